// Pair drawing and assembly: keyed permutation of candidate starts, goal draw, gather of
// the point subset, one fused pass for normalisation and augmentation per cloud pair.
#include "pairs/sampler.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/hash.h"
#include "core/rng.h"
#include "pairs/image.h"

namespace gala::pairs {
namespace {

uint64_t mix64(uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  x ^= x >> 31;
  return x;
}

// fills out[3] with the composite map p ↦ s·R·p + t in float for the inner loop
struct SimF {
  float s_r[9];
  float t[3];
  explicit SimF(const geometry::Sim3& m) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) s_r[r * 3 + c] = float(m.scale * m.rotation(r, c));
      t[r] = float(m.translation[r]);
    }
  }
  void apply(float* p, int64_t n) const {
    for (int64_t i = 0; i < n; ++i) {
      const float x = p[3 * i], y = p[3 * i + 1], z = p[3 * i + 2];
      p[3 * i] = s_r[0] * x + s_r[1] * y + s_r[2] * z + t[0];
      p[3 * i + 1] = s_r[3] * x + s_r[4] * y + s_r[5] * z + t[1];
      p[3 * i + 2] = s_r[6] * x + s_r[7] * y + s_r[8] * z + t[2];
    }
  }
};

// copies the subset `idx` (or all points when idx is empty) of `src` into `dst`
void gather(const float* src, std::span<const int32_t> idx, int n, float* dst) {
  if (idx.empty()) {
    std::memcpy(dst, src, size_t(n) * 3 * sizeof(float));
    return;
  }
  for (int i = 0; i < n; ++i) {
    const float* p = src + size_t(idx[size_t(i)]) * 3;
    dst[3 * i] = p[0];
    dst[3 * i + 1] = p[1];
    dst[3 * i + 2] = p[2];
  }
}

// shared centroid/radius normalisation of the clouds listed in `clouds` (each n points),
// the same rule as geometry::pair_normalization with PairCentre::kCentroid/kBoundingBox
Result<geometry::Sim3> normalization_of(std::span<float* const> clouds, int n, const geometry::NormalizeOptions& o) {
  // one branch-free pass for the sums (a non-finite point makes a sum non-finite), the
  // box only when it is the centre
  double sx = 0, sy = 0, sz = 0;
  double lo[3] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                  std::numeric_limits<double>::infinity()};
  double hi[3] = {-lo[0], -lo[1], -lo[2]};
  for (float* c : clouds) {
    for (int i = 0; i < n; ++i) {
      sx += double(c[3 * i]);
      sy += double(c[3 * i + 1]);
      sz += double(c[3 * i + 2]);
    }
    if (o.centre == geometry::PairCentre::kBoundingBox) {
      for (int i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
          lo[k] = std::min(lo[k], double(c[3 * i + k]));
          hi[k] = std::max(hi[k], double(c[3 * i + k]));
        }
      }
    }
  }
  if (!std::isfinite(sx + sy + sz)) return invalid_argument("a point of the pair is not finite");
  const double count = double(clouds.size()) * n;
  Eigen::Vector3d c;
  if (o.centre == geometry::PairCentre::kCentroid) {
    c = Eigen::Vector3d(sx / count, sy / count, sz / count);
  } else {
    c = Eigen::Vector3d(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]));
  }
  double r2 = 0;
  for (float* cl : clouds) {
    for (int i = 0; i < n; ++i) {
      const double dx = cl[3 * i] - c[0], dy = cl[3 * i + 1] - c[1], dz = cl[3 * i + 2] - c[2];
      r2 = std::max(r2, dx * dx + dy * dy + dz * dz);
    }
  }
  const double r = std::sqrt(r2);
  geometry::Sim3 m;
  m.scale = r < o.min_radius_m ? 1.0 : 1.0 / r;
  m.translation = -m.scale * c;
  return m;
}

// one pair being assembled into slot `slot` of `batch`: the frames after the reversal,
// `n` points per emitted cloud
struct PairSlot {
  const shard::EpisodeView& ep;
  PairBatch* batch;
  int slot;
  int n;
  int s_frame, g_frame;
  bool reversed;
  PairInfo& info;

  float* start(Side hand) const { return batch->start_at(slot, hand); }
  float* goal(Side hand) const { return batch->goal_at(slot, hand); }
  size_t cloud_bytes() const { return size_t(n) * 3 * sizeof(float); }
};

// point subset: a partial Fisher–Yates shuffle, one per pair; empty (every point) when
// the pair keeps all stored points
std::span<const int32_t> point_subset(int stored_points, int n, uint64_t key, int64_t key_index) {
  thread_local std::vector<int32_t> idx;
  if (n >= stored_points) return {};
  idx.resize(size_t(stored_points));
  for (int i = 0; i < stored_points; ++i) idx[size_t(i)] = i;
  Rng rng(key, "", key_index, -1, Purpose::kAugment);
  for (int i = 0; i < n; ++i) std::swap(idx[size_t(i)], idx[size_t(i) + rng.below(uint64_t(stored_points - i))]);
  return std::span<const int32_t>(idx.data(), size_t(n));
}

// per branch: the stored side it comes from (the only side of a single-arm episode for
// both), its validity, and the stored points of a real branch; invalid branches zeroed
std::array<Side, 2> gather_branches(const PairSlot& p, std::optional<Side> single, std::span<const int32_t> subset) {
  std::array<Side, 2> source = {Side::kLeft, Side::kRight};
  for (const Side hand : kSides) {
    const size_t side = size_t(index_of(hand));
    if (single) {
      source[side] = *single;
      p.info.duplicated[side] = hand != *single;
    }
    p.info.valid[side] = p.ep.valid(p.s_frame, source[side]) && p.ep.valid(p.g_frame, source[side]);
    float* sp = p.start(hand);
    float* gp = p.goal(hand);
    if (!p.info.valid[side]) {
      std::memset(sp, 0, p.cloud_bytes());
      std::memset(gp, 0, p.cloud_bytes());
      continue;
    }
    if (p.info.duplicated[side]) continue;  // copied from the source branch later
    gather(p.ep.points(p.s_frame, hand).data(), subset, p.n, sp);
    gather(p.ep.points(p.g_frame, hand).data(), subset, p.n, gp);
  }
  return source;
}

// normalisation, one over every valid real branch
Status normalize_both_hands(const PairSlot& p, const geometry::NormalizeOptions& o, const ErrorContext& where) {
  float* clouds[4];
  int count = 0;
  for (const Side hand : kSides) {
    const size_t side = size_t(index_of(hand));
    if (p.info.valid[side] && !p.info.duplicated[side]) {
      // earlier frame first, so that a reversed pair sums in the same order
      clouds[count++] = p.reversed ? p.goal(hand) : p.start(hand);
      clouds[count++] = p.reversed ? p.start(hand) : p.goal(hand);
    }
  }
  if (count > 0) {
    auto m = normalization_of(std::span<float* const>(clouds, size_t(count)), p.n, o);
    if (!m.is_ok()) return Status(m.status()).with(where);
    for (int side = 0; side < 2; ++side) p.info.normalization[side] = *m;
  }
  return Status::ok();
}

// normalisation, one per valid real branch
Status normalize_each_hand(const PairSlot& p, const geometry::NormalizeOptions& o, const ErrorContext& where) {
  for (const Side hand : kSides) {
    const size_t side = size_t(index_of(hand));
    if (!p.info.valid[side] || p.info.duplicated[side]) continue;
    float* clouds[2] = {p.start(hand), p.goal(hand)};
    if (p.reversed) std::swap(clouds[0], clouds[1]);
    auto m = normalization_of(std::span<float* const>(clouds, 2), p.n, o);
    if (!m.is_ok()) return Status(m.status()).with(where);
    p.info.normalization[side] = *m;
  }
  return Status::ok();
}

// augmentation A(P) = aRP + t, one per hand (or shared), the same for both ends; then
// the total map A ∘ N applied to each valid real branch
void augment_branches(const PairSlot& p, const SamplerOptions& o, bool augment, uint64_t key, int64_t key_index) {
  for (const Side hand : kSides) {
    const size_t side = size_t(index_of(hand));
    if (!p.info.valid[side] || p.info.duplicated[side]) continue;
    if (augment) {
      const int key_side = o.shared_augmentation ? -1 : index_of(hand);
      Rng rng(key, "", key_index, key_side, Purpose::kAugment);
      p.info.augmentation[side] = geometry::sample_augmentation(o.augment_ranges, rng);
    }
    const SimF total(p.info.total(hand));
    total.apply(p.start(hand), p.n);
    total.apply(p.goal(hand), p.n);
  }
}

// a duplicated branch: the clouds and maps of its source branch
void copy_duplicated(const PairSlot& p, const std::array<Side, 2>& source) {
  for (const Side hand : kSides) {
    const size_t side = size_t(index_of(hand));
    if (!p.info.duplicated[side] || !p.info.valid[side]) continue;
    const Side src = source[side];
    std::memcpy(p.start(hand), p.start(src), p.cloud_bytes());
    std::memcpy(p.goal(hand), p.goal(src), p.cloud_bytes());
    p.info.normalization[side] = p.info.normalization[index_of(src)];
    p.info.augmentation[side] = p.info.augmentation[index_of(src)];
  }
}

}  // namespace

void PairBatch::resize(int pairs, int points, int image_side) {
  size = pairs;
  num_points = points;
  image_size = image_side;
  start.assign(size_t(pairs) * 2 * points * 3, 0.0f);
  goal.assign(size_t(pairs) * 2 * points * 3, 0.0f);
  start_image.assign(size_t(pairs) * image_bytes(), 0);
  goal_image.assign(size_t(pairs) * image_bytes(), 0);
  info.assign(size_t(pairs), PairInfo{});
}

uint64_t epoch_key(uint64_t seed, int64_t epoch) { return rng_key(seed, "epoch", epoch, -1, Purpose::kShuffle); }

uint64_t permute_index(uint64_t i, uint64_t n, uint64_t key) {
  if (n <= 1) return 0;
  int bits = 2;
  while ((uint64_t(1) << bits) < n) ++bits;
  if (bits % 2) ++bits;
  const int half = bits / 2;
  const uint64_t mask = (uint64_t(1) << half) - 1;
  uint64_t x = i;
  do {
    uint64_t l = x >> half, r = x & mask;
    for (uint64_t round = 0; round < 4; ++round) {
      const uint64_t f = mix64(r ^ mix64(key + round)) & mask;
      const uint64_t nl = r;
      r = l ^ f;
      l = nl;
    }
    x = (l << half) | r;
  } while (x >= n);
  return x;
}

Result<PairSampler> PairSampler::create(const shard::Dataset& dataset, const SamplerOptions& o) {
  std::vector<SamplerSource> one(1);
  one[0].dataset = dataset;
  return create_mixture(std::move(one), o, false);
}

Result<PairSampler> PairSampler::create(std::vector<SamplerSource> sources, const SamplerOptions& o) {
  return create_mixture(std::move(sources), o, true);
}

Result<PairSampler> PairSampler::create_mixture(std::vector<SamplerSource> sources, const SamplerOptions& o,
                                                bool name_datasets) {
  const auto bad = [](const std::string& key, const std::string& what) {
    return invalid_argument(what, ErrorContext{.field = key});
  };
  const auto bad_interval = [](const IntervalRange& r) { return !(r.min >= 0) || !(r.max >= r.min) || r.max <= 0; };
  if (bad_interval(o.interval)) return bad("interval", "interval range must satisfy 0 <= min <= max and max > 0");
  if (o.num_points < 0) return bad("num_points", "num_points must be >= 0");
  if (!(o.reverse_probability >= 0 && o.reverse_probability <= 1))
    return bad("reverse_probability", "reverse_probability must be in [0, 1]");
  if (o.augment && !(o.augment_ranges.scale_min > 0 && o.augment_ranges.scale_max >= o.augment_ranges.scale_min))
    return bad("augment.scale", "augmentation scale range must satisfy 0 < min <= max");
  if (o.pairs_per_epoch < 0) return bad("pairs_per_epoch", "pairs_per_epoch must be >= 0");
  if (!o.camera.empty() && o.image_size < 1) return bad("image_size", "image_size must be at least 1 pixel");
  if (sources.empty()) return bad("datasets", "a mixture needs at least one dataset");
  // an error about one dataset: its root, and with a mixture the field under datasets/<d>/
  const auto field_of = [&](size_t d, const std::string& key) {
    return name_datasets ? "datasets/" + std::to_string(d) + "/" + key : key;
  };
  const auto where = [&](size_t d, const std::string& key) {
    return ErrorContext{.path = sources[d].dataset.root(), .field = field_of(d, key)};
  };

  auto st = std::make_shared<State>();
  st->options = o;
  double total_weight = 0;
  bool seconds = false;
  for (size_t d = 0; d < sources.size(); ++d) {
    const SamplerSource& src = sources[d];
    if (!(src.weight > 0) || !std::isfinite(src.weight))
      return invalid_argument("dataset weight must be a finite number > 0", where(d, "weight"));
    if (src.interval && bad_interval(*src.interval))
      return invalid_argument("interval range must satisfy 0 <= min <= max and max > 0", where(d, "interval"));
    Source s;
    s.interval = src.interval.value_or(o.interval);
    seconds |= s.interval.unit == IntervalUnit::kSeconds;
    total_weight += src.weight;
    st->sources.push_back(s);
  }
  double cumulative = 0;
  for (size_t d = 0; d < sources.size(); ++d) {
    Source& s = st->sources[d];
    s.share = sources[d].weight / total_weight;
    cumulative += s.share;
    // the last one closes the range exactly: a uniform draw below 1 always finds a dataset
    s.cumulative = d + 1 == sources.size() ? 1.0 : cumulative;
  }

  // headers, validity and timestamps only: the clouds are read when a pair needs them
  for (size_t d = 0; d < sources.size(); ++d) {
    const shard::Dataset& dataset = sources[d].dataset;
    Source& source = st->sources[d];
    source.first_episode = int64_t(st->info.size());
    for (int64_t e = 0; e < dataset.num_episodes(); ++e) {
      GALA_ASSIGN_OR_RETURN(shard::EpisodeSummary summary, dataset.episode_summary(e));
      const shard::EpisodeHeader& h = *summary.info;
      if (source.stored_points == 0) source.stored_points = h.num_points;
      if (h.num_points != source.stored_points) {
        return invalid_argument("episode has " + std::to_string(h.num_points) + " points per cloud, others " +
                                    std::to_string(source.stored_points),
                                ErrorContext{.path = dataset.root(), .episode = h.id, .field = "num_points"});
      }
      EpisodeInfo info;
      info.id = h.id;
      info.embodiment = h.embodiment;
      info.num_frames = h.num_frames;
      info.source = int(d);
      info.first_slot = st->valid.size();
      bool ever[2] = {false, false};
      for (int f = 0; f < h.num_frames; ++f)
        for (const Side side : kSides) ever[index_of(side)] |= summary.is_valid(f, side);
      if (o.duplicate_single_arm && ever[0] != ever[1]) info.single_arm_side = ever[0] ? Side::kLeft : Side::kRight;
      st->valid.insert(st->valid.end(), summary.valid.begin(), summary.valid.end());
      if (seconds)
        st->timestamps_s.insert(st->timestamps_s.end(), summary.timestamps_s.begin(), summary.timestamps_s.end());
      st->language_hash.push_back(h.language.empty() ? 0 : xxh64(h.language));
      const bool camera = !o.camera.empty() && h.has_camera(o.camera);
      st->has_camera.push_back(camera ? 1 : 0);
      st->info.push_back(std::move(info));
    }
    if (o.num_points > source.stored_points)
      return invalid_argument("num_points " + std::to_string(o.num_points) + " exceeds the stored " +
                                  std::to_string(source.stored_points) + " points per cloud",
                              ErrorContext{.path = dataset.root(), .field = "num_points"});
  }
  // every stored point (num_points 0) needs one count for all: a batch has one size
  for (size_t d = 1; d < sources.size(); ++d) {
    if (o.num_points == 0 && st->sources[d].stored_points != st->sources[0].stored_points)
      return invalid_argument("num_points 0 (every stored point) needs one stored count in every dataset: " +
                                  std::to_string(st->sources[d].stored_points) + " here, " +
                                  std::to_string(st->sources[0].stored_points) + " in the first",
                              ErrorContext{.path = sources[d].dataset.root(), .field = "num_points"});
  }
  st->out_points = o.num_points > 0 ? o.num_points : st->sources[0].stored_points;
  if (!o.camera.empty() && std::find(st->has_camera.begin(), st->has_camera.end(), 1) == st->has_camera.end())
    return invalid_argument(
        "no episode has a camera stream named '" + o.camera + "'",
        ErrorContext{.path = sources.size() == 1 ? sources[0].dataset.root() : std::string(), .field = "camera"});
  std::vector<std::string> roots;
  std::vector<shard::Dataset> datasets;
  for (SamplerSource& src : sources) {
    roots.push_back(src.dataset.root());
    datasets.push_back(std::move(src.dataset));
  }
  st->cache = std::make_unique<EpisodeCache>(std::move(datasets), o.episode_cache_bytes);

  PairSampler sampler;
  sampler.s_ = st;
  std::vector<int> goals;
  for (size_t d = 0; d < st->sources.size(); ++d) {
    Source& source = st->sources[d];
    source.first_candidate = int64_t(st->candidates.size());
    const int64_t end_episode =
        d + 1 < st->sources.size() ? st->sources[d + 1].first_episode : int64_t(st->info.size());
    for (int64_t e = source.first_episode; e < end_episode; ++e) {
      for (int f = 0; f < st->info[size_t(e)].num_frames; ++f) {
        sampler.goals_of(e, f, &goals);
        if (!goals.empty()) st->candidates.push_back((uint64_t(e) << 32) | uint32_t(f));
      }
    }
    source.num_candidates = int64_t(st->candidates.size()) - source.first_candidate;
    if (source.num_candidates == 0)
      return invalid_argument("no start frame has a goal in the interval range with a valid hand at both ends",
                              ErrorContext{.path = roots[d], .field = field_of(d, "interval")});
  }
  st->pairs_per_epoch = o.pairs_per_epoch > 0 ? o.pairs_per_epoch : int64_t(st->candidates.size());
  return sampler;
}

void PairSampler::goals_of(int64_t episode, int start, std::vector<int>* out) const {
  out->clear();
  const EpisodeInfo& ep = s_->info[size_t(episode)];
  const IntervalRange& interval = s_->sources[size_t(ep.source)].interval;
  const std::optional<Side> single = ep.single_arm_side;
  const uint8_t* valid = s_->valid.data() + ep.first_slot;
  const auto is_valid = [&](int f, Side side) { return valid[shard::Episode::slot(f, side)] != 0; };
  const auto usable = [&](int g) {
    if (single) return is_valid(start, *single) && is_valid(g, *single);
    return (is_valid(start, Side::kLeft) && is_valid(g, Side::kLeft)) ||
           (is_valid(start, Side::kRight) && is_valid(g, Side::kRight));
  };
  const int T = ep.num_frames;
  if (interval.unit == IntervalUnit::kFrames) {
    const int lo = std::max(start + 1, start + int(std::ceil(interval.min)));
    const int hi = std::min(T - 1, start + int(std::floor(interval.max)));
    for (int g = lo; g <= hi; ++g)
      if (usable(g)) out->push_back(g);
  } else {
    // timestamps are kept when some interval is in seconds: T per episode, in the order
    // of `valid`
    const double* t = s_->timestamps_s.data() + ep.first_slot / kNumSides;
    for (int g = start + 1; g < T; ++g) {
      const double dt = t[size_t(g)] - t[size_t(start)];
      if (dt > interval.max) break;
      if (dt >= interval.min && usable(g)) out->push_back(g);
    }
  }
}

int PairSampler::pick_dataset(uint64_t key, int64_t index) const {
  const auto& sources = s_->sources;
  // one dataset draws nothing here, so its pairs are those of a sampler without mixtures
  if (sources.size() == 1) return 0;
  Rng rng(key, "mixture", index, -1, Purpose::kMixture);
  const double u = rng.uniform();
  for (size_t d = 0; d + 1 < sources.size(); ++d)
    if (u < sources[d].cumulative) return int(d);
  return int(sources.size()) - 1;
}

PairSpec PairSampler::draw(int64_t epoch, int64_t index) const {
  const uint64_t key = epoch_key(s_->options.seed, epoch);
  const int d = pick_dataset(key, index);
  const Source& source = s_->sources[size_t(d)];
  // index walks the dataset's own permutation of its candidates; a new round (index past
  // its candidate count) and each dataset after the first have their own permutation key
  const uint64_t n = uint64_t(source.num_candidates);
  const uint64_t round = uint64_t(index) / n;
  uint64_t permutation_key = mix64(key + round);
  if (d > 0) permutation_key = mix64(permutation_key ^ mix64(uint64_t(d)));
  const uint64_t cand =
      s_->candidates[size_t(source.first_candidate) + permute_index(uint64_t(index) % n, n, permutation_key)];
  PairSpec spec;
  spec.episode = int64_t(cand >> 32);
  spec.start_frame = int32_t(cand & 0xffffffffu);
  spec.dataset = d;
  thread_local std::vector<int> goals;
  goals_of(spec.episode, spec.start_frame, &goals);
  Rng rng(key, "", index, -1, Purpose::kPairInterval);
  spec.goal_frame = goals[rng.below(goals.size())];
  if (s_->options.reverse_probability > 0) spec.reversed = rng.uniform() < s_->options.reverse_probability;
  return spec;
}

Status PairSampler::fill(int64_t global_index, PairBatch* batch, int slot) const {
  const int64_t epoch = global_index / s_->pairs_per_epoch;
  const int64_t index = global_index % s_->pairs_per_epoch;
  return fill_spec(draw(epoch, index), s_->options.augment, index, epoch, batch, slot);
}

Status PairSampler::fill_spec(const PairSpec& spec, bool augment, int64_t key_index, int64_t epoch, PairBatch* batch,
                              int slot) const {
  const auto& o = s_->options;
  const uint64_t key = epoch_key(o.seed, epoch);
  PairInfo& info = batch->info[size_t(slot)];
  info = PairInfo{};
  info.spec = spec;
  const EpisodeInfo& episode = s_->info[size_t(spec.episode)];
  info.spec.dataset = episode.source;
  info.language_hash = s_->language_hash[size_t(spec.episode)];
  GALA_ASSIGN_OR_RETURN(const std::shared_ptr<const shard::EpisodeView> ep, s_->cache->get(spec.episode));
  const PairSlot p{.ep = *ep,
                   .batch = batch,
                   .slot = slot,
                   .n = s_->out_points,
                   .s_frame = spec.reversed ? spec.goal_frame : spec.start_frame,
                   .g_frame = spec.reversed ? spec.start_frame : spec.goal_frame,
                   .reversed = spec.reversed,
                   .info = info};
  const int stored_points = s_->sources[size_t(episode.source)].stored_points;
  const std::span<const int32_t> subset = point_subset(stored_points, p.n, key, key_index);
  const std::array<Side, 2> source = gather_branches(p, episode.single_arm_side, subset);

  // normalisation: per hand, or one over every valid real branch
  const ErrorContext where{.episode = p.ep.id(), .frame = p.s_frame, .field = "points"};
  GALA_RETURN_IF_ERROR(o.normalization == NormalizationScope::kBothHands ? normalize_both_hands(p, o.normalize, where)
                                                                         : normalize_each_hand(p, o.normalize, where));
  augment_branches(p, o, augment, key, key_index);
  copy_duplicated(p, source);
  return fill_images(*ep, spec, batch, slot);
}

Status PairSampler::fill_images(const shard::EpisodeView& ep, const PairSpec& spec, PairBatch* batch,
                                int slot) const {
  if (batch->image_size == 0) return Status::ok();
  const auto& o = s_->options;
  PairInfo& info = batch->info[size_t(slot)];
  uint8_t* out[2] = {batch->start_image_at(slot), batch->goal_image_at(slot)};
  const int frames[2] = {spec.reversed ? spec.goal_frame : spec.start_frame,
                         spec.reversed ? spec.start_frame : spec.goal_frame};
  info.image_valid = 0;
  if (s_->has_camera[size_t(spec.episode)]) {
    std::string_view jpeg[2];
    bool present = true;
    for (int k = 0; k < 2; ++k) {
      GALA_ASSIGN_OR_RETURN(jpeg[k], ep.image(o.camera, frames[k]));
      present &= !jpeg[k].empty();
    }
    if (present) {
      for (int k = 0; k < 2; ++k) {
        const Status st = decode_square_rgb(jpeg[k], batch->image_size, out[k]);
        if (!st.is_ok())
          return Status(st).with(ErrorContext{.episode = ep.id(), .frame = frames[k], .field = "images/" + o.camera});
      }
      info.image_valid = 1;
      return Status::ok();
    }
  }
  std::memset(out[0], 0, batch->image_bytes());
  std::memset(out[1], 0, batch->image_bytes());
  return Status::ok();
}

Status PairSampler::make_batch(int64_t first, int count, PairBatch* out) const {
  if (out->size != count || out->num_points != s_->out_points || out->image_size != image_size())
    prepare_batch(count, out);
  for (int i = 0; i < count; ++i) GALA_RETURN_IF_ERROR(fill(first + i, out, i));
  return Status::ok();
}

}  // namespace gala::pairs
