// Inside/outside tests of posed sample points against the other links' closed meshes,
// by ray parity through Embree (kept out of public headers).
#pragma once

#include <memory>
#include <vector>

#include "core/status.h"
#include "embodiment/kinematics.h"
#include "geometry/types.h"

namespace gala::embodiment {

/// Immutable per-embodiment Embree scenes, one per part with a closed surface, in the
/// part's link frame; thread-safe for concurrent queries.
class BuriedPointCuller {
 public:
  /// Errors: unsupported when Embree cannot create a device.
  static Result<std::unique_ptr<BuriedPointCuller>> create(const KinematicModel& model,
                                                           const std::vector<int>& part_link);
  ~BuriedPointCuller();

  /// Per-thread, per-frame state: inverse part transforms and posed bounds.
  struct Frame {
    std::vector<Eigen::Isometry3f> T_link_common;
    std::vector<Eigen::AlignedBox3f> box_common;  ///< posed bounds of each closed part
  };
  /// Prepares `frame` for the part poses T_common_link (common frame).
  void prepare(const std::vector<Eigen::Isometry3f>& T_common_link, Frame* frame) const;
  /// Whether `x_common` (a point of part `part`) lies inside the closed mesh of another part.
  bool is_buried(int part, const Eigen::Vector3f& x_common, const Frame& frame) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gala::embodiment
