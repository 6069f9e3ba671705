// MANO pose parameters in the three forms found in datasets (48 axis-angle values, PCA
// coefficients, rotation matrices as HaMeR/WiLoR output them), converted to one internal
// form: 16 rotation matrices. Angles in radians, translations in metres.
#pragma once

#include <array>
#include <span>

#include "core/status.h"
#include "human/mano_model.h"

namespace gala::human {

/// Whether articulation values are relative to MANO's `hands_mean`. There is no default:
/// datasets differ (manopth and HOI4D use kFlat; smplx's default flat_hand_mean=False
/// means kAddMean; HaMeR/WiLoR rotation matrices never add the mean).
enum class HandMean {
  kFlat,     ///< values are the articulation itself (flat_hand_mean=True)
  kAddMean,  ///< hands_mean is added to the values (flat_hand_mean=False)
};

/// A hand pose as 16 rotations in MANO joint order: [0] the global orientation (maps
/// hand-rest coordinates to the camera frame, rotating about the wrist joint), [1..15]
/// each joint's rotation relative to its parent.
struct ManoPose {
  std::array<Eigen::Matrix3d, kNumJoints> rotations;

  /// All identities: the flat hand, unrotated.
  static ManoPose identity();
  /// From 48 axis-angle values (3 global + 45 articulation, MANO joint order 1..15).
  /// Errors: invalid_argument on a wrong count or a non-finite value (names its index).
  static Result<ManoPose> from_axis_angle(std::span<const double> pose48, const ManoModel& model, HandMean mean);
  /// From a global axis-angle and k ≤ 45 PCA coefficients:
  /// articulation = coeffs · hands_components[0:k] (+ hands_mean for kAddMean).
  static Result<ManoPose> from_pca(const Eigen::Vector3d& global_axis_angle, std::span<const double> coeffs,
                                   const ManoModel& model, HandMean mean);
  /// From rotation matrices (HaMeR/WiLoR `global_orient` 3×3 and `hand_pose` 15×3×3,
  /// 144 values row-major, global first; no hands_mean is added). Matrices within 1e-2
  /// of SO(3) are projected onto it; others are an invalid_argument naming the joint.
  static Result<ManoPose> from_rotation_matrices(std::span<const double> rotations144);

  /// The 48 axis-angle values (global first), without any mean removed.
  std::array<double, 48> to_axis_angle() const;
  /// The same pose for the mirrored hand (reflection x → −x of MANO's frame): R ↦ S R S
  /// with S = diag(−1, 1, 1), i.e. axis-angle (a, b, c) ↦ (a, −b, −c).
  ManoPose mirrored() const;
};

/// A full MANO parameter set for one hand in one frame.
struct ManoParams {
  ManoPose pose = ManoPose::identity();
  Eigen::Matrix<double, kNumBetas, 1> betas = Eigen::Matrix<double, kNumBetas, 1>::Zero();  ///< shape, unitless
  Eigen::Vector3d trans = Eigen::Vector3d::Zero();  ///< translation added to every point, metres, camera frame

  /// Parameters of the mirrored hand (pose mirrored, trans x negated, same betas): with a
  /// left model that mirrors the right one, they give the mirrored mesh.
  ManoParams mirrored() const;
};

/// Rotation → axis-angle (radians), stable near 0 and π.
Eigen::Vector3d axis_angle_from_rotation(const Eigen::Matrix3d& R);
/// Inverse of the right Jacobian of SO(3) at axis-angle `w`: d log(R exp(δ)) / dδ.
Eigen::Matrix3d so3_right_jacobian_inverse(const Eigen::Vector3d& w);

}  // namespace gala::human
