// Probe metric definitions.
#include "eval/probe_metrics.h"

#include <cmath>
#include <numbers>

#include "geometry/transform.h"

namespace gala::eval {

double position_error_cm(const Eigen::Vector3d& p, const Eigen::Vector3d& t) { return 100.0 * (p - t).norm(); }

double rotation_error_deg(const Eigen::Matrix3d& p, const Eigen::Matrix3d& t) {
  return geometry::rotation_angle_between(p, t) * 180.0 / std::numbers::pi;
}

double finger_error_deg(std::span<const double> p, std::span<const double> t, std::span<const uint8_t> valid) {
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < p.size() && i < t.size(); ++i) {
    if (!valid.empty() && (i >= valid.size() || !valid[i])) continue;
    sum += std::fabs(p[i] - t[i]);
    ++n;
  }
  return n ? sum / n * 180.0 / std::numbers::pi : 0.0;
}

void ProbeErrors::add(double pos_cm, double rot_deg, double fin_deg) {
  position_cm += pos_cm;
  rotation_deg += rot_deg;
  finger_deg += fin_deg;
  ++count;
}

}  // namespace gala::eval
