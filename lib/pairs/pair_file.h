// Fixed pair sets for evaluation (docs/formats/pairs.md): a checked little-endian file
// with a JSON description, then one fixed-size record per pair with its clouds and,
// in version 2, the camera frames of its start and goal.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"
#include "pairs/sampler.h"

namespace gala::pairs {

inline constexpr char kPairFileMagic[8] = {'G', 'A', 'L', 'A', 'P', 'A', 'I', 'R'};
/// Version of files without images (byte-identical to every file written before images).
inline constexpr uint16_t kPairFileVersion = 1;
/// Version of files with images (header image_size > 0, images after the clouds).
inline constexpr uint16_t kPairFileImageVersion = 2;
inline constexpr uint32_t kPairHeaderSize = 64;
/// Record bytes before the clouds.
inline constexpr uint32_t kPairRecordHead = 448;
/// Largest image side a version-2 file can hold (the record size is a u32).
inline constexpr int kPairFileMaxImageSize = 16384;

/// A fixed set of pairs with what is needed to trace them back to the dataset.
struct PairSet {
  /// Ids of the dataset's episodes, by ordinal (PairInfo::spec.episode indexes this).
  std::vector<std::string> episode_ids;
  /// Free description: sampler options, dataset manifest hash, tool (written as is).
  nlohmann::json description = nlohmann::json::object();
  /// Clouds, PairInfo per pair and, when pairs.image_size > 0, the start and goal images
  /// (PairBatch layout; PairInfo::image_valid 0 marks a pair whose images are zero).
  PairBatch pairs;
};

/// Bytes of one record for `num_points` points per cloud and images of
/// `image_size` × `image_size` RGB pixels (0 = no images): 448 + 48·N + 6·S².
inline uint64_t pair_record_size(uint64_t num_points, uint64_t image_size = 0) {
  return kPairRecordHead + num_points * 2 * 2 * 3 * 4 + image_size * image_size * 3 * 2;
}

/// Pairs [first, first + count) of the sampler's global stream as a PairSet, with the
/// sampler's images when it has a camera (description.sampler then names camera and
/// image_size).
Result<PairSet> sample_pair_set(const PairSampler& sampler, int64_t first, int64_t count);

/// Writes atomically: version 1 when set.pairs.image_size is 0, else version 2 with the
/// images. Errors: invalid_argument when the batch's arrays do not match its sizes or
/// the image side exceeds kPairFileMaxImageSize; io_error.
Status write_pair_file(const std::string& path, const PairSet& set);
/// Reads versions 1 and 2 and checks magic, version, sizes and both checksums; each
/// mismatch is a data_loss naming the path and header field. Fills pairs.image_size
/// (0 for version 1), the images and PairInfo::image_valid.
Result<PairSet> read_pair_file(const std::string& path);

/// The sampler options as JSON (the keys of gala-train's data section); camera and
/// image_size only when a camera is set.
nlohmann::json options_to_json(const SamplerOptions& o);

}  // namespace gala::pairs
