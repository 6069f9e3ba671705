// Start–goal pair sampling over a shard::Dataset, or a weighted mixture of several (paper
// Sec. III-A-2/3): interval draw, shared-centre/scale normalisation, pair-consistent
// Sim(3) augmentation, optional reversal and single-arm duplication, deterministic from
// (seed, epoch, index).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/status.h"
#include "geometry/normalize.h"
#include "geometry/transform.h"
#include "pairs/episode_cache.h"
#include "shard/reader.h"

namespace gala::pairs {

/// Unit of the start–goal interval range.
enum class IntervalUnit { kFrames, kSeconds };

/// Goal g of start s is drawn uniformly among frames with min <= g − s <= max (frames),
/// or min <= t_g − t_s <= max (seconds, from the episode timestamps), g > s.
struct IntervalRange {
  IntervalUnit unit = IntervalUnit::kFrames;
  double min = 1;
  double max = 15;
};

/// Which clouds share one normalisation (centre and scale).
enum class NormalizationScope {
  /// start and goal of one hand (default): each hand's clouds live in their own wrist
  /// frame, so a centre shared with the other hand has no geometric meaning
  kPerHand,
  /// all four clouds of the pair (keeps the two hands' relative scale)
  kBothHands,
};

struct SamplerOptions {
  uint64_t seed = 1;
  /// The interval of every dataset that has none of its own (SamplerSource::interval).
  IntervalRange interval;
  /// Points per cloud handed out; 0 = every stored point. Fewer points are a random
  /// subset (the same indices for start and goal and both sides, so temporal point
  /// correspondence survives), drawn per pair.
  int num_points = 0;
  NormalizationScope normalization = NormalizationScope::kPerHand;
  geometry::NormalizeOptions normalize;
  bool augment = true;
  geometry::AugmentRanges augment_ranges;
  /// One augmentation for both hands instead of one per hand.
  bool shared_augmentation = false;
  /// Probability of swapping start and goal (recorded in PairInfo::reversed).
  double reverse_probability = 0;
  /// Single-arm episodes (one side never valid) feed the valid side to both branches.
  bool duplicate_single_arm = true;
  /// Pairs per epoch; 0 = one per candidate start frame (of all datasets together).
  int64_t pairs_per_epoch = 0;
  /// Camera stream whose frames travel with each pair (the visual branch); "" = none.
  /// Each emitted image is the centre square of the stored frame resized to
  /// image_size × image_size pixels, RGB, 8 bits per channel. The point-cloud
  /// augmentation never touches images.
  std::string camera;
  int image_size = 64;
  /// Most bytes of opened episodes kept in memory (EpisodeCache; the least recently used
  /// go first). Which pairs are drawn does not depend on it; 0 = keep every episode.
  size_t episode_cache_bytes = size_t(1) << 30;
};

/// One dataset of a mixture (an entry of gala-train's data.datasets).
struct SamplerSource {
  shard::Dataset dataset;
  /// Relative share of the pairs: a pair comes from this dataset with probability
  /// weight / (sum of all weights); > 0.
  double weight = 1;
  /// This dataset's start–goal interval; none = SamplerOptions::interval.
  std::optional<IntervalRange> interval;
};

/// Which frames of which episode make a pair (before normalisation).
struct PairSpec {
  /// Sampler ordinal: the episodes of the sampler's datasets in order, each dataset's in
  /// its own ordinal order (with one dataset, the dataset ordinal).
  int64_t episode = 0;
  int32_t start_frame = 0;
  int32_t goal_frame = 0;
  bool reversed = false;  ///< the emitted start is goal_frame's cloud and vice versa
  /// Index of the dataset (SamplerSource, data.datasets entry) holding the episode; 0
  /// with one dataset. fill_spec sets it from `episode`.
  int32_t dataset = 0;
};

/// What was done to one pair; per side 0 left, 1 right.
struct PairInfo {
  PairSpec spec;
  /// 1 when this branch carries a cloud (valid at both ends, or duplicated).
  uint8_t valid[2] = {0, 0};
  /// 1 when this branch is a copy of the other side's cloud (single-arm episode).
  uint8_t duplicated[2] = {0, 0};
  /// N: stored common-frame metres → normalised units (shared by start and goal).
  geometry::Sim3 normalization[2];
  /// A = (a, R, t) applied after N to both ends; identity when augmentation is off.
  geometry::Sim3 augmentation[2];
  uint64_t language_hash = 0;  ///< XXH64 of the episode's instruction (0 when empty)
  /// 1 when both emitted images are present (the camera has a frame at both ends).
  uint8_t image_valid = 0;
  /// The full map from stored points to emitted points: A ∘ N.
  geometry::Sim3 total(Side side) const { return augmentation[index_of(side)] * normalization[index_of(side)]; }
};

/// A batch of pairs. Layout of start/goal: [pair][side][point][xyz] float32, the emitted
/// (normalised, augmented) coordinates; branches with valid = 0 are all zero. With a
/// camera, start_image/goal_image: [pair][row][column][RGB] uint8, image_size² pixels per
/// image (the emitted start's frame and the emitted goal's, so reversal swaps them too);
/// pairs with image_valid = 0 are all zero.
struct PairBatch {
  int size = 0;
  int num_points = 0;
  int image_size = 0;  ///< 0 = no images
  std::vector<float> start;
  std::vector<float> goal;
  std::vector<uint8_t> start_image;
  std::vector<uint8_t> goal_image;
  std::vector<PairInfo> info;

  void resize(int pairs, int points, int image_size = 0);
  size_t image_bytes() const { return size_t(image_size) * image_size * 3; }
  uint8_t* start_image_at(int pair) { return start_image.data() + size_t(pair) * image_bytes(); }
  uint8_t* goal_image_at(int pair) { return goal_image.data() + size_t(pair) * image_bytes(); }
  const uint8_t* start_image_at(int pair) const { return start_image.data() + size_t(pair) * image_bytes(); }
  const uint8_t* goal_image_at(int pair) const { return goal_image.data() + size_t(pair) * image_bytes(); }
  /// Offset of (pair, side)'s cloud in start and goal, floats.
  size_t cloud_offset(int pair, Side side) const { return shard::Episode::slot(pair, side) * size_t(num_points) * 3; }
  float* start_at(int pair, Side side) { return start.data() + cloud_offset(pair, side); }
  float* goal_at(int pair, Side side) { return goal.data() + cloud_offset(pair, side); }
  const float* start_at(int pair, Side side) const { return start.data() + cloud_offset(pair, side); }
  const float* goal_at(int pair, Side side) const { return goal.data() + cloud_offset(pair, side); }
  /// Both sides' clouds of a pair, left then right: 2 × num_points × 3 floats.
  size_t pair_floats() const { return size_t(kNumSides) * size_t(num_points) * 3; }
  std::span<float> start_pair(int pair) { return {start.data() + size_t(pair) * pair_floats(), pair_floats()}; }
  std::span<float> goal_pair(int pair) { return {goal.data() + size_t(pair) * pair_floats(), pair_floats()}; }
  std::span<const float> start_pair(int pair) const {
    return {start.data() + size_t(pair) * pair_floats(), pair_floats()};
  }
  std::span<const float> goal_pair(int pair) const {
    return {goal.data() + size_t(pair) * pair_floats(), pair_floats()};
  }
};

/// Draws and assembles pairs. Immutable after create(); every method is thread-safe.
/// Global pair index k belongs to epoch k / pairs_per_epoch(), index k % pairs_per_epoch().
class PairSampler {
 public:
  /// Reads every episode's header, validity and timestamps (not its clouds: those are read
  /// when a pair needs them, through a bounded EpisodeCache) and lists candidate start
  /// frames (a start with at least one goal in range where some branch is valid at both
  /// ends). Errors: invalid_argument for a bad option (naming it) or a dataset without any
  /// candidate; the reader's data_loss for a damaged header, validity or timestamps
  /// (damage elsewhere surfaces from fill() when a pair reads it).
  static Result<PairSampler> create(const shard::Dataset& dataset, const SamplerOptions& options);
  /// A mixture: pair k comes from dataset d with probability weight_d / Σ weights (a keyed
  /// draw per pair, Purpose::kMixture), then is that dataset's own draw under its own
  /// interval. Every dataset must hold a candidate; with num_points 0 they must store the
  /// same points per cloud. Errors as above; an error about one dataset names the field
  /// "datasets/<d>/<key>" (d its index, e.g. "datasets/1/weight") and its root as path,
  /// an empty list the field "datasets". One source draws exactly the pairs of
  /// create(dataset, options).
  static Result<PairSampler> create(std::vector<SamplerSource> sources, const SamplerOptions& options);

  const SamplerOptions& options() const { return s_->options; }
  int64_t pairs_per_epoch() const { return s_->pairs_per_epoch; }
  int64_t num_candidates() const { return int64_t(s_->candidates.size()); }
  /// Datasets of the mixture (1 for create(dataset, options)).
  int num_datasets() const { return int(s_->sources.size()); }
  /// Candidate start frames of dataset `d`.
  int64_t num_candidates(int d) const { return s_->sources[size_t(d)].num_candidates; }
  /// Share of the pairs drawn from dataset `d`: weight_d / Σ weights.
  double share(int d) const { return s_->sources[size_t(d)].share; }
  /// The interval rule of dataset `d` (its own or SamplerOptions::interval).
  const IntervalRange& interval(int d) const { return s_->sources[size_t(d)].interval; }
  /// Sampler ordinal of dataset `d`'s first episode (its episodes are consecutive).
  int64_t first_episode(int d) const { return s_->sources[size_t(d)].first_episode; }
  /// Index of the dataset holding sampler episode `i`.
  int dataset_of(int64_t i) const { return s_->info[size_t(i)].source; }
  /// Embodiment name of sampler episode `i` (its header's `embodiment`).
  const std::string& embodiment(int64_t i) const { return s_->info[size_t(i)].embodiment; }
  /// Points per emitted cloud.
  int num_points() const { return s_->out_points; }
  /// Side of the emitted images, pixels; 0 without a camera.
  int image_size() const { return s_->options.camera.empty() ? 0 : s_->options.image_size; }
  /// Sizes `batch` for `pairs` pairs of this sampler (points and images).
  void prepare_batch(int pairs, PairBatch* batch) const { batch->resize(pairs, num_points(), image_size()); }
  /// Episodes of all datasets together; the accessors below take sampler ordinals.
  int64_t num_episodes() const { return int64_t(s_->info.size()); }
  const std::string& episode_id(int64_t i) const { return s_->info[size_t(i)].id; }
  int num_frames(int64_t i) const { return s_->info[size_t(i)].num_frames; }
  /// Episode `i`, opened through the sampler's cache.
  Result<std::shared_ptr<const shard::EpisodeView>> episode(int64_t i) const { return s_->cache->get(i); }
  EpisodeCache::Stats cache_stats() const { return s_->cache->stats(); }

  /// The frames of pair (epoch, index): with several datasets first the dataset, from
  /// Rng(epoch key, "mixture", index, −1, kMixture); then a candidate of that dataset from
  /// a keyed permutation of the epoch, a goal from Rng(epoch key, "", index, −1,
  /// kPairInterval), then the reversal.
  PairSpec draw(int64_t epoch, int64_t index) const;
  /// Assembles global pair `global_index` into slot `slot` of `batch` (already sized).
  Status fill(int64_t global_index, PairBatch* batch, int slot) const;
  /// Assembles the given frames (no draw): `augment` false gives the normalised pair
  /// only, as gala-encode uses; the point subset and augmentation are keyed by `key_index`.
  Status fill_spec(const PairSpec& spec, bool augment, int64_t key_index, int64_t epoch, PairBatch* batch,
                   int slot) const;
  /// Pairs [first, first + count) of the global stream as one batch.
  Status make_batch(int64_t first, int count, PairBatch* out) const;

  /// Goal frames in range of `start` in `episode` (under its dataset's interval) where
  /// some branch is valid at both ends.
  void goals_of(int64_t episode, int start, std::vector<int>* out) const;

 private:
  static Result<PairSampler> create_mixture(std::vector<SamplerSource> sources, const SamplerOptions& options,
                                            bool name_datasets);
  Status fill_images(const shard::EpisodeView& ep, const PairSpec& spec, PairBatch* batch, int slot) const;
  /// The dataset of pair (epoch key, index).
  int pick_dataset(uint64_t key, int64_t index) const;
  struct EpisodeInfo {
    std::string id;
    std::string embodiment;
    int num_frames = 0;
    int source = 0;                       ///< index into State::sources
    size_t first_slot = 0;                ///< where its T×2 validity starts in State::valid
    std::optional<Side> single_arm_side;  ///< the only side ever valid, if one is
  };
  struct Source {
    IntervalRange interval;
    double share = 1;             ///< weight / Σ weights
    double cumulative = 1;        ///< Σ of the shares up to and including this one (the last is 1)
    int64_t first_episode = 0;    ///< sampler ordinal
    int64_t first_candidate = 0;  ///< its candidates are State::candidates[first, first + num)
    int64_t num_candidates = 0;
    int stored_points = 0;
  };
  struct State {
    SamplerOptions options;
    std::vector<Source> sources;
    std::unique_ptr<EpisodeCache> cache;
    std::vector<EpisodeInfo> info;
    std::vector<uint8_t> valid;         ///< every episode's valid [T, 2], concatenated
    std::vector<double> timestamps_s;   ///< every episode's timestamps (when some interval is in seconds)
    std::vector<uint64_t> language_hash;
    std::vector<uint8_t> has_camera;   ///< per episode: holds options.camera
    std::vector<uint64_t> candidates;  ///< (episode << 32) | start frame, grouped by source
    int64_t pairs_per_epoch = 0;
    int out_points = 0;
  };
  std::shared_ptr<const State> s_;
};

/// The 64-bit key of epoch `epoch`'s streams.
uint64_t epoch_key(uint64_t seed, int64_t epoch);

/// A bijection of [0, n) keyed by `key` (a 4-round Feistel network with cycle walking).
uint64_t permute_index(uint64_t i, uint64_t n, uint64_t key);

}  // namespace gala::pairs
