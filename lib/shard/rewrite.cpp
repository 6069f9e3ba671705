// Dataset rewrite: read each episode whole, write it through the current writer.
#include "shard/rewrite.h"

#include <filesystem>

#include "shard/reader.h"

namespace gala::shard {

namespace fs = std::filesystem;

namespace {

Status check_output(const Dataset& in, const std::string& output) {
  std::error_code ec;
  if (fs::exists(fs::path(output) / kManifestFileName, ec))
    return invalid_argument("output folder already holds a dataset", {.path = output});
  if (fs::exists(output, ec) && !in.root().empty() && fs::equivalent(in.root(), output, ec))
    return invalid_argument("output folder is the input's folder", {.path = output});
  return Status::ok();
}

// The input's storage options where the caller left them unset.
Result<WriteOptions> storage_of(const Dataset& in, const RewriteOptions& o) {
  WriteOptions w;
  w.max_shard_bytes = o.max_shard_bytes;
  w.zstd_level = o.zstd_level;
  w.codec =
      o.codec.value_or(in.num_shards() > 0 && (in.shard(0).file_header().flags & 1u) ? Codec::kZstd : Codec::kNone);
  if (o.points_dtype) {
    w.points_dtype = *o.points_dtype;
  } else if (in.num_episodes() > 0) {
    GALA_ASSIGN_OR_RETURN(EpisodeView first, in.episode(0));
    w.points_dtype = first.points_were_half() ? DType::kF16 : DType::kF32;
  }
  return w;
}

}  // namespace

Result<Manifest> rewrite_dataset(const std::string& input, const std::string& output, const RewriteOptions& o) {
  GALA_ASSIGN_OR_RETURN(Dataset in, Dataset::open(input));
  GALA_RETURN_IF_ERROR(check_output(in, output));
  DatasetWriteOptions wo;
  GALA_ASSIGN_OR_RETURN(wo.shard, storage_of(in, o));
  wo.created_by = "gala-convert rewrite";
  if (in.manifest()) wo.config_hash = in.manifest()->config_hash;
  GALA_ASSIGN_OR_RETURN(DatasetWriter writer, DatasetWriter::create(output, wo));
  Progress progress("rewrite", in.num_episodes(), "episodes", o.progress);
  for (int64_t i = 0; i < in.num_episodes(); ++i) {
    GALA_ASSIGN_OR_RETURN(EpisodeView view, in.episode(i));
    GALA_ASSIGN_OR_RETURN(Episode episode, view.to_episode());
    GALA_RETURN_IF_ERROR(writer.add(episode));
    progress.add();
  }
  progress.finish();
  return writer.finish();
}

}  // namespace gala::shard
