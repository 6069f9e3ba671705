// Franka Panda kinematics: the modified DH chain and a damped least-squares inverse.
#include "synth/panda.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>

namespace gala::synth {
namespace {

constexpr double kHalfPi = std::numbers::pi / 2;
// modified DH rows (a_{i−1}, d_i, alpha_{i−1}) of joints 1…7, then the flange
constexpr std::array<std::array<double, 3>, 8> kDh = {{{0.0, 0.333, 0.0},
                                                       {0.0, 0.0, -kHalfPi},
                                                       {0.0, 0.316, kHalfPi},
                                                       {0.0825, 0.0, kHalfPi},
                                                       {-0.0825, 0.384, -kHalfPi},
                                                       {0.0, 0.0, kHalfPi},
                                                       {0.088, 0.0, kHalfPi},
                                                       {0.0, 0.107, 0.0}}};

// T_{i−1}_i = RotX(alpha) · TransX(a) · RotZ(theta) · TransZ(d)
Eigen::Isometry3d dh_link(double a, double d, double alpha, double theta) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.rotate(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()));
  T.translate(Eigen::Vector3d(a, 0, 0));
  T.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  T.translate(Eigen::Vector3d(0, 0, d));
  return T;
}

using Jacobian = Eigen::Matrix<double, 6, 7>;

// T_base_flange and the geometric Jacobian (rows: linear, angular velocity in the base
// frame) at q
Eigen::Isometry3d forward_with_jacobian(const PandaJoints& q, Jacobian* J) {
  std::array<Eigen::Vector3d, 7> axis, origin;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (size_t i = 0; i < 7; ++i) {
    T = T * dh_link(kDh[i][0], kDh[i][1], kDh[i][2], q[i]);
    axis[i] = T.linear().col(2);  // joint i turns about z of its own frame
    origin[i] = T.translation();
  }
  T = T * dh_link(kDh[7][0], kDh[7][1], kDh[7][2], 0.0);
  if (J)
    for (size_t i = 0; i < 7; ++i) {
      J->block<3, 1>(0, Eigen::Index(i)) = axis[i].cross(T.translation() - origin[i]);
      J->block<3, 1>(3, Eigen::Index(i)) = axis[i];
    }
  return T;
}

// the twist that takes `T` to `target`: position error (m), orientation error as an
// axis-angle vector in the base frame (rad)
Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Isometry3d& target, const Eigen::Isometry3d& T) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = target.translation() - T.translation();
  const Eigen::AngleAxisd r(target.linear() * T.linear().transpose());
  e.tail<3>() = r.angle() * r.axis();
  return e;
}

}  // namespace

Eigen::Isometry3d panda_forward(const PandaJoints& q) { return forward_with_jacobian(q, nullptr); }

Result<PandaJoints> panda_inverse(const Eigen::Isometry3d& T_base_flange, const PandaJoints& seed) {
  constexpr int kMaxIterations = 500;
  constexpr double kTolerance = 1e-9;    // m and rad
  constexpr double kDampingSq = 1e-6;    // λ² of the damped least squares, near a singularity
  constexpr double kSingularEig = 1e-4;  // smallest eigenvalue of J Jᵀ below which to damp
  constexpr double kMaxStepRad = 0.2;    // per iteration, the largest joint change
  constexpr double kPostureGain = 0.05;  // share of the way to kPandaReadyRad per iteration
  Eigen::Matrix<double, 7, 1> q;
  for (int i = 0; i < 7; ++i) q[i] = std::clamp(seed[size_t(i)], kPandaLowerRad[size_t(i)], kPandaUpperRad[size_t(i)]);
  Eigen::Matrix<double, 7, 1> ready;
  for (int i = 0; i < 7; ++i) ready[i] = kPandaReadyRad[size_t(i)];
  Eigen::Matrix<double, 6, 1> e;
  for (int it = 0; it < kMaxIterations; ++it) {
    PandaJoints a;
    for (int i = 0; i < 7; ++i) a[size_t(i)] = q[i];
    Jacobian J;
    e = pose_error(T_base_flange, forward_with_jacobian(a, &J));
    if (e.head<3>().norm() < kTolerance && e.tail<3>().norm() < kTolerance) return a;
    // J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹, undamped (λ = 0) away from singularities so that the
    // posture term moves only in the null space of J and the pose error reaches 1e-9
    Eigen::Matrix<double, 6, 6> JJt = J * J.transpose();
    const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(JJt, Eigen::EigenvaluesOnly)
                                .eigenvalues()
                                .minCoeff();
    if (smallest < kSingularEig) JJt += kDampingSq * Eigen::Matrix<double, 6, 6>::Identity();
    const Eigen::Matrix<double, 7, 6> pinv = J.transpose() * JJt.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
    const Eigen::Matrix<double, 7, 7> null_space = Eigen::Matrix<double, 7, 7>::Identity() - pinv * J;
    Eigen::Matrix<double, 7, 1> dq = pinv * e + null_space * (kPostureGain * (ready - q));
    const double largest = dq.cwiseAbs().maxCoeff();
    if (largest > kMaxStepRad) dq *= kMaxStepRad / largest;
    q += dq;
    for (int i = 0; i < 7; ++i) q[i] = std::clamp(q[i], kPandaLowerRad[size_t(i)], kPandaUpperRad[size_t(i)]);
  }
  const Eigen::Vector3d p = T_base_flange.translation();
  return invalid_argument(
      fmt::format("no Panda joint positions within the limits reach the flange pose at "
                  "({:.4f}, {:.4f}, {:.4f}) m: {:.2e} m and {:.2e} rad away after {} iterations",
                  p.x(), p.y(), p.z(), e.head<3>().norm(), e.tail<3>().norm(), kMaxIterations));
}

}  // namespace gala::synth
