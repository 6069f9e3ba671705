// End-effector point clouds from link surfaces: each link sampled once in its own frame,
// the point budget split across links by area, and per frame one rigid transform per
// link into the common frame (or farthest-point resampling of a denser posed surface).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/status.h"
#include "embodiment/kinematics.h"
#include "embodiment/spec.h"
#include "geometry/types.h"

namespace gala::embodiment {

enum class CloudMode {
  kSampleOnce,     ///< fixed samples per link: temporal correspondence, fastest
  kFarthestPoint,  ///< per frame: pose an oversampled surface, keep N by farthest-point sampling
};

struct CloudOptions {
  CloudMode mode = CloudMode::kSampleOnce;
  int fps_oversample = 4;  ///< kFarthestPoint: pool = fps_oversample × N samples
  /// Drop points that lie inside another link's closed mesh in the posed frame and refill
  /// from reserve samples of the same link (Embree ray parity, in the other link's frame,
  /// only for points within its bounds). Costs ray casts per frame.
  bool cull_buried = false;
  int cull_reserve = 1;  ///< reserve samples per link, as a multiple of its allocation
};

class BuriedPointCuller;  // Embree scene, in buried_cull.cpp

/// The cloud of one side of an embodiment: immutable, shared by all threads.
class EndEffectorCloud {
 public:
  /// Per-thread scratch for pose(); allocated on first use, reused afterwards.
  struct Scratch {
    std::vector<Eigen::Isometry3f> T_common_link;  ///< per part
    geometry::Points3f pool;                       ///< kFarthestPoint: posed pool
    std::shared_ptr<void> cull_frame;              ///< cull_buried: per-frame culling state
  };

  /// Samples every link of `side` once (area-weighted, Rng keyed by (seed,
  /// "<embodiment>/<link>", side, kSurfaceSample), independent of episodes) and splits
  /// `num_points` across links by area. Errors: a listed link without geometry, or
  /// num_points < number of links with geometry.
  static Result<std::shared_ptr<const EndEffectorCloud>> build(const KinematicModel& model, const SideSpec& side,
                                                               Side which, const std::string& embodiment_name,
                                                               uint64_t seed, int num_points,
                                                               const CloudOptions& options = {});
  ~EndEffectorCloud();

  int num_points() const { return num_points_; }
  int num_parts() const { return int(part_link_.size()); }
  /// Model link index of each part (part id = index into the side's `links`).
  const std::vector<int>& part_link() const { return part_link_; }
  const std::vector<std::string>& part_names() const { return part_names_; }
  /// Points per part in the sample-once cloud (sums to num_points()).
  const std::vector<int>& allocation() const { return allocation_; }
  /// Sample-once part id of each point (the same every frame).
  const std::vector<uint8_t>& part_ids() const { return part_ids_; }
  /// Sample-once points in their links' frames (N×3, metres), for inspection.
  const geometry::Points3f& link_points() const { return link_points_; }
  int root_link() const { return root_link_; }
  const Eigen::Isometry3d& T_root_common() const { return T_root_common_; }
  const CloudOptions& options() const { return options_; }

  /// Transform of every part into the common frame for link poses `ws` (after
  /// KinematicModel::forward): T_common_link = T_root_common⁻¹ · T_model_root⁻¹ · T_model_link.
  void part_transforms(const Workspace& ws, std::vector<Eigen::Isometry3f>* T_common_link) const;

  /// Writes num_points() points (N×3 float, metres, common frame) to `xyz` and their part
  /// ids to `parts` (may be null). No allocation after the first call with `scratch`.
  void pose(const Workspace& ws, Scratch& scratch, float* xyz, uint8_t* parts) const;

 private:
  friend struct CloudCodec;  // the start-up cache (load_cache.cpp) stores and restores the samples
  EndEffectorCloud() = default;
  void pose_sample_once(Scratch& s, float* xyz, uint8_t* parts) const;
  void pose_fps(Scratch& s, float* xyz, uint8_t* parts) const;
  void pose_culled(Scratch& s, float* xyz, uint8_t* parts) const;

  int num_points_ = 0;
  int root_link_ = 0;
  Eigen::Isometry3d T_root_common_ = Eigen::Isometry3d::Identity();
  CloudOptions options_;
  std::vector<int> part_link_;
  std::vector<std::string> part_names_;
  std::vector<int> allocation_;
  std::vector<int> offset_;  // first point of each part
  std::vector<uint8_t> part_ids_;
  geometry::Points3f link_points_;
  // kFarthestPoint pool (in link frames), grouped by part
  geometry::Points3f pool_points_;
  std::vector<int> pool_offset_;
  std::vector<uint8_t> pool_parts_;
  // cull_buried: primary + reserve candidates per part, grouped by part
  geometry::Points3f candidates_;
  std::vector<int> cand_offset_;
  std::unique_ptr<BuriedPointCuller> culler_;
};

}  // namespace gala::embodiment
