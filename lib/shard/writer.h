// Shard and dataset writers: episodes go into size-capped shards written atomically
// (temporary file, fsync, rename), and a dataset writer adds the manifest.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/file.h"
#include "core/hash.h"
#include "core/status.h"
#include "shard/episode.h"
#include "shard/format.h"
#include "shard/manifest.h"

namespace gala::shard {

struct WriteOptions {
  Codec codec = Codec::kNone;                      ///< per-block compression
  int zstd_level = 3;                              ///< when codec is kZstd
  DType points_dtype = DType::kF32;                ///< kF32 or kF16
  uint64_t max_shard_bytes = uint64_t(256) << 20;  ///< a shard is closed before it would pass this
};

/// What a finished shard holds.
struct ShardSummary {
  std::string path;
  uint64_t size_bytes = 0;
  uint64_t xxh64 = 0;
  std::vector<IndexEntry> entries;
  uint64_t frames = 0;
};

/// Writes one shard file. Nothing appears at `path` until finish() succeeds.
class ShardWriter {
 public:
  static Result<ShardWriter> create(const std::string& path, const WriteOptions& options = {});

  /// Checks the episode's shapes, then appends its blocks.
  Status add(const Episode& episode);
  /// Writes index and trailer and publishes the file.
  Result<ShardSummary> finish();

  uint64_t bytes_written() const { return file_.offset(); }
  int episodes() const { return int(entries_.size()); }

 private:
  Status write_bytes(const void* data, size_t n);
  /// Writes one block; returns its offset. Adds the raw payload to `fingerprint` if set.
  Result<uint64_t> write_block(BlockKind kind, const void* data, size_t n, uint32_t episode, Fingerprint* fingerprint,
                               Codec codec);

  AtomicFile file_;
  WriteOptions options_;
  std::unique_ptr<Xxh64Stream> file_hash_;
  /// One zstd compression context for every block (a fresh one per block allocates and
  /// clears its tables each time); same output bytes as one-shot ZSTD_compress.
  std::shared_ptr<void> zstd_;
  std::string compressed_;  ///< reused output buffer of the compressor
  std::vector<IndexEntry> entries_;
  uint64_t frames_ = 0;
  bool any_compressed_ = false;
};

/// Estimated bytes an episode takes in a shard without compression (for size caps).
uint64_t estimated_episode_bytes(const Episode& episode, const WriteOptions& options);

struct DatasetWriteOptions {
  WriteOptions shard;
  std::string shard_prefix = "shard";  ///< shards are <prefix>-00000.gshard, ...
  std::string manifest_name = kManifestFileName;
  std::string created_by = "gala";
  std::string config_hash;
};

/// Writes episodes into `<dir>/<prefix>-NNNNN.gshard` shards and a manifest.
class DatasetWriter {
 public:
  static Result<DatasetWriter> create(const std::string& dir, const DatasetWriteOptions& options = {});
  Status add(const Episode& episode);
  /// Closes the last shard and writes the manifest atomically; returns it.
  Result<Manifest> finish();

 private:
  Status close_shard();
  /// Adds the episode to the manifest's statistics as stored (f16 points rounded).
  Status add_stored_statistics(const Episode& e);

  std::string dir_;
  DatasetWriteOptions options_;
  std::unique_ptr<ShardWriter> current_;
  Manifest manifest_;
  std::vector<EpisodeRecord> pending_;  // episodes of the open shard
};

/// The library version, as written into manifests.
const char* version_string();

}  // namespace gala::shard
