// Continuous feature sidecars (`.glf`, docs/formats/features.md): rows of float32
// features keyed by (episode, start frame, goal frame), with a JSON description of the
// method that made them. The probe and retrieval score any method from these files;
// kept torch-free in gala::pairs so that gala-encode, gala-features and the evaluators
// share one reader.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/status.h"

namespace gala::pairs {

inline constexpr char kFeaturesMagic[8] = {'G', 'A', 'L', 'A', 'F', 'E', 'A', 'T'};
inline constexpr uint16_t kFeaturesVersion = 1;
inline constexpr uint32_t kFeaturesHeaderSize = 64;

/// The transition a row describes: frames `start` → `goal` of episode `episode`.
struct FeatureKey {
  int32_t episode = 0;  ///< index into FeatureTable::episodes
  int32_t start = 0;    ///< start frame s (0-based)
  int32_t goal = 0;     ///< goal frame g > s (any span)
};

/// A feature per transition. `description` is free JSON; the keys readers use are
/// `method` (e.g. "gala", "native"), `branch` ("geometric", "visual"), `checkpoint` and,
/// for a dense file (every pair (s, s + H)), `horizon` H.
struct FeatureTable {
  std::vector<std::string> episodes;  ///< episode ids
  std::vector<FeatureKey> keys;       ///< one per row
  int32_t dim = 0;                    ///< values per row
  std::vector<float> values;          ///< keys.size() * dim, row-major
  nlohmann::json description = nlohmann::json::object();
};

/// Writes atomically. Errors (invalid_argument, naming the field): dim < 1, values not
/// keys.size() · dim, an empty or repeated episode id, a key whose episode is outside the
/// list, whose start is negative or whose goal is not after the start, a repeated key, a
/// non-finite value; io_error.
Status write_features(const std::string& path, const FeatureTable& table);
/// Reads and checks the file (data_loss naming the file and the field for a short file,
/// bad magic, a flipped byte in header or payload, sizes that do not add up, and the
/// key and value rules of write_features).
Result<FeatureTable> read_features(const std::string& path);

/// Rows of a table by (episode id, start, goal). The table must outlive the index and
/// not change while it is used.
class FeatureIndex {
 public:
  FeatureIndex() = default;
  explicit FeatureIndex(const FeatureTable& table);
  /// Row of the transition, or -1 when the table has none.
  int64_t find(std::string_view episode, int32_t start, int32_t goal) const;
  /// Ordinal of an episode id in the table, or -1.
  int32_t episode(std::string_view id) const;
  /// The row's `dim` values.
  const float* row(int64_t r) const { return table_->values.data() + size_t(r) * size_t(table_->dim); }
  const FeatureTable& table() const { return *table_; }

 private:
  struct KeyHash {
    size_t operator()(const FeatureKey& k) const;
  };
  struct KeyEq {
    bool operator()(const FeatureKey& a, const FeatureKey& b) const {
      return a.episode == b.episode && a.start == b.start && a.goal == b.goal;
    }
  };
  const FeatureTable* table_ = nullptr;
  std::unordered_map<std::string, int32_t> episodes_;
  std::unordered_map<FeatureKey, int64_t, KeyHash, KeyEq> rows_;
};

}  // namespace gala::pairs
