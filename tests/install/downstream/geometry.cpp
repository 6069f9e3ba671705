// gala::geometry from an installed gala: a rotation and its angle.
#include <cmath>
#include <cstdio>

#include "all_headers.h"

int main() {
  const Eigen::Matrix3d r = gala::geometry::rotation_from_rpy(0.0, 0.0, 0.5);
  const double angle = gala::geometry::rotation_angle_between(r, Eigen::Matrix3d::Identity());
  std::printf("geometry: angle %.6f rad\n", angle);
  return std::abs(angle - 0.5) < 1e-9 ? 0 : 1;
}
