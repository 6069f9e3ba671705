// Raw DROID episodes (trajectory.h5 + metadata_*.json + recordings/MP4) → one episode:
// gripper cloud of the right side posed from gripper_position, wrist pose from the flange
// pose, joint positions and gripper as native state, every action/* column as action.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "core/status.h"
#include "embodiment/embodiment.h"
#include "io/joint_log.h"
#include "io/video.h"
#include "shard/episode.h"

namespace gala::io {

struct DroidOptions {
  /// The gripper (robotiq_2f85): needs a `gripper` mapping and a right side; its
  /// flange_to_root and frame give T_flange_common.
  std::shared_ptr<const embodiment::Embodiment> embodiment;
  std::string dataset = "droid";
  double fps = 15;      ///< nominal control rate, Hz (DROID: 15)
  LimitOptions limits;  ///< for the gripper joints (gripper_position outside [0, 1])
  bool images = false;  ///< decode the camera MP4s into JPEG streams
  /// Cameras to keep, by metadata name ("wrist", "ext1", "ext2") or serial; empty = all.
  std::vector<std::string> cameras;
  VideoJpegOptions video;  ///< resize width and JPEG quality
  /// Intrinsics at the source video resolution, by serial or camera name ("*": any
  /// camera); scaled to the stored size. DROID's h5 has none: cameras without an entry
  /// get zeros.
  std::map<std::string, shard::CameraIntrinsics> intrinsics;
  /// Fewer video frames than trajectory steps: the missing tail gets empty images (with
  /// a warning) instead of failing the episode.
  bool allow_short_video = true;
};

/// Paths of one raw episode.
struct DroidEpisodePaths {
  std::filesystem::path folder;      ///< the episode folder
  std::filesystem::path trajectory;  ///< <folder>/trajectory.h5
  std::filesystem::path metadata;    ///< <folder>/metadata_*.json (first by name), empty when absent
};

/// Resolves an episode folder or its trajectory.h5. Errors: not_found naming the path.
Result<DroidEpisodePaths> find_droid_episode(const std::filesystem::path& input);

/// Reads one raw episode. Frame f uses row f of every dataset:
///   valid right, invalid (zero) left;
///   q = neutral, gripper joints = open + gripper_position · (closed − open), limits per
///   options.limits; cloud in the gripper's common frame (metres);
///   T_ref_wrist = T_base_flange · T_flange_common, T_base_flange from
///   observation/robot_state/cartesian_position (x, y, z in m; roll, pitch, yaw extrinsic
///   xyz in rad); pose_frame "world" (the robot base);
///   state = observation/robot_state/joint_positions (joint_position.0 … n−1) +
///   gripper_position; action = every numeric dataset under action/ (sorted by name,
///   6-vectors named <name>.x/.y/.z/.roll/.pitch/.yaw, others <name>.<i>, scalars <name>);
///   timestamps from observation/timestamp/robot_state/robot_timestamp_{seconds,nanos},
///   relative to the first step (absent: step / fps).
/// With options.images, each stored camera stream (serial S) gets T_ref_camera =
///   T_base_camera from observation/camera_extrinsics/S_left (x, y, z in m; roll, pitch,
///   yaw extrinsic xyz in rad, as cartesian_position; the stored MP4 is the left view);
///   the dataset absent: no poses, noted in attributes.cameras.<name>.pose (warning).
/// Episode id = metadata uuid (else the folder name); language = metadata current_task
/// (else the h5 attribute). Errors name the path, episode, frame and dataset: missing
/// datasets, wrong shapes, NaN or Inf (a camera extrinsic too), limits (kReject),
/// timestamps that do not increase.
Result<shard::Episode> read_droid_episode(const std::filesystem::path& input, const DroidOptions& options);

/// A DROID pose 6-vector (cartesian_position, camera extrinsics: x, y, z in metres, then
/// extrinsic roll, pitch, yaw in radians) as the pose it stands for, e.g. T_base_flange.
Eigen::Isometry3d droid_pose(std::span<const double, 6> xyz_rpy);

}  // namespace gala::io
