// EgoDex joint names and the camera-frame keypoints of one hand.
#include "human/egodex.h"

namespace gala::human {

std::array<std::string, kNumKeypoints> egodex_keypoint_joints(Side side) {
  const std::string s(to_string(side));
  std::array<std::string, kNumKeypoints> n;
  n[0] = s + "Hand";
  const std::array<const char*, 4> stages = {"Knuckle", "IntermediateBase", "IntermediateTip", "Tip"};
  const std::array<const char*, 5> fingers = {"Thumb", "IndexFinger", "MiddleFinger", "RingFinger", "LittleFinger"};
  for (int f = 0; f < 5; ++f)
    for (int k = 0; k < 4; ++k) n[size_t(1 + 4 * f + k)] = s + fingers[size_t(f)] + stages[size_t(k)];
  return n;
}

std::array<std::string, 4> egodex_unused_joints(Side side) {
  const std::string s(to_string(side));
  return {s + "IndexFingerMetacarpal", s + "MiddleFingerMetacarpal", s + "RingFingerMetacarpal",
          s + "LittleFingerMetacarpal"};
}

HandObservation egodex_observation(const Eigen::Matrix4d& T_world_camera,
                                   std::span<const Eigen::Matrix4d> T_world_joint, std::span<const float> confidence) {
  HandObservation o;
  if (T_world_joint.size() != size_t(kNumKeypoints) || !T_world_camera.allFinite()) {
    o.present = false;
    return o;
  }
  const Eigen::Matrix4d T_camera_world = T_world_camera.inverse();
  for (int i = 0; i < kNumKeypoints; ++i) {
    const Eigen::Vector4d p = T_camera_world * T_world_joint[size_t(i)].col(3);
    o.keypoints.row(i) = p.head<3>().transpose();
    o.confidence[i] = confidence.size() == size_t(kNumKeypoints) ? double(confidence[size_t(i)]) : 1.0;
  }
  return o;
}

}  // namespace gala::human
