// The episode model: what one recorded sequence holds per frame and side (docs/architecture.md,
// decision 5), in memory. Writers take an Episode; readers give EpisodeViews over it.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"

namespace gala::shard {

/// Side index used in every per-side array: 0 left, 1 right.
enum Side : int { kLeft = 0, kRight = 1 };
inline constexpr int kNumSides = 2;
inline constexpr int kDefaultNumPoints = 1024;

/// Pinhole intrinsics in pixels (OpenCV convention: +x right, +y down, +z forward).
struct CameraIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

/// One camera stream of an episode: one JPEG per frame (empty string = no image) and,
/// optionally, the camera's pose per frame.
struct CameraStream {
  std::string name;     ///< e.g. "exterior_1_left", "ego"
  int width = 0;        ///< stored image size, pixels
  int height = 0;
  CameraIntrinsics intrinsics;  ///< for the stored (resized) image
  std::vector<std::string> jpeg;  ///< per frame, JPEG bytes
  /// Per frame, T_ref_camera: the camera's pose in the episode's `pose_frame`, T×16
  /// row-major 4×4, metres (p_ref = T_ref_camera · p_camera; camera axes OpenCV: +x
  /// right, +y down, +z forward). Empty = unknown: the shard gets no
  /// `camera_poses/<name>` array.
  std::vector<double> T_ref_camera;

  bool has_poses() const { return !T_ref_camera.empty(); }
  double* pose_at(int frame) { return T_ref_camera.data() + size_t(frame) * 16; }
  const double* pose_at(int frame) const { return T_ref_camera.data() + size_t(frame) * 16; }
};

/// A whole episode. Array layouts (row-major, T frames, N points):
///   timestamps_s T; valid T×2; points T×2×N×3 (metres, common frame of the side's end
///   effector: wrist/root-centred, palm-aligned, docs/frames.md); part_ids T×2×N;
///   T_ref_wrist T×2×4×4 (pose of the common frame in `pose_frame`, metres);
///   state T×Ds; action T×Da.
/// Invalid (frame, side) entries are all zero in points, part_ids and T_ref_wrist.
struct Episode {
  std::string id;              ///< unique within a dataset
  std::string dataset;         ///< e.g. "droid", "hoi4d"
  std::string embodiment;      ///< e.g. "robotiq_2f85", "mano"
  std::string embodiment_kind; ///< "human_hand", "dexterous_hand" or "gripper"
  std::string source_path;     ///< raw input this episode came from
  std::string language;        ///< instruction; may be empty
  double fps = 0;              ///< nominal frame rate, Hz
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
  float* points_at(int frame, int side) { return points.data() + (size_t(frame) * kNumSides + side) * num_points * 3; }
  const float* points_at(int frame, int side) const {
    return points.data() + (size_t(frame) * kNumSides + side) * num_points * 3;
  }
  uint8_t* part_ids_at(int frame, int side) { return part_ids.data() + (size_t(frame) * kNumSides + side) * num_points; }
  double* pose_at(int frame, int side) { return T_ref_wrist.data() + (size_t(frame) * kNumSides + side) * 16; }
  const double* pose_at(int frame, int side) const { return T_ref_wrist.data() + (size_t(frame) * kNumSides + side) * 16; }
  bool is_valid(int frame, int side) const { return valid[size_t(frame) * kNumSides + side] != 0; }

  /// Checks that the metadata is present and every array has the size its layout
  /// requires (camera poses: T×16 or empty, and finite); the error names the episode
  /// and field (and the frame of a non-finite camera pose).
  Status check_shapes() const;
};

}  // namespace gala::shard
