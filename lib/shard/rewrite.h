// Rewriting a dataset into the current shard format (e.g. v1 → v2, which stores clouds
// only for the sides an episode has), optionally with other storage options.
#pragma once

#include <optional>
#include <string>

#include "core/progress.h"
#include "core/status.h"
#include "shard/manifest.h"
#include "shard/writer.h"

namespace gala::shard {

struct RewriteOptions {
  std::optional<Codec> codec;         ///< unset: the input's (zstd when its first shard may hold zstd blocks)
  std::optional<DType> points_dtype;  ///< unset: the input's (f16 when its first episode stores f16 points)
  uint64_t max_shard_bytes = uint64_t(256) << 20;
  int zstd_level = 3;
  ProgressOptions progress;
};

/// Reads every episode of the dataset at `input` (a manifest, a folder or one shard, any
/// readable version, checksums verified) and writes it, in the same order and with the
/// same content, to a new dataset in `output` (shards `shard-NNNNN.gshard` and
/// manifest.json; created_by "gala-convert rewrite", the input's config hash kept).
/// `output` must not hold a manifest already and must not be the input's folder. Points
/// stored as f16 decode exactly, so an f16 → f16 rewrite keeps every value.
Result<Manifest> rewrite_dataset(const std::string& input, const std::string& output,
                                 const RewriteOptions& options = {});

}  // namespace gala::shard
