// Sample-once link clouds and their per-frame posing (the hot path), plus the
// farthest-point resampling mode.
#include "embodiment/cloud.h"

#include "core/rng.h"
#include "embodiment/buried_cull.h"
#include "geometry/sampling.h"
#include "geometry/transform.h"

namespace gala::embodiment {

EndEffectorCloud::~EndEffectorCloud() = default;

namespace {
Result<geometry::Points3f> sample_link(const LinkInfo& link, int n, uint64_t seed, const std::string& key, Side which) {
  if (n == 0) return geometry::Points3f(0, 3);
  Rng rng(seed, key, -1, which, Purpose::kSurfaceSample);
  auto s = geometry::sample_surface(link.surface, n, rng);
  if (!s.is_ok()) {
    Status st = s.status();
    return st.with_field("link " + link.name);
  }
  return std::move(s->points);
}
}  // namespace

Result<std::shared_ptr<const EndEffectorCloud>> EndEffectorCloud::build(const KinematicModel& model,
                                                                        const SideSpec& side, Side which,
                                                                        const std::string& embodiment_name,
                                                                        uint64_t seed, int num_points,
                                                                        const CloudOptions& options) {
  std::shared_ptr<EndEffectorCloud> c(new EndEffectorCloud());
  c->num_points_ = num_points;
  c->options_ = options;
  c->T_root_common_ = side.T_root_common;
  c->root_link_ = model.find_link(side.root_link);
  if (c->root_link_ < 0) return not_found("unknown root link '" + side.root_link + "'");
  if (side.links.size() > 255) return invalid_argument("more than 255 links on one side (part ids are uint8)");
  std::vector<double> areas;
  for (const auto& name : side.links) {
    const int l = model.find_link(name);
    if (l < 0) return not_found("unknown link '" + name + "'");
    if (model.link(l).surface.empty())
      return invalid_argument("link '" + name + "' is listed as a surface link but has no geometry");
    c->part_link_.push_back(l);
    c->part_names_.push_back(name);
    areas.push_back(model.link(l).surface.area());
  }
  if (num_points < int(areas.size()))
    return invalid_argument("points (" + std::to_string(num_points) + ") is less than the number of links (" +
                            std::to_string(areas.size()) + ")");
  GALA_ASSIGN_OR_RETURN(c->allocation_, geometry::allocate_by_weight(areas, num_points));

  const int parts = c->num_parts();
  c->link_points_.resize(num_points, 3);
  c->part_ids_.resize(num_points);
  c->offset_.resize(parts + 1, 0);
  for (int p = 0; p < parts; ++p) {
    const int n = c->allocation_[p];
    const int at = c->offset_[p];
    c->offset_[p + 1] = at + n;
    const std::string key = embodiment_name + "/" + c->part_names_[p];
    const LinkInfo& link = model.link(c->part_link_[p]);
    if (options.cull_buried) {
      // primary samples and reserves drawn as one stream: the first n are the cloud
      const int reserve = std::max(1, options.cull_reserve) * n;
      GALA_ASSIGN_OR_RETURN(geometry::Points3f pts, sample_link(link, n + reserve, seed, key, which));
      c->link_points_.middleRows(at, n) = pts.topRows(n);
      c->cand_offset_.push_back(int(c->candidates_.rows()));
      c->candidates_.conservativeResize(c->candidates_.rows() + pts.rows(), 3);
      c->candidates_.bottomRows(pts.rows()) = pts;
    } else {
      GALA_ASSIGN_OR_RETURN(geometry::Points3f pts, sample_link(link, n, seed, key, which));
      c->link_points_.middleRows(at, n) = pts;
    }
    for (int i = 0; i < n; ++i) c->part_ids_[at + i] = uint8_t(p);
  }
  if (options.cull_buried) {
    c->cand_offset_.push_back(int(c->candidates_.rows()));
    GALA_ASSIGN_OR_RETURN(c->culler_, BuriedPointCuller::create(model, c->part_link_));
  }
  if (options.mode == CloudMode::kFarthestPoint) {
    const int pool = std::max(1, options.fps_oversample) * num_points;
    GALA_ASSIGN_OR_RETURN(const std::vector<int> alloc, geometry::allocate_by_weight(areas, pool));
    c->pool_points_.resize(pool, 3);
    c->pool_parts_.resize(pool);
    c->pool_offset_.assign(parts + 1, 0);
    for (int p = 0; p < parts; ++p) {
      const int at = c->pool_offset_[p];
      c->pool_offset_[p + 1] = at + alloc[p];
      const std::string key = embodiment_name + "/" + c->part_names_[p] + "/fps-pool";
      GALA_ASSIGN_OR_RETURN(geometry::Points3f pts,
                            sample_link(model.link(c->part_link_[p]), alloc[p], seed, key, which));
      c->pool_points_.middleRows(at, alloc[p]) = pts;
      for (int i = 0; i < alloc[p]; ++i) c->pool_parts_[at + i] = uint8_t(p);
    }
  }
  return std::shared_ptr<const EndEffectorCloud>(std::move(c));
}

void EndEffectorCloud::part_transforms(const Workspace& ws, std::vector<Eigen::Isometry3f>* out) const {
  const Eigen::Isometry3d T_common_model = (ws.T_model_link[root_link_] * T_root_common_).inverse();
  out->resize(part_link_.size());
  for (size_t p = 0; p < part_link_.size(); ++p)
    (*out)[p] = (T_common_model * ws.T_model_link[part_link_[p]]).cast<float>();
}

void EndEffectorCloud::pose(const Workspace& ws, Scratch& s, float* xyz, uint8_t* parts) const {
  part_transforms(ws, &s.T_common_link);
  if (options_.mode == CloudMode::kFarthestPoint) {
    pose_fps(s, xyz, parts);
  } else if (culler_) {
    pose_culled(s, xyz, parts);
  } else {
    pose_sample_once(s, xyz, parts);
  }
}

void EndEffectorCloud::pose_sample_once(Scratch& s, float* xyz, uint8_t* parts) const {
  const float* in = link_points_.data();
  for (int p = 0; p < num_parts(); ++p)
    geometry::transform_points(s.T_common_link[p], in + 3 * offset_[p], xyz + 3 * offset_[p], allocation_[p]);
  if (parts) std::copy(part_ids_.begin(), part_ids_.end(), parts);
}

void EndEffectorCloud::pose_fps(Scratch& s, float* xyz, uint8_t* parts) const {
  s.pool.resize(pool_points_.rows(), 3);
  for (int p = 0; p < num_parts(); ++p)
    geometry::transform_points(s.T_common_link[p], pool_points_.data() + 3 * pool_offset_[p],
                               s.pool.data() + 3 * pool_offset_[p], pool_offset_[p + 1] - pool_offset_[p]);
  // start from the pool's first point: deterministic, independent of the frame
  const std::vector<int32_t> keep = geometry::farthest_point_sampling(s.pool, num_points_, 0);
  for (int i = 0; i < num_points_; ++i) {
    const int k = keep[std::min<size_t>(i, keep.size() - 1)];
    xyz[3 * i] = s.pool(k, 0);
    xyz[3 * i + 1] = s.pool(k, 1);
    xyz[3 * i + 2] = s.pool(k, 2);
    if (parts) parts[i] = pool_parts_[k];
  }
}

void EndEffectorCloud::pose_culled(Scratch& s, float* xyz, uint8_t* parts) const {
  if (!s.cull_frame) s.cull_frame = std::make_shared<BuriedPointCuller::Frame>();
  auto& frame = *static_cast<BuriedPointCuller::Frame*>(s.cull_frame.get());
  culler_->prepare(s.T_common_link, &frame);
  // a buried sample keeps its slot but takes the next reserve of its link that is not
  // buried (reserves are tested only when needed); if none is left it stays
  for (int p = 0; p < num_parts(); ++p) {
    const int n = allocation_[p], c0 = cand_offset_[p], c1 = cand_offset_[p + 1];
    const Eigen::Isometry3f& T = s.T_common_link[p];
    int next_reserve = c0 + n;
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3f x = T * candidates_.row(c0 + i).transpose();
      if (culler_->is_buried(p, x, frame)) {
        while (next_reserve < c1) {
          const Eigen::Vector3f r = T * candidates_.row(next_reserve++).transpose();
          if (!culler_->is_buried(p, r, frame)) {
            x = r;
            break;
          }
        }
      }
      const int out = offset_[p] + i;
      xyz[3 * out] = x.x();
      xyz[3 * out + 1] = x.y();
      xyz[3 * out + 2] = x.z();
    }
  }
  if (parts) std::copy(part_ids_.begin(), part_ids_.end(), parts);
}

}  // namespace gala::embodiment
