// Embree ray-parity culling: a point is buried when a ray from it crosses another
// link's closed surface an odd number of times.
#include "embodiment/buried_cull.h"

#include <embree3/rtcore.h>

#include <bitset>
#include <limits>

namespace gala::embodiment {

struct BuriedPointCuller::Impl {
  RTCDevice device = nullptr;
  std::vector<RTCScene> part_scene;  // nullptr for parts without a closed surface
  ~Impl() {
    for (RTCScene s : part_scene)
      if (s) rtcReleaseScene(s);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {
struct ThreadScene {
  RTCScene top = nullptr;
  std::vector<RTCGeometry> instance;  // per part (nullptr when not closed)
  ~ThreadScene() {
    for (RTCGeometry g : instance)
      if (g) rtcReleaseGeometry(g);
    if (top) rtcReleaseScene(top);
  }
};
}  // namespace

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
  }
  return c;
}

void BuriedPointCuller::mark_buried(const std::vector<Eigen::Isometry3f>& T_common_link,
                                    const geometry::Points3f& points, const std::vector<int>& offset,
                                    std::shared_ptr<void>* state, std::vector<uint8_t>* buried) const {
  const int parts = int(impl_->part_scene.size());
  if (!*state) {
    auto ts = std::make_shared<ThreadScene>();
    ts->top = rtcNewScene(impl_->device);
    ts->instance.assign(parts, nullptr);
    for (int p = 0; p < parts; ++p) {
      if (!impl_->part_scene[p]) continue;
      RTCGeometry inst = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_INSTANCE);
      rtcSetGeometryInstancedScene(inst, impl_->part_scene[p]);
      rtcAttachGeometryByID(ts->top, inst, unsigned(p));
      ts->instance[p] = inst;
    }
    *state = ts;
  }
  auto* ts = static_cast<ThreadScene*>(state->get());
  for (int p = 0; p < parts; ++p) {
    if (!ts->instance[p]) continue;
    const Eigen::Matrix<float, 3, 4> M = T_common_link[p].affine();  // column-major 3×4
    rtcSetGeometryTransform(ts->instance[p], 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, M.data());
    rtcCommitGeometry(ts->instance[p]);
  }
  rtcCommitScene(ts->top);

  buried->assign(points.rows(), 0);
  RTCIntersectContext context;
  for (int p = 0; p < parts; ++p) {
    for (int k = offset[p]; k < offset[p + 1]; ++k) {
      std::bitset<256> parity;
      float tnear = 0.0f;
      // a fixed, slightly skewed direction avoids rays running along mesh edges
      for (int hits = 0; hits < 64; ++hits) {
        rtcInitIntersectContext(&context);
        RTCRayHit rh;
        rh.ray.org_x = points(k, 0);
        rh.ray.org_y = points(k, 1);
        rh.ray.org_z = points(k, 2);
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
        rtcIntersect1(ts->top, &context, &rh);
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) break;
        const unsigned hit_part = rh.hit.instID[0];
        if (hit_part != unsigned(p) && hit_part < 256) parity.flip(hit_part);
        tnear = rh.ray.tfar + 1e-6f;
      }
      (*buried)[k] = parity.any() ? 1 : 0;
    }
  }
}

}  // namespace gala::embodiment
