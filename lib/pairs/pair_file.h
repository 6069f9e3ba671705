// Fixed pair sets for evaluation (docs/formats/pairs.md): a checked little-endian file
// with a JSON description, then one fixed-size record per pair with its clouds.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"
#include "pairs/sampler.h"

namespace gala::pairs {

inline constexpr char kPairFileMagic[8] = {'G', 'A', 'L', 'A', 'P', 'A', 'I', 'R'};
inline constexpr uint16_t kPairFileVersion = 1;
inline constexpr uint32_t kPairHeaderSize = 64;
/// Record bytes before the clouds.
inline constexpr uint32_t kPairRecordHead = 448;

/// A fixed set of pairs with what is needed to trace them back to the dataset.
struct PairSet {
  /// Ids of the dataset's episodes, by ordinal (PairInfo::spec.episode indexes this).
  std::vector<std::string> episode_ids;
  /// Free description: sampler options, dataset manifest hash, tool (written as is).
  nlohmann::json description = nlohmann::json::object();
  PairBatch pairs;
};

/// Bytes of one record for `num_points` points per cloud.
inline uint64_t pair_record_size(int num_points) { return kPairRecordHead + uint64_t(num_points) * 2 * 2 * 3 * 4; }

/// Pairs [first, first + count) of the sampler's global stream as a PairSet.
Result<PairSet> sample_pair_set(const PairSampler& sampler, int64_t first, int64_t count);

/// Writes atomically. Errors: io_error.
Status write_pair_file(const std::string& path, const PairSet& set);
/// Reads and checks magic, version, sizes and both checksums; each mismatch is a
/// data_loss naming the path and header field.
Result<PairSet> read_pair_file(const std::string& path);

/// The sampler options as JSON (the keys of gala-train's data section).
nlohmann::json options_to_json(const SamplerOptions& o);

}  // namespace gala::pairs
