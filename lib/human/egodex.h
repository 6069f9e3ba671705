// EgoDex (Apple Vision Pro / ARKit) hand skeletons mapped onto MANO's 21 keypoints, so a
// converter can fit MANO to them: joint names per hand and the camera-frame observation.
#pragma once

#include <array>
#include <span>
#include <string>

#include "human/mano_fit.h"

namespace gala::human {

/// EgoDex joint (dataset `transforms/<name>`, `confidences/<name>`) of each of the 21
/// keypoints in OpenPose order: `<side>Hand` is the wrist; thumb Knuckle /
/// IntermediateBase / IntermediateTip / Tip ≈ CMC / MCP / IP / tip; other fingers
/// Knuckle / IntermediateBase / IntermediateTip / Tip ≈ MCP / PIP / DIP / tip (Little =
/// pinky). `<side>` is "left" or "right".
std::array<std::string, kNumKeypoints> egodex_keypoint_joints(Side side);

/// The four EgoDex metacarpal joints (index, middle, ring, little) that have no MANO
/// keypoint; the fit does not use them.
std::array<std::string, 4> egodex_unused_joints(Side side);

/// An observation from EgoDex poses: T_world_camera (`transforms/camera`) and the 21
/// joints' T_world_joint in egodex_keypoint_joints order (4×4, metres, ARKit world);
/// keypoints become p_camera = T_world_camera⁻¹ · p_world. `confidence` has 21 values in
/// [0, 1] or is empty (older files without confidences: all 1).
HandObservation egodex_observation(const Eigen::Matrix4d& T_world_camera,
                                   std::span<const Eigen::Matrix4d> T_world_joint, std::span<const float> confidence);

}  // namespace gala::human
