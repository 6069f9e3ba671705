// `gala-convert rewrite`: a dataset of any readable shard version → the current version
// (v2 stores clouds only for the sides an episode has), with the same content.
#include <optional>

#include "convert_common.h"
#include "core/log.h"
#include "shard/rewrite.h"
#include "tool_main.h"

namespace gala::tools {

ConvertCommand add_rewrite_command(CLI::App& app) {
  static std::string input, output, codec, points_dtype;
  static double max_shard_mib = 256;
  static int zstd_level = 3;
  static bool quiet = false;
  ConvertCommand cmd;
  cmd.app = app.add_subcommand("rewrite", "rewrite a dataset (e.g. shard format v1) in the current shard format");
  cmd.app->add_option("input", input, "dataset: manifest.json, its folder, or one .gshard")->required();
  cmd.app->add_option("-o,--output", output, "new dataset folder")->required();
  cmd.app->add_option("--codec", codec, "block compression (default: the input's)")
      ->check(CLI::IsMember({"none", "zstd"}));
  cmd.app->add_option("--zstd-level", zstd_level, "zstd level (1 fastest … 19 smallest)")
      ->capture_default_str()
      ->check(CLI::Range(1, 19));
  cmd.app->add_option("--points-dtype", points_dtype, "point storage type (default: the input's)")
      ->check(CLI::IsMember({"f32", "f16"}));
  cmd.app->add_option("--max-shard-mib", max_shard_mib, "shard size cap (MiB)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd.app->add_flag("-q,--quiet", quiet, "no progress line");
  cmd.run = [] {
    shard::RewriteOptions o;
    if (!codec.empty()) o.codec = codec == "zstd" ? shard::Codec::kZstd : shard::Codec::kNone;
    if (!points_dtype.empty()) o.points_dtype = points_dtype == "f16" ? shard::DType::kF16 : shard::DType::kF32;
    o.max_shard_bytes = uint64_t(max_shard_mib * 1024 * 1024);
    o.zstd_level = zstd_level;
    o.progress.quiet = quiet;
    auto m = shard::rewrite_dataset(input, output, o);
    if (!m.is_ok()) return report(m.status());
    log::info("wrote {}/manifest.json: {} episodes, {} frames, {} shards", output, m->episodes.size(),
              m->total_frames(), m->shards.size());
    return 0;
  };
  return cmd;
}

}  // namespace gala::tools
