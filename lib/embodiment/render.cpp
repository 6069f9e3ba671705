// The pictures behind gala-embodiment --render: one layout (centre and scale) shared by
// a side's poses, three orthographic panels drawn with gala::render, a legend of parts.
#include "embodiment/render.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <system_error>

#include "core/file.h"
#include "render/canvas.h"

namespace gala::embodiment {
namespace {

using render::Rgb;

render::ViewAxes view_axes(View v) {
  switch (v) {
    case View::kTop:
      return {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()};
    case View::kSide:
      return {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitY()};
    case View::kFront:
      return {Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX()};
  }
  return {};
}

const char* view_label(View v) {
  switch (v) {
    case View::kTop:
      return "top, from +z: x right, y up";
    case View::kSide:
      return "side, from -y: x right, z up";
    case View::kFront:
      return "front, from +x: y right, z up";
  }
  return "?";
}

constexpr View kViews[3] = {View::kTop, View::kSide, View::kFront};
constexpr int kMarginPx = 32;

}  // namespace

const char* to_string(View view) {
  switch (view) {
    case View::kTop:
      return "top";
    case View::kSide:
      return "side";
    case View::kFront:
      return "front";
  }
  return "?";
}

render::Viewport RenderLayout::viewport(View view) const {
  render::Viewport v;
  v.panel = {int(view) * options.panel_px, options.title_px, options.panel_px, options.panel_px};
  v.axes = view_axes(view);
  v.center = center;
  v.px_per_m = px_per_m;
  return v;
}

Result<RenderLayout> fit_layout(const std::vector<const PosedCloud*>& clouds, const RenderOptions& options) {
  if (options.panel_px < 64 || options.panel_px > 4096)
    return invalid_argument(fmt::format("panel size {} px outside 64-4096", options.panel_px),
                            ErrorContext{.field = "panel_px"});
  RenderLayout layout;
  layout.options = options;
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // the origin is always shown
  for (const PosedCloud* c : clouds)
    for (const auto& p : c->points) {
      lo = lo.cwiseMin(p.cast<double>());
      hi = hi.cwiseMax(p.cast<double>());
    }
  layout.center = 0.5 * (lo + hi);
  const double half = std::max(0.5 * (hi - lo).maxCoeff(), 1e-3);  // every view shows two of the axes
  layout.px_per_m = (0.5 * options.panel_px - kMarginPx) / half;
  layout.scale_bar_m = render::round_length(0.25 * options.panel_px / layout.px_per_m);
  return layout;
}

Image render_cloud(const PosedCloud& cloud, const std::vector<std::string>& part_names, const RenderLayout& layout,
                   const std::string& title) {
  const RenderOptions& o = layout.options;
  Image img(layout.width(), layout.height(), o.background);
  render::Canvas canvas(&img);
  const Rgb kInk = {30, 30, 30}, kFrame = {180, 180, 180};

  canvas.text(6, (o.title_px - 9) / 2, title, kInk);
  canvas.line({0, double(o.title_px - 1)}, {double(img.width - 1), double(o.title_px - 1)}, kFrame);

  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float));
  const std::span<const float> xyz(reinterpret_cast<const float*>(cloud.points.data()), cloud.points.size() * 3);
  std::vector<Rgb> colours(cloud.points.size());
  for (size_t i = 0; i < colours.size(); ++i) colours[i] = part_colour(cloud.parts[i]);
  for (const View view : kViews) {
    const render::Viewport vp = layout.viewport(view);
    // points shaded by depth (nearer brighter), then the common frame's axes over them
    render::draw_points(&img, vp, xyz, colours, {.radius_px = o.point_radius_px, .shade_by_depth = true});
    render::draw_axes(&img, vp, Eigen::Vector3d::Zero(), layout.scale_bar_m * Eigen::Matrix3d::Identity());
    render::Canvas panel(&img, vp.panel);
    panel.text(vp.panel.x + 6, vp.panel.y + 6, view_label(view), kInk);
    render::draw_scale_bar(&img, vp, layout.scale_bar_m, kInk);
    const double x1 = vp.panel.x + vp.panel.width - 1;
    canvas.line({x1, double(vp.panel.y)}, {x1, double(img.height - 1)}, kFrame);
  }

  // legend: part id, colour, link; then the axes' colours and length
  const int lx = 3 * o.panel_px + 8;
  int ly = o.title_px + 8;
  canvas.text(lx, ly, "parts (id link):", kInk);
  ly += 14;
  const int max_rows = std::max(0, (img.height - ly - 44) / 12);
  for (size_t p = 0; p < part_names.size(); ++p) {
    if (int(p) >= max_rows && p + 1 < part_names.size()) {
      canvas.text(lx, ly, fmt::format("... {} more", part_names.size() - p), kInk);
      ly += 12;
      break;
    }
    canvas.fill(lx, ly, lx + 9, ly + 9, part_colour(int(p)));
    canvas.text(lx + 14, ly, fmt::format("{} {}", p, part_names[p]), kInk);
    ly += 12;
  }
  ly = img.height - 34;
  int tx = canvas.text(lx, ly, "axes: ", kInk);
  for (int a = 0; a < 3; ++a) tx = canvas.text(tx, ly, std::string(1, char('x' + a)) + " ", render::axis_colour(a));
  canvas.text(lx, ly + 14, "axis length " + render::length_label(layout.scale_bar_m), kInk);
  return img;
}

Result<std::vector<RenderedFile>> render_embodiment(const Embodiment& e, const std::filesystem::path& dir,
                                                    const RenderOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return io_error("cannot create the folder: " + ec.message(), ErrorContext{.path = dir.string()});
  std::vector<RenderedFile> out;
  const ReferencePose poses[3] = {ReferencePose::kZero, ReferencePose::kMid, ReferencePose::kLimit};
  for (Side s : {Side::kLeft, Side::kRight}) {
    if (!e.has_side(s)) continue;
    std::vector<PosedCloud> clouds;
    for (ReferencePose p : poses) {
      GALA_ASSIGN_OR_RETURN(PosedCloud c, posed_cloud(e, s, reference_pose(e, p)));
      clouds.push_back(std::move(c));
    }
    GALA_ASSIGN_OR_RETURN(const RenderLayout layout, fit_layout({&clouds[0], &clouds[1], &clouds[2]}, options));
    for (int k = 0; k < 3; ++k) {
      const std::string title =
          fmt::format("{} {} side, {} pose (common frame, orthographic)", e.name(), to_string(s), to_string(poses[k]));
      const Image img = render_cloud(clouds[k], e.cloud(s).part_names(), layout, title);
      const auto path = dir / fmt::format("{}-{}-{}.png", e.name(), to_string(s), to_string(poses[k]));
      GALA_RETURN_IF_ERROR(render::write_png(path, img));
      out.push_back({path, s, poses[k], layout});
    }
  }
  return out;
}

}  // namespace gala::embodiment
