// The dataset manifest (manifest.json, schemas/manifest.schema.json): shards with sizes
// and hashes, episodes with their shard and counts, tool version, config hash and
// statistics. Manifests of --part jobs merge into one.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"
#include "shard/stats.h"

namespace gala::shard {

inline constexpr int kManifestVersion = 1;
inline constexpr const char* kManifestFileName = "manifest.json";

struct ShardRecord {
  std::string path;  ///< relative to the manifest's folder
  uint64_t size_bytes = 0;
  uint64_t xxh64 = 0;  ///< XXH64 (seed 0) of the whole file
  uint32_t episodes = 0;
  uint64_t frames = 0;
};

struct EpisodeRecord {
  std::string id;
  std::string dataset;
  std::string embodiment;
  uint32_t shard = 0;  ///< index into Manifest::shards
  uint32_t index = 0;  ///< episode ordinal within that shard
  uint32_t frames = 0;
  uint64_t fingerprint = 0;  ///< content fingerprint (as in the shard index)
};

struct Manifest {
  std::string tool_version;
  std::string created_by;   ///< tool that wrote it
  std::string config_hash;  ///< hex XXH64 of the conversion config; "" when none
  std::vector<ShardRecord> shards;
  std::vector<EpisodeRecord> episodes;
  DatasetStats statistics;
  /// The `counts` object as the file states it (null for a manifest built in memory);
  /// to_json() recomputes it, gala-check compares the two.
  nlohmann::json declared_counts;

  uint64_t total_frames() const;

  /// JSON with derived counts (per embodiment and dataset) for readers' convenience.
  nlohmann::json to_json() const;
  /// Parses and validates against manifest.schema.json; errors name the path and key.
  static Result<Manifest> from_json(const nlohmann::json& j, const std::string& path);
  static Result<Manifest> load(const std::string& path);
  /// Writes atomically.
  Status save(const std::string& path) const;
};

/// Merges manifests of disjoint parts that live in the same folder: shards and
/// episodes concatenated in the order given, statistics merged exactly. Errors on a
/// duplicate episode id or shard path, or a differing config hash.
Result<Manifest> merge_manifests(const std::vector<Manifest>& parts);

/// One dataset made of others without copying a byte: the manifests of `inputs` (dataset
/// folders or manifest files) concatenated in the order given into `out_dir`/manifest.json,
/// whose shard paths point at the inputs' shards relative to `out_dir` (`../droid/shard-00000.gshard`).
/// Statistics merge exactly; config_hash is the XXH64 of the inputs' hashes in order.
/// Errors: an input without a manifest, an episode id in two inputs (naming both), the
/// same shard twice, `out_dir` being one of the inputs or holding shards of its own.
/// Moving the inputs relative to `out_dir` breaks the combined manifest (gala-check says so).
Result<Manifest> combine_datasets(const std::vector<std::string>& inputs, const std::string& out_dir);

}  // namespace gala::shard
