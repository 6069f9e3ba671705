// Embree ray-parity culling: a point is buried when a ray from it crosses another
// link's closed surface an odd number of times. Each link is its own scene in its own
// frame, so nothing is rebuilt per frame; a bounds test in the link frame skips most rays.
#include "embodiment/buried_cull.h"

#include <embree3/rtcore.h>

#include <limits>

namespace gala::embodiment {

struct BuriedPointCuller::Impl {
  RTCDevice device = nullptr;
  std::vector<RTCScene> part_scene;           // nullptr for parts without a closed surface
  std::vector<Eigen::AlignedBox3f> part_box;  // link-frame bounds of each closed part
  ~Impl() {
    for (RTCScene s : part_scene)
      if (s) rtcReleaseScene(s);
    if (device) rtcReleaseDevice(device);
  }
};

BuriedPointCuller::~BuriedPointCuller() = default;

Result<std::unique_ptr<BuriedPointCuller>> BuriedPointCuller::create(const KinematicModel& model,
                                                                     const std::vector<int>& part_link) {
  std::unique_ptr<BuriedPointCuller> c(new BuriedPointCuller());
  c->impl_ = std::make_unique<Impl>();
  c->impl_->device = rtcNewDevice("threads=1");
  if (!c->impl_->device) return unsupported("Embree could not create a device");
  for (int link : part_link) {
    const LinkInfo& info = model.link(link);
    if (!info.closed || info.surface.empty()) {
      c->impl_->part_scene.push_back(nullptr);
      c->impl_->part_box.emplace_back();  // empty
      continue;
    }
    RTCScene scene = rtcNewScene(c->impl_->device);
    RTCGeometry geom = rtcNewGeometry(c->impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), info.surface.num_vertices()));
    for (int i = 0; i < info.surface.num_vertices(); ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + k] = float(info.surface.vertices(i, k));
    auto* f = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                             3 * sizeof(unsigned), info.surface.num_faces()));
    for (int i = 0; i < info.surface.num_faces(); ++i)
      for (int k = 0; k < 3; ++k) f[3 * i + k] = unsigned(info.surface.faces(i, k));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
    c->impl_->part_scene.push_back(scene);
    c->impl_->part_box.resize(c->impl_->part_scene.size());
    Eigen::AlignedBox3f box;
    for (int i = 0; i < info.surface.num_vertices(); ++i)
      box.extend(info.surface.vertices.row(i).transpose().cast<float>());
    c->impl_->part_box.back() = box;
  }
  return c;
}

void BuriedPointCuller::prepare(const std::vector<Eigen::Isometry3f>& T_common_link, Frame* frame) const {
  const int parts = int(impl_->part_scene.size());
  frame->T_link_common.resize(parts);
  frame->box_common.resize(parts);
  for (int q = 0; q < parts; ++q) {
    frame->T_link_common[q] = T_common_link[q].inverse();
    Eigen::AlignedBox3f posed;  // empty unless q is a closed part
    const Eigen::AlignedBox3f& b = impl_->part_box[q];
    if (impl_->part_scene[q] && !b.isEmpty()) {
      for (int corner = 0; corner < 8; ++corner)
        posed.extend(T_common_link[q] * b.corner(static_cast<Eigen::AlignedBox3f::CornerType>(corner)));
    }
    frame->box_common[q] = posed;
  }
}

bool BuriedPointCuller::is_buried(int part, const Eigen::Vector3f& x, const Frame& frame) const {
  const int parts = int(impl_->part_scene.size());
  RTCIntersectContext context;
  for (int q = 0; q < parts; ++q) {
    if (q == part || frame.box_common[q].isEmpty() || !frame.box_common[q].contains(x)) continue;
    // the point in q's link frame; outside q's own bounds it cannot be inside q
    const Eigen::Vector3f y = frame.T_link_common[q] * x;
    if (!impl_->part_box[q].contains(y)) continue;
    // parity of crossings along a fixed, slightly skewed ray (avoids running along edges)
    int crossings = 0;
    float tnear = 0.0f;
    for (int hits = 0; hits < 64; ++hits) {
      rtcInitIntersectContext(&context);
      RTCRayHit rh;
      rh.ray.org_x = y.x();
      rh.ray.org_y = y.y();
      rh.ray.org_z = y.z();
      rh.ray.dir_x = 0.5773f;
      rh.ray.dir_y = 0.5774f;
      rh.ray.dir_z = 0.5772f;
      rh.ray.tnear = tnear;
      rh.ray.tfar = std::numeric_limits<float>::infinity();
      rh.ray.mask = 0xffffffffu;
      rh.ray.flags = 0;
      rh.ray.time = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(impl_->part_scene[q], &context, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) break;
      ++crossings;
      tnear = rh.ray.tfar + 1e-6f;
    }
    if (crossings % 2 == 1) return true;
  }
  return false;
}

}  // namespace gala::embodiment
