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
