// Shard writing: array blocks, then the episode header block, per episode; the index
// and trailer at the end; the dataset writer rolls shards at the size cap.
#include "shard/writer.h"

#include <zstd.h>

#include <filesystem>

#include <fmt/format.h>

namespace gala::shard {

const char* version_string() { return GALA_VERSION; }

namespace {

struct ArraySpec {
  std::string name;
  DType dtype;
  std::vector<int64_t> shape;
  const void* data;
  size_t bytes;
};

// an episode's arrays in the order they are written, with the buffers (f16 points,
// concatenated JPEGs and their offsets) the specs point into; filled in place and never
// moved, so the pointers stay valid. Everything else points straight into the Episode.
struct EpisodeArrays {
  std::vector<Side> sides;  // the sides stored: those valid on some frame
  std::vector<std::vector<uint16_t>> half;
  std::vector<std::vector<uint64_t>> image_offsets;
  std::vector<std::string> image_blobs;
  std::vector<ArraySpec> specs;
};

// per stored side: points/<side>, then part_ids/<side>, then T_ref_wrist/<side>
void collect_side_arrays(const Episode& e, DType points_dtype, EpisodeArrays& out) {
  const int64_t t = e.num_frames(), n = e.num_points;
  for (const Side side : kSides)
    if (e.has_side(side)) out.sides.push_back(side);
  out.half.resize(out.sides.size());
  for (size_t k = 0; k < out.sides.size(); ++k) {
    const auto p = e.side_points(out.sides[k]);
    const std::string name = std::string("points/") + to_string(out.sides[k]);
    if (points_dtype == DType::kF16) {
      out.half[k].resize(p.size());
      floats_to_halves(p.data(), p.size(), out.half[k].data());
      out.specs.push_back({name, DType::kF16, {t, n, 3}, out.half[k].data(), p.size() * 2});
    } else {
      out.specs.push_back({name, DType::kF32, {t, n, 3}, p.data(), p.size() * 4});
    }
  }
  for (const Side side : out.sides) {
    const auto ids = e.side_part_ids(side);
    out.specs.push_back({std::string("part_ids/") + to_string(side), DType::kU8, {t, n}, ids.data(), ids.size()});
  }
  for (const Side side : out.sides) {
    const auto poses = e.side_poses(side);
    out.specs.push_back(
        {std::string("T_ref_wrist/") + to_string(side), DType::kF64, {t, 4, 4}, poses.data(), poses.size() * 8});
  }
}

void collect_arrays(const Episode& e, DType points_dtype, EpisodeArrays& out) {
  const int64_t t = e.num_frames();
  auto& arrays = out.specs;
  arrays.push_back({"timestamps_s", DType::kF64, {t}, e.timestamps_s.data(), e.timestamps_s.size() * 8});
  arrays.push_back({"valid", DType::kU8, {t, kNumSides}, e.valid.data(), e.valid.size()});
  collect_side_arrays(e, points_dtype, out);
  arrays.push_back({"state", DType::kF32, {t, int64_t(e.state_names.size())}, e.state.data(), e.state.size() * 4});
  arrays.push_back({"action", DType::kF32, {t, int64_t(e.action_names.size())}, e.action.data(), e.action.size() * 4});
  out.image_offsets.resize(e.cameras.size());
  out.image_blobs.resize(e.cameras.size());
  for (size_t c = 0; c < e.cameras.size(); ++c) {
    auto& offs = out.image_offsets[c];
    auto& blob = out.image_blobs[c];
    offs.push_back(0);
    for (const auto& j : e.cameras[c].jpeg) {
      blob += j;
      offs.push_back(blob.size());
    }
    arrays.push_back({"image_offsets/" + e.cameras[c].name, DType::kU64, {t + 1}, offs.data(), offs.size() * 8});
    arrays.push_back({"images/" + e.cameras[c].name, DType::kU8, {int64_t(blob.size())}, blob.data(), blob.size()});
  }
  // optional per-frame camera poses, after every image array; a stream without poses
  // writes nothing here
  for (const auto& c : e.cameras)
    if (c.has_poses())
      arrays.push_back(
          {"camera_poses/" + c.name, DType::kF64, {t, 4, 4}, c.T_ref_camera.data(), c.T_ref_camera.size() * 8});
}

// the episode header block's JSON: metadata, names, cameras, the array table and the
// fingerprint of the raw array payloads
nlohmann::json episode_header(const Episode& e, const std::vector<Side>& sides, nlohmann::json array_table,
                              uint64_t fingerprint) {
  nlohmann::json h;
  h["format"] = "gala-episode";
  h["version"] = kFormatVersion;
  h["episode_id"] = e.id;
  h["dataset"] = e.dataset;
  h["embodiment"] = e.embodiment;
  h["embodiment_kind"] = e.embodiment_kind;
  h["source_path"] = e.source_path;
  h["language"] = e.language;
  h["fps"] = e.fps;
  h["pose_frame"] = e.pose_frame;
  h["num_frames"] = e.num_frames();
  h["num_points"] = e.num_points;
  auto& stored = h["sides"] = nlohmann::json::array();
  for (const Side side : sides) stored.push_back(to_string(side));
  h["part_names"] = e.part_names;
  h["state_names"] = e.state_names;
  h["action_names"] = e.action_names;
  auto& cams = h["cameras"] = nlohmann::json::array();
  for (const auto& c : e.cameras)
    cams.push_back(
        {{"name", c.name},
         {"width", c.width},
         {"height", c.height},
         {"intrinsics",
          {{"fx", c.intrinsics.fx}, {"fy", c.intrinsics.fy}, {"cx", c.intrinsics.cx}, {"cy", c.intrinsics.cy}}}});
  h["attributes"] = e.attributes;
  h["arrays"] = std::move(array_table);
  h["fingerprint"] = hex64(fingerprint);
  return h;
}

}  // namespace

uint64_t estimated_episode_bytes(const Episode& e, const WriteOptions& o) {
  const uint64_t t = uint64_t(e.num_frames()), n = uint64_t(e.num_points);
  uint64_t sides = 0;
  for (const Side side : kSides) sides += e.has_side(side) ? 1 : 0;
  uint64_t bytes = t * 8 + t * 2 + sides * (t * n * 3 * dtype_size(o.points_dtype) + t * n + t * 128 + 3 * 128) +
                   t * 4 * (e.state_names.size() + e.action_names.size()) + 4 * 128 + 4096;
  for (const auto& c : e.cameras) {
    bytes += (t + 1) * 8 + 128;
    for (const auto& j : c.jpeg) bytes += j.size();
    if (c.has_poses()) bytes += t * 128 + 64;
  }
  return bytes;
}

Result<ShardWriter> ShardWriter::create(const std::string& path, const WriteOptions& options) {
  if (options.points_dtype != DType::kF32 && options.points_dtype != DType::kF16)
    return invalid_argument("points dtype must be f32 or f16", {.path = path});
  ShardWriter w;
  GALA_ASSIGN_OR_RETURN(w.file_, AtomicFile::create(path));
  w.options_ = options;
  w.file_hash_ = std::make_unique<Xxh64Stream>(0);
  // the file header is final once written: flags say whether compression may occur
  FileHeader h;
  h.flags = options.codec == Codec::kZstd ? 1u : 0u;
  const std::string bytes = encode_file_header(h);
  GALA_RETURN_IF_ERROR(w.write_bytes(bytes.data(), bytes.size()));
  return w;
}

Status ShardWriter::write_bytes(const void* data, size_t n) {
  file_hash_->update(data, n);
  return file_.write(data, n);
}

Result<uint64_t> ShardWriter::write_block(BlockKind kind, const void* data, size_t n, uint32_t episode,
                                          Fingerprint* fingerprint, Codec codec) {
  const void* stored = data;
  size_t stored_size = n;
  if (codec == Codec::kZstd && n > 0) {
    if (!zstd_)
      zstd_ = std::shared_ptr<void>(ZSTD_createCCtx(), [](void* c) { ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(c)); });
    if (compressed_.size() < ZSTD_compressBound(n)) compressed_.resize(ZSTD_compressBound(n));
    const size_t c = ZSTD_compressCCtx(static_cast<ZSTD_CCtx*>(zstd_.get()), compressed_.data(), compressed_.size(),
                                       data, n, options_.zstd_level);
    if (ZSTD_isError(c)) return internal_error(std::string("zstd: ") + ZSTD_getErrorName(c), {.path = file_.path()});
    if (c < n) {
      stored = compressed_.data();
      stored_size = c;
      any_compressed_ = true;
    } else {
      codec = Codec::kNone;  // incompressible: store raw
    }
  } else {
    codec = Codec::kNone;
  }
  BlockHeader h;
  h.kind = kind;
  h.codec = codec;
  h.stored_size = stored_size;
  h.raw_size = n;
  h.payload_xxh64 = xxh64(stored, stored_size);
  h.episode = episode;
  // an uncompressed payload's checksum is the raw bytes' hash the fingerprint needs
  if (fingerprint) fingerprint->add(data, n, h.payload_xxh64, codec == Codec::kNone);
  const uint64_t offset = file_.offset();
  const std::string header = encode_block_header(h);
  GALA_RETURN_IF_ERROR(write_bytes(header.data(), header.size()));
  GALA_RETURN_IF_ERROR(write_bytes(stored, stored_size));
  static const char kZeros[kAlignment] = {};
  const size_t pad = size_t(align_up(stored_size) - stored_size);
  if (pad) GALA_RETURN_IF_ERROR(write_bytes(kZeros, pad));
  return offset;
}

Status ShardWriter::add(const Episode& e) {
  GALA_RETURN_IF_ERROR(e.check_shapes());
  const uint32_t ordinal = uint32_t(entries_.size());
  EpisodeArrays arrays;
  collect_arrays(e, options_.points_dtype, arrays);

  Fingerprint fingerprint(kFormatVersion);
  nlohmann::json array_table = nlohmann::json::array();
  uint64_t first_offset = 0;
  for (size_t i = 0; i < arrays.specs.size(); ++i) {
    const auto& a = arrays.specs[i];
    // JPEG bytes are already compressed: never spend zstd on them
    const Codec codec = a.name.rfind("images/", 0) == 0 ? Codec::kNone : options_.codec;
    GALA_ASSIGN_OR_RETURN(uint64_t off, write_block(BlockKind::kArray, a.data, a.bytes, ordinal, &fingerprint, codec));
    if (i == 0) first_offset = off;
    array_table.push_back({{"name", a.name}, {"dtype", dtype_name(a.dtype)}, {"shape", a.shape}, {"offset", off}});
  }

  const std::string header_text = episode_header(e, arrays.sides, std::move(array_table), fingerprint.digest()).dump();
  GALA_ASSIGN_OR_RETURN(uint64_t header_offset, write_block(BlockKind::kEpisodeHeader, header_text.data(),
                                                            header_text.size(), ordinal, nullptr, options_.codec));

  IndexEntry entry;
  entry.header_offset = header_offset;
  entry.first_offset = first_offset;
  entry.end_offset = file_.offset();
  entry.num_frames = uint32_t(e.num_frames());
  entry.fingerprint = fingerprint.digest();
  entry.episode_id = e.id;
  entries_.push_back(std::move(entry));
  frames_ += uint64_t(e.num_frames());
  return Status::ok();
}

Result<ShardSummary> ShardWriter::finish() {
  const std::string index = encode_index(entries_);
  GALA_ASSIGN_OR_RETURN(uint64_t index_offset,
                        write_block(BlockKind::kIndex, index.data(), index.size(), kNoEpisode, nullptr, Codec::kNone));
  Trailer t;
  t.index_offset = index_offset;
  t.file_size = file_.offset() + kTrailerSize;
  t.episode_count = uint32_t(entries_.size());
  t.total_frames = frames_;
  const std::string trailer = encode_trailer(t);
  GALA_RETURN_IF_ERROR(write_bytes(trailer.data(), trailer.size()));
  ShardSummary s;
  s.path = file_.path();
  s.size_bytes = file_.offset();
  s.xxh64 = file_hash_->digest();
  s.entries = entries_;
  s.frames = frames_;
  GALA_RETURN_IF_ERROR(file_.commit());
  return s;
}

Result<DatasetWriter> DatasetWriter::create(const std::string& dir, const DatasetWriteOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return io_error("cannot create output folder: " + ec.message(), {.path = dir});
  DatasetWriter w;
  w.dir_ = dir;
  w.options_ = options;
  w.manifest_.tool_version = version_string();
  w.manifest_.created_by = options.created_by;
  w.manifest_.config_hash = options.config_hash;
  return w;
}

Status DatasetWriter::add(const Episode& e) {
  // everything that can reject the episode runs before its first byte is written, so a
  // rejected episode leaves shards and manifest consistent
  GALA_RETURN_IF_ERROR(e.check_shapes());
  if (Status s = manifest_.statistics.check_names(e.embodiment, e.state_names, e.action_names); !s.is_ok())
    return s.with_episode(e.id);
  const uint64_t estimate = estimated_episode_bytes(e, options_.shard);
  if (current_ && current_->episodes() > 0 && current_->bytes_written() + estimate > options_.shard.max_shard_bytes)
    GALA_RETURN_IF_ERROR(close_shard());
  if (!current_) {
    const std::string name = fmt::format("{}-{:05}.gshard", options_.shard_prefix, manifest_.shards.size());
    GALA_ASSIGN_OR_RETURN(ShardWriter w,
                          ShardWriter::create((std::filesystem::path(dir_) / name).string(), options_.shard));
    current_ = std::make_unique<ShardWriter>(std::move(w));
  }
  const uint32_t index = uint32_t(current_->episodes());
  GALA_RETURN_IF_ERROR(current_->add(e));
  GALA_RETURN_IF_ERROR(add_stored_statistics(e));
  pending_.push_back(
      {e.id, e.dataset, e.embodiment, uint32_t(manifest_.shards.size()), index, uint32_t(e.num_frames()), 0});
  return Status::ok();
}

Status DatasetWriter::add_stored_statistics(const Episode& e) {
  if (options_.shard.points_dtype != DType::kF16) return manifest_.statistics.add_episode(e);
  // the statistics describe what is stored: the points as a reader decodes them
  std::vector<uint16_t> half(size_t(e.num_points) * 3);
  std::vector<float> stored(half.size());
  auto rounded = [&](int frame, Side side) {
    const auto p = e.points_at(frame, side);
    floats_to_halves(p.data(), p.size(), half.data());
    halves_to_floats(half.data(), half.size(), stored.data());
    return std::span<const float>(stored);
  };
  return manifest_.statistics.add_arrays(e.embodiment, e.state_names, e.action_names, e.num_frames(), e.num_points,
                                         e.valid, rounded, e.state, e.action);
}

Status DatasetWriter::close_shard() {
  if (!current_) return Status::ok();
  GALA_ASSIGN_OR_RETURN(ShardSummary s, current_->finish());
  current_.reset();
  for (size_t i = 0; i < pending_.size(); ++i) pending_[i].fingerprint = s.entries[i].fingerprint;
  manifest_.episodes.insert(manifest_.episodes.end(), pending_.begin(), pending_.end());
  pending_.clear();
  manifest_.shards.push_back(
      {std::filesystem::path(s.path).filename().string(), s.size_bytes, s.xxh64, uint32_t(s.entries.size()), s.frames});
  return Status::ok();
}

Result<Manifest> DatasetWriter::finish() {
  GALA_RETURN_IF_ERROR(close_shard());
  GALA_RETURN_IF_ERROR(manifest_.save((std::filesystem::path(dir_) / options_.manifest_name).string()));
  return manifest_;
}

}  // namespace gala::shard
