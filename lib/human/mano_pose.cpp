// Conversions between MANO pose forms (axis-angle, PCA, rotation matrices).
#include "human/mano_pose.h"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <cmath>

#include "geometry/transform.h"

namespace gala::human {

ManoPose ManoPose::identity() {
  ManoPose p;
  for (auto& R : p.rotations) R.setIdentity();
  return p;
}

Result<ManoPose> ManoPose::from_axis_angle(std::span<const double> pose48, const ManoModel& model, HandMean mean) {
  if (pose48.size() != 48)
    return invalid_argument(fmt::format("pose has {} values, expected 48 (3 global + 45 articulation)", pose48.size()),
                            {.field = "pose"});
  for (size_t i = 0; i < 48; ++i)
    if (!std::isfinite(pose48[i]))
      return invalid_argument(fmt::format("pose value {} is not finite", i), {.field = "pose"});
  ManoPose p;
  const Eigen::VectorXd& mu = model.arrays().hands_mean;
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Vector3d w(pose48[3 * j], pose48[3 * j + 1], pose48[3 * j + 2]);
    if (j > 0 && mean == HandMean::kAddMean) w += mu.segment<3>(3 * (j - 1));
    p.rotations[j] = geometry::rotation_from_axis_angle(w);
  }
  return p;
}

Result<ManoPose> ManoPose::from_pca(const Eigen::Vector3d& global_axis_angle, std::span<const double> coeffs,
                                    const ManoModel& model, HandMean mean) {
  if (coeffs.size() > size_t(kNumArticulation))
    return invalid_argument(fmt::format("{} PCA coefficients given, at most 45 exist", coeffs.size()),
                            {.field = "pca"});
  if (!global_axis_angle.allFinite())
    return invalid_argument("global orientation is not finite", {.field = "global_orient"});
  Eigen::Matrix<double, kNumArticulation, 1> art = Eigen::Matrix<double, kNumArticulation, 1>::Zero();
  const Eigen::MatrixXd& C = model.arrays().hands_components;
  for (size_t k = 0; k < coeffs.size(); ++k) {
    if (!std::isfinite(coeffs[k]))
      return invalid_argument(fmt::format("PCA coefficient {} is not finite", k), {.field = "pca"});
    art += coeffs[k] * C.row(Eigen::Index(k)).transpose();
  }
  if (mean == HandMean::kAddMean) art += model.arrays().hands_mean;
  ManoPose p;
  p.rotations[0] = geometry::rotation_from_axis_angle(global_axis_angle);
  for (int j = 1; j < kNumJoints; ++j) p.rotations[j] = geometry::rotation_from_axis_angle(art.segment<3>(3 * (j - 1)));
  return p;
}

Result<ManoPose> ManoPose::from_rotation_matrices(std::span<const double> r) {
  if (r.size() != 144)
    return invalid_argument(fmt::format("rotation matrices have {} values, expected 144 (16 × 3 × 3)", r.size()),
                            {.field = "hand_pose"});
  ManoPose p;
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Matrix3d R;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) R(a, b) = r[9 * j + 3 * a + b];
    const char* field = j == 0 ? "global_orient" : "hand_pose";
    if (!R.allFinite()) return invalid_argument(fmt::format("rotation of joint {} is not finite", j), {.field = field});
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-2 || R.determinant() < 0)
      return invalid_argument(fmt::format("matrix of joint {} is not a rotation (|RᵀR − I| > 0.01 or det < 0)", j),
                              {.field = field});
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    p.rotations[j] = svd.matrixU() * svd.matrixV().transpose();
  }
  return p;
}

std::array<double, 48> ManoPose::to_axis_angle() const {
  std::array<double, 48> out{};
  for (int j = 0; j < kNumJoints; ++j) {
    const Eigen::Vector3d w = axis_angle_from_rotation(rotations[j]);
    for (int c = 0; c < 3; ++c) out[3 * j + c] = w[c];
  }
  return out;
}

ManoPose ManoPose::mirrored() const {
  const Eigen::Matrix3d S = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  ManoPose p;
  for (int j = 0; j < kNumJoints; ++j) p.rotations[j] = S * rotations[j] * S;
  return p;
}

ManoParams ManoParams::mirrored() const {
  ManoParams m;
  m.pose = pose.mirrored();
  m.betas = betas;
  m.trans = Eigen::Vector3d(-trans.x(), trans.y(), trans.z());
  return m;
}

Eigen::Vector3d axis_angle_from_rotation(const Eigen::Matrix3d& R) {
  const double c = std::clamp((R.trace() - 1.0) * 0.5, -1.0, 1.0);
  const double angle = std::acos(c);
  const Eigen::Vector3d v(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  if (angle < 1e-6) return 0.5 * v;  // sin θ ≈ θ
  if (angle < M_PI - 1e-4) return v * (angle / (2.0 * std::sin(angle)));
  // near π: axis from the symmetric part, sign from the skew part
  const Eigen::Matrix3d B = 0.5 * (R + Eigen::Matrix3d::Identity());
  int k = 0;
  B.diagonal().maxCoeff(&k);
  Eigen::Vector3d axis = B.col(k) / std::sqrt(std::max(B(k, k), 1e-300));
  axis.normalize();
  if (axis.dot(v) < 0) axis = -axis;
  return axis * angle;
}

Eigen::Matrix3d so3_right_jacobian_inverse(const Eigen::Vector3d& w) {
  const double t = w.norm();
  Eigen::Matrix3d W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  if (t < 1e-5) return Eigen::Matrix3d::Identity() + 0.5 * W + (1.0 / 12.0) * W * W;
  const double coef = 1.0 / (t * t) - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
  return Eigen::Matrix3d::Identity() + 0.5 * W + coef * W * W;
}

}  // namespace gala::human
