// Fine-grained motion probe metrics (paper Sec. IV-A): position error (cm, Euclidean
// between predicted and true end-effector displacement), rotation error (degrees,
// geodesic between predicted and true wrist rotation) and finger error (degrees, mean
// absolute error over valid finger or gripper joints).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <span>

namespace gala::eval {

/// ‖Δp̂ − Δp‖ in centimetres; displacements in metres.
double position_error_cm(const Eigen::Vector3d& predicted_dp_m, const Eigen::Vector3d& true_dp_m);
/// Geodesic angle between predicted and true rotations, degrees in [0, 180].
double rotation_error_deg(const Eigen::Matrix3d& predicted_dR, const Eigen::Matrix3d& true_dR);
/// Mean |Δq̂ − Δq| over joints whose mask byte is non-zero (empty mask: all), radians in,
/// degrees out; 0 when no joint is valid.
double finger_error_deg(std::span<const double> predicted_dq_rad, std::span<const double> true_dq_rad,
                        std::span<const uint8_t> valid = {});

/// Running means of the three errors over a test set.
struct ProbeErrors {
  double position_cm = 0, rotation_deg = 0, finger_deg = 0;
  int64_t count = 0;
  void add(double pos_cm, double rot_deg, double finger_deg);
  double mean_position_cm() const { return count ? position_cm / double(count) : 0; }
  double mean_rotation_deg() const { return count ? rotation_deg / double(count) : 0; }
  double mean_finger_deg() const { return count ? finger_deg / double(count) : 0; }
};

}  // namespace gala::eval
