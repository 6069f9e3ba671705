// Counter-based deterministic random numbers (Philox4x32-10). Every random choice in
// gala draws from a stream keyed by (seed, episode, frame, side, purpose), so results do
// not depend on thread count, job partitioning or the order in which work is done.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/side.h"

namespace gala {

/// Why a stream is drawn; part of the key so that purposes never share numbers.
enum class Purpose : uint32_t {
  kSurfaceSample = 1,  ///< surface sample positions (faces and barycentrics)
  kFarthestPoint = 2,  ///< farthest-point sampling start index
  kPairInterval = 3,   ///< start–goal interval choice
  kAugment = 4,        ///< pair-consistent Sim(3) augmentation
  kShuffle = 5,        ///< epoch order
  kSynthetic = 6,      ///< synthetic example and test data
  kModelInit = 7,      ///< model parameters
  kMixture = 8,        ///< which dataset of a mixture a pair comes from
  kUser = 100,         ///< first value free for downstream code
};

/// Philox4x32-10 block generator; `counter` advances by one per 4 outputs.
void philox4x32(const uint32_t counter[4], const uint32_t key[2], uint32_t out[4]);

/// A random stream. Copyable; a copy continues independently from the same position.
class Rng {
 public:
  using result_type = uint32_t;

  /// The stream for (seed, episode id, frame, side, purpose). frame and side (the
  /// index_of a Side) may be -1 when a draw is per episode or per embodiment.
  Rng(uint64_t seed, std::string_view episode, int64_t frame, int side, Purpose purpose);
  Rng(uint64_t seed, std::string_view episode, int64_t frame, Side side, Purpose purpose)
      : Rng(seed, episode, frame, index_of(side), purpose) {}
  /// A stream from an already-derived 64-bit key.
  explicit Rng(uint64_t key);

  /// Key of the stream, e.g. to record in a file how a value was drawn.
  uint64_t key() const { return key_; }

  uint32_t next_u32();
  uint64_t next_u64();
  /// Uniform in [0, 1) with 53 random bits.
  double uniform();
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n), unbiased (rejection); n > 0.
  uint64_t below(uint64_t n);
  /// Standard normal (Box–Muller on two uniforms; no cached state between calls).
  double normal();

  // UniformRandomBitGenerator, for std::shuffle-like algorithms inside gala only:
  // std distributions differ across standard libraries, so gala never uses them.
  static constexpr uint32_t min() { return 0; }
  static constexpr uint32_t max() { return 0xffffffffu; }
  uint32_t operator()() { return next_u32(); }

 private:
  uint64_t key_;
  uint64_t block_ = 0;
  uint32_t buf_[4] = {0, 0, 0, 0};
  int used_ = 4;
};

/// The 64-bit key used by Rng for the given coordinates (documented in docs/determinism.md).
uint64_t rng_key(uint64_t seed, std::string_view episode, int64_t frame, int side, Purpose purpose);
inline uint64_t rng_key(uint64_t seed, std::string_view episode, int64_t frame, Side side, Purpose purpose) {
  return rng_key(seed, episode, frame, index_of(side), purpose);
}

}  // namespace gala
