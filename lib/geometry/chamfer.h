// Masked symmetric Chamfer distance between two point clouds: brute force for small
// clouds, a nanoflann kd-tree for large ones (same result either way).
#pragma once

#include <cstdint>
#include <span>

#include "core/status.h"
#include "geometry/types.h"

namespace gala::geometry {

struct ChamferOptions {
  /// true: squared Euclidean distances (m²), as in most point-cloud losses; false: metres.
  bool squared = true;
  /// Use the kd-tree when |A|·|B| (valid points) exceeds this many pairs.
  int64_t brute_force_max_pairs = int64_t(1) << 20;
};

struct ChamferResult {
  double a_to_b = 0;  ///< mean over valid a of the distance to the nearest valid b
  double b_to_a = 0;  ///< mean over valid b of the distance to the nearest valid a
  double total() const { return a_to_b + b_to_a; }
};

/// CD(A, B) = mean_a min_b d(a, b) + mean_b min_a d(b, a) over points whose mask byte is
/// non-zero (an empty mask means all points valid). Errors: invalid_argument when either
/// side has no valid point, a mask length differs from its cloud, or a valid point is
/// not finite.
Result<ChamferResult> chamfer_distance(const Eigen::Ref<const Points3f>& a, std::span<const uint8_t> a_mask,
                                       const Eigen::Ref<const Points3f>& b, std::span<const uint8_t> b_mask,
                                       const ChamferOptions& options = {});

}  // namespace gala::geometry
