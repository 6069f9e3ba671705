// Shard reading: trailer → index → episode header → arrays, each checked as it is read.
#include "shard/reader.h"

#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

#include <fmt/format.h>

#include "core/hash.h"
#include "core/json_schema.h"

namespace gala::shard {

namespace fs = std::filesystem;

uint64_t ArrayInfo::count() const {
  uint64_t n = 1;
  for (int64_t d : shape) n *= uint64_t(d);
  return n;
}

std::span<const float> EpisodeView::points(int frame, Side side) const {
  const SideArrays& a = sides_[size_t(index_of(side))];
  const size_t n = size_t(num_points()) * 3;
  return a.points.empty() ? a.points : a.points.subspan(a.cloud(frame) * n, n);
}
std::span<const uint16_t> EpisodeView::points_half(int frame, Side side) const {
  const SideArrays& a = sides_[size_t(index_of(side))];
  const size_t n = size_t(num_points()) * 3;
  return a.points_half.empty() ? a.points_half : a.points_half.subspan(a.cloud(frame) * n, n);
}
std::span<const uint8_t> EpisodeView::part_ids(int frame, Side side) const {
  const SideArrays& a = sides_[size_t(index_of(side))];
  const size_t n = size_t(num_points());
  return a.part_ids.subspan(a.cloud(frame) * n, n);
}
std::span<const double, 16> EpisodeView::pose(int frame, Side side) const {
  const SideArrays& a = sides_[size_t(index_of(side))];
  return a.poses.subspan(a.cloud(frame) * 16).first<16>();
}
std::span<const double> EpisodeView::camera_pose(std::string_view camera, int frame) const {
  if (frame < 0 || frame >= num_frames()) return {};
  auto all = typed<double>("camera_poses/" + std::string(camera));
  if (all.size() != size_t(num_frames()) * 16) return {};
  return all.subspan(size_t(frame) * 16, 16);
}
std::span<const float> EpisodeView::state(int frame) const {
  return typed<float>("state").subspan(size_t(frame) * size_t(state_dims()), size_t(state_dims()));
}
std::span<const float> EpisodeView::action(int frame) const {
  return typed<float>("action").subspan(size_t(frame) * size_t(action_dims()), size_t(action_dims()));
}

std::span<const unsigned char> EpisodeView::raw(std::string_view name) const {
  auto it = data_.find(name);
  return it == data_.end() ? std::span<const unsigned char>{} : it->second;
}

Result<std::string_view> EpisodeView::image(std::string_view camera, int frame) const {
  const std::string cam(camera);
  auto offs = typed<uint64_t>("image_offsets/" + cam);
  if (offs.empty()) return not_found("no camera '" + cam + "'", {.episode = id(), .field = "cameras"});
  if (frame < 0 || frame >= num_frames())
    return invalid_argument("frame out of range", {.episode = id(), .frame = frame});
  auto blob = raw("images/" + cam);
  return std::string_view(reinterpret_cast<const char*>(blob.data()) + offs[size_t(frame)],
                          offs[size_t(frame) + 1] - offs[size_t(frame)]);
}

Result<Episode> EpisodeView::to_episode() const {
  const EpisodeHeader& h = *info_;
  Episode e;
  e.id = h.id;
  e.dataset = h.dataset;
  e.embodiment = h.embodiment;
  e.embodiment_kind = h.embodiment_kind;
  e.source_path = h.source_path;
  e.language = h.language;
  e.fps = h.fps;
  e.pose_frame = h.pose_frame;
  e.num_points = h.num_points;
  e.part_names = h.part_names;
  e.state_names = h.state_names;
  e.action_names = h.action_names;
  e.attributes = h.attributes;
  auto copy = [&](auto* vec, std::string_view name) {
    using T = typename std::remove_reference_t<decltype(*vec)>::value_type;
    auto s = typed<T>(name);
    vec->assign(s.begin(), s.end());
  };
  e.resize(h.num_frames);  // zero-filled clouds, side-major
  copy(&e.timestamps_s, "timestamps_s");
  copy(&e.valid, "valid");
  copy(&e.state, "state");
  copy(&e.action, "action");
  for (const Side side : kSides) {
    if (!stores_side(side)) continue;
    for (int f = 0; f < h.num_frames; ++f) {
      if (has_float_points()) {
        std::ranges::copy(points(f, side), e.points_at(f, side).begin());
      } else {
        const auto half = points_half(f, side);
        halves_to_floats(half.data(), half.size(), e.points_at(f, side).data());
      }
      std::ranges::copy(part_ids(f, side), e.part_ids_at(f, side).begin());
      std::ranges::copy(pose(f, side), e.pose_at(f, side).begin());
    }
  }
  for (const CameraInfo& c : h.cameras) {
    CameraStream cam;
    cam.name = c.name;
    cam.width = c.width;
    cam.height = c.height;
    cam.intrinsics = c.intrinsics;
    for (int f = 0; f < h.num_frames; ++f) {
      GALA_ASSIGN_OR_RETURN(std::string_view jpg, image(cam.name, f));
      cam.jpeg.emplace_back(jpg);
    }
    auto poses = typed<double>("camera_poses/" + cam.name);
    cam.T_ref_camera.assign(poses.begin(), poses.end());
    e.cameras.push_back(std::move(cam));
  }
  return e;
}

Result<ShardReader> ShardReader::open(const std::string& path, const ReadOptions& options) {
  GALA_ASSIGN_OR_RETURN(MappedFile map, MappedFile::open(path));
  return open(std::make_shared<const MappedFile>(std::move(map)), options);
}

Result<ShardReader> ShardReader::open(std::shared_ptr<const MappedFile> file, const ReadOptions& options) {
  ShardReader r;
  r.options_ = options;
  r.file_ = std::move(file);
  const std::string& path = r.file_->path();
  const unsigned char* p = r.file_->data();
  const size_t size = r.file_->size();
  std::vector<FormatIssue> issues;
  if (!decode_file_header(p, size, &r.header_, &issues)) return issues_to_status(issues, path);
  if (size < kFileHeaderSize + kBlockHeaderSize + kTrailerSize || size % kAlignment != 0) {
    return data_loss(
        fmt::format("file is {} bytes: truncated (a shard is a multiple of 64 bytes with a trailer)", size),
        {.path = path, .field = "trailer"});
  }
  if (!decode_trailer(p + size - kTrailerSize, kTrailerSize, size - kTrailerSize, &r.trailer_, &issues))
    return issues_to_status(issues, path);
  BlockHeader bh;
  std::vector<unsigned char> storage;
  auto index = r.read_block(r.trailer_.index_offset, &bh, &storage);
  if (!index.is_ok()) return Status(index.status()).with_field("index");
  if (bh.kind != BlockKind::kIndex)
    return data_loss("trailer does not point at the index block", {.path = path, .field = "trailer.index_offset"});
  if (bh.next_offset(r.trailer_.index_offset) != size - kTrailerSize)
    return data_loss("index block does not end where the trailer begins", {.path = path, .field = "index"});
  if (!decode_index(index->data(), index->size(), r.trailer_.index_offset, &r.entries_, &issues))
    return issues_to_status(issues, path);
  if (r.entries_.size() != r.trailer_.episode_count)
    return data_loss(
        fmt::format("index lists {} episodes, trailer says {}", r.entries_.size(), r.trailer_.episode_count),
        {.path = path, .field = "trailer.episode_count"});
  uint64_t frames = 0, prev_end = kFileHeaderSize;
  for (size_t i = 0; i < r.entries_.size(); ++i) {
    const auto& e = r.entries_[i];
    frames += e.num_frames;
    if (e.first_offset != prev_end || e.header_offset < e.first_offset || e.end_offset <= e.header_offset ||
        e.end_offset > r.trailer_.index_offset || e.header_offset % kAlignment != 0)
      return data_loss(fmt::format("index entry {} has inconsistent offsets", i),
                       {.path = path, .episode = e.episode_id, .field = "index"});
    prev_end = e.end_offset;
  }
  if (prev_end != r.trailer_.index_offset)
    return data_loss("blocks between the last episode and the index", {.path = path, .field = "index"});
  if (frames != r.trailer_.total_frames)
    return data_loss(fmt::format("index sums to {} frames, trailer says {}", frames, r.trailer_.total_frames),
                     {.path = path, .field = "trailer.total_frames"});
  return r;
}

int ShardReader::find(std::string_view id) const {
  for (size_t i = 0; i < entries_.size(); ++i)
    if (entries_[i].episode_id == id) return int(i);
  return -1;
}

Result<std::span<const unsigned char>> ShardReader::read_block(uint64_t offset, BlockHeader* h,
                                                               std::vector<unsigned char>* storage) const {
  const unsigned char* p = file_->data();
  const uint64_t limit = file_->size() - kTrailerSize;
  const ErrorContext where{.path = path()};
  if (offset % kAlignment != 0 || offset < kFileHeaderSize || offset + kBlockHeaderSize > limit)
    return data_loss(fmt::format("block offset {} is out of range", offset), where);
  std::vector<FormatIssue> issues;
  if (!decode_block_header(p + offset, kBlockHeaderSize, offset, h, &issues)) return issues_to_status(issues, path());
  if (h->stored_size > limit - offset - kBlockHeaderSize)
    return data_loss(fmt::format("block at byte {} claims {} bytes, past the end of the file", offset, h->stored_size),
                     {.path = path(), .field = "block_header.stored_size"});
  const unsigned char* payload = p + offset + kBlockHeaderSize;
  if (options_.verify_checksums && xxh64(payload, h->stored_size) != h->payload_xxh64)
    return data_loss(fmt::format("payload checksum mismatch in block at byte {}", offset),
                     {.path = path(), .field = "block.payload"});
  if (h->codec == Codec::kNone) return std::span<const unsigned char>(payload, h->stored_size);
  storage->resize(h->raw_size);
  // one decompression context per thread, reused (a fresh one per block costs its set-up)
  thread_local const std::unique_ptr<ZSTD_DCtx, size_t (*)(ZSTD_DCtx*)> dctx(ZSTD_createDCtx(), ZSTD_freeDCtx);
  const size_t n = ZSTD_decompressDCtx(dctx.get(), storage->data(), storage->size(), payload, h->stored_size);
  if (ZSTD_isError(n) || n != h->raw_size)
    return data_loss(fmt::format("zstd block at byte {} does not decompress to {} bytes", offset, h->raw_size),
                     {.path = path(), .field = "block.payload"});
  return std::span<const unsigned char>(storage->data(), storage->size());
}

namespace {

Status expect_shape(const ArrayInfo& a, const std::vector<DType>& dtypes, const std::vector<int64_t>& shape,
                    const ErrorContext& where) {
  bool dtype_ok = false;
  for (DType t : dtypes) dtype_ok |= a.dtype == t;
  if (!dtype_ok) return data_loss(fmt::format("array {} has dtype {}", a.name, dtype_name(a.dtype)), where);
  if (a.shape != shape) {
    std::string want, have;
    for (auto d : shape) want += (want.empty() ? "" : ",") + std::to_string(d);
    for (auto d : a.shape) have += (have.empty() ? "" : ",") + std::to_string(d);
    return data_loss(fmt::format("array {} has shape [{}], expected [{}]", a.name, have, want), where);
  }
  return Status::ok();
}

// The header's fields, typed (the schema has been checked, so every key is present
// with its type).
EpisodeHeader parse_episode_header(const nlohmann::json& h) {
  EpisodeHeader out;
  out.version = h.at("version");
  out.id = h.at("episode_id");
  out.dataset = h.at("dataset");
  out.embodiment = h.at("embodiment");
  out.embodiment_kind = h.at("embodiment_kind");
  out.source_path = h.at("source_path");
  out.language = h.at("language");
  out.fps = h.at("fps");
  out.pose_frame = h.at("pose_frame");
  out.num_frames = h.at("num_frames");
  out.num_points = h.at("num_points");
  if (out.version == 1) {
    out.sides.assign(kSides.begin(), kSides.end());
  } else {
    for (const auto& name : h.at("sides")) out.sides.push_back(*parse_side(name.get<std::string>()));
  }
  out.part_names = h.at("part_names").get<std::vector<std::string>>();
  out.state_names = h.at("state_names").get<std::vector<std::string>>();
  out.action_names = h.at("action_names").get<std::vector<std::string>>();
  for (const auto& c : h.at("cameras")) {
    const auto& k = c.at("intrinsics");
    out.cameras.push_back(
        {c.at("name"), c.at("width"), c.at("height"), {k.at("fx"), k.at("fy"), k.at("cx"), k.at("cy")}});
  }
  out.attributes = h.at("attributes");
  return out;
}

const ArrayInfo* find_array(const std::vector<ArrayInfo>& arrays, std::string_view name) {
  for (const auto& a : arrays)
    if (a.name == name) return &a;
  return nullptr;
}

struct RequiredArray {
  std::string name;
  std::vector<DType> dtypes;
  std::vector<int64_t> shape;
};

// The per-side arrays of each layout: v1 one [T, 2, ...] array of each kind, v2
// `<kind>/<side>` arrays [T, ...] for the stored sides only.
std::vector<RequiredArray> required_side_arrays(const EpisodeHeader& h) {
  const int64_t t = h.num_frames, n = h.num_points;
  if (h.version == 1)
    return {{"points", {DType::kF32, DType::kF16}, {t, kNumSides, n, 3}},
            {"part_ids", {DType::kU8}, {t, kNumSides, n}},
            {"T_ref_wrist", {DType::kF64}, {t, kNumSides, 4, 4}}};
  std::vector<RequiredArray> out;
  for (const Side side : h.sides)
    out.push_back({std::string("points/") + to_string(side), {DType::kF32, DType::kF16}, {t, n, 3}});
  for (const Side side : h.sides) out.push_back({std::string("part_ids/") + to_string(side), {DType::kU8}, {t, n}});
  for (const Side side : h.sides)
    out.push_back({std::string("T_ref_wrist/") + to_string(side), {DType::kF64}, {t, 4, 4}});
  return out;
}

// Whether `name` is a per-side array of either layout.
bool is_side_array(std::string_view name) {
  for (std::string_view kind : {"points", "part_ids", "T_ref_wrist"})
    if (name == kind || (name.starts_with(kind) && name.size() > kind.size() && name[kind.size()] == '/')) return true;
  return false;
}

// Every array the format requires, with its dtype and shape, and no per-side array the
// layout does not have (v1 names in a v2 episode, a side the header does not list).
Status check_required_arrays(const std::vector<ArrayInfo>& arrays, const EpisodeHeader& h, const ErrorContext& where) {
  const int64_t t = h.num_frames;
  std::vector<RequiredArray> required = {
      {"timestamps_s", {DType::kF64}, {t}},
      {"valid", {DType::kU8}, {t, kNumSides}},
      {"state", {DType::kF32}, {t, int64_t(h.state_names.size())}},
      {"action", {DType::kF32}, {t, int64_t(h.action_names.size())}},
  };
  const std::vector<RequiredArray> per_side = required_side_arrays(h);
  required.insert(required.end(), per_side.begin(), per_side.end());
  for (const auto& req : required) {
    const ArrayInfo* a = find_array(arrays, req.name);
    ErrorContext w = where;
    w.field = req.name;
    if (!a) return data_loss("missing array " + req.name, w);
    GALA_RETURN_IF_ERROR(expect_shape(*a, req.dtypes, req.shape, w));
  }
  for (const auto& a : arrays) {
    if (!is_side_array(a.name)) continue;
    const bool expected =
        std::any_of(per_side.begin(), per_side.end(), [&](const RequiredArray& r) { return r.name == a.name; });
    ErrorContext w = where;
    w.field = a.name;
    if (!expected)
      return data_loss(fmt::format("array {} does not belong to a version {} episode storing {} side(s)", a.name,
                                   h.version, h.sides.size()),
                       w);
  }
  return Status::ok();
}

// The v2 header's `sides`: known names, left before right, no repeats (the reader
// relies on it; the schema checks the names only).
Status check_sides(const nlohmann::json& header, int version, const ErrorContext& where) {
  ErrorContext w = where;
  w.field = "sides";
  const bool has = header.contains("sides");
  if (version == 1 && has) return data_loss("a version 1 episode header has no 'sides'", w);
  if (version == 1) return Status::ok();
  if (!has) return data_loss("a version 2 episode header must list its stored 'sides'", w);
  int last = -1;
  for (const auto& name : header.at("sides")) {
    const auto side = parse_side(name.get<std::string>());
    if (!side.is_ok()) return data_loss("unknown side '" + name.get<std::string>() + "'", w);
    if (index_of(*side) <= last) return data_loss("sides must be listed once each, left before right", w);
    last = index_of(*side);
  }
  return Status::ok();
}
}  // namespace

bool EpisodeHeader::has_camera(std::string_view name) const {
  return std::any_of(cameras.begin(), cameras.end(), [&](const CameraInfo& c) { return c.name == name; });
}

Result<std::shared_ptr<const nlohmann::json>> ShardReader::read_episode_header(
    int i, const ErrorContext& where, std::vector<unsigned char>* storage) const {
  const IndexEntry& entry = entries_[size_t(i)];
  BlockHeader bh;
  auto header_bytes = read_block(entry.header_offset, &bh, storage);
  if (!header_bytes.is_ok()) return Status(header_bytes.status()).with(where).with_field("episode_header");
  if (bh.kind != BlockKind::kEpisodeHeader || bh.episode != uint32_t(i))
    return data_loss("index does not point at this episode's header block", ErrorContext(where));
  auto header = std::make_shared<nlohmann::json>();
  try {
    *header = nlohmann::json::parse(header_bytes->begin(), header_bytes->end());
  } catch (const nlohmann::json::exception& e) {
    return data_loss(std::string("episode header is not JSON: ") + e.what(), where);
  }
  GALA_RETURN_IF_ERROR(check_json_schema(*header, "shard_episode.schema.json", where));
  const int version = header->at("version");
  if (version != header_.format_version)
    return data_loss(fmt::format("episode header version {} in a version {} shard", version, header_.format_version),
                     ErrorContext{.path = where.path, .episode = where.episode, .field = "version"});
  GALA_RETURN_IF_ERROR(check_sides(*header, version, where));
  if (header->at("episode_id") != entry.episode_id) return data_loss("episode header id differs from the index", where);
  if (header->at("num_frames") != entry.num_frames)
    return data_loss(
        fmt::format("header has {} frames, index {}", header->at("num_frames").get<int64_t>(), entry.num_frames),
        where);
  return std::shared_ptr<const nlohmann::json>(std::move(header));
}

namespace {

// One entry of the header's array table, its block read and checked against it.
struct ReadArray {
  ArrayInfo info;
  std::span<const unsigned char> bytes;
  BlockHeader block;
};

Result<ReadArray> read_array(const ShardReader& r, int i, const nlohmann::json& aj, const ErrorContext& where,
                             std::vector<unsigned char>* storage) {
  const IndexEntry& entry = r.entry(i);
  ReadArray out;
  ArrayInfo& a = out.info;
  a.name = aj.at("name");
  if (!parse_dtype(aj.at("dtype").get<std::string>(), &a.dtype))
    return data_loss("array " + a.name + " has an unknown dtype", where);
  a.shape = aj.at("shape").get<std::vector<int64_t>>();
  a.offset = aj.at("offset");
  if (a.offset < entry.first_offset || a.offset >= entry.header_offset)
    return data_loss("array " + a.name + " lies outside its episode", where);
  auto bytes = r.read_block(a.offset, &out.block, storage);
  if (!bytes.is_ok()) {
    // the block's own finding (e.g. a payload checksum at byte N) names the array, as
    // gala-check does: field arrays/<name>
    ErrorContext at = bytes.status().where();
    at.field = "arrays/" + a.name;
    return Status(bytes.status().code(), bytes.status().message(), at).with(where);
  }
  if (out.block.kind != BlockKind::kArray || out.block.episode != uint32_t(i))
    return data_loss("array " + a.name + " points at a block of another kind or episode", where);
  if (bytes->size() != a.count() * dtype_size(a.dtype))
    return data_loss(fmt::format("array {} holds {} bytes, its shape needs {}", a.name, bytes->size(),
                                 a.count() * dtype_size(a.dtype)),
                     ErrorContext{.path = r.path(), .episode = entry.episode_id, .field = a.name});
  out.bytes = *bytes;
  return out;
}

}  // namespace

Status ShardReader::read_episode_arrays(int i, const ErrorContext& where, EpisodeView* v) const {
  const IndexEntry& entry = entries_[size_t(i)];
  Fingerprint fingerprint(v->info_->version);
  for (const auto& aj : v->header_->at("arrays")) {
    v->owned_->emplace_back();
    GALA_ASSIGN_OR_RETURN(ReadArray a, read_array(*this, i, aj, where, &v->owned_->back()));
    // read_block verified an uncompressed payload against payload_xxh64: its raw hash
    if (options_.verify_checksums)
      fingerprint.add(a.bytes.data(), a.bytes.size(), a.block.payload_xxh64, a.block.codec == Codec::kNone);
    v->data_[a.info.name] = a.bytes;
    v->arrays_.push_back(std::move(a.info));
  }
  if (options_.verify_checksums && fingerprint.digest() != entry.fingerprint)
    return data_loss("content fingerprint differs from the index", where);
  return Status::ok();
}

Result<EpisodeSummary> ShardReader::episode_summary(int i) const {
  if (i < 0 || i >= num_episodes())
    return invalid_argument(fmt::format("episode ordinal {} out of range", i), {.path = path()});
  const ErrorContext where{.path = path(), .episode = entries_[size_t(i)].episode_id};
  std::vector<unsigned char> storage;
  GALA_ASSIGN_OR_RETURN(auto header, read_episode_header(i, where, &storage));
  EpisodeSummary out;
  auto info = std::make_shared<EpisodeHeader>(parse_episode_header(*header));
  const int64_t t = info->num_frames;
  const RequiredArray wanted[] = {{"valid", {DType::kU8}, {t, kNumSides}}, {"timestamps_s", {DType::kF64}, {t}}};
  for (const RequiredArray& req : wanted) {
    ErrorContext w = where;
    w.field = req.name;
    const nlohmann::json* entry = nullptr;
    for (const auto& aj : header->at("arrays"))
      if (aj.at("name") == req.name) entry = &aj;
    if (!entry) return data_loss("missing array " + req.name, w);
    GALA_ASSIGN_OR_RETURN(ReadArray a, read_array(*this, i, *entry, where, &storage));
    GALA_RETURN_IF_ERROR(expect_shape(a.info, req.dtypes, req.shape, w));
    if (req.name == "valid") {
      out.valid.assign(a.bytes.begin(), a.bytes.end());
    } else {
      out.timestamps_s.resize(size_t(t));
      std::memcpy(out.timestamps_s.data(), a.bytes.data(), a.bytes.size());
    }
  }
  // as in episode(): a side the shard does not store is invalid on every frame
  for (const Side side : kSides) {
    if (std::find(info->sides.begin(), info->sides.end(), side) != info->sides.end()) continue;
    for (int f = 0; f < info->num_frames; ++f)
      if (out.is_valid(f, side))
        return data_loss("frame is valid on a side whose clouds the shard does not store",
                         ErrorContext{.path = where.path, .episode = where.episode, .frame = f, .side = side,
                                      .field = "valid"});
  }
  out.info = std::move(info);
  return out;
}

size_t EpisodeView::memory_bytes() const {
  size_t n = 0;
  for (const auto& [name, bytes] : data_) n += bytes.size();
  return n;
}

void EpisodeView::release_pages() const {
  if (file_ && end_offset_ > first_offset_) file_->release_pages(first_offset_, end_offset_ - first_offset_);
}

// Each listed camera's images; camera poses only for listed cameras, f64 [T, 4, 4].
Status EpisodeView::check_cameras(const ErrorContext& where) const {
  const int64_t t = num_frames();
  for (const CameraInfo& c : info_->cameras) {
    const ArrayInfo* offs = find_array(arrays_, "image_offsets/" + c.name);
    const ArrayInfo* blob = find_array(arrays_, "images/" + c.name);
    ErrorContext w = where;
    w.field = "images/" + c.name;
    if (!offs || !blob) return data_loss("camera " + c.name + " lacks its image arrays", w);
    GALA_RETURN_IF_ERROR(expect_shape(*offs, {DType::kU64}, {t + 1}, w));
    auto o = typed<uint64_t>(offs->name);
    for (size_t k = 1; k < o.size(); ++k)
      if (o[k] < o[k - 1]) return data_loss("image offsets decrease", w);
    if (o.front() != 0 || o.back() != uint64_t(blob->count()))
      return data_loss("image offsets do not span the image bytes", w);
  }
  const std::string prefix = "camera_poses/";
  for (const auto& a : arrays_) {
    if (a.name.rfind(prefix, 0) != 0) continue;
    const std::string cam = a.name.substr(prefix.size());
    ErrorContext w = where;
    w.field = a.name;
    if (!info_->has_camera(cam))
      return data_loss("camera pose array of camera " + cam + ", which the header does not list", w);
    GALA_RETURN_IF_ERROR(expect_shape(a, {DType::kF64}, {t, 4, 4}, w));
  }
  return Status::ok();
}

// A side the shard does not store must be invalid on every frame.
Status EpisodeView::check_unstored_sides(const ErrorContext& where) const {
  const auto valid = typed<uint8_t>("valid");
  for (const Side side : kSides) {
    if (stores_side(side)) continue;
    for (int f = 0; f < num_frames(); ++f)
      if (valid[Episode::slot(f, side)] != 0) {
        ErrorContext w = where;
        w.frame = f;
        w.side = side;
        w.field = "valid";
        return data_loss("frame is valid on a side whose clouds the shard does not store", w);
      }
  }
  return Status::ok();
}

void EpisodeView::decode_half_points(bool decode) {
  for (const auto& a : arrays_) {
    if (a.dtype != DType::kF16 || !(a.name == "points" || a.name.starts_with("points/"))) continue;
    points_half_ = true;
    points_decoded_ = decode;
    auto half = typed<uint16_t>(a.name);
    half_points_[a.name] = half;
    if (!decode) continue;
    owned_->emplace_back(half.size() * sizeof(float));
    halves_to_floats(half.data(), half.size(), reinterpret_cast<float*>(owned_->back().data()));
    data_[a.name] = std::span<const unsigned char>(owned_->back().data(), owned_->back().size());
  }
}

// Points each side's views at its arrays (v1: interleaved in one array; v2: its own
// arrays, or the zero cloud when not stored).
void EpisodeView::bind_sides() {
  const size_t n = size_t(num_points());
  for (const Side side : kSides) {
    SideArrays& a = sides_[size_t(index_of(side))];
    const auto half = [&](const std::string& name) {
      const auto it = half_points_.find(name);
      return it == half_points_.end() ? std::span<const uint16_t>() : it->second;
    };
    const auto floats = [&](const std::string& name) {
      return has_float_points() ? typed<float>(name) : std::span<const float>();
    };
    if (info_->version == 1) {
      a = {floats("points"), half("points"), typed<uint8_t>("part_ids"), typed<double>("T_ref_wrist"),
           size_t(index_of(side)), kNumSides};
      continue;
    }
    const std::string s = to_string(side);
    if (find_array(arrays_, "points/" + s)) {
      a = {floats("points/" + s), half("points/" + s), typed<uint8_t>("part_ids/" + s),
           typed<double>("T_ref_wrist/" + s), 0, 1};
      continue;
    }
    // one zero-filled cloud serves every frame of a side that is not stored
    // (points, part ids and pose all view the start of one buffer of zero bytes)
    owned_->emplace_back(std::max(n * 3 * sizeof(float), 16 * sizeof(double)), 0);
    const unsigned char* z = owned_->back().data();
    a = {has_float_points() ? std::span<const float>(reinterpret_cast<const float*>(z), n * 3) : std::span<const float>(),
         points_half_ ? std::span<const uint16_t>(reinterpret_cast<const uint16_t*>(z), n * 3)
                      : std::span<const uint16_t>(),
         {z, n},
         {reinterpret_cast<const double*>(z), 16},
         0,
         0};
  }
}

Result<EpisodeView> ShardReader::episode(int i) const {
  if (i < 0 || i >= num_episodes())
    return invalid_argument(fmt::format("episode ordinal {} out of range", i), {.path = path()});
  const ErrorContext where{.path = path(), .episode = entries_[size_t(i)].episode_id};
  EpisodeView v;
  v.file_ = file_;
  v.first_offset_ = entries_[size_t(i)].first_offset;
  v.end_offset_ = entries_[size_t(i)].end_offset;
  v.owned_ = std::make_shared<std::vector<std::vector<unsigned char>>>();
  v.owned_->reserve(64);
  v.owned_->emplace_back();
  GALA_ASSIGN_OR_RETURN(v.header_, read_episode_header(i, where, &v.owned_->back()));
  v.info_ = std::make_shared<const EpisodeHeader>(parse_episode_header(*v.header_));
  GALA_RETURN_IF_ERROR(read_episode_arrays(i, where, &v));
  GALA_RETURN_IF_ERROR(check_required_arrays(v.arrays_, *v.info_, where));
  GALA_RETURN_IF_ERROR(v.check_cameras(where));
  v.decode_half_points(options_.decode_half_points);
  v.bind_sides();
  GALA_RETURN_IF_ERROR(v.check_unstored_sides(where));
  return v;
}

Result<Dataset> Dataset::open(const std::string& path, const ReadOptions& options) {
  std::error_code ec;
  std::string manifest_path = path;
  if (fs::is_directory(path, ec)) {
    manifest_path = (fs::path(path) / kManifestFileName).string();
    if (!fs::exists(manifest_path, ec)) {  // e.g. a batch still running: its shards, in name order
      std::vector<std::string> shards;
      for (const auto& e : fs::directory_iterator(path, ec))
        if (e.path().extension() == ".gshard") shards.push_back(e.path().string());
      if (shards.empty()) return not_found("folder holds neither manifest.json nor .gshard files", {.path = path});
      std::sort(shards.begin(), shards.end());
      return open_shards(shards, options);
    }
  }
  if (fs::path(manifest_path).extension() == ".gshard") return open_shards({manifest_path}, options);
  GALA_ASSIGN_OR_RETURN(Manifest m, Manifest::load(manifest_path));
  const fs::path root = fs::path(manifest_path).parent_path();
  std::vector<std::string> paths;
  for (const auto& s : m.shards) paths.push_back((root / s.path).string());
  GALA_ASSIGN_OR_RETURN(Dataset d, open_shards(paths, options));
  d.manifest_ = std::move(m);
  d.root_ = root.string();
  return d;
}

Result<Dataset> Dataset::open_shards(const std::vector<std::string>& paths, const ReadOptions& options) {
  Dataset d;
  for (const auto& p : paths) {
    GALA_ASSIGN_OR_RETURN(ShardReader r, ShardReader::open(p, options));
    for (int i = 0; i < r.num_episodes(); ++i) d.locations_.emplace_back(int(d.shards_.size()), i);
    d.shards_.push_back(std::move(r));
  }
  if (!paths.empty()) d.root_ = fs::path(paths.front()).parent_path().string();
  return d;
}

Result<EpisodeView> Dataset::episode(int64_t i) const {
  if (i < 0 || i >= num_episodes()) return invalid_argument(fmt::format("episode {} out of range", i));
  const auto [s, e] = locations_[size_t(i)];
  return shards_[size_t(s)].episode(e);
}

Result<EpisodeSummary> Dataset::episode_summary(int64_t i) const {
  if (i < 0 || i >= num_episodes()) return invalid_argument(fmt::format("episode {} out of range", i));
  const auto [s, e] = locations_[size_t(i)];
  return shards_[size_t(s)].episode_summary(e);
}

int64_t Dataset::find(std::string_view id) const {
  for (size_t i = 0; i < locations_.size(); ++i) {
    const auto [s, e] = locations_[i];
    if (shards_[size_t(s)].entry(e).episode_id == id) return int64_t(i);
  }
  return -1;
}

}  // namespace gala::shard
