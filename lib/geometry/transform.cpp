// Sim(3) algebra, frames from axes, Euler/axis-angle conversions, random rotations and
// the float point-transform kernel.
#include "geometry/transform.h"

#include <cmath>
#include <numbers>

namespace gala::geometry {

Sim3 Sim3::from_isometry(const Eigen::Isometry3d& T) {
  Sim3 s;
  s.rotation = T.linear();
  s.translation = T.translation();
  return s;
}

Sim3 Sim3::from_matrix(const Eigen::Matrix4d& m) {
  Sim3 s;
  const Eigen::Matrix3d sR = m.topLeftCorner<3, 3>();
  s.scale = std::cbrt(sR.determinant());
  s.rotation = sR / s.scale;
  s.translation = m.topRightCorner<3, 1>();
  return s;
}

Eigen::Matrix4d Sim3::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Sim3 Sim3::inverse() const {
  // x = R^T (y - t) / s
  Sim3 inv;
  inv.scale = 1.0 / scale;
  inv.rotation = rotation.transpose();
  inv.translation = -inv.scale * (inv.rotation * translation);
  return inv;
}

Sim3 Sim3::operator*(const Sim3& b) const {
  Sim3 c;
  c.scale = scale * b.scale;
  c.rotation = rotation * b.rotation;
  c.translation = scale * (rotation * b.translation) + translation;
  return c;
}

void Sim3::apply(Points3f* points) const {
  for (Eigen::Index i = 0; i < points->rows(); ++i) {
    const Eigen::Vector3d p = points->row(i).transpose().cast<double>();
    points->row(i) = apply(p).transpose().cast<float>();
  }
}

Eigen::Isometry3d frame_from_axes(const Eigen::Vector3d& origin, const Eigen::Vector3d& x_axis,
                                  const Eigen::Vector3d& z_hint, bool* ok) {
  // relative tolerance on |x| and on the sine of the angle between x and the z hint
  constexpr double kTolerance = 1e-9;
  if (ok) *ok = false;
  const double x_norm = x_axis.norm(), z_norm = z_hint.norm();
  if (!std::isfinite(x_norm) || !std::isfinite(z_norm) || !origin.allFinite()) return Eigen::Isometry3d::Identity();
  if (x_norm <= 0 || z_norm <= 0) return Eigen::Isometry3d::Identity();
  const Eigen::Vector3d x = x_axis / x_norm;
  const Eigen::Vector3d z_perp = z_hint - z_hint.dot(x) * x;
  if (z_perp.norm() <= kTolerance * z_norm) return Eigen::Isometry3d::Identity();
  const Eigen::Vector3d z = z_perp.normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = origin;
  if (ok) *ok = true;
  return T;
}

Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& R) {
  // R = Rz Ry Rx: R(2,0) = -sin(pitch), R(2,1)/R(2,2) = tan(roll), R(1,0)/R(0,0) = tan(yaw)
  const double cos_pitch = std::hypot(R(0, 0), R(1, 0));
  const double pitch = std::atan2(-R(2, 0), cos_pitch);
  if (cos_pitch < 1e-10) {
    // gimbal lock: only yaw − roll (or yaw + roll) is defined; report roll = 0
    return {0.0, pitch, std::atan2(-R(0, 1), R(1, 1))};
  }
  return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
}

Eigen::Matrix3d rotation_from_axis_angle(const Eigen::Vector3d& axis_angle) {
  const double angle = axis_angle.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, axis_angle / angle).toRotationMatrix();
}

double rotation_angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // via the quaternion of a^T b: 2 atan2(|v|, |w|) is accurate near 0 and near π
  const Eigen::Quaterniond q(Eigen::Matrix3d(a.transpose() * b));
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

Eigen::Matrix3d random_rotation(Rng& rng) {
  const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const double t2 = 2.0 * std::numbers::pi * u2, t3 = 2.0 * std::numbers::pi * u3;
  const Eigen::Quaterniond q(b * std::cos(t3), a * std::sin(t2), a * std::cos(t2), b * std::sin(t3));
  return q.toRotationMatrix();
}

Eigen::Matrix3d random_rotation_bounded(Rng& rng, double max_angle_rad) {
  // axis uniform on the sphere (z uniform in [-1, 1], azimuth uniform), then the angle
  const double z = rng.uniform(-1.0, 1.0);
  const double azimuth = rng.uniform(0.0, 2.0 * std::numbers::pi);
  const double angle = rng.uniform(-max_angle_rad, max_angle_rad);
  const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
  const Eigen::Vector3d axis(rho * std::cos(azimuth), rho * std::sin(azimuth), z);
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

using RowMajor4d = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;

Eigen::Matrix4d load_pose_matrix(std::span<const double, 16> row_major) {
  return Eigen::Map<const RowMajor4d>(row_major.data());
}
Eigen::Isometry3d load_pose(std::span<const double, 16> row_major) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = pose_rotation(row_major);
  T.translation() = pose_translation(row_major);
  return T;
}
Eigen::Matrix3d pose_rotation(std::span<const double, 16> row_major) {
  return Eigen::Map<const RowMajor4d>(row_major.data()).topLeftCorner<3, 3>();
}
Eigen::Vector3d pose_translation(std::span<const double, 16> row_major) {
  return {row_major[3], row_major[7], row_major[11]};
}
void store_pose(const Eigen::Isometry3d& T, std::span<double, 16> row_major) { store_pose(T.matrix(), row_major); }
void store_pose(const Eigen::Matrix4d& T, std::span<double, 16> row_major) {
  Eigen::Map<RowMajor4d>(row_major.data()) = T;
}

void transform_points(const Eigen::Isometry3f& T, const float* in, float* out, int64_t n) {
  const Eigen::Matrix3f R = T.linear();
  const Eigen::Vector3f t = T.translation();
  const float r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2);
  const float r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2);
  const float r20 = R(2, 0), r21 = R(2, 1), r22 = R(2, 2);
  const float t0 = t[0], t1 = t[1], t2 = t[2];
  for (int64_t i = 0; i < n; ++i) {
    // read the whole point before writing: in and out may alias
    const float x = in[3 * i], y = in[3 * i + 1], z = in[3 * i + 2];
    out[3 * i] = r00 * x + r01 * y + r02 * z + t0;
    out[3 * i + 1] = r10 * x + r11 * y + r12 * z + t1;
    out[3 * i + 2] = r20 * x + r21 * y + r22 * z + t2;
  }
}

}  // namespace gala::geometry
