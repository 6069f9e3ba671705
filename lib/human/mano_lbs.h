// MANO linear blend skinning: shape blend shapes, joint regression, pose blend shapes and
// skinning, evaluated into a per-thread workspace without allocating per frame.
#pragma once

#include <array>
#include <span>

#include "human/mano_model.h"
#include "human/mano_pose.h"

namespace gala::human {

/// Switches of the skinning.
struct LbsOptions {
  bool pose_blend_shapes = true;   ///< add posedirs · (R − I) (MANO's corrective offsets)
  bool shape_blend_shapes = true;  ///< add shapedirs · betas
};

/// Mutable per-thread state of MANO evaluation (cf. Pinocchio's Model/Data). Sized for one
/// model at construction; all per-frame work reuses its buffers.
struct ManoWorkspace {
  /// Buffers sized for `model` (use the workspace with that model only).
  explicit ManoWorkspace(const ManoModel& model);

  // shape cache: v_shaped and rest joints are recomputed only when betas change
  Eigen::Matrix<double, kNumBetas, 1> cached_betas;
  bool shape_cached = false;
  bool cached_shape_blend = true;
  Eigen::VectorXf v_shaped;  ///< 3V, rest vertices with shape, metres (model frame)
  Eigen::VectorXf v_posed;   ///< 3V, v_shaped + pose blend shapes
  Joints16 rest_joints;      ///< joints of v_shaped, metres (model frame)
  Eigen::Matrix<float, kNumPoseFeatures, 1> pose_features;
  std::array<Eigen::Matrix3d, kNumJoints> local_rotations;  ///< the pose of the last mano_pose_joints

  // outputs of the last evaluation
  std::array<Eigen::Isometry3d, kNumJoints> joint_transforms;  ///< G_j: joint j frame → camera (incl. trans)
  Joints16 joints;                                             ///< posed joint positions, metres, camera frame
  geometry::Points3d vertices;  ///< V×3 skinned vertices in the frame requested from mano_skin
  Keypoints21 keypoints;        ///< OpenPose order, metres, camera frame (after mano_skin)
};

/// Stage 1: shape (cached), rest joints and forward kinematics. Fills joint_transforms and
/// joints (camera frame = frame of params.trans and the global orientation).
void mano_pose_joints(const ManoModel& model, const ManoParams& params, const LbsOptions& options, ManoWorkspace* ws);

/// Stage 2 (after mano_pose_joints): pose blend shapes and skinning. Writes vertices in the
/// frame `T_out_camera` maps the camera frame to (identity: camera frame), and the 21
/// keypoints (tips from the skinned vertices) in the camera frame.
void mano_skin(const ManoModel& model, const LbsOptions& options, const Eigen::Isometry3d& T_out_camera,
               ManoWorkspace* ws);

/// Stage 2 for several frames, each workspace after its own mano_pose_joints: the same bits
/// as mano_skin(model, options, T_out_camera[i], ws[i]) for every i, with the pose blend
/// shapes of four frames evaluated in one pass over MANO's posedirs. The workspaces must be
/// distinct; T_out_camera has one transform per workspace.
void mano_skin_batch(const ManoModel& model, const LbsOptions& options, std::span<const Eigen::Isometry3d> T_out_camera,
                     std::span<ManoWorkspace* const> ws);

/// Both stages, vertices and keypoints in the camera frame.
void mano_forward(const ManoModel& model, const ManoParams& params, const LbsOptions& options, ManoWorkspace* ws);

}  // namespace gala::human
