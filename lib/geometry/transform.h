// Frames, SE(3) and Sim(3) helpers. Naming: T_a_b maps coordinates in frame b to frame a
// (p_a = T_a_b * p_b); rotations in radians; translations in metres.
#pragma once

#include <span>

#include "core/rng.h"
#include "geometry/types.h"

namespace gala::geometry {

/// A similarity transform x ↦ scale · rotation · x + translation.
struct Sim3 {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  static Sim3 identity() { return {}; }
  static Sim3 from_isometry(const Eigen::Isometry3d& T);
  /// From a 4×4 [sR t; 0 1] matrix; the scale is the cube root of det(sR).
  static Sim3 from_matrix(const Eigen::Matrix4d& m);
  Eigen::Matrix4d matrix() const;
  Sim3 inverse() const;
  /// (a * b)(x) = a(b(x)).
  Sim3 operator*(const Sim3& b) const;
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * (rotation * p) + translation; }
  /// Maps every row of `points` in place.
  void apply(Points3f* points) const;
};

/// Right-handed frame with origin `origin`, +x along `x_axis`, +z along the part of
/// `z_hint` orthogonal to x, +y = z × x. Returns T_parent_frame. Degenerate input (zero
/// or parallel axes) returns the identity and sets *ok = false (else *ok = true).
Eigen::Isometry3d frame_from_axes(const Eigen::Vector3d& origin, const Eigen::Vector3d& x_axis,
                                  const Eigen::Vector3d& z_hint, bool* ok = nullptr);

/// Rotation from extrinsic x-y-z Euler angles (roll about x, then pitch about y, then yaw
/// about z, all about fixed axes: R = Rz(yaw) Ry(pitch) Rx(roll)), as scipy's "xyz" and
/// URDF rpy. Radians.
Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw);
/// Inverse of rotation_from_rpy (pitch in [-π/2, π/2]).
Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& R);
/// Rotation from an axis-angle vector (direction = axis, norm = angle in radians).
Eigen::Matrix3d rotation_from_axis_angle(const Eigen::Vector3d& axis_angle);
/// Geodesic angle between two rotations, radians in [0, π].
double rotation_angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);
/// Rotation drawn uniformly from SO(3) (Shoemake's quaternion method).
Eigen::Matrix3d random_rotation(Rng& rng);
/// Rotation about a uniformly drawn axis by an angle uniform in [-max_angle, max_angle].
Eigen::Matrix3d random_rotation_bounded(Rng& rng, double max_angle_rad);

/// Poses as the shard format stores them (T_ref_wrist, T_ref_camera, EgoDex transforms):
/// 16 doubles, a row-major 4×4 [R t; 0 1], metres.
Eigen::Matrix4d load_pose_matrix(std::span<const double, 16> row_major);
/// The same as an isometry (the bottom row is not read).
Eigen::Isometry3d load_pose(std::span<const double, 16> row_major);
/// Rotation block and translation of a stored pose.
Eigen::Matrix3d pose_rotation(std::span<const double, 16> row_major);
Eigen::Vector3d pose_translation(std::span<const double, 16> row_major);
/// Writes T as a row-major 4×4 (bottom row 0 0 0 1).
void store_pose(const Eigen::Isometry3d& T, std::span<double, 16> row_major);
void store_pose(const Eigen::Matrix4d& T, std::span<double, 16> row_major);

/// Maps `n` packed xyz float triples by T (float arithmetic); in and out may alias.
void transform_points(const Eigen::Isometry3f& T, const float* in, float* out, int64_t n);

}  // namespace gala::geometry
