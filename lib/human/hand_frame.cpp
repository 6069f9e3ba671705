// Hand frame from keypoints and the native human action vector.
#include "human/hand_frame.h"

#include "geometry/transform.h"
#include "human/mano_pose.h"

namespace gala::human {

Eigen::Isometry3d hand_frame_from_keypoints(const Keypoints21& k, Side side, bool* ok) {
  const Eigen::Vector3d wrist = k.row(0).transpose();
  const Eigen::Vector3d index = k.row(5).transpose() - wrist;
  const Eigen::Vector3d middle = k.row(9).transpose() - wrist;
  const Eigen::Vector3d pinky = k.row(17).transpose() - wrist;
  if (!wrist.allFinite() || !index.allFinite() || !middle.allFinite() || !pinky.allFinite()) {
    if (ok) *ok = false;
    return Eigen::Isometry3d::Identity();
  }
  const Eigen::Vector3d z_hint = side == Side::kRight ? index.cross(pinky) : pinky.cross(index);
  return geometry::frame_from_axes(wrist, middle, z_hint, ok);
}

int native_action_size(RotationFormat format) { return 3 + (format == RotationFormat::kAxisAngle ? 3 : 6) + 60; }

std::vector<std::string> native_action_names(Side side, RotationFormat format) {
  const std::string p = std::string(to_string(side)) + "_";
  std::vector<std::string> n = {p + "wrist_x", p + "wrist_y", p + "wrist_z"};
  if (format == RotationFormat::kAxisAngle) {
    for (const char* s : {"wrist_rx", "wrist_ry", "wrist_rz"}) n.push_back(p + s);
  } else {
    for (const char* s : {"wrist_r00", "wrist_r10", "wrist_r20", "wrist_r01", "wrist_r11", "wrist_r21"})
      n.push_back(p + s);
  }
  const auto& names = openpose_keypoint_names();
  for (int i = 1; i < kNumKeypoints; ++i)
    for (const char* c : {"_x", "_y", "_z"}) n.push_back(p + std::string(names[i]) + c);
  return n;
}

void native_action(const Eigen::Isometry3d& T_camera_wrist, const Keypoints21& keypoints_camera, RotationFormat format,
                   float* out) {
  int o = 0;
  for (int c = 0; c < 3; ++c) out[o++] = float(T_camera_wrist.translation()[c]);
  const Eigen::Matrix3d R = T_camera_wrist.linear();
  if (format == RotationFormat::kAxisAngle) {
    const Eigen::Vector3d w = axis_angle_from_rotation(R);
    for (int c = 0; c < 3; ++c) out[o++] = float(w[c]);
  } else {
    for (int col = 0; col < 2; ++col)
      for (int r = 0; r < 3; ++r) out[o++] = float(R(r, col));
  }
  const Eigen::Isometry3d T_wrist_camera = T_camera_wrist.inverse();
  for (int i = 1; i < kNumKeypoints; ++i) {
    const Eigen::Vector3d p = T_wrist_camera * keypoints_camera.row(i).transpose();
    for (int c = 0; c < 3; ++c) out[o++] = float(p[c]);
  }
}

}  // namespace gala::human
