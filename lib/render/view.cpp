// Views, viewports, point splats (painter's order by depth, cv::circle discs), axes and
// scale bars.
#include "render/view.h"

#include <Eigen/Geometry>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

namespace gala::render {

ViewAxes view_from_angles(double azimuth_deg, double elevation_deg) {
  const double az = azimuth_deg * std::numbers::pi / 180, el = elevation_deg * std::numbers::pi / 180;
  ViewAxes v;
  v.toward = Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  v.right = Eigen::Vector3d(-std::sin(az), std::cos(az), 0);
  v.up = v.toward.cross(v.right);
  // exact named views (no 1e-17 residues), so pictures do not depend on rounding
  for (Eigen::Vector3d* a : {&v.toward, &v.right, &v.up})
    for (int k = 0; k < 3; ++k)
      if (std::abs((*a)[k]) < 1e-12) (*a)[k] = 0;
  return v;
}

Result<ViewAxes> named_view(std::string_view name) {
  if (name == "top") return view_from_angles(-90, 90);
  if (name == "side") return view_from_angles(-90, 0);
  if (name == "front") return view_from_angles(0, 0);
  if (name == "oblique") return view_from_angles(-60, 25);
  return invalid_argument(fmt::format("unknown view '{}' (top, side, front or oblique)", name),
                          ErrorContext{.field = "view"});
}

Eigen::Vector2d Viewport::project(const Eigen::Vector3d& p) const {
  const double cx = panel.x + 0.5 * (panel.width - 1), cy = panel.y + 0.5 * (panel.height - 1);
  const Eigen::Vector3d d = p - center;
  return {cx + px_per_m * d.dot(axes.right), cy - px_per_m * d.dot(axes.up)};
}

Viewport fit_viewport(const Rect& panel, const ViewAxes& axes, std::span<const Eigen::Vector3d> points, int margin_px,
                      double min_half_extent_m) {
  Viewport v;
  v.panel = panel;
  v.axes = axes;
  if (points.empty()) {
    v.px_per_m = (0.5 * (std::min(panel.width, panel.height) - 1) - margin_px) / min_half_extent_m;
    return v;
  }
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) {
    const double r = p.dot(axes.right), u = p.dot(axes.up);
    lo[0] = std::min(lo[0], r), hi[0] = std::max(hi[0], r);
    lo[1] = std::min(lo[1], u), hi[1] = std::max(hi[1], u);
    mean += p;
  }
  mean /= double(points.size());
  // centre: the box's middle across the image, the mean along the line of sight
  v.center = 0.5 * (lo[0] + hi[0]) * axes.right + 0.5 * (lo[1] + hi[1]) * axes.up + mean.dot(axes.toward) * axes.toward;
  const double half_w = std::max(0.5 * (hi[0] - lo[0]), min_half_extent_m);
  const double half_h = std::max(0.5 * (hi[1] - lo[1]), min_half_extent_m);
  v.px_per_m = std::min((0.5 * (panel.width - 1) - margin_px) / half_w, (0.5 * (panel.height - 1) - margin_px) / half_h);
  v.px_per_m = std::max(v.px_per_m, 1e-6);
  return v;
}

double round_length(double at_most) {
  double bar = std::pow(10.0, std::floor(std::log10(at_most)));
  for (double m : {5.0, 2.0, 1.0})
    if (bar * m <= at_most * (1 + 1e-9)) return bar * m;
  return bar;
}

std::string length_label(double m) {
  if (m < 0.01 - 1e-12) return fmt::format("{:g} mm", m * 1000);
  if (m < 1 - 1e-12) return fmt::format("{:g} cm", m * 100);
  return fmt::format("{:g} m", m);
}

void draw_points(Image* image, const Viewport& view, std::span<const float> xyz, std::span<const Rgb> colours,
                 const PointStyle& style) {
  const size_t n = std::min(xyz.size() / 3, colours.size());
  if (n == 0) return;
  std::vector<double> depth(n);
  double dmin = std::numeric_limits<double>::infinity(), dmax = -dmin;
  for (size_t i = 0; i < n; ++i) {
    depth[i] = view.depth(Eigen::Vector3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]));
    dmin = std::min(dmin, depth[i]);
    dmax = std::max(dmax, depth[i]);
  }
  const double drange = dmax - dmin;
  // painter's order: farthest first, so the nearest point of a pixel is drawn last
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return depth[a] < depth[b]; });
  Canvas canvas(image, view.panel);
  for (const size_t i : order) {
    const Eigen::Vector2d px = view.project(Eigen::Vector3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]));
    Rgb c = colours[i];
    if (style.shade_by_depth) {
      const double shade = drange > 1e-12 ? 0.6 + 0.4 * (depth[i] - dmin) / drange : 1.0;
      c = {uint8_t(c[0] * shade), uint8_t(c[1] * shade), uint8_t(c[2] * shade)};
    }
    canvas.circle(px, std::max(0, style.radius_px), c, -1);
  }
}

Rgb axis_colour(int axis) {
  static constexpr Rgb kAxis[3] = {{220, 0, 0}, {0, 160, 0}, {0, 0, 230}};
  return kAxis[std::clamp(axis, 0, 2)];
}

void draw_axes(Image* image, const Viewport& view, const Eigen::Vector3d& origin, const Eigen::Matrix3d& axes,
               double label_height_px) {
  static constexpr const char* kName[3] = {"x", "y", "z"};
  Canvas canvas(image, view.panel);
  const Eigen::Vector2d o = view.project(origin);
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d e = axes.col(a);
    const Eigen::Vector2d tip = view.project(origin + e);
    const double len_px = e.norm() * view.px_per_m;
    const Rgb c = axis_colour(a);
    if ((tip - o).norm() < 0.3 * len_px) {  // nearly along the line of sight
      canvas.circle(o, 6, c, 2);
      if (e.dot(view.axes.toward) > 0) {
        canvas.fill(int(std::lround(o.x())) - 1, int(std::lround(o.y())) - 1, int(std::lround(o.x())) + 2,
                    int(std::lround(o.y())) + 2, c);
      } else {
        canvas.line(o + Eigen::Vector2d(-4, -4), o + Eigen::Vector2d(4, 4), c, 2);
        canvas.line(o + Eigen::Vector2d(-4, 4), o + Eigen::Vector2d(4, -4), c, 2);
      }
      canvas.text(int(o.x()) + 8, int(o.y()) + 4, kName[a], c, label_height_px);
      continue;
    }
    canvas.arrow(o, tip, c, 2, 8);
    const Eigen::Vector2d label = tip + 7 * (tip - o).normalized();
    canvas.text(int(label.x()) - 3, int(label.y()) - int(label_height_px / 2), kName[a], c, label_height_px);
  }
}

void draw_scale_bar(Image* image, const Viewport& view, double length_m, Rgb ink, double label_height_px,
                    const std::string& label) {
  Canvas canvas(image, view.panel);
  const int bar_px = int(std::lround(length_m * view.px_per_m));
  const double x0 = view.panel.x + 10, by = view.panel.y + view.panel.height - 12;
  canvas.line({x0, by}, {x0 + bar_px, by}, ink, 2);
  canvas.line({x0, by - 4}, {x0, by + 4}, ink, 2);
  canvas.line({x0 + bar_px, by - 4}, {x0 + bar_px, by + 4}, ink, 2);
  canvas.text(int(x0) + bar_px + 6, int(by - label_height_px / 2), label.empty() ? length_label(length_m) : label, ink,
              label_height_px);
}

}  // namespace gala::render
