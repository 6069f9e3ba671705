// Inside/outside tests of posed sample points against the other links' closed meshes,
// by ray parity through Embree (kept out of public headers).
#pragma once

#include <memory>
#include <vector>

#include "core/status.h"
#include "embodiment/kinematics.h"
#include "geometry/types.h"

namespace gala::embodiment {

/// Immutable per-embodiment Embree scenes (one per part with a closed surface);
/// per-thread instance scenes live in the caller's state.
class BuriedPointCuller {
 public:
  /// Errors: unsupported when Embree cannot create a device.
  static Result<std::unique_ptr<BuriedPointCuller>> create(const KinematicModel& model, const std::vector<int>& part_link);
  ~BuriedPointCuller();

  /// Sets buried[k] = 1 when point k (in the common frame, part p for
  /// k ∈ [offset[p], offset[p+1])) lies inside the closed mesh of another part posed by
  /// T_common_link; `state` holds this thread's instance scene between calls.
  void mark_buried(const std::vector<Eigen::Isometry3f>& T_common_link, const geometry::Points3f& points,
                   const std::vector<int>& offset, std::shared_ptr<void>* state, std::vector<uint8_t>* buried) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gala::embodiment
