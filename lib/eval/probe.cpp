// Motion probe: examples from episodes and latent-code sidecars, the Eigen MLP and its
// Adam training loop, and the seed-averaged report.
#include "eval/probe.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <numeric>
#include <optional>
#include <regex>
#include <unordered_map>

#include "core/hash.h"
#include "core/parallel.h"
#include "core/rng.h"
#include "eval/probe_metrics.h"
#include "geometry/transform.h"

namespace gala::eval {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// side of a state entry from its name: a left/right prefix, else the right side (gala's
// single-arm convention: DROID and the synthetic gripper log the right arm)
Side side_of_name(const std::string& name) {
  const std::string n = lower(name);
  if (n.rfind("left", 0) == 0 || n.rfind("l_", 0) == 0) return Side::kLeft;
  return Side::kRight;
}

// what one episode contributes, kept after the pass over the dataset
struct EpisodeData {
  std::string id, embodiment;
  int frames = 0;
  int layout = 0;                 // index into the finger-joint layouts
  std::vector<int> state_column;  // per state entry: its column in the state block
  std::vector<float> state;       // frames × state dims
  std::vector<uint8_t> valid;     // frames × 2, at shard::Episode::slot(frame, side)
  std::vector<double> pose;       // frames × 2 × 16 (T_ref_wrist)

  bool valid_at(int frame, Side side) const { return valid[shard::Episode::slot(frame, side)] != 0; }
  std::span<const double, 16> pose_at(int frame, Side side) const {
    return std::span<const double, 16>(pose.data() + shard::Episode::slot(frame, side) * 16, 16);
  }
  std::vector<size_t> sidecar_episode;  // per source: ordinal in that sidecar
};

// a code row: true with codes, false when every value is kNoCode; errors on a mixed or
// out-of-range row
}  // namespace

Result<bool> LatentSource::row_has_codes(const int32_t* c, const std::string& episode, int frame) const {
  const ErrorContext where{.path = name, .episode = episode, .frame = frame, .field = "codes"};
  int none = 0;
  for (int k = 0; k < codes.codes_per_frame; ++k) {
    if (c[k] == pairs::kNoCode) {
      ++none;
    } else if (c[k] < 0 || c[k] >= codes.codebook_size) {
      return data_loss(fmt::format("code {} of episode '{}' frame {} in {} is outside [0, {})", c[k], episode, frame,
                                   name, codes.codebook_size),
                       where);
    }
  }
  if (none == 0) return true;
  if (none == codes.codes_per_frame) return false;
  return data_loss(fmt::format("the row of episode '{}' frame {} in {} mixes codes and -1", episode, frame, name),
                   where);
}

const char* to_string(ProbeSplit s) {
  switch (s) {
    case ProbeSplit::kTrain:
      return "train";
    case ProbeSplit::kValidation:
      return "validation";
    case ProbeSplit::kTest:
      return "test";
  }
  return "?";
}

ProbeSplit probe_split(std::string_view id, const SplitOptions& o) {
  const double u = double(xxh64(id, o.seed) >> 11) * 0x1.0p-53;
  if (u < o.train) return ProbeSplit::kTrain;
  if (u < o.train + o.validation) return ProbeSplit::kValidation;
  return ProbeSplit::kTest;
}

// ---------------------------------------------------------------------------------------
// latent sources

void LatentSource::feature(const int32_t* c, float* out) const {
  for (int k = 0; k < codes.codes_per_frame; ++k, out += code_dim) {
    if (one_hot) {
      std::fill_n(out, code_dim, 0.f);
      out[c[k]] = 1.f;
    } else {
      std::copy_n(codebook.data() + size_t(c[k]) * size_t(code_dim), code_dim, out);
    }
  }
}

Result<LatentSource> make_latent_source(pairs::LatentCodes codes, std::string name) {
  LatentSource s;
  s.name = std::move(name);
  const auto bad = [&](const std::string& field, const std::string& what) {
    return invalid_argument(what, {.path = s.name, .field = field});
  };
  const nlohmann::json& d = codes.description;
  const int K = codes.codebook_size;
  if (K <= 0) return bad("header.codebook_size", "codebook size is zero");
  if (d.is_object() && d.contains("branch")) {
    if (!d["branch"].is_string()) return bad("description.branch", "branch is not a string");
    s.branch = d["branch"].get<std::string>();
  }
  int declared_dim = 0;
  if (d.is_object() && d.contains("code_dim")) {
    if (!d["code_dim"].is_number_integer() || d["code_dim"].get<int>() <= 0)
      return bad("description.code_dim", "code_dim is not a positive integer");
    declared_dim = d["code_dim"].get<int>();
  }
  if (d.is_object() && d.contains("codebook")) {
    const auto& cb = d["codebook"];
    if (!cb.is_array() || int(cb.size()) != K)
      return bad("description.codebook",
                 fmt::format("codebook has {} rows, the header says {} codes", cb.is_array() ? cb.size() : 0, K));
    for (int k = 0; k < K; ++k) {
      const auto& row = cb[size_t(k)];
      if (!row.is_array() || row.empty())
        return bad("description.codebook", fmt::format("codebook row {} is not a list of numbers", k));
      if (k == 0) s.code_dim = int(row.size());
      if (int(row.size()) != s.code_dim)
        return bad("description.codebook",
                   fmt::format("codebook row {} has {} values, row 0 has {}", k, row.size(), s.code_dim));
      for (const auto& v : row) {
        if (!v.is_number() || !std::isfinite(v.get<double>()))
          return bad("description.codebook", fmt::format("codebook row {} has a value that is not a finite number", k));
        s.codebook.push_back(v.get<float>());
      }
    }
    if (declared_dim && declared_dim != s.code_dim)
      return bad("description.code_dim",
                 fmt::format("code_dim {} but codebook rows have {} values", declared_dim, s.code_dim));
  } else {
    s.one_hot = true;
    s.code_dim = K;
  }
  s.codes = std::move(codes);
  return s;
}

Result<LatentSource> load_latent_source(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(pairs::LatentCodes c, pairs::read_latent_codes(path));
  return make_latent_source(std::move(c), path);
}

// ---------------------------------------------------------------------------------------
// examples

int64_t ProbeExamples::count(ProbeSplit s) const { return std::count(split.begin(), split.end(), s); }
int64_t ProbeExamples::episodes_in(ProbeSplit s) const {
  return std::count(episode_split.begin(), episode_split.end(), s);
}

namespace {

// the options that can be checked before any file is read
Status check_input_options(const std::vector<LatentSource>& sources, const std::vector<FeatureSource>& features,
                           const ProbeInputOptions& o) {
  if (!(o.split.train > 0) || o.split.validation < 0 || o.split.train + o.split.validation >= 1.0 + 1e-12)
    return invalid_argument(fmt::format("split fractions {} (train) and {} (validation) must be positive, leaving room "
                                        "for a test split",
                                        o.split.train, o.split.validation),
                            {.field = "split"});
  if (!o.use_state && sources.empty() && features.empty())
    return invalid_argument("no probe input: the state is disabled and no latent-code or feature file is given");
  return Status::ok();
}

// horizon: the sidecars and the dense feature files agree with each other and with the option
Result<int> agreed_horizon(const std::vector<LatentSource>& sources, const std::vector<FeatureSource>& features,
                           int option) {
  int horizon = option;
  std::string horizon_from = horizon > 0 ? "the horizon option" : "";
  const auto agree = [&](const std::string& name, int h, const char* field) -> Status {
    if (horizon <= 0) {
      horizon = h;
      horizon_from = name;
    } else if (h != horizon) {
      return invalid_argument(
          fmt::format("horizon mismatch: {} has horizon {}, {} has {}", name, h, horizon_from, horizon),
          {.path = name, .field = field});
    }
    return Status::ok();
  };
  for (const auto& s : sources) GALA_RETURN_IF_ERROR(agree(s.name, s.codes.horizon, "header.horizon"));
  for (const auto& f : features)
    if (f.horizon > 0) GALA_RETURN_IF_ERROR(agree(f.name, f.horizon, "description.horizon"));
  if (horizon <= 0)
    return invalid_argument(
        "no horizon: give one when no latent-code file or dense feature file (description.horizon) is given",
        {.field = "horizon"});
  return horizon;
}

Result<std::regex> finger_regex(const std::string& pattern) {
  try {
    return std::regex(pattern, std::regex::ECMAScript | std::regex::icase);
  } catch (const std::regex_error& e) {
    return invalid_argument(fmt::format("finger-joint regex '{}' is invalid: {}", pattern, e.what()),
                            {.field = "finger_joints"});
  }
}

// what the pass over the dataset gathers: per episode its arrays, over the dataset the
// state layouts and embodiments
struct DatasetPass {
  std::vector<EpisodeData> eps;
  std::map<std::string, int> state_column;  // name → column of the state block
  std::vector<std::string> state_names_union;
  std::map<std::string, int> embodiment_index;
  std::map<std::pair<std::string, std::vector<std::string>>, int> layouts;
};

// the finger joints of one state layout: the state names the regex finds, per side
FingerJoints finger_joints_of(const std::string& embodiment, const std::vector<std::string>& names,
                              const std::regex& finger_re, double gripper_rad_per_unit) {
  FingerJoints fj;
  fj.embodiment = embodiment;
  for (size_t k = 0; k < names.size(); ++k) {
    if (!std::regex_search(names[k], finger_re)) continue;
    const int side = index_of(side_of_name(names[k]));
    fj.names[side].push_back(names[k]);
    fj.index[side].push_back(int(k));
    fj.scale[side].push_back(lower(names[k]).find("gripper") != std::string::npos ? gripper_rad_per_unit : 1.0);
  }
  return fj;
}

// the state columns, embodiment and finger-joint layout of episode `e` (state `names`);
// a layout seen for the first time joins ex->finger_joints
void add_layout(const std::vector<std::string>& names, const std::regex& finger_re, const ProbeInputOptions& o,
                EpisodeData* e, DatasetPass* pass, ProbeExamples* ex) {
  for (const auto& n : names) {
    auto [it, fresh] = pass->state_column.emplace(n, int(pass->state_names_union.size()));
    if (fresh) pass->state_names_union.push_back(n);
    e->state_column.push_back(it->second);
  }
  pass->embodiment_index.emplace(e->embodiment, int(pass->embodiment_index.size()));
  auto [lit, fresh] = pass->layouts.emplace(std::make_pair(e->embodiment, names), int(ex->finger_joints.size()));
  if (fresh) {
    FingerJoints fj = finger_joints_of(e->embodiment, names, finger_re, o.gripper_rad_per_unit);
    for (int side = 0; side < 2; ++side) ex->finger_slots = std::max(ex->finger_slots, int(fj.index[side].size()));
    ex->finger_joints.push_back(std::move(fj));
  }
  e->layout = lit->second;
}

// the arrays the targets need: state, validity and wrist poses
void copy_arrays(const shard::EpisodeView& v, EpisodeData* e) {
  const auto st = v.raw("state");
  e->state.assign(reinterpret_cast<const float*>(st.data()), reinterpret_cast<const float*>(st.data()) + st.size() / 4);
  e->valid.resize(size_t(e->frames) * 2);
  e->pose.resize(size_t(e->frames) * 2 * 16);
  for (int f = 0; f < e->frames; ++f)
    for (const Side side : kSides) {
      const size_t slot = shard::Episode::slot(f, side);
      e->valid[slot] = v.valid(f, side) ? 1 : 0;
      std::ranges::copy(v.pose(f, side), e->pose.begin() + ptrdiff_t(slot) * 16);
    }
}

using SidecarIndex = std::vector<std::unordered_map<std::string, size_t>>;  // per source: episode id → ordinal

SidecarIndex index_sidecars(const std::vector<LatentSource>& sources) {
  SidecarIndex index(sources.size());
  for (size_t k = 0; k < sources.size(); ++k)
    for (size_t i = 0; i < sources[k].codes.episode_ids.size(); ++i)
      index[k].emplace(sources[k].codes.episode_ids[i], i);
  return index;
}

// the ordinal of episode `e` in each sidecar; an error when one lacks it or has another
// number of frames
Status match_sidecars(const std::vector<LatentSource>& sources, const SidecarIndex& index, EpisodeData* e) {
  for (size_t k = 0; k < sources.size(); ++k) {
    const auto it = index[k].find(e->id);
    if (it == index[k].end())
      return not_found(fmt::format("episode '{}' is not in latent-code file {}", e->id, sources[k].name),
                       {.path = sources[k].name, .episode = e->id});
    const int frames = sources[k].codes.episode_frames[it->second];
    if (frames != e->frames)
      return invalid_argument(fmt::format("episode '{}' has {} frames in the dataset but {} in latent-code file {}",
                                          e->id, e->frames, frames, sources[k].name),
                              {.path = sources[k].name, .episode = e->id, .field = "episodes.frames"});
    e->sidecar_episode.push_back(it->second);
  }
  return Status::ok();
}

// pass over the dataset: state layouts, finger joints, the arrays the targets need
Result<DatasetPass> read_dataset(const shard::Dataset& dataset, const std::vector<LatentSource>& sources,
                                 const std::regex& finger_re, const ProbeInputOptions& o, ProbeExamples* ex) {
  const SidecarIndex sidecar_index = index_sidecars(sources);
  DatasetPass pass;
  pass.eps.resize(static_cast<size_t>(dataset.num_episodes()));
  for (int64_t i = 0; i < dataset.num_episodes(); ++i) {
    GALA_ASSIGN_OR_RETURN(shard::EpisodeView v, dataset.episode(i));
    EpisodeData& e = pass.eps[size_t(i)];
    e.id = v.id();
    e.embodiment = v.embodiment();
    e.frames = v.num_frames();
    add_layout(v.info().state_names, finger_re, o, &e, &pass, ex);
    copy_arrays(v, &e);
    GALA_RETURN_IF_ERROR(match_sidecars(sources, sidecar_index, &e));
  }
  return pass;
}

// where each block starts in an input row; -1 for a block that is absent
struct InputLayout {
  int state_at = -1, embodiment_at = -1, side_at = -1;
  std::vector<int> source_at;   // per source
  std::vector<int> feature_at;  // per feature file
};

// the input blocks: state, embodiment one-hot, side one-hot, one per sidecar, one per feature file
InputLayout lay_out_inputs(const DatasetPass& pass, const std::vector<LatentSource>& sources,
                           const std::vector<FeatureSource>& features, bool use_state, ProbeExamples* ex) {
  auto add_block = [&](std::string name, int size, std::string detail) {
    ex->blocks.push_back({std::move(name), ex->input_dim, size, std::move(detail)});
    ex->input_dim += size;
  };
  InputLayout at;
  if (use_state && !pass.state_names_union.empty()) {
    at.state_at = ex->input_dim;
    add_block("state", int(pass.state_names_union.size()),
              pass.eps.empty() || pass.state_names_union.size() == pass.eps.front().state_column.size()
                  ? "start-frame state"
                  : "start-frame state, union of the episodes' state names (absent entries 0)");
  }
  if (use_state && pass.embodiment_index.size() > 1) {
    at.embodiment_at = ex->input_dim;
    add_block("embodiment", int(pass.embodiment_index.size()), "one-hot");
  }
  at.side_at = ex->input_dim;
  add_block("side", 2, "one-hot (left, right)");
  for (const auto& s : sources) {
    at.source_at.push_back(ex->input_dim);
    const std::string label = s.branch.empty() ? std::filesystem::path(s.name).filename().string() : s.branch;
    add_block(label, s.feature_dim(),
              s.one_hot ? fmt::format("{} codes one-hot over {} (no codebook in the description)",
                                      s.codes.codes_per_frame, s.codes.codebook_size)
                        : fmt::format("{} codes x {}-d codebook", s.codes.codes_per_frame, s.code_dim));
  }
  for (const auto& f : features) {
    at.feature_at.push_back(ex->input_dim);
    add_block(f.label, f.dim(), f.detail());
  }
  return at;
}

// what every example of the dataset shares
struct ExampleInputs {
  const std::vector<LatentSource>& sources;
  const std::vector<FeatureSource>& features;
  const InputLayout& at;
  const std::map<std::string, int>& embodiment_index;
  int horizon;
};

// true when every sidecar has codes for start frame `s` of `e`, false when one has none
Result<bool> all_sources_have_codes(const std::vector<LatentSource>& sources, const EpisodeData& e, int s) {
  for (size_t k = 0; k < sources.size(); ++k) {
    GALA_ASSIGN_OR_RETURN(const bool has,
                          sources[k].row_has_codes(sources[k].codes.at(e.sidecar_episode[k], s), e.id, s));
    if (!has) return false;
  }
  return true;
}

// the row of the pair (s, g) of `e` in each feature file; not_found naming the first
// file without one
Status feature_rows(const std::vector<FeatureSource>& features, const EpisodeData& e, int s, int g,
                    std::vector<int64_t>* rows) {
  rows->resize(features.size());
  for (size_t k = 0; k < features.size(); ++k) {
    (*rows)[k] = features[k].find(e.id, s, g);
    if ((*rows)[k] < 0)
      return not_found(fmt::format("feature file {} has no row for episode '{}' start {} goal {} (the pair (s, s + {}), "
                                   "some side valid at both ends)",
                                   features[k].name, e.id, s, g, g - s),
                       {.path = features[k].name, .episode = e.id, .frame = s, .field = "keys"});
  }
  return Status::ok();
}

// the input row of (e, start frame s, side): zeros but for the blocks that apply;
// `rows` are the pair's rows in the feature files
void append_input(const ExampleInputs& in, const EpisodeData& e, int s, size_t side,
                  const std::vector<int64_t>& rows, ProbeExamples* ex) {
  const size_t row = ex->inputs.size();
  ex->inputs.resize(row + size_t(ex->input_dim), 0.f);
  float* x = ex->inputs.data() + row;
  const size_t ds = e.state_column.size();
  const float* st = e.state.data() + size_t(s) * ds;
  if (in.at.state_at >= 0)
    for (size_t k = 0; k < ds; ++k) x[in.at.state_at + e.state_column[k]] = st[k];
  if (in.at.embodiment_at >= 0) x[in.at.embodiment_at + in.embodiment_index.at(e.embodiment)] = 1.f;
  x[in.at.side_at + side] = 1.f;
  for (size_t k = 0; k < in.sources.size(); ++k)
    in.sources[k].feature(in.sources[k].codes.at(e.sidecar_episode[k], s), x + in.at.source_at[k]);
  for (size_t k = 0; k < in.features.size(); ++k)
    std::copy_n(in.features[k].row(rows[k]), in.features[k].dim(), x + in.at.feature_at[k]);
}

// the targets of (e, s → g, hand): Δp and ΔR in the start wrist frame, Δq of the finger joints
void append_targets(const EpisodeData& e, const FingerJoints& fj, int s, int g, Side hand, ProbeExamples* ex) {
  const size_t side = size_t(index_of(hand));
  const auto Ts = e.pose_at(s, hand), Tg = e.pose_at(g, hand);
  const Eigen::Matrix3d Rs = geometry::pose_rotation(Ts), Rg = geometry::pose_rotation(Tg);
  const Eigen::Vector3d dp = Rs.transpose() * (geometry::pose_translation(Tg) - geometry::pose_translation(Ts));
  const Eigen::Matrix3d dR = Rs.transpose() * Rg;
  for (int k = 0; k < 3; ++k) ex->dp.push_back(dp[k]);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) ex->dR.push_back(dR(r, c));
  const size_t ds = e.state_column.size();
  const float* st = e.state.data() + size_t(s) * ds;
  const float* sg = e.state.data() + size_t(g) * ds;
  const size_t nj = fj.index[side].size();
  for (int k = 0; k < ex->finger_slots; ++k) {
    const bool has = size_t(k) < nj;
    const int idx = has ? fj.index[side][size_t(k)] : 0;
    ex->dq.push_back(has ? (double(sg[idx]) - double(st[idx])) * fj.scale[side][size_t(k)] : 0.0);
    ex->dq_mask.push_back(has ? 1 : 0);
  }
}

// the examples of episode `i`: every start frame with a goal `horizon` frames later, per
// side valid at both ends, when every sidecar has codes there
Status add_episode_examples(const ExampleInputs& in, int64_t i, const EpisodeData& e, ProbeSplit split,
                            ProbeExamples* ex) {
  const FingerJoints& fj = ex->finger_joints[size_t(e.layout)];
  std::vector<int64_t> rows;
  for (int s = 0; s + in.horizon < e.frames; ++s) {
    const int g = s + in.horizon;
    ++ex->pairs_considered;
    int sides = 0;
    for (const Side side : kSides) sides += e.valid_at(s, side) && e.valid_at(g, side);
    if (!sides) {
      ++ex->pairs_no_side;
      continue;
    }
    GALA_ASSIGN_OR_RETURN(const bool have_codes, all_sources_have_codes(in.sources, e, s));
    if (!have_codes) {
      ++ex->pairs_no_code;
      continue;
    }
    GALA_RETURN_IF_ERROR(feature_rows(in.features, e, s, g, &rows));
    for (const Side hand : kSides) {
      const size_t side = size_t(index_of(hand));
      if (!(e.valid_at(s, hand) && e.valid_at(g, hand))) continue;
      append_input(in, e, s, side, rows, ex);
      append_targets(e, fj, s, g, hand, ex);
      ex->episode.push_back(i);
      ex->start.push_back(s);
      ex->side.push_back(int(side));
      ex->split.push_back(split);
    }
  }
  return Status::ok();
}

}  // namespace

Result<ProbeExamples> build_probe_examples(const shard::Dataset& dataset, const std::vector<LatentSource>& sources,
                                           const ProbeInputOptions& o, const std::vector<FeatureSource>& features) {
  const auto t0 = Clock::now();
  ProbeExamples ex;
  GALA_RETURN_IF_ERROR(check_input_options(sources, features, o));
  GALA_ASSIGN_OR_RETURN(ex.horizon, agreed_horizon(sources, features, o.horizon));
  GALA_ASSIGN_OR_RETURN(const std::regex finger_re, finger_regex(o.finger_joints));
  GALA_ASSIGN_OR_RETURN(const DatasetPass pass, read_dataset(dataset, sources, finger_re, o, &ex));
  const InputLayout at = lay_out_inputs(pass, sources, features, o.use_state, &ex);
  const ExampleInputs in{sources, features, at, pass.embodiment_index, ex.horizon};
  for (size_t i = 0; i < pass.eps.size(); ++i) {
    const EpisodeData& e = pass.eps[i];
    const ProbeSplit split = probe_split(e.id, o.split);
    ex.episode_ids.push_back(e.id);
    ex.episode_split.push_back(split);
    GALA_RETURN_IF_ERROR(add_episode_examples(in, int64_t(i), e, split, &ex));
  }
  ex.build_seconds = seconds_since(t0);
  return ex;
}

// ---------------------------------------------------------------------------------------
// MLP

Mlp::Mlp(int inputs, int hidden, int outputs, uint64_t seed) {
  Rng rng(seed, "probe-mlp", -1, -1, Purpose::kModelInit);
  const int dims[4] = {inputs, hidden, hidden, outputs};
  for (int l = 0; l < 3; ++l) {
    const int fan_in = dims[l], fan_out = dims[l + 1];
    // He-uniform into the ReLU layers, Glorot-uniform into the linear output
    const double a = l < 2 ? std::sqrt(6.0 / std::max(1, fan_in)) : std::sqrt(6.0 / std::max(1, fan_in + fan_out));
    w[l].resize(fan_in, fan_out);
    for (int c = 0; c < fan_out; ++c)
      for (int r = 0; r < fan_in; ++r) w[l](r, c) = float(rng.uniform(-a, a));
    b[l] = Eigen::RowVectorXf::Zero(fan_out);
  }
}

Eigen::MatrixXf Mlp::predict(const Eigen::MatrixXf& x) const {
  Eigen::MatrixXf h = ((x * w[0]).rowwise() + b[0]).cwiseMax(0.f);
  h = ((h * w[1]).rowwise() + b[1]).cwiseMax(0.f);
  return (h * w[2]).rowwise() + b[2];
}

double masked_mse(const Eigen::MatrixXf& p, const Eigen::MatrixXf& y, const Eigen::MatrixXf& m) {
  const double n = m.cast<double>().sum();
  if (n <= 0) return 0;
  return (p - y).cwiseProduct(m).cast<double>().squaredNorm() / n;
}

namespace {

struct Adam {
  Eigen::MatrixXf mw[3], vw[3];
  Eigen::RowVectorXf mb[3], vb[3];
  int64_t t = 0;
  explicit Adam(const Mlp& net) {
    for (int l = 0; l < 3; ++l) {
      mw[l] = vw[l] = Eigen::MatrixXf::Zero(net.w[l].rows(), net.w[l].cols());
      mb[l] = vb[l] = Eigen::RowVectorXf::Zero(net.b[l].size());
    }
  }
};

template <typename P, typename G, typename M>
void adam_update(P& p, const G& g, M& m, M& v, float lr_t, float decay) {
  constexpr float b1 = 0.9f, b2 = 0.999f, eps = 1e-8f;
  m = b1 * m + (1 - b1) * g;
  v = b2 * v + (1 - b2) * g.cwiseProduct(g);
  if (decay > 0) p *= (1 - decay);
  p.array() -= lr_t * m.array() / (v.array().sqrt() + eps);
}

}  // namespace

MlpFit fit_mlp(Mlp* net, const Eigen::MatrixXf& x, const Eigen::MatrixXf& y, const Eigen::MatrixXf& mask,
               const Eigen::MatrixXf& xv, const Eigen::MatrixXf& yv, const Eigen::MatrixXf& mv, const MlpOptions& o,
               uint64_t seed) {
  MlpFit fit;
  const int64_t n = x.rows();
  if (n == 0) return fit;
  Adam adam(*net);
  Mlp best = *net;
  fit.best_validation_loss = std::numeric_limits<double>::infinity();
  const bool have_val = xv.rows() > 0 && mv.sum() > 0;
  std::vector<int> order(static_cast<size_t>(n));
  std::vector<int> idx;
  int since_best = 0;
  const int B = std::max(1, o.batch_size);
  const float decay = float(o.learning_rate * o.weight_decay);
  for (int epoch = 1; epoch <= o.epochs; ++epoch) {
    std::iota(order.begin(), order.end(), 0);
    Rng rng(seed, "probe-batches", epoch, -1, Purpose::kShuffle);
    for (int64_t i = n - 1; i > 0; --i) std::swap(order[size_t(i)], order[size_t(rng.below(uint64_t(i + 1)))]);
    double sse = 0, count = 0;
    for (int64_t at = 0; at < n; at += B) {
      const int64_t nb = std::min<int64_t>(B, n - at);
      idx.assign(order.begin() + at, order.begin() + at + nb);
      const Eigen::MatrixXf xb = x(idx, Eigen::all), yb = y(idx, Eigen::all), mb = mask(idx, Eigen::all);
      // forward
      const Eigen::MatrixXf z1 = (xb * net->w[0]).rowwise() + net->b[0];
      const Eigen::MatrixXf a1 = z1.cwiseMax(0.f);
      const Eigen::MatrixXf z2 = (a1 * net->w[1]).rowwise() + net->b[1];
      const Eigen::MatrixXf a2 = z2.cwiseMax(0.f);
      const Eigen::MatrixXf out = (a2 * net->w[2]).rowwise() + net->b[2];
      const Eigen::MatrixXf err = (out - yb).cwiseProduct(mb);
      const float denom = std::max(1.f, mb.sum());
      sse += double(err.squaredNorm());
      count += double(mb.sum());
      // backward
      const Eigen::MatrixXf g3 = (2.f / denom) * err;
      const Eigen::MatrixXf g2 = (g3 * net->w[2].transpose()).cwiseProduct((z2.array() > 0.f).cast<float>().matrix());
      const Eigen::MatrixXf g1 = (g2 * net->w[1].transpose()).cwiseProduct((z1.array() > 0.f).cast<float>().matrix());
      const Eigen::MatrixXf gw[3] = {xb.transpose() * g1, a1.transpose() * g2, a2.transpose() * g3};
      const Eigen::RowVectorXf gb[3] = {g1.colwise().sum(), g2.colwise().sum(), g3.colwise().sum()};
      ++adam.t;
      const double c1 = 1 - std::pow(0.9, double(adam.t)), c2 = 1 - std::pow(0.999, double(adam.t));
      const float lr_t = float(o.learning_rate * std::sqrt(c2) / c1);
      for (int l = 0; l < 3; ++l) {
        adam_update(net->w[l], gw[l], adam.mw[l], adam.vw[l], lr_t, decay);
        adam_update(net->b[l], gb[l], adam.mb[l], adam.vb[l], lr_t, decay);
      }
    }
    fit.epochs_run = epoch;
    fit.final_train_loss = count > 0 ? sse / count : 0;
    const double val = have_val ? masked_mse(net->predict(xv), yv, mv) : fit.final_train_loss;
    if (!have_val || val < fit.best_validation_loss) {
      fit.best_validation_loss = val;
      fit.best_epoch = epoch;
      best = *net;
      since_best = 0;
    } else if (++since_best >= o.patience) {
      break;
    }
  }
  *net = std::move(best);
  return fit;
}

Eigen::Matrix3d rotation_from_6d(const double* six) {
  const Eigen::Vector3d c1(six[0], six[1], six[2]), c2(six[3], six[4], six[5]);
  const double n1 = c1.norm();
  if (!(n1 > 1e-12)) return Eigen::Matrix3d::Identity();
  const Eigen::Vector3d a1 = c1 / n1;
  Eigen::Vector3d b2 = c2 - a1.dot(c2) * a1;
  if (!(b2.norm() > 1e-12)) {
    // c2 parallel to c1: any unit vector orthogonal to a1
    b2 = a1.unitOrthogonal();
  }
  const Eigen::Vector3d a2 = b2.normalized();
  Eigen::Matrix3d R;
  R.col(0) = a1;
  R.col(1) = a2;
  R.col(2) = a1.cross(a2);
  return R;
}

// ---------------------------------------------------------------------------------------
// probe

namespace {

// the target row of an example: Δp (3), the first two columns of ΔR (6), Δq (F)
void target_row(const ProbeExamples& ex, int64_t i, double* y, double* m) {
  const int F = ex.finger_slots;
  for (int k = 0; k < 3; ++k) y[k] = ex.dp[size_t(i) * 3 + size_t(k)];
  const double* R = ex.dR.data() + size_t(i) * 9;
  for (int c = 0; c < 2; ++c)
    for (int r = 0; r < 3; ++r) y[3 + 3 * c + r] = R[3 * r + c];
  for (int k = 0; k < 9; ++k) m[k] = 1;
  for (int k = 0; k < F; ++k) {
    y[9 + k] = ex.dq[size_t(i) * size_t(F) + size_t(k)];
    m[9 + k] = ex.dq_mask[size_t(i) * size_t(F) + size_t(k)];
  }
}

struct Standardiser {
  // x_std = (x − mean) / scale; x = x_std · unscale + mean, where a constant column (no
  // spread over the training split) has scale 1 and unscale 0, so that its prediction is
  // exactly its training value rather than a residual of the fit in raw units
  std::vector<double> mean, scale, unscale;
  // column statistics over `rows` of a (value, mask) source; constant or empty columns get scale 1
  template <typename Get>
  void fit(const std::vector<int64_t>& rows, int dims, const Get& get) {
    std::vector<double> s(size_t(dims), 0), ss(size_t(dims), 0), n(size_t(dims), 0), v(static_cast<size_t>(dims)),
        m(static_cast<size_t>(dims));
    for (int64_t r : rows) {
      get(r, v.data(), m.data());
      for (int k = 0; k < dims; ++k)
        if (m[size_t(k)] > 0) {
          s[size_t(k)] += v[size_t(k)];
          n[size_t(k)] += 1;
        }
    }
    mean.assign(size_t(dims), 0);
    for (int k = 0; k < dims; ++k) mean[size_t(k)] = n[size_t(k)] > 0 ? s[size_t(k)] / n[size_t(k)] : 0;
    for (int64_t r : rows) {
      get(r, v.data(), m.data());
      for (int k = 0; k < dims; ++k)
        if (m[size_t(k)] > 0) ss[size_t(k)] += (v[size_t(k)] - mean[size_t(k)]) * (v[size_t(k)] - mean[size_t(k)]);
    }
    scale.assign(size_t(dims), 1);
    unscale.assign(size_t(dims), 0);
    for (int k = 0; k < dims; ++k) {
      const double sd = n[size_t(k)] > 0 ? std::sqrt(ss[size_t(k)] / n[size_t(k)]) : 0;
      const bool spread = sd > 1e-9 * std::max(1.0, std::fabs(mean[size_t(k)]));
      scale[size_t(k)] = spread ? sd : 1.0;
      unscale[size_t(k)] = spread ? sd : 0.0;
    }
  }
};

struct ProbeData {
  Standardiser in, out;
  std::vector<int64_t> rows[3];
  int outputs = 0;
};

ProbeData prepare(const ProbeExamples& ex) {
  ProbeData d;
  for (int64_t i = 0; i < ex.size(); ++i) d.rows[int(ex.split[size_t(i)])].push_back(i);
  const auto& train = d.rows[int(ProbeSplit::kTrain)];
  d.in.fit(train, ex.input_dim, [&](int64_t r, double* v, double* m) {
    const float* x = ex.inputs.data() + size_t(r) * size_t(ex.input_dim);
    for (int k = 0; k < ex.input_dim; ++k) {
      v[k] = x[k];
      m[k] = 1;
    }
  });
  d.outputs = 9 + ex.finger_slots;
  d.out.fit(train, d.outputs, [&](int64_t r, double* v, double* m) { target_row(ex, r, v, m); });
  return d;
}

void matrices(const ProbeExamples& ex, const ProbeData& d, ProbeSplit split, Eigen::MatrixXf* x, Eigen::MatrixXf* y,
              Eigen::MatrixXf* m) {
  const auto& rows = d.rows[int(split)];
  const int I = ex.input_dim, O = d.outputs;
  x->resize(int64_t(rows.size()), I);
  y->resize(int64_t(rows.size()), O);
  m->resize(int64_t(rows.size()), O);
  std::vector<double> yv(static_cast<size_t>(O)), mv(static_cast<size_t>(O));
  for (size_t j = 0; j < rows.size(); ++j) {
    const float* xr = ex.inputs.data() + size_t(rows[j]) * size_t(I);
    for (int k = 0; k < I; ++k) (*x)(int64_t(j), k) = float((xr[k] - d.in.mean[size_t(k)]) / d.in.scale[size_t(k)]);
    target_row(ex, rows[j], yv.data(), mv.data());
    for (int k = 0; k < O; ++k) {
      (*y)(int64_t(j), k) =
          mv[size_t(k)] > 0 ? float((yv[size_t(k)] - d.out.mean[size_t(k)]) / d.out.scale[size_t(k)]) : 0.f;
      (*m)(int64_t(j), k) = float(mv[size_t(k)]);
    }
  }
}

// scores of standardised predictions (one row per example of `split`)
ProbeScores score(const ProbeExamples& ex, const ProbeData& d, ProbeSplit split, const Eigen::MatrixXf& pred) {
  ProbeScores s;
  const auto& rows = d.rows[int(split)];
  const int O = d.outputs, F = ex.finger_slots;
  std::vector<double> yhat(static_cast<size_t>(O)), yv(static_cast<size_t>(O)), mv(static_cast<size_t>(O));
  double pos = 0, rot = 0, fin = 0;
  for (size_t j = 0; j < rows.size(); ++j) {
    for (int k = 0; k < O; ++k)
      yhat[size_t(k)] = double(pred(int64_t(j), k)) * d.out.unscale[size_t(k)] + d.out.mean[size_t(k)];
    target_row(ex, rows[j], yv.data(), mv.data());
    const Eigen::Vector3d dp_hat(yhat[0], yhat[1], yhat[2]), dp(yv[0], yv[1], yv[2]);
    const Eigen::Matrix3d R =
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(ex.dR.data() + size_t(rows[j]) * 9);
    pos += position_error_cm(dp_hat, dp);
    rot += rotation_error_deg(rotation_from_6d(yhat.data() + 3), R);
    const uint8_t* mask = ex.dq_mask.data() + size_t(rows[j]) * size_t(F);
    if (F > 0 && std::any_of(mask, mask + F, [](uint8_t b) { return b != 0; })) {
      fin += finger_error_deg({yhat.data() + 9, size_t(F)}, {yv.data() + 9, size_t(F)}, {mask, size_t(F)});
      ++s.finger_examples;
    }
  }
  s.examples = int64_t(rows.size());
  if (s.examples) {
    s.position_cm = pos / double(s.examples);
    s.rotation_deg = rot / double(s.examples);
  }
  if (s.finger_examples) s.finger_deg = fin / double(s.finger_examples);
  return s;
}

Status check_splits(const ProbeExamples& ex) {
  const int64_t tr = ex.count(ProbeSplit::kTrain), va = ex.count(ProbeSplit::kValidation),
                te = ex.count(ProbeSplit::kTest);
  if (tr == 0 || te == 0)
    return invalid_argument(
        fmt::format("the probe needs train and test examples; the split gives {} train, {} validation "
                    "and {} test examples ({} / {} / {} episodes)",
                    tr, va, te, ex.episodes_in(ProbeSplit::kTrain), ex.episodes_in(ProbeSplit::kValidation),
                    ex.episodes_in(ProbeSplit::kTest)),
        {.field = "split"});
  if (ex.input_dim <= 0) return invalid_argument("the probe has no input", {.field = "inputs"});
  return Status::ok();
}

}  // namespace

nlohmann::json ProbeScores::to_json() const {
  nlohmann::json j = {{"position_cm", position_cm},
                      {"rotation_deg", rotation_deg},
                      {"examples", examples},
                      {"finger_examples", finger_examples}};
  j["finger_deg"] = finger_examples ? nlohmann::json(finger_deg) : nlohmann::json(nullptr);
  return j;
}

Result<ProbeSeedResult> train_probe(const ProbeExamples& ex, const MlpOptions& o, uint64_t seed) {
  GALA_RETURN_IF_ERROR(check_splits(ex));
  if (o.hidden <= 0 || o.epochs <= 0 || o.batch_size <= 0 || !(o.learning_rate > 0))
    return invalid_argument("hidden width, epochs, batch size and learning rate must be positive", {.field = "mlp"});
  const auto t0 = Clock::now();
  const ProbeData d = prepare(ex);
  Eigen::MatrixXf x[3], y[3], m[3];
  for (int s = 0; s < 3; ++s) matrices(ex, d, ProbeSplit(s), &x[s], &y[s], &m[s]);
  ProbeSeedResult r;
  r.seed = seed;
  Mlp net(ex.input_dim, o.hidden, d.outputs, seed);
  r.fit = fit_mlp(&net, x[0], y[0], m[0], x[1], y[1], m[1], o, seed);
  r.validation = score(ex, d, ProbeSplit::kValidation, net.predict(x[1]));
  r.test = score(ex, d, ProbeSplit::kTest, net.predict(x[2]));
  r.train_seconds = seconds_since(t0);
  return r;
}

Result<ProbeReport> run_probe(const ProbeExamples& ex, const MlpOptions& o, const std::vector<uint64_t>& seeds,
                              const std::function<void(const ProbeSeedResult&)>& on_seed, int threads) {
  GALA_RETURN_IF_ERROR(check_splits(ex));
  if (seeds.empty()) return invalid_argument("no seeds", {.field = "seeds"});
  ProbeReport rep;
  rep.mlp = o;
  rep.horizon = ex.horizon;
  rep.input_dim = ex.input_dim;
  rep.finger_slots = ex.finger_slots;
  rep.blocks = ex.blocks;
  rep.finger_joints = ex.finger_joints;
  for (int s = 0; s < 3; ++s) {
    rep.examples[s] = ex.count(ProbeSplit(s));
    rep.episodes[s] = ex.episodes_in(ProbeSplit(s));
  }
  rep.pairs_no_side = ex.pairs_no_side;
  rep.pairs_no_code = ex.pairs_no_code;
  rep.build_seconds = ex.build_seconds;
  // one seed per task: the seeds share only the (read-only) examples
  std::vector<std::optional<Result<ProbeSeedResult>>> results(seeds.size());
  std::mutex report_mutex;
  parallel_for(
      int64_t(seeds.size()),
      [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) {
          results[size_t(i)] = train_probe(ex, o, seeds[size_t(i)]);
          if (on_seed && results[size_t(i)]->is_ok()) {
            std::lock_guard<std::mutex> lock(report_mutex);
            on_seed(**results[size_t(i)]);
          }
        }
      },
      threads);
  for (auto& r : results) {
    if (!r->is_ok()) return r->status();
    rep.train_seconds += (*r)->train_seconds;
    rep.seeds.push_back(std::move(**r));
  }
  const double n = double(rep.seeds.size());
  auto field = [](ProbeScores& s, int k) -> double& {
    return k == 0 ? s.position_cm : k == 1 ? s.rotation_deg : s.finger_deg;
  };
  for (int k = 0; k < 3; ++k) {
    double sum = 0, sq = 0;
    for (auto& r : rep.seeds) sum += field(r.test, k);
    const double mean = sum / n;
    for (auto& r : rep.seeds) sq += (field(r.test, k) - mean) * (field(r.test, k) - mean);
    field(rep.mean, k) = mean;
    field(rep.stddev, k) = std::sqrt(sq / n);
  }
  rep.mean.examples = rep.stddev.examples = rep.seeds.front().test.examples;
  rep.mean.finger_examples = rep.stddev.finger_examples = rep.seeds.front().test.finger_examples;
  // baseline: the training mean of every target, i.e. 0 in standardised units
  const ProbeData d = prepare(ex);
  rep.baseline = score(ex, d, ProbeSplit::kTest, Eigen::MatrixXf::Zero(int64_t(d.rows[2].size()), d.outputs));
  return rep;
}

nlohmann::json ProbeReport::to_json() const {
  nlohmann::json j;
  j["mean"] = mean.to_json();
  j["std"] = stddev.to_json();
  j["baseline_train_mean"] = baseline.to_json();
  nlohmann::json seeds_j = nlohmann::json::array();
  for (const auto& r : seeds)
    seeds_j.push_back({{"seed", r.seed},
                       {"test", r.test.to_json()},
                       {"validation", r.validation.to_json()},
                       {"epochs_run", r.fit.epochs_run},
                       {"best_epoch", r.fit.best_epoch},
                       {"best_validation_loss", r.fit.best_validation_loss},
                       {"final_train_loss", r.fit.final_train_loss},
                       {"train_seconds", r.train_seconds}});
  j["seeds"] = seeds_j;
  nlohmann::json blocks_j = nlohmann::json::array();
  for (const auto& b : blocks)
    blocks_j.push_back({{"name", b.name}, {"offset", b.offset}, {"size", b.size}, {"detail", b.detail}});
  j["inputs"] = {{"dim", input_dim}, {"blocks", blocks_j}};
  nlohmann::json fj = nlohmann::json::array();
  for (const auto& f : finger_joints)
    fj.push_back({{"embodiment", f.embodiment}, {"left", f.names[0]}, {"right", f.names[1]}});
  j["finger_joints"] = fj;
  j["finger_slots"] = finger_slots;
  j["horizon"] = horizon;
  j["split"] = {{"examples", {{"train", examples[0]}, {"validation", examples[1]}, {"test", examples[2]}}},
                {"episodes", {{"train", episodes[0]}, {"validation", episodes[1]}, {"test", episodes[2]}}}};
  j["skipped_pairs"] = {{"no_valid_side", pairs_no_side}, {"no_code", pairs_no_code}};
  j["mlp"] = {{"hidden", mlp.hidden},
              {"layers", 2},
              {"epochs", mlp.epochs},
              {"batch_size", mlp.batch_size},
              {"learning_rate", mlp.learning_rate},
              {"weight_decay", mlp.weight_decay},
              {"patience", mlp.patience},
              {"rotation_output", "6d"}};
  const int64_t n = examples[0] + examples[1] + examples[2];
  j["timing"] = {{"build_seconds", build_seconds},
                 {"examples_per_second", build_seconds > 0 ? double(n) / build_seconds : 0.0},
                 {"train_seconds", train_seconds}};
  return j;
}

std::string ProbeReport::to_text() const {
  std::string out = fmt::format(
      "fine-grained motion probe, horizon {}: {} / {} / {} examples (train / validation / test) "
      "from {} / {} / {} episodes\n",
      horizon, examples[0], examples[1], examples[2], episodes[0], episodes[1], episodes[2]);
  out += fmt::format("inputs ({}):", input_dim);
  for (size_t i = 0; i < blocks.size(); ++i)
    out += fmt::format("{} {} {} ({})", i ? "," : "", blocks[i].name, blocks[i].size, blocks[i].detail);
  out += "\n";
  auto finger = [](const ProbeScores& s) {
    return s.finger_examples ? fmt::format("{:14.3f}", s.finger_deg) : fmt::format("{:>14}", "-");
  };
  out +=
      fmt::format("{:<14}{:>10}{:>11}{:>14}{:>16}\n", "seed", "pos (cm)", "rot (deg)", "finger (deg)", "epochs (best)");
  for (const auto& r : seeds)
    out += fmt::format("{:<14}{:10.3f}{:11.3f}{}{:>16}\n", r.seed, r.test.position_cm, r.test.rotation_deg,
                       finger(r.test), fmt::format("{} ({})", r.fit.epochs_run, r.fit.best_epoch));
  out += fmt::format("{:<14}{:10.3f}{:11.3f}{}\n", "mean", mean.position_cm, mean.rotation_deg, finger(mean));
  out += fmt::format("{:<14}{:10.3f}{:11.3f}{}\n", "std", stddev.position_cm, stddev.rotation_deg, finger(stddev));
  out += fmt::format("{:<14}{:10.3f}{:11.3f}{}\n", "train mean", baseline.position_cm, baseline.rotation_deg,
                     finger(baseline));
  return out;
}

}  // namespace gala::eval
