// 256 random joint vectors within an embodiment's limits, cycled through by the
// embodiment benchmarks so that forward kinematics sees changing input.
#pragma once

#include <vector>

#include "core/rng.h"
#include "embodiment/embodiment.h"

namespace gala::embodiment::bench {

inline std::vector<std::vector<double>> random_frames(const Embodiment& e, const char* tag) {
  Rng rng(1, tag, -1, 1, Purpose::kSynthetic);
  std::vector<std::vector<double>> qs(256, e.neutral());
  for (auto& q : qs)
    for (int i = 0; i < e.model().num_positions(); ++i) {
      const JointInfo& j = e.model().position_joint(i);
      if (j.limited) q[i] = rng.uniform(j.lower, j.upper);
    }
  return qs;
}

}  // namespace gala::embodiment::bench
