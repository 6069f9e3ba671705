// Probe metrics in the paper's units: centimetres and degrees.
#include "eval/probe_metrics.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>

namespace gala::eval {
namespace {

TEST(ProbeMetricsTest, PositionInCentimetres) { EXPECT_DOUBLE_EQ(position_error_cm({0.03, 0.04, 0}, {0, 0, 0}), 5.0); }

TEST(ProbeMetricsTest, RotationGeodesicInDegrees) {
  const Eigen::Matrix3d a = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d b =
      a * Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  EXPECT_NEAR(rotation_error_deg(a, b), 90.0, 1e-9);
  EXPECT_NEAR(rotation_error_deg(a, a), 0.0, 1e-6);
}

TEST(ProbeMetricsTest, RotationErrorsOfKnownAngles) {
  const auto R = [](double deg, const Eigen::Vector3d& axis) {
    return Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, axis.normalized()).toRotationMatrix();
  };
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(), z = Eigen::Vector3d::UnitZ();
  // about one axis the angles subtract: Rx(10°) vs Rx(−20°) is 30°
  EXPECT_NEAR(rotation_error_deg(R(10, x), R(-20, x)), 30.0, 1e-9);
  // the error is the angle of R̂ᵀR, whatever the common start: Rz(30°) vs Rz(30°)·Ry(45°) is 45°
  EXPECT_NEAR(rotation_error_deg(R(30, z), R(30, z) * R(45, y)), 45.0, 1e-9);
  // symmetric, and in [0, 180]: 200° about z is 160° the short way
  EXPECT_NEAR(rotation_error_deg(R(45, y), R(30, z)), rotation_error_deg(R(30, z), R(45, y)), 1e-12);
  EXPECT_NEAR(rotation_error_deg(Eigen::Matrix3d::Identity(), R(200, z)), 160.0, 1e-9);
  // the half-turn (trace −1) and a tiny angle, where acos is least accurate
  EXPECT_NEAR(rotation_error_deg(Eigen::Matrix3d::Identity(), R(180, Eigen::Vector3d(1, 2, 3))), 180.0, 1e-6);
  EXPECT_NEAR(rotation_error_deg(R(5, x), R(5.001, x)), 0.001, 1e-6);
  // two 90° turns about orthogonal axes: Rx(90°)·Ry(90°) is 120° about (1, 1, 1)
  EXPECT_NEAR(rotation_error_deg(Eigen::Matrix3d::Identity(), R(90, x) * R(90, y)), 120.0, 1e-9);
}

TEST(ProbeMetricsTest, FingerMeanOverValidJoints) {
  const double d = std::numbers::pi / 180.0;
  const std::vector<double> p = {10 * d, 0, 5 * d}, t = {0, 0, 0};
  EXPECT_NEAR(finger_error_deg(p, t), 5.0, 1e-12);
  const std::vector<uint8_t> mask = {0, 1, 1};
  EXPECT_NEAR(finger_error_deg(p, t, mask), 2.5, 1e-12);
  ProbeErrors e;
  e.add(1, 2, 3);
  e.add(3, 4, 5);
  EXPECT_DOUBLE_EQ(e.mean_position_cm(), 2);
  EXPECT_DOUBLE_EQ(e.mean_finger_deg(), 4);
}

}  // namespace
}  // namespace gala::eval
