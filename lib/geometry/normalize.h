// Start–goal pair normalisation with one shared centre and scale, and pair-consistent
// Sim(3) augmentation A(P) = aRP + t applied identically to both ends of a pair.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "core/rng.h"
#include "core/status.h"
#include "geometry/transform.h"

namespace gala::geometry {

/// How the shared centre of a pair is chosen.
enum class PairCentre {
  kCentroid,     ///< mean of all valid points of start and goal
  kBoundingBox,  ///< centre of their joint axis-aligned bounding box
};

struct NormalizeOptions {
  PairCentre centre = PairCentre::kCentroid;
  /// Below this radius (m) the pair is treated as a point: scale = 1 (no blow-up).
  double min_radius_m = 1e-6;
};

/// The Sim(3) N that maps both clouds of a pair into a shared normalised frame:
/// N(p) = (p − c) / r, c the shared centre and r the largest distance of any valid
/// point of either cloud from c, so all valid points land in the unit ball and the
/// start–goal motion is preserved up to the one scale 1/r. `start_mask`/`goal_mask`
/// (one byte per point, non-zero = valid) may be empty to mean all valid; masked-out
/// points are ignored whatever their values. Returned as Sim3{1/r, I, −c/r}.
/// Errors: invalid_argument if a mask length differs from its cloud, no valid point
/// remains, or a valid point is not finite.
Result<Sim3> pair_normalization(const Eigen::Ref<const Points3f>& start, std::span<const uint8_t> start_mask,
                                const Eigen::Ref<const Points3f>& goal, std::span<const uint8_t> goal_mask,
                                const NormalizeOptions& options = {});

/// Ranges of the pair augmentation.
struct AugmentRanges {
  double scale_min = 0.8;  ///< a drawn uniformly in [scale_min, scale_max]
  double scale_max = 1.2;
  /// Rotation about a uniform axis by an angle uniform in [-max, max] radians; a value
  /// ≥ π draws R uniformly from SO(3) instead. Default 30° (0.5236 rad): on the medium
  /// study a rotation uniform on SO(3) cost the trained model most of its fine motion
  /// and alignment (docs/study.md).
  double max_rotation_rad = 30.0 * 3.14159265358979323846 / 180.0;
  /// t drawn uniformly per axis in [-translation_max, translation_max] (normalised units).
  Eigen::Vector3d translation_max = Eigen::Vector3d::Constant(0.1);
};

/// Draws one augmentation A = (a, R, t) from `rng`, in that order (a, then R, then t
/// x, y, z). Apply it to both ends of the pair.
Sim3 sample_augmentation(const AugmentRanges& ranges, Rng& rng);

}  // namespace gala::geometry
