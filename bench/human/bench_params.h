// The hand parameters of the human benchmarks, shared by human_bench and the numpy peer's
// data export so that both time the same frames.
#pragma once

#include <array>
#include <cmath>

#include "human/mano_pose.h"

namespace gala::human {

/// A smooth pose sequence: articulation 0.3·sin(phase + 0.7·i) radians per axis-angle value,
/// betas 0.3, translation (0.05, −0.02, 0.5) m.
inline ManoParams bench_params(const ManoModel& model, double phase) {
  std::array<double, 48> aa{};
  for (int i = 0; i < 48; ++i) aa[size_t(i)] = 0.3 * std::sin(phase + 0.7 * i);
  ManoParams p;
  p.pose = value_or_throw(ManoPose::from_axis_angle(aa, model, HandMean::kFlat));
  p.betas.setConstant(0.3);
  p.trans = Eigen::Vector3d(0.05, -0.02, 0.5);
  return p;
}

}  // namespace gala::human
