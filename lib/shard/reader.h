// Shard and dataset readers. A shard is memory-mapped; an episode view gives any
// frame's points, poses and vectors in place (no copy for uncompressed float32 points;
// compressed or float16 arrays are decoded once when the episode is opened).
#pragma once

#include <nlohmann/json.hpp>

#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/file.h"
#include "core/status.h"
#include "shard/episode.h"
#include "shard/format.h"
#include "shard/manifest.h"

namespace gala::shard {

struct ReadOptions {
  bool verify_checksums = true;  ///< check each block's header and payload XXH64 when read
  /// float16 points (written with --points-dtype f16) are decoded to float32 when an
  /// episode is opened. false keeps them as stored: EpisodeView::points_half() views
  /// them (in the mapped file when uncompressed) and points() is empty.
  bool decode_half_points = true;
};

/// One array of an episode as the header declares it.
struct ArrayInfo {
  std::string name;
  DType dtype = DType::kU8;
  std::vector<int64_t> shape;
  uint64_t offset = 0;  ///< block offset in the shard
  uint64_t count() const;
};

class EpisodeView {
 public:
  /// The header, parsed (everything but the array table).
  const EpisodeHeader& info() const { return *info_; }
  /// The header's raw JSON, for the array table and free-form fields.
  const nlohmann::json& header() const { return *header_; }
  const std::string& id() const { return info_->id; }
  const std::string& dataset() const { return info_->dataset; }
  const std::string& embodiment() const { return info_->embodiment; }
  const std::string& embodiment_kind() const { return info_->embodiment_kind; }
  int num_frames() const { return info_->num_frames; }
  int num_points() const { return info_->num_points; }
  int state_dims() const { return int(info_->state_names.size()); }
  int action_dims() const { return int(info_->action_names.size()); }
  const std::vector<ArrayInfo>& arrays() const { return arrays_; }
  /// Whether points are stored as float16 (decoded to float32 on open unless
  /// ReadOptions::decode_half_points is false).
  bool points_were_half() const { return points_half_; }
  /// Whether points() holds the points: false only for float16 points opened with
  /// ReadOptions::decode_half_points false.
  bool has_float_points() const { return !points_half_ || points_decoded_; }
  /// Whether the shard stores clouds, part ids and poses of `side` (v1: both sides
  /// always; v2: the sides valid on some frame). A side not stored reads as zero-filled
  /// and invalid on every frame.
  bool stores_side(Side side) const { return sides_[size_t(index_of(side))].stride != 0; }
  /// Clouds between frame f's and frame f + 1's cloud of `side` in the arrays that
  /// points(), points_half(), part_ids() and pose() view: 2 in v1 (sides interleaved),
  /// 1 in v2, 0 for a side not stored (one zero cloud serves every frame). With it a
  /// reader views all of a side's frames at once from points(0, side) on.
  size_t cloud_stride(Side side) const { return sides_[size_t(index_of(side))].stride; }

  std::span<const double> timestamps_s() const { return typed<double>("timestamps_s"); }
  bool valid(int frame, Side side) const { return typed<uint8_t>("valid")[Episode::slot(frame, side)] != 0; }
  /// N×3 float32 points (x, y, z per point), metres, common frame (empty when
  /// has_float_points() is false).
  std::span<const float> points(int frame, Side side) const;
  /// N×3 IEEE binary16 points as stored, metres, common frame: only where
  /// points_were_half() (else empty). Uncompressed shards: a view of the mapped file.
  std::span<const uint16_t> points_half(int frame, Side side) const;
  std::span<const uint8_t> part_ids(int frame, Side side) const;
  /// Row-major 4×4 T_ref_wrist (all zero when the side is invalid; geometry::load_pose).
  std::span<const double, 16> pose(int frame, Side side) const;
  std::span<const float> state(int frame) const;
  std::span<const float> action(int frame) const;
  /// JPEG bytes of `camera` at `frame` (empty when that frame has no image).
  Result<std::string_view> image(std::string_view camera, int frame) const;
  /// Row-major 4×4 T_ref_camera of `camera` at `frame`: the camera's pose in the
  /// episode's pose_frame (metres; camera axes OpenCV: +x right, +y down, +z forward).
  /// Empty when the stream has no `camera_poses/<camera>` array, the camera is unknown
  /// or the frame is out of range.
  std::span<const double> camera_pose(std::string_view camera, int frame) const;
  /// Whether `camera` has per-frame poses.
  bool has_camera_poses(std::string_view camera) const { return !raw("camera_poses/" + std::string(camera)).empty(); }
  /// Raw decoded bytes of any declared array.
  std::span<const unsigned char> raw(std::string_view name) const;

  /// A full in-memory copy (for round trips and rewriting).
  Result<Episode> to_episode() const;

  /// Bytes this view keeps in memory: its arrays as read (mapped or decoded).
  size_t memory_bytes() const;
  /// Drops the process's resident pages of this episode's bytes in the mapped shard
  /// (MappedFile::release_pages); the view stays usable. For bounding a reader's RSS.
  void release_pages() const;

 private:
  friend class ShardReader;
  /// Where one side's clouds, part ids and poses are: cloud k of the arrays is (frame f,
  /// this side) for k = first + f · stride. stride 0 = not stored (the zero cloud).
  struct SideArrays {
    std::span<const float> points;
    std::span<const uint16_t> points_half;  ///< the stored binary16 points (float16 episodes)
    std::span<const uint8_t> part_ids;
    std::span<const double> poses;
    size_t first = 0;
    size_t stride = 0;
    size_t cloud(int frame) const { return first + size_t(frame) * stride; }
  };
  Status check_cameras(const ErrorContext& where) const;
  Status check_unstored_sides(const ErrorContext& where) const;
  void decode_half_points(bool decode);
  void bind_sides();
  template <typename T>
  std::span<const T> typed(std::string_view name) const {
    auto r = raw(name);
    return {reinterpret_cast<const T*>(r.data()), r.size() / sizeof(T)};
  }

  std::shared_ptr<const MappedFile> file_;
  uint64_t first_offset_ = 0, end_offset_ = 0;  ///< the episode's bytes in the shard
  std::shared_ptr<const nlohmann::json> header_;
  std::shared_ptr<const EpisodeHeader> info_;
  bool points_half_ = false;
  bool points_decoded_ = false;
  std::map<std::string, std::span<const uint16_t>, std::less<>> half_points_;  ///< as stored, by array name
  SideArrays sides_[kNumSides];
  std::vector<ArrayInfo> arrays_;
  std::map<std::string, std::span<const unsigned char>, std::less<>> data_;
  std::shared_ptr<std::vector<std::vector<unsigned char>>> owned_;  // decoded buffers
};

/// What choosing frames of an episode needs, without its clouds: the checked header and
/// the `valid` [T, 2] and `timestamps_s` [T] arrays (their blocks verified under
/// verify_checksums; the fingerprint, which covers every array, is checked only by
/// ShardReader::episode). Reading it touches the header and those two blocks only.
struct EpisodeSummary {
  std::shared_ptr<const EpisodeHeader> info;
  std::vector<uint8_t> valid;        ///< frame-major, Episode::slot(frame, side)
  std::vector<double> timestamps_s;  ///< seconds
  bool is_valid(int frame, Side side) const { return valid[Episode::slot(frame, side)] != 0; }
};

/// A memory-mapped shard with its index. Cheap to copy (shares the map); thread-safe.
class ShardReader {
 public:
  /// Opens and checks the file header, trailer and index. Errors are data_loss with the
  /// path and the field (e.g. "trailer.magic" for a truncated shard).
  static Result<ShardReader> open(const std::string& path, const ReadOptions& options = {});
  /// The same over an already mapped file (shared, e.g. with gala-check's byte walk).
  static Result<ShardReader> open(std::shared_ptr<const MappedFile> file, const ReadOptions& options = {});

  const std::string& path() const { return file_->path(); }
  const FileHeader& file_header() const { return header_; }
  const Trailer& trailer() const { return trailer_; }
  int num_episodes() const { return int(entries_.size()); }
  const IndexEntry& entry(int i) const { return entries_[size_t(i)]; }
  /// Episode ordinal of `id`, or -1.
  int find(std::string_view id) const;
  /// Decodes and checks episode `i` (its header against shard_episode.schema.json, every
  /// array's dtype and shape; with verify_checksums also the block checksums and the
  /// content fingerprint).
  Result<EpisodeView> episode(int i) const;
  /// The header, validity and timestamps of episode `i`, checked as episode() checks
  /// them (schema, shapes, unstored sides invalid), without reading the other arrays.
  Result<EpisodeSummary> episode_summary(int i) const;

  /// Reads and checks one block at `offset`: its payload, decompressed. Used by
  /// episode() and by gala-check.
  Result<std::span<const unsigned char>> read_block(uint64_t offset, BlockHeader* header,
                                                    std::vector<unsigned char>* storage) const;

 private:
  Result<std::shared_ptr<const nlohmann::json>> read_episode_header(int i, const ErrorContext& where,
                                                                    std::vector<unsigned char>* storage) const;
  Status read_episode_arrays(int i, const ErrorContext& where, EpisodeView* v) const;

  std::shared_ptr<const MappedFile> file_;
  ReadOptions options_;
  FileHeader header_;
  Trailer trailer_;
  std::vector<IndexEntry> entries_;
};

/// A dataset: the shards of a manifest, or a plain list of shards.
class Dataset {
 public:
  /// `path` is a manifest file, a folder holding manifest.json (or, without one, the
  /// folder's .gshard files in name order), or one .gshard file.
  static Result<Dataset> open(const std::string& path, const ReadOptions& options = {});
  static Result<Dataset> open_shards(const std::vector<std::string>& paths, const ReadOptions& options = {});

  /// The manifest, when the dataset was opened through one.
  const std::optional<Manifest>& manifest() const { return manifest_; }
  const std::string& root() const { return root_; }
  int num_shards() const { return int(shards_.size()); }
  const ShardReader& shard(int i) const { return shards_[size_t(i)]; }
  int64_t num_episodes() const { return int64_t(locations_.size()); }
  /// Episode by dataset-wide ordinal (shard order, then index order).
  Result<EpisodeView> episode(int64_t i) const;
  Result<EpisodeSummary> episode_summary(int64_t i) const;
  /// (shard, index) of the dataset-wide ordinal.
  std::pair<int, int> location(int64_t i) const { return locations_[size_t(i)]; }
  /// Ordinal of the episode `id`, or -1.
  int64_t find(std::string_view id) const;

 private:
  std::optional<Manifest> manifest_;
  std::string root_;
  std::vector<ShardReader> shards_;
  std::vector<std::pair<int, int>> locations_;
};

}  // namespace gala::shard
