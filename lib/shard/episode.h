// The episode model: what one recorded sequence holds per frame and side (docs/architecture.md,
// decision 5), in memory. Writers take an Episode; readers give EpisodeViews over it.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/side.h"
#include "core/status.h"

namespace gala::shard {

inline constexpr int kDefaultNumPoints = 1024;

/// Pinhole intrinsics in pixels (OpenCV convention: +x right, +y down, +z forward).
struct CameraIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

/// One camera stream of an episode: one JPEG per frame (empty string = no image) and,
/// optionally, the camera's pose per frame.
struct CameraStream {
  std::string name;  ///< e.g. "exterior_1_left", "ego"
  int width = 0;     ///< stored image size, pixels
  int height = 0;
  CameraIntrinsics intrinsics;    ///< for the stored (resized) image
  std::vector<std::string> jpeg;  ///< per frame, JPEG bytes
  /// Per frame, T_ref_camera: the camera's pose in the episode's `pose_frame`, T×16
  /// row-major 4×4, metres (p_ref = T_ref_camera · p_camera; camera axes OpenCV: +x
  /// right, +y down, +z forward). Empty = unknown: the shard gets no
  /// `camera_poses/<name>` array.
  std::vector<double> T_ref_camera;

  bool has_poses() const { return !T_ref_camera.empty(); }
  std::span<double, 16> pose_at(int frame) {
    return std::span<double, 16>(T_ref_camera.data() + size_t(frame) * 16, 16);
  }
  std::span<const double, 16> pose_at(int frame) const {
    return std::span<const double, 16>(T_ref_camera.data() + size_t(frame) * 16, 16);
  }
};

/// The one rule for timestamps: each frame's time must exceed the previous frame's (a
/// NaN never does). Returns the first frame f ≥ `from` (from ≥ 1) where values[f] is
/// not greater than values[f − 1], or -1 when there is none.
int64_t first_non_increasing(std::span<const double> values, int64_t from = 1);

/// One camera as an episode header lists it.
struct CameraInfo {
  std::string name;
  int width = 0;  ///< stored image size, pixels
  int height = 0;
  CameraIntrinsics intrinsics;
};

/// An episode's metadata as its shard header stores it (docs/formats/shard.md), parsed
/// once by the reader. `attributes` is the free-form source metadata.
struct EpisodeHeader {
  int version = 0;
  std::string id;
  std::string dataset;
  std::string embodiment;
  std::string embodiment_kind;  ///< "human_hand", "dexterous_hand" or "gripper"
  std::string source_path;
  std::string language;
  double fps = 0;          ///< Hz
  std::string pose_frame;  ///< "camera" or "world"
  int num_frames = 0;
  int num_points = 0;
  std::vector<Side> sides;  ///< sides whose clouds the shard stores (v1: both)
  std::vector<std::string> part_names;
  std::vector<std::string> state_names;
  std::vector<std::string> action_names;
  std::vector<CameraInfo> cameras;
  nlohmann::json attributes = nlohmann::json::object();

  bool has_camera(std::string_view name) const;
};

/// A whole episode in memory. Array layouts (row-major, T frames, N points):
///   timestamps_s T; valid T×2 (frame-major: slot(frame, side));
///   points 2×T×N×3 (side-major: all of the left side's frames, then the right side's;
///   metres, common frame of the side's end effector: wrist/root-centred, palm-aligned,
///   docs/frames.md); part_ids 2×T×N; T_ref_wrist 2×T×4×4 (pose of the common frame in
///   `pose_frame`, metres); state T×Ds; action T×Da.
/// Side-major clouds make each side one contiguous run, which is what a shard stores per
/// side (docs/formats/shard.md, v2): a writer hands it to the file without a copy.
/// Invalid (frame, side) entries are all zero in points, part_ids and T_ref_wrist.
struct Episode {
  std::string id;                     ///< unique within a dataset
  std::string dataset;                ///< e.g. "droid", "hoi4d"
  std::string embodiment;             ///< e.g. "robotiq_2f85", "mano"
  std::string embodiment_kind;        ///< "human_hand", "dexterous_hand" or "gripper"
  std::string source_path;            ///< raw input this episode came from
  std::string language;               ///< instruction; may be empty
  double fps = 0;                     ///< nominal frame rate, Hz
  std::string pose_frame = "camera";  ///< frame of T_ref_wrist: "camera" or "world"
  int num_points = kDefaultNumPoints;

  std::vector<double> timestamps_s;
  std::vector<uint8_t> valid;
  std::vector<float> points;
  std::vector<uint8_t> part_ids;
  std::vector<double> T_ref_wrist;
  std::vector<std::string> part_names;  ///< name of each part id value
  std::vector<std::string> state_names;
  std::vector<float> state;
  std::vector<std::string> action_names;
  std::vector<float> action;
  std::vector<CameraStream> cameras;
  nlohmann::json attributes = nlohmann::json::object();  ///< free-form source metadata

  int num_frames() const { return int(timestamps_s.size()); }

  /// Allocates every array for `frames` frames (zeros; all sides invalid).
  void resize(int frames);

  /// Index of (frame, side) in the frame-major T×2 `valid` layout (also used by the
  /// pair batch and the probe for their own T×2 arrays).
  static size_t slot(int frame, Side side) { return size_t(frame) * kNumSides + size_t(index_of(side)); }
  /// Index of (frame, side) among the side-major clouds: the one place that knows that
  /// layout. The views below are sized by num_points, so a write past a side's cloud is a
  /// bounds error in checked builds, not a silent overwrite of the next cloud.
  size_t cloud_slot(int frame, Side side) const { return size_t(index_of(side)) * timestamps_s.size() + size_t(frame); }
  std::span<float> points_at(int frame, Side side) {
    return {points.data() + cloud_slot(frame, side) * num_points * 3, size_t(num_points) * 3};
  }
  std::span<const float> points_at(int frame, Side side) const {
    return {points.data() + cloud_slot(frame, side) * num_points * 3, size_t(num_points) * 3};
  }
  std::span<uint8_t> part_ids_at(int frame, Side side) {
    return {part_ids.data() + cloud_slot(frame, side) * num_points, size_t(num_points)};
  }
  std::span<const uint8_t> part_ids_at(int frame, Side side) const {
    return {part_ids.data() + cloud_slot(frame, side) * num_points, size_t(num_points)};
  }
  /// T_ref_wrist of (frame, side), row-major 4×4 (geometry::load_pose / store_pose).
  std::span<double, 16> pose_at(int frame, Side side) {
    return std::span<double, 16>(T_ref_wrist.data() + cloud_slot(frame, side) * 16, 16);
  }
  std::span<const double, 16> pose_at(int frame, Side side) const {
    return std::span<const double, 16>(T_ref_wrist.data() + cloud_slot(frame, side) * 16, 16);
  }
  /// Every frame of one side: T×N×3 points, T×N part ids, T×16 poses (contiguous).
  std::span<const float> side_points(Side side) const {
    const size_t n = timestamps_s.size() * size_t(num_points) * 3;
    return {points.data() + size_t(index_of(side)) * n, n};
  }
  std::span<const uint8_t> side_part_ids(Side side) const {
    const size_t n = timestamps_s.size() * size_t(num_points);
    return {part_ids.data() + size_t(index_of(side)) * n, n};
  }
  std::span<const double> side_poses(Side side) const {
    const size_t n = timestamps_s.size() * 16;
    return {T_ref_wrist.data() + size_t(index_of(side)) * n, n};
  }
  /// Whether `side` is valid on some frame: the sides a v2 shard stores.
  bool has_side(Side side) const;
  bool is_valid(int frame, Side side) const { return valid[slot(frame, side)] != 0; }
  void set_valid(int frame, Side side, bool is_valid = true) { valid[slot(frame, side)] = is_valid ? 1 : 0; }

  /// Checks that the metadata is present and every array has the size its layout
  /// requires (camera poses: T×16 or empty, and finite); the error names the episode
  /// and field (and the frame of a non-finite camera pose).
  Status check_shapes() const;
};

}  // namespace gala::shard
