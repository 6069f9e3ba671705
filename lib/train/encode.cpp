// gala-encode's work: a trained model over every (episode, start frame) of a dataset,
// written as a latent-code sidecar next to the shards.
#include <filesystem>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/hash.h"
#include "core/log.h"
#include "core/file.h"
#include "core/progress.h"
#include "pairs/annotations.h"
#include "pairs/features.h"
#include "pairs/latent_codes.h"
#include "pairs/pair_file.h"
#include "shard/reader.h"
#include "train/trainer.h"

namespace gala::train {

namespace {

// the codebook as description JSON: K rows of code_dim floats
nlohmann::json codebook_json(const std::vector<float>& flat, int codes) {
  nlohmann::json rows = nlohmann::json::array();
  const size_t dim = codes > 0 ? flat.size() / size_t(codes) : 0;
  for (int k = 0; k < codes; ++k)
    rows.push_back(std::vector<float>(flat.begin() + std::ptrdiff_t(size_t(k) * dim),
                                      flat.begin() + std::ptrdiff_t(size_t(k + 1) * dim)));
  return rows;
}

// the visual file beside a geometric one: x<ext> → x.visual<ext> (else + ".visual" + ext)
std::string visual_sibling(const std::string& geometric_path, const std::string& ext) {
  if (geometric_path.size() >= ext.size() &&
      geometric_path.compare(geometric_path.size() - ext.size(), ext.size(), ext) == 0)
    return geometric_path.substr(0, geometric_path.size() - ext.size()) + ".visual" + ext;
  return geometric_path + ".visual" + ext;
}

// where outputs go by default: the dataset's folder (a shard's or manifest's parent)
std::filesystem::path dataset_folder(const std::string& dataset) {
  namespace fs = std::filesystem;
  return fs::is_directory(dataset) ? fs::path(dataset) : fs::path(dataset).parent_path();
}

// one sidecar per branch the model has
struct Branch {
  pairs::LatentCodes codes;
  bool visual = false;
};

Status check_encode_options(const EncodeOptions& o) {
  if (o.horizon < 1) return invalid_argument("horizon must be at least 1 frame", ErrorContext{.field = "horizon"});
  if (o.batch_size < 1) return invalid_argument("batch size must be at least 1", ErrorContext{.field = "batch"});
  return Status::ok();
}

// the training pipeline's normalisation, without augmentation or reversal, goal at s + H
Result<pairs::SamplerOptions> encode_sampler_options(const LatentEncoder& encoder, const std::string& checkpoint,
                                                     const EncodeOptions& o) {
  pairs::SamplerOptions so = encoder.config().data.sampler;
  so.augment = false;
  so.reverse_probability = 0;
  so.interval = {pairs::IntervalUnit::kFrames, double(o.horizon), double(o.horizon)};
  so.num_points = encoder.num_points();
  so.pairs_per_epoch = 0;
  if (encoder.has_visual()) {
    if (!o.camera.empty()) so.camera = o.camera;
    if (so.camera.empty())
      return invalid_argument(
          "the model's visual branch was trained from a pair file: name the camera stream (--camera)",
          ErrorContext{.path = checkpoint, .field = "camera"});
    so.image_size = encoder.image_size();
  } else {
    so.camera.clear();
  }
  return so;
}

// the description every sidecar shares: where the codes come from and how pairs were made
nlohmann::json common_description(const LatentEncoder& encoder, const std::string& checkpoint,
                                  const std::string& dataset, const pairs::SamplerOptions& so) {
  return {{"checkpoint", std::filesystem::path(checkpoint).filename().string()},
          {"checkpoint_step", encoder.info().step},
          {"config_hash", hex64(xxh64(encoder.info().config.dump()))},
          {"dataset_manifest_hash", dataset_manifest_hash(dataset)},
          {"training_manifest_hash", encoder.info().manifest_hash},
          {"uemr", encoder.config().model.uemr},
          {"num_points", encoder.num_points()},
          {"sampler", pairs::options_to_json(so)}};
}

Branch make_branch(bool visual, int codes_per_frame, int codebook_size, const nlohmann::json& description,
                   int horizon) {
  Branch b;
  b.visual = visual;
  b.codes.codes_per_frame = codes_per_frame;
  b.codes.codebook_size = codebook_size;
  b.codes.description = description;
  b.codes.horizon = horizon;
  return b;
}

// the geometric branch first, then the visual one
std::vector<Branch> make_branches(const LatentEncoder& encoder, const nlohmann::json& common,
                                  const pairs::SamplerOptions& so, int horizon) {
  std::vector<Branch> branches;
  const auto& mc = encoder.config().model;
  if (encoder.has_geometric()) {
    nlohmann::json d = common;
    d.update({{"branch", "geometric"},
              {"latent_tokens", mc.latent_tokens},
              {"code_dim", mc.code_dim},
              {"codebook", codebook_json(encoder.codebook(), mc.codebook_size)}});
    branches.push_back(make_branch(false, encoder.codes_per_pair(), encoder.codebook_size(), d, horizon));
  }
  if (encoder.has_visual()) {
    nlohmann::json d = common;
    d.update({{"branch", "visual"},
              {"latent_tokens", mc.visual.latent_tokens},
              {"code_dim", mc.visual.code_dim},
              {"camera", so.camera},
              {"image_size", encoder.image_size()},
              {"codebook", codebook_json(encoder.visual_codebook(), mc.visual.codebook_size)}});
    branches.push_back(make_branch(true, encoder.visual_codes_per_pair(), encoder.visual_codebook_size(), d, horizon));
  }
  return branches;
}

// encodes every (episode, start frame) with a pair into the branches' rows, a batch at a time
Status encode_pairs(const LatentEncoder& encoder, const pairs::PairSampler& sampler, const EncodeOptions& o,
                    std::vector<Branch>& branches) {
  struct Pending {
    size_t episode;
    int frame;
  };
  std::vector<Pending> pending;
  pairs::PairBatch batch;
  sampler.prepare_batch(o.batch_size, &batch);
  const auto flush = [&]() -> Status {
    if (pending.empty()) return Status::ok();
    batch.size = int(pending.size());
    GALA_ASSIGN_OR_RETURN(const PairCodes codes, encoder.encode(batch));
    for (auto& b : branches) {
      const std::vector<int32_t>& src = b.visual ? codes.visual : codes.geometric;
      const size_t w = size_t(b.codes.codes_per_frame);
      for (size_t i = 0; i < pending.size(); ++i)
        std::copy_n(src.data() + i * w, w, b.codes.at(pending[i].episode, pending[i].frame));
    }
    pending.clear();
    batch.size = o.batch_size;
    return Status::ok();
  };
  int64_t total = 0;
  for (int64_t e = 0; e < sampler.num_episodes(); ++e) total += sampler.num_frames(e);
  Progress progress("encode", total, "frames", {.quiet = o.quiet});
  std::vector<int> goals;
  for (int64_t e = 0; e < sampler.num_episodes(); ++e) {
    const int frames = sampler.num_frames(e);
    size_t ord = 0;
    for (auto& b : branches) ord = b.codes.add_episode(sampler.episode_id(e), frames);
    for (int s = 0; s < frames; ++s) {
      sampler.goals_of(e, s, &goals);
      if (goals.empty()) continue;  // no pair: the row stays kNoCode
      const pairs::PairSpec spec{.episode = e, .start_frame = s, .goal_frame = s + o.horizon};
      // point subset keyed by (episode ordinal, start frame)
      GALA_RETURN_IF_ERROR(sampler.fill_spec(spec, false, s, e, &batch, int(pending.size())));
      pending.push_back({ord, s});
      if (int(pending.size()) == o.batch_size) GALA_RETURN_IF_ERROR(flush());
    }
    progress.add(frames);
  }
  GALA_RETURN_IF_ERROR(flush());
  progress.finish();
  return Status::ok();
}

// the sidecars: the geometric one at `output` (default: in the dataset's folder), the visual one beside it
Result<std::vector<std::string>> write_branches(const std::vector<Branch>& branches, const std::string& dataset,
                                                const EncodeOptions& o) {
  std::string path = o.output;
  if (path.empty()) path = (dataset_folder(dataset) / ("latent-codes-h" + std::to_string(o.horizon) + ".glc")).string();
  std::vector<std::string> written;
  for (const auto& b : branches) {
    const std::string p = b.visual ? visual_codes_path(path) : path;
    GALA_RETURN_IF_ERROR(pairs::write_latent_codes(p, b.codes));
    written.push_back(p);
  }
  return written;
}

// one annotated transition to encode, and the line that asked for it
struct Transition {
  int64_t episode = 0;  // dataset ordinal
  int start = 0;
  int goal = 0;
  int line = 0;
};

// the distinct (episode, start, goal) of the annotation file, in first-seen order
Result<std::vector<Transition>> read_transitions(const std::string& path, const pairs::PairSampler& sampler,
                                                 const shard::Dataset& ds, int horizon) {
  GALA_ASSIGN_OR_RETURN(const std::vector<pairs::Annotation> annotations,
                        pairs::read_annotations(path, /*require_label=*/false));
  std::vector<Transition> out;
  std::map<std::tuple<int64_t, int, int>, size_t> seen;
  for (const pairs::Annotation& a : annotations) {
    const auto bad = [&](const std::string& what, const char* field) {
      return invalid_argument("line " + std::to_string(a.line) + ": " + what,
                              ErrorContext{.path = path, .episode = a.episode, .field = field});
    };
    Transition t{.start = a.start, .goal = a.goal.value_or(a.start + horizon), .line = int(a.line)};
    t.episode = ds.find(a.episode);
    if (t.episode < 0) return bad("episode is not in the dataset", "episode");
    const int frames = sampler.num_frames(t.episode);
    if (t.start < 0 || t.start >= frames || t.goal >= frames)
      return bad("frames " + std::to_string(t.start) + "→" + std::to_string(t.goal) + " outside the episode's " +
                     std::to_string(frames),
                 "start");
    if (t.goal <= t.start) return bad("goal must come after start", "goal");
    if (seen.emplace(std::tuple{t.episode, t.start, t.goal}, out.size()).second) out.push_back(t);
  }
  if (out.empty()) return invalid_argument("no annotated transitions", ErrorContext{.path = path});
  return out;
}

// post-quantisation latent of `codes` (codes_per_pair entries) from a flat codebook
void append_latent(const int32_t* codes, int count, const std::vector<float>& codebook, int code_dim,
                   std::vector<float>* out) {
  for (int c = 0; c < count; ++c) {
    const float* row = codebook.data() + size_t(codes[c]) * size_t(code_dim);
    out->insert(out->end(), row, row + code_dim);
  }
}


}  // namespace

Result<std::vector<std::string>> encode_transitions(const std::string& checkpoint, const std::string& dataset,
                                                    const EncodeOptions& o) {
  namespace fs = std::filesystem;
  GALA_RETURN_IF_ERROR(check_encode_options(o));
  if (o.annotations.empty()) return invalid_argument("no annotation file", ErrorContext{.field = "annotations"});
  GALA_ASSIGN_OR_RETURN(auto encoder, LatentEncoder::load(checkpoint, o.threads));
  GALA_ASSIGN_OR_RETURN(const auto ds, shard::Dataset::open(dataset));
  GALA_ASSIGN_OR_RETURN(const pairs::SamplerOptions so, encode_sampler_options(*encoder, checkpoint, o));
  auto sampler = pairs::PairSampler::create(ds, so);
  if (!sampler.is_ok()) return Status(sampler.status()).with_path(dataset);
  GALA_ASSIGN_OR_RETURN(const std::vector<Transition> transitions,
                        read_transitions(o.annotations, *sampler, ds, o.horizon));

  const auto& mc = encoder->config().model;
  struct Out {
    bool visual;
    int code_dim;
    std::vector<float> codebook;
    pairs::FeatureTable table;
  };
  std::vector<Out> outs;
  const nlohmann::json common = common_description(*encoder, checkpoint, dataset, so);
  const auto add_out = [&](bool visual, int code_dim, std::vector<float> codebook, int per_pair) {
    Out x{.visual = visual, .code_dim = code_dim, .codebook = std::move(codebook)};
    x.table.dim = per_pair * code_dim;
    x.table.description = common;
    x.table.description.update({{"method", "gala"},
                                {"branch", visual ? "visual" : "geometric"},
                                {"feature", "post-quantisation latent (codebook rows of the pair's codes)"},
                                {"annotations", fs::path(o.annotations).filename().string()}});
    for (int64_t e = 0; e < sampler->num_episodes(); ++e) x.table.episodes.push_back(sampler->episode_id(e));
    outs.push_back(std::move(x));
  };
  if (encoder->has_geometric()) add_out(false, mc.code_dim, encoder->codebook(), encoder->codes_per_pair());
  if (encoder->has_visual())
    add_out(true, mc.visual.code_dim, encoder->visual_codebook(), encoder->visual_codes_per_pair());

  pairs::PairBatch batch;
  sampler->prepare_batch(o.batch_size, &batch);
  std::vector<const Transition*> pending;
  const auto flush = [&]() -> Status {
    if (pending.empty()) return Status::ok();
    batch.size = int(pending.size());
    GALA_ASSIGN_OR_RETURN(const PairCodes codes, encoder->encode(batch));
    for (auto& x : outs) {
      const std::vector<int32_t>& src = x.visual ? codes.visual : codes.geometric;
      const int w = x.visual ? encoder->visual_codes_per_pair() : encoder->codes_per_pair();
      for (size_t i = 0; i < pending.size(); ++i) {
        x.table.keys.push_back({.episode = int32_t(pending[i]->episode),
                                .start = pending[i]->start,
                                .goal = pending[i]->goal});
        append_latent(src.data() + i * size_t(w), w, x.codebook, x.code_dim, &x.table.values);
      }
    }
    pending.clear();
    batch.size = o.batch_size;
    return Status::ok();
  };
  Progress progress("encode", int64_t(transitions.size()), "transitions", {.quiet = o.quiet});
  for (const Transition& t : transitions) {
    const pairs::PairSpec spec{.episode = t.episode, .start_frame = t.start, .goal_frame = t.goal};
    const int slot = int(pending.size());
    // point subset keyed like gala-encode's dense rows: (episode ordinal, start frame)
    GALA_RETURN_IF_ERROR(sampler->fill_spec(spec, false, t.start, t.episode, &batch, slot));
    const pairs::PairInfo& info = batch.info[size_t(slot)];
    if (encoder->has_geometric() && !info.valid[0] && !info.valid[1])
      return invalid_argument("no hand is valid at both the start and the goal (line " + std::to_string(t.line) + ")",
                              ErrorContext{.path = o.annotations, .episode = sampler->episode_id(t.episode)});
    pending.push_back(&t);
    if (int(pending.size()) == o.batch_size) GALA_RETURN_IF_ERROR(flush());
    progress.add(1);
  }
  GALA_RETURN_IF_ERROR(flush());
  progress.finish();

  std::string path = o.output;
  if (path.empty()) path = (dataset_folder(dataset) / (fs::path(o.annotations).stem().string() + ".glf")).string();
  std::vector<std::string> written;
  for (const auto& x : outs) {
    const std::string p = x.visual ? visual_sibling(path, ".glf") : path;
    GALA_RETURN_IF_ERROR(pairs::write_features(p, x.table));
    written.push_back(p);
  }
  return written;
}

std::string visual_codes_path(const std::string& geometric_path) { return visual_sibling(geometric_path, ".glc"); }

Result<std::vector<std::string>> encode_dataset(const std::string& checkpoint, const std::string& dataset,
                                                const EncodeOptions& o) {
  GALA_RETURN_IF_ERROR(check_encode_options(o));
  GALA_ASSIGN_OR_RETURN(auto encoder, LatentEncoder::load(checkpoint, o.threads));
  GALA_ASSIGN_OR_RETURN(const auto ds, shard::Dataset::open(dataset));
  GALA_ASSIGN_OR_RETURN(const pairs::SamplerOptions so, encode_sampler_options(*encoder, checkpoint, o));
  auto sampler = pairs::PairSampler::create(ds, so);
  if (!sampler.is_ok()) return Status(sampler.status()).with_path(dataset);
  const nlohmann::json common = common_description(*encoder, checkpoint, dataset, so);
  std::vector<Branch> branches = make_branches(*encoder, common, so, o.horizon);
  GALA_RETURN_IF_ERROR(encode_pairs(*encoder, *sampler, o, branches));
  return write_branches(branches, dataset, o);
}

}  // namespace gala::train
