// gala-encode's work: a trained model over every (episode, start frame) of a dataset,
// written as a latent-code sidecar next to the shards.
#include <filesystem>

#include "core/hash.h"
#include "core/log.h"
#include "core/progress.h"
#include "pairs/latent_codes.h"
#include "pairs/pair_file.h"
#include "shard/reader.h"
#include "train/trainer.h"

namespace gala::train {

Result<std::string> encode_dataset(const std::string& checkpoint, const std::string& dataset,
                                   const EncodeOptions& o) {
  namespace fs = std::filesystem;
  if (o.horizon < 1) return invalid_argument("horizon must be at least 1 frame", ErrorContext{.field = "horizon"});
  if (o.batch_size < 1) return invalid_argument("batch size must be at least 1", ErrorContext{.field = "batch"});
  GALA_ASSIGN_OR_RETURN(auto encoder, LatentEncoder::load(checkpoint, o.threads));
  GALA_ASSIGN_OR_RETURN(const auto ds, shard::Dataset::open(dataset));
  // the training pipeline's normalisation, without augmentation or reversal, goal at s + H
  pairs::SamplerOptions so = encoder->config().data.sampler;
  so.augment = false;
  so.reverse_probability = 0;
  so.interval = {pairs::IntervalUnit::kFrames, double(o.horizon), double(o.horizon)};
  so.num_points = encoder->num_points();
  so.pairs_per_epoch = 0;
  auto sampler_r = pairs::PairSampler::create(ds, so);
  if (!sampler_r.is_ok()) return Status(sampler_r.status()).with_path(dataset);
  const pairs::PairSampler& sampler = *sampler_r;

  pairs::LatentCodes out;
  out.codes_per_frame = encoder->codes_per_pair();
  out.codebook_size = encoder->codebook_size();
  out.horizon = o.horizon;
  out.description = {{"checkpoint", fs::path(checkpoint).filename().string()},
                     {"checkpoint_step", encoder->info().step},
                     {"config_hash", hex64(xxh64(encoder->info().config.dump()))},
                     {"dataset_manifest_hash", dataset_manifest_hash(dataset)},
                     {"training_manifest_hash", encoder->info().manifest_hash},
                     {"uemr", encoder->config().model.uemr},
                     {"latent_tokens", encoder->config().model.latent_tokens},
                     {"num_points", encoder->num_points()},
                     {"sampler", pairs::options_to_json(so)}};

  struct Pending {
    size_t episode;
    int frame;
  };
  std::vector<Pending> pending;
  pairs::PairBatch batch;
  batch.resize(o.batch_size, sampler.num_points());
  const auto flush = [&]() -> Status {
    if (pending.empty()) return Status::ok();
    batch.size = int(pending.size());
    GALA_ASSIGN_OR_RETURN(const auto codes, encoder->encode(batch));
    for (size_t i = 0; i < pending.size(); ++i)
      std::copy_n(codes.data() + i * size_t(out.codes_per_frame), out.codes_per_frame,
                  out.at(pending[i].episode, pending[i].frame));
    pending.clear();
    batch.size = o.batch_size;
    return Status::ok();
  };
  int64_t total = 0;
  for (int64_t e = 0; e < sampler.num_episodes(); ++e) total += sampler.episode(e).num_frames();
  Progress progress("encode", total, "frames", {.quiet = o.quiet});
  std::vector<int> goals;
  for (int64_t e = 0; e < sampler.num_episodes(); ++e) {
    const auto& ep = sampler.episode(e);
    const size_t ord = out.add_episode(ep.id(), ep.num_frames());
    for (int s = 0; s < ep.num_frames(); ++s) {
      sampler.goals_of(e, s, &goals);
      if (goals.empty()) continue;  // no pair: the row stays kNoCode
      const pairs::PairSpec spec{.episode = e, .start_frame = s, .goal_frame = s + o.horizon};
      // point subset keyed by (episode ordinal, start frame)
      GALA_RETURN_IF_ERROR(sampler.fill_spec(spec, false, s, e, &batch, int(pending.size())));
      pending.push_back({ord, s});
      if (int(pending.size()) == o.batch_size) GALA_RETURN_IF_ERROR(flush());
    }
    progress.add(ep.num_frames());
  }
  GALA_RETURN_IF_ERROR(flush());
  progress.finish();
  std::string path = o.output;
  if (path.empty()) {
    const fs::path root = fs::is_directory(dataset) ? fs::path(dataset) : fs::path(dataset).parent_path();
    path = (root / ("latent-codes-h" + std::to_string(o.horizon) + ".glc")).string();
  }
  GALA_RETURN_IF_ERROR(pairs::write_latent_codes(path, out));
  return path;
}

}  // namespace gala::train
