// The common hand frame of decision 1 of docs/architecture.md built from 21 keypoints, and the human native
// action of the paper (Section III-B-2): wrist pose in the camera frame plus finger
// keypoints in the wrist frame.
#pragma once

#include <string>
#include <vector>

#include "human/mano_model.h"

namespace gala::human {

/// The hand frame from keypoints (OpenPose order, metres, camera frame): origin at the
/// wrist; +x from the wrist toward the middle finger's base (MCP); +z the palm normal,
/// pointing out of the palm (toward what the hand grasps), from the wrist–index-MCP and
/// wrist–pinky-MCP vectors (right: (index − wrist) × (pinky − wrist); left: the reverse,
/// the same rule for the mirrored hand); +y = z × x. Returns T_camera_wrist, which maps
/// wrist-frame coordinates to the camera frame. *ok is false (identity returned) for
/// degenerate or non-finite keypoints.
Eigen::Isometry3d hand_frame_from_keypoints(const Keypoints21& keypoints_camera, Side side, bool* ok = nullptr);

/// Mirror of the wrist frame used to map a left hand onto a right one (and back): the
/// reflection y → −y. In the common frame a left hand is the mirror image of a right one
/// across the x–z plane, so this gives it the right hand's chirality.
inline Eigen::Matrix3d chirality_mirror() { return Eigen::Vector3d(1, -1, 1).asDiagonal(); }

/// How the wrist rotation is written in the native action.
enum class RotationFormat {
  kAxisAngle,  ///< 3 values, radians (rotation vector of R_camera_wrist)
  kRot6d,      ///< 6 values: the first two columns of R_camera_wrist (column 0, then 1)
};

/// Values per hand of the native action: 3 (position) + 3 or 6 (rotation) + 60 (the 20
/// non-wrist keypoints × xyz).
int native_action_size(RotationFormat format);

/// Names of the native action values of one hand, prefixed "left_" or "right_":
/// wrist_x, wrist_y, wrist_z (metres, camera frame), then wrist_rx, wrist_ry, wrist_rz
/// (axis-angle, radians) or wrist_r00, wrist_r10, wrist_r20, wrist_r01, wrist_r11,
/// wrist_r21 (6D), then <keypoint>_x/_y/_z for thumb_cmc … pinky_tip (OpenPose order,
/// metres, wrist frame).
std::vector<std::string> native_action_names(Side side, RotationFormat format);

/// Writes the native action of one hand into out[0 .. native_action_size(format)):
/// T_camera_wrist's translation and rotation, then keypoints 1..20 mapped into the wrist
/// frame (p_wrist = T_camera_wrist⁻¹ · p_camera). Never mirrored.
void native_action(const Eigen::Isometry3d& T_camera_wrist, const Keypoints21& keypoints_camera, RotationFormat format,
                   float* out);

}  // namespace gala::human
