// Point clouds → per-frame JPEG images: camera choice (recorded or virtual), pinhole
// projection, z-buffered splats, OpenCV JPEG encoding.
#include "io/camera_render.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <fmt/format.h>

#include "render/palette.h"

#include "geometry/transform.h"

namespace gala::io {

namespace {

constexpr int kMaxImageSide = 4096;
constexpr int kMaxRadius = 16;
constexpr double kMinWristDepthM = 0.05;  // recorded camera: wrists at least this far in front
constexpr double kNearM = 0.01;           // points closer than this to the camera are dropped
constexpr double kFitFraction = 0.85;     // virtual camera: content within this part of the half-image
constexpr double kMinFitDepthM = 0.05;    // virtual camera: every point at least this far in front
constexpr double kMinVirtualDistanceM = 0.1;
constexpr double kVirtualElevationRad = 30.0 * std::numbers::pi / 180.0;  // world view: 30° below horizontal

using Mat4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;

Status bad_option(const std::string& field, const std::string& what) {
  return invalid_argument(what, {.field = field});
}

// the world-frame virtual camera's rotation R_ref_camera: optical axis toward −x and down,
// image down (camera +y) the part of −z_ref orthogonal to it, image right = +y_ref
Eigen::Matrix3d world_view_rotation() {
  const Eigen::Vector3d forward(-std::cos(kVirtualElevationRad), 0, -std::sin(kVirtualElevationRad));
  const Eigen::Vector3d up_hint = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d down = -(up_hint - up_hint.dot(forward) * forward).normalized();
  Eigen::Matrix3d R;
  R.col(0) = down.cross(forward);  // camera +x = y × z
  R.col(1) = down;
  R.col(2) = forward;
  return R;
}

// true when every valid wrist origin lies in front of the recorded camera and inside the image
bool wrists_seen_by_recorded_camera(const shard::Episode& e, const shard::CameraIntrinsics& k, int width, int height) {
  for (int f = 0; f < e.num_frames(); ++f) {
    for (const Side side : kSides) {
      if (!e.is_valid(f, side)) continue;
      const Eigen::Vector3d p = geometry::pose_translation(e.pose_at(f, side));
      const double x = p.x(), y = p.y(), z = p.z();
      if (!(z >= kMinWristDepthM)) return false;  // also false for NaN
      const double u = k.fx * x / z + k.cx, v = k.fy * y / z + k.cy;
      if (!(u >= -0.5 && u <= width - 0.5 && v >= -0.5 && v <= height - 0.5)) return false;
    }
  }
  return true;
}

// calls fn(p_ref) for every finite valid point of the episode, in frame, side, point order
template <typename Fn>
void for_each_valid_point(const shard::Episode& e, Fn&& fn) {
  for (int f = 0; f < e.num_frames(); ++f) {
    for (const Side side : kSides) {
      if (!e.is_valid(f, side)) continue;
      const Mat4 T = geometry::load_pose_matrix(e.pose_at(f, side));
      const std::span<const float> p = e.points_at(f, side);
      for (int i = 0; i < e.num_points; ++i) {
        const Eigen::Vector3d q =
            T.topLeftCorner<3, 3>() * Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]) + T.topRightCorner<3, 1>();
        if (q.allFinite()) fn(q);
      }
    }
  }
}

}  // namespace

Status check_render_options(const RenderOptions& o) {
  if (o.camera.empty()) return bad_option("camera", "camera name is empty");
  if (o.camera.find('/') != std::string::npos)
    return bad_option("camera", "camera name '" + o.camera + "' contains '/'");
  if (o.width < 1 || o.width > kMaxImageSide)
    return bad_option("width", fmt::format("image width {} is not in 1..{}", o.width, kMaxImageSide));
  if (o.height < 1 || o.height > kMaxImageSide)
    return bad_option("height", fmt::format("image height {} is not in 1..{}", o.height, kMaxImageSide));
  if (!(o.fov_deg > 0 && o.fov_deg < 170))
    return bad_option("fov_deg", fmt::format("field of view {} degrees is not in (0, 170)", o.fov_deg));
  if (!(o.virtual_fov_deg > 0 && o.virtual_fov_deg < 170))
    return bad_option("virtual_fov_deg",
                      fmt::format("virtual field of view {} degrees is not in (0, 170)", o.virtual_fov_deg));
  if (o.jpeg_quality < 1 || o.jpeg_quality > 100)
    return bad_option("jpeg_quality", fmt::format("JPEG quality {} is not in 1..100", o.jpeg_quality));
  if (o.point_radius_px < 0 || o.point_radius_px > kMaxRadius)
    return bad_option("point_radius_px",
                      fmt::format("point radius {} pixels is not in 0..{}", o.point_radius_px, kMaxRadius));
  return Status::ok();
}

shard::CameraIntrinsics pinhole_intrinsics(int width, int height, double fov_deg) {
  const double f = 0.5 * width / std::tan(0.5 * fov_deg * std::numbers::pi / 180.0);
  return {f, f, 0.5 * (width - 1), 0.5 * (height - 1)};
}

std::array<uint8_t, 3> render_colour_rgb(Side side, int part) { return render::side_part_colour(side, part); }

Result<RenderCamera> choose_render_camera(const shard::Episode& e, const RenderOptions& o) {
  GALA_RETURN_IF_ERROR(check_render_options(o));
  GALA_RETURN_IF_ERROR(e.check_shapes());
  RenderCamera cam;
  cam.width = o.width;
  cam.height = o.height;
  cam.intrinsics = pinhole_intrinsics(o.width, o.height, o.fov_deg);
  Mat4 T_ref_camera = Mat4::Identity();
  if (e.pose_frame == "camera" && wrists_seen_by_recorded_camera(e, cam.intrinsics, o.width, o.height)) {
    cam.virtual_view = false;
  } else {
    cam.virtual_view = true;
    cam.intrinsics = pinhole_intrinsics(o.width, o.height, o.virtual_fov_deg);
    const Eigen::Matrix3d R = e.pose_frame == "camera" ? Eigen::Matrix3d::Identity() : world_view_rotation();
    // target: centre of the box of every valid point (origin when there is none)
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    bool any = false;
    for_each_valid_point(e, [&](const Eigen::Vector3d& p) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      any = true;
    });
    const Eigen::Vector3d target = any ? Eigen::Vector3d(0.5 * (lo + hi)) : Eigen::Vector3d::Zero();
    // distance: with q = R^T (p - target), a point projects inside the central fraction when
    // |q.x| <= a_x (d + q.z) and |q.y| <= a_y (d + q.z)
    const double a_x = kFitFraction * (0.5 * (o.width - 1) + 0.5) / cam.intrinsics.fx;
    const double a_y = kFitFraction * (0.5 * (o.height - 1) + 0.5) / cam.intrinsics.fy;
    double d = kMinVirtualDistanceM;
    for_each_valid_point(e, [&](const Eigen::Vector3d& p) {
      const Eigen::Vector3d q = R.transpose() * (p - target);
      d = std::max({d, kMinFitDepthM - q.z(), std::abs(q.x()) / a_x - q.z(), std::abs(q.y()) / a_y - q.z()});
    });
    T_ref_camera.topLeftCorner<3, 3>() = R;
    T_ref_camera.topRightCorner<3, 1>() = target - d * R.col(2);
  }
  geometry::store_pose(Eigen::Matrix4d(T_ref_camera), cam.T_ref_camera);
  return cam;
}

Result<std::string> render_frame_jpeg(const shard::Episode& e, const RenderCamera& cam, int frame,
                                      const RenderOptions& o) {
  GALA_RETURN_IF_ERROR(check_render_options(o));
  if (frame < 0 || frame >= e.num_frames())
    return invalid_argument(fmt::format("frame {} is not in 0..{}", frame, e.num_frames() - 1),
                            {.episode = e.id, .frame = frame});
  if (cam.width != o.width || cam.height != o.height)
    return invalid_argument(
        fmt::format("camera is {}x{}, options ask for {}x{}", cam.width, cam.height, o.width, o.height),
        {.episode = e.id, .field = "width"});
  const int w = o.width, h = o.height, r = o.point_radius_px;
  const auto& k = cam.intrinsics;
  const auto& bg = o.background_rgb;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(bg[2], bg[1], bg[0]));  // BGR
  std::vector<double> depth(size_t(w) * size_t(h), std::numeric_limits<double>::infinity());
  const Mat4 T_camera_ref = Mat4(geometry::load_pose_matrix(cam.T_ref_camera)).inverse();
  for (const Side side : kSides) {
    if (!e.is_valid(frame, side)) continue;
    const Mat4 T = T_camera_ref * Mat4(geometry::load_pose_matrix(e.pose_at(frame, side)));  // T_camera_wrist
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T.topRightCorner<3, 1>();
    const std::span<const float> p = e.points_at(frame, side);
    const std::span<const uint8_t> part = e.part_ids_at(frame, side);
    for (int i = 0; i < e.num_points; ++i) {
      const Eigen::Vector3d q = R * Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]) + t;
      if (!(q.z() >= kNearM) || !q.allFinite()) continue;
      const double u = k.fx * q.x() / q.z() + k.cx, v = k.fy * q.y() / q.z() + k.cy;
      if (!(std::abs(u) < 1e6 && std::abs(v) < 1e6)) continue;
      const int pu = int(std::floor(u + 0.5)), pv = int(std::floor(v + 0.5));
      const auto c = render_colour_rgb(side, part[i]);
      for (int dv = -r; dv <= r; ++dv) {
        const int y = pv + dv;
        if (y < 0 || y >= h) continue;
        for (int du = -r; du <= r; ++du) {
          const int x = pu + du;
          if (x < 0 || x >= w || du * du + dv * dv > r * r + r) continue;
          double& z = depth[size_t(y) * size_t(w) + size_t(x)];
          if (!(q.z() < z)) continue;  // nearest wins; ties keep the earlier point
          z = q.z();
          img.at<cv::Vec3b>(y, x) = cv::Vec3b(c[2], c[1], c[0]);
        }
      }
    }
  }
  std::vector<uchar> buf;
  if (!cv::imencode(".jpg", img, buf, {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality}))
    return internal_error("JPEG encoding failed", {.episode = e.id, .frame = frame});
  return std::string(reinterpret_cast<const char*>(buf.data()), buf.size());
}

Status add_rendered_camera(shard::Episode* e, const RenderOptions& o) {
  if (e == nullptr) return invalid_argument("no episode to render", {.field = "episode"});
  GALA_ASSIGN_OR_RETURN(const RenderCamera cam, choose_render_camera(*e, o));
  shard::CameraStream stream;
  stream.name = o.camera;
  stream.width = cam.width;
  stream.height = cam.height;
  stream.intrinsics = cam.intrinsics;
  stream.jpeg.reserve(size_t(e->num_frames()));
  for (int f = 0; f < e->num_frames(); ++f) {
    GALA_ASSIGN_OR_RETURN(std::string jpg, render_frame_jpeg(*e, cam, f, o));
    stream.jpeg.push_back(std::move(jpg));
  }
  auto same = std::find_if(e->cameras.begin(), e->cameras.end(), [&](const auto& c) { return c.name == o.camera; });
  if (same != e->cameras.end())
    *same = std::move(stream);
  else
    e->cameras.push_back(std::move(stream));
  if (!e->attributes.is_object()) e->attributes = nlohmann::json::object();
  auto& rendered = e->attributes["rendered_cameras"];
  if (!rendered.is_object()) rendered = nlohmann::json::object();
  rendered[o.camera] = {{"view", cam.virtual_view ? "virtual" : "recorded"},
                        {"T_ref_camera", std::vector<double>(cam.T_ref_camera.begin(), cam.T_ref_camera.end())}};
  return Status::ok();
}

}  // namespace gala::io
