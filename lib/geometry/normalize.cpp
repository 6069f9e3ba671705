// Shared-centre, shared-scale normalisation of a start–goal pair and the draw of one
// pair-consistent Sim(3) augmentation.
#include "geometry/normalize.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace gala::geometry {
namespace {

Status check_mask(const Eigen::Ref<const Points3f>& points, std::span<const uint8_t> mask, const char* name) {
  if (!mask.empty() && Eigen::Index(mask.size()) != points.rows()) {
    return invalid_argument(std::string(name) + "_mask has " + std::to_string(mask.size()) + " bytes for " +
                            std::to_string(points.rows()) + " points");
  }
  return Status::ok();
}

bool valid(std::span<const uint8_t> mask, Eigen::Index i) { return mask.empty() || mask[size_t(i)] != 0; }

// calls f(point) for every valid point of both clouds
template <typename F>
void for_each_valid(const Eigen::Ref<const Points3f>& start, std::span<const uint8_t> start_mask,
                    const Eigen::Ref<const Points3f>& goal, std::span<const uint8_t> goal_mask, F&& f) {
  for (Eigen::Index i = 0; i < start.rows(); ++i) {
    if (valid(start_mask, i)) f(Eigen::Vector3d(start.row(i).transpose().cast<double>()));
  }
  for (Eigen::Index i = 0; i < goal.rows(); ++i) {
    if (valid(goal_mask, i)) f(Eigen::Vector3d(goal.row(i).transpose().cast<double>()));
  }
}

Status check_finite(const Eigen::Ref<const Points3f>& points, std::span<const uint8_t> mask, const char* name) {
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (valid(mask, i) && !points.row(i).allFinite()) {
      return invalid_argument(std::string(name) + " point " + std::to_string(i) + " is not finite");
    }
  }
  return Status::ok();
}

}  // namespace

Result<Sim3> pair_normalization(const Eigen::Ref<const Points3f>& start, std::span<const uint8_t> start_mask,
                                const Eigen::Ref<const Points3f>& goal, std::span<const uint8_t> goal_mask,
                                const NormalizeOptions& options) {
  GALA_RETURN_IF_ERROR(check_mask(start, start_mask, "start"));
  GALA_RETURN_IF_ERROR(check_mask(goal, goal_mask, "goal"));
  GALA_RETURN_IF_ERROR(check_finite(start, start_mask, "start"));
  GALA_RETURN_IF_ERROR(check_finite(goal, goal_mask, "goal"));

  int64_t count = 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for_each_valid(start, start_mask, goal, goal_mask, [&](const Eigen::Vector3d& p) {
    ++count;
    sum += p;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  });
  if (count == 0) return invalid_argument("no valid point in start or goal");

  const Eigen::Vector3d centre =
      options.centre == PairCentre::kCentroid ? Eigen::Vector3d(sum / double(count)) : Eigen::Vector3d(0.5 * (lo + hi));
  double radius_sq = 0;
  for_each_valid(start, start_mask, goal, goal_mask,
                 [&](const Eigen::Vector3d& p) { radius_sq = std::max(radius_sq, (p - centre).squaredNorm()); });
  const double radius = std::sqrt(radius_sq);

  Sim3 n;
  n.scale = radius < options.min_radius_m ? 1.0 : 1.0 / radius;
  n.translation = -n.scale * centre;
  return n;
}

Sim3 sample_augmentation(const AugmentRanges& ranges, Rng& rng) {
  Sim3 a;
  a.scale = rng.uniform(ranges.scale_min, ranges.scale_max);
  a.rotation = ranges.max_rotation_rad >= std::numbers::pi ? random_rotation(rng)
                                                           : random_rotation_bounded(rng, ranges.max_rotation_rad);
  for (int k = 0; k < 3; ++k) a.translation[k] = rng.uniform(-ranges.translation_max[k], ranges.translation_max[k]);
  return a;
}

}  // namespace gala::geometry
