// Config hash, seed rules and the intrinsics file of conversion jobs (io/conversion_setup.h).
#include "io/conversion_setup.h"

#include <algorithm>

#include "core/file.h"
#include "core/hash.h"

namespace gala::io {

std::string conversion_config_hash(const ConversionConfig& c) {
  // key order is nlohmann's (sorted): the hash does not depend on how the JSON was built
  nlohmann::json full = {{"format", c.format},         {"seed", c.seed},
                         {"codec", c.codec},           {"points_dtype", c.points_dtype},
                         {"group_size", c.group_size}, {"converter", c.converter}};
  if (c.codec == "zstd" && c.zstd_level != 3) full["zstd_level"] = c.zstd_level;
  return hex64(xxh64(full.dump()));
}

uint64_t spec_seed_under(uint64_t spec_seed, uint64_t global_seed) {
  return global_seed ? spec_seed * 1000003u + global_seed : spec_seed;
}

uint64_t input_seed(uint64_t global_seed, int64_t index) { return global_seed * 1000003u + uint64_t(index); }

Result<std::string> file_content_hash(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(const std::string bytes, read_file(path));
  return hex64(xxh64(bytes));
}

Result<std::map<std::string, shard::CameraIntrinsics>> load_camera_intrinsics(const std::string& path) {
  std::map<std::string, shard::CameraIntrinsics> out;
  if (path.empty()) return out;
  GALA_ASSIGN_OR_RETURN(std::string text, read_file(path));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    return invalid_argument(std::string("intrinsics file is not valid JSON: ") + e.what(), {.path = path});
  }
  if (!j.is_object()) return invalid_argument("intrinsics file: expected {camera: [fx, fy, cx, cy]}", {.path = path});
  for (const auto& [k, v] : j.items()) {
    if (!v.is_array() || v.size() != 4 || !std::all_of(v.begin(), v.end(), [](const auto& x) { return x.is_number(); }))
      return invalid_argument("intrinsics of '" + k + "': expected [fx, fy, cx, cy]", {.path = path, .field = k});
    out[k] = {v[0].get<double>(), v[1].get<double>(), v[2].get<double>(), v[3].get<double>()};
  }
  return out;
}

}  // namespace gala::io
