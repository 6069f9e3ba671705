// The rules a conversion job applies before its first input, kept in the library so that
// every front end (gala-convert, a Python driver, a test) applies the same ones: the
// config hash that ties the jobs of one batch together, how the global --seed moves the
// seeds of specs and inputs, and the camera intrinsics file of `gala-convert droid`.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <string>

#include "core/status.h"
#include "shard/episode.h"

namespace gala::io {

/// What a batch's config hash covers: the format and the options that change the bytes
/// written (never paths: jobs on other machines see other paths).
struct ConversionConfig {
  std::string format;  ///< "droid", "joints", "mano", "egodex", "synthetic"
  uint64_t seed = 0;   ///< global seed (--seed)
  std::string codec = "none";
  std::string points_dtype = "f32";
  int zstd_level = 3;  ///< with codec "zstd"; recorded in the hash only when not 3 (older hashes stay valid)
  int group_size = 64;
  nlohmann::json converter = nlohmann::json::object();  ///< the format's own options and content hashes
};

/// Hex XXH64 of the configuration's canonical JSON: the manifest's config_hash and the
/// batch description's (a job with another hash is refused in the same folder).
std::string conversion_config_hash(const ConversionConfig& config);

/// The seed of a spec's surface samples under the global seed: the spec's own seed when
/// the global one is 0, else spec_seed · 1000003 + global_seed (fixed: shards depend on it).
uint64_t spec_seed_under(uint64_t spec_seed, uint64_t global_seed);

/// The seed of input `index` of a batch under the global seed (same rule as above).
uint64_t input_seed(uint64_t global_seed, int64_t index);

/// Hex XXH64 of a file's bytes: what a config hash records of a model, spec or
/// descriptor file (never its path). Errors: those of reading the file.
Result<std::string> file_content_hash(const std::string& path);

/// Reads `{"<serial | camera name | *>": [fx, fy, cx, cy]}` (pixels, at the source video
/// resolution); an empty path gives no entries. Errors: io_error or not_found for the
/// file, invalid_argument naming the file and the camera for a bad entry.
Result<std::map<std::string, shard::CameraIntrinsics>> load_camera_intrinsics(const std::string& path);

}  // namespace gala::io
