// Dataset statistics that merge exactly: per embodiment and per state/action dimension
// count, mean, std, min, max, and point-cloud extents. Sums are kept as exact
// fixed-point integers, so merging partial statistics in any order gives the same bits
// as computing them in one pass.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "core/status.h"
#include "shard/episode.h"

namespace gala::shard {

/// Exact sum of float32 values and of their squares (both exact in a 704-bit two's
/// complement fixed-point integer whose lowest bit weighs 2^-320).
class ExactSum {
 public:
  static constexpr int kLimbs = 11;
  static constexpr int kLowExponent = -320;

  /// Adds a finite double whose value is a multiple of 2^-320 and below 2^320 in
  /// magnitude (true of every float32 and every float32 square); false otherwise.
  bool add(double v);
  void merge(const ExactSum& other);
  /// The sum rounded to long double.
  long double value() const;
  /// 176 hex digits, most significant limb first.
  std::string to_hex() const;
  static bool from_hex(const std::string& hex, ExactSum* out);
  bool operator==(const ExactSum& o) const { return limbs_ == o.limbs_; }

 private:
  std::array<uint64_t, kLimbs> limbs_{};  // little-endian limbs, two's complement
};

/// Statistics of one scalar series.
struct DimStats {
  uint64_t count = 0;
  double min = 0, max = 0;
  ExactSum sum, sum_sq;

  void add(float v);
  void merge(const DimStats& other);
  double mean() const;
  /// Population standard deviation.
  double std() const;
};

/// Statistics of one named vector series (state or action of one embodiment).
struct VectorStats {
  std::vector<std::string> names;
  std::vector<DimStats> dims;
  /// Values that were not finite (they are not counted in dims).
  uint64_t non_finite = 0;
};

/// Extents of the valid clouds of one embodiment, in the common frame (metres).
struct CloudExtents {
  uint64_t valid_clouds = 0;
  std::array<float, 3> min{0, 0, 0}, max{0, 0, 0};
  float max_radius_m = 0;  ///< largest distance of any point from the origin (the wrist)
  void merge(const CloudExtents& o);
};

struct EmbodimentStats {
  uint64_t episodes = 0, frames = 0;
  VectorStats state, action;
  CloudExtents clouds;
};

/// Statistics of a whole dataset, keyed by embodiment name.
class DatasetStats {
 public:
  /// Adds every frame of `episode`. Errors when the state/action names differ from
  /// those already recorded for the embodiment.
  Status add_episode(const Episode& episode);
  /// The cloud of (frame, side): N×3 float32, metres (asked for valid ones only).
  using CloudAt = std::function<std::span<const float>(int frame, Side side)>;
  /// The same from arrays (valid T×2 frame-major, state T×Ds, action T×Da) and the
  /// clouds by (frame, side), e.g. straight from a shard's episode view.
  Status add_arrays(const std::string& embodiment, const std::vector<std::string>& state_names,
                    const std::vector<std::string>& action_names, int frames, int num_points,
                    std::span<const uint8_t> valid, const CloudAt& cloud_at, std::span<const float> state,
                    std::span<const float> action);
  /// Ok when an episode of `embodiment` with these names can be added (its names match
  /// those recorded, or the embodiment is new); the error says which entry differs.
  Status check_names(const std::string& embodiment, const std::vector<std::string>& state_names,
                     const std::vector<std::string>& action_names) const;
  /// Merges another partial result (e.g. of another --part job). Same name rules.
  Status merge(const DatasetStats& other);

  const std::map<std::string, EmbodimentStats>& by_embodiment() const { return by_embodiment_; }

  nlohmann::json to_json() const;
  static Result<DatasetStats> from_json(const nlohmann::json& j);

 private:
  std::map<std::string, EmbodimentStats> by_embodiment_;
};

}  // namespace gala::shard
