// Episode pictures: the fitted scale of an episode, frame pictures drawn with
// gala::render, and their arrangement into sheets, videos and grids.
#include "preview/episode_pictures.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "geometry/transform.h"
#include "render/canvas.h"
#include "render/palette.h"
#include "render/video.h"

namespace gala::preview {
namespace {

using render::Rgb;
constexpr Rgb kWhite = {255, 255, 255}, kInk = {30, 30, 30}, kBorder = {190, 190, 190};
constexpr Rgb kInvalidFill = {236, 236, 236}, kInvalidInk = {200, 0, 0};
constexpr int kTitlePx = 24, kCaptionPx = 16;

// the camera's own view of its frame (OpenCV axes: +x right, +y down, +z forward)
render::ViewAxes camera_view() {
  return {Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ()};
}

Eigen::Isometry3d placement(const shard::EpisodeView& e, Space space, int frame, Side side) {
  if (space == Space::kCommon) return Eigen::Isometry3d::Identity();
  return geometry::load_pose(e.pose(frame, side));
}

// the points of (frame, side) where the picture draws them, metres
std::vector<float> placed_points(const shard::EpisodeView& e, Space space, int frame, Side side) {
  const std::span<const float> p = e.points(frame, side);
  std::vector<float> out(p.begin(), p.end());
  if (space == Space::kCommon) return out;
  const Eigen::Isometry3d T = placement(e, space, frame, side);
  for (size_t i = 0; i + 2 < out.size(); i += 3) {
    const Eigen::Vector3d q = T * Eigen::Vector3d(out[i], out[i + 1], out[i + 2]);
    out[i] = float(q.x()), out[i + 1] = float(q.y()), out[i + 2] = float(q.z());
  }
  return out;
}

void cross_out(render::Image* img, const render::Rect& r) {
  render::Canvas c(img, r);
  c.fill(r.x, r.y, r.x + r.width, r.y + r.height, kInvalidFill);
  const double m = 20;
  c.line({r.x + m, r.y + m}, {r.x + r.width - 1 - m, r.y + r.height - 1 - m}, kInvalidInk, 2);
  c.line({r.x + m, r.y + r.height - 1 - m}, {r.x + r.width - 1 - m, r.y + m}, kInvalidInk, 2);
  const std::string s = "invalid";
  c.text(r.x + (r.width - render::text_width(s, 12)) / 2, r.y + r.height / 2 + 14, s, kInvalidInk, 12);
}

void frame_border(render::Image* img, const render::Rect& r) {
  render::Canvas c(img);
  const double x1 = r.x + r.width - 1, y1 = r.y + r.height - 1;
  c.line({double(r.x), y1}, {x1, y1}, kBorder);
  c.line({x1, double(r.y)}, {x1, y1}, kBorder);
}

}  // namespace

Status check_picture_options(const PictureOptions& o) {
  if (o.panel_px < 64 || o.panel_px > 2048)
    return invalid_argument(fmt::format("panel size {} px outside 64-2048", o.panel_px), ErrorContext{.field = "panel_px"});
  if (o.point_radius_px < 0 || o.point_radius_px > 16)
    return invalid_argument(fmt::format("point radius {} px outside 0-16", o.point_radius_px),
                            ErrorContext{.field = "point_radius_px"});
  if (!(o.axis_length_m >= 0) || !std::isfinite(o.axis_length_m))
    return invalid_argument(fmt::format("axis length {} m is not a length", o.axis_length_m),
                            ErrorContext{.field = "axis_length_m"});
  return Status::ok();
}

Result<EpisodeRenderer> EpisodeRenderer::create(const shard::EpisodeView& e, const PictureOptions& options,
                                                const std::vector<int>& fit_frames) {
  GALA_RETURN_IF_ERROR(check_picture_options(options));
  const ErrorContext where{.episode = e.id()};
  EpisodeRenderer r;
  r.episode_ = e;
  r.options_ = options;
  if (options.camera.empty()) {
    if (!e.info().cameras.empty()) r.camera_ = e.info().cameras.front().name;
  } else if (options.camera != "none") {
    if (!e.info().has_camera(options.camera))
      return invalid_argument(fmt::format("the episode has no camera '{}'", options.camera),
                              ErrorContext{.episode = e.id(), .field = "camera"});
    r.camera_ = options.camera;
  }
  render::ViewAxes axes = render::view_from_angles(-60, 25);
  if (options.view) {
    axes = *options.view;
  } else if (options.space == Space::kReference && e.info().pose_frame == "camera") {
    axes = camera_view();
  }

  // one scale for every fitted frame: their valid points and the wrists
  std::vector<int> frames = fit_frames;
  if (frames.empty()) {
    frames.resize(size_t(e.num_frames()));
    std::iota(frames.begin(), frames.end(), 0);
  }
  for (const int f : frames)
    if (f < 0 || f >= e.num_frames())
      return invalid_argument(fmt::format("frame {} out of range (the episode has {} frames)", f, e.num_frames()),
                              ErrorContext{.episode = e.id(), .frame = f});
  const size_t budget = 200000;  // points fitted at most (a stride over long episodes)
  const size_t total = frames.size() * size_t(std::max(e.num_points(), 1)) * 2;
  const size_t stride = std::max<size_t>(1, total / budget);
  std::vector<Eigen::Vector3d> fit;
  if (options.space == Space::kCommon) fit.push_back(Eigen::Vector3d::Zero());
  for (const int f : frames)
    for (const Side s : kSides) {
      if (!e.valid(f, s)) continue;
      const Eigen::Isometry3d T = placement(e, options.space, f, s);
      fit.push_back(T.translation());
      const auto p = e.points(f, s);
      for (size_t i = 0; i + 2 < p.size(); i += 3 * stride) fit.push_back(T * Eigen::Vector3d(p[i], p[i + 1], p[i + 2]));
    }

  int x = 0;
  const int y = kLabelPx, n = options.panel_px;
  const render::Viewport fitted = render::fit_viewport({0, y, n, n}, axes, fit, 28);
  if (options.space == Space::kCommon) {
    for (const Side s : kSides)
      if (e.stores_side(s)) r.panel_sides_.push_back(s);
    if (r.panel_sides_.empty()) r.panel_sides_.push_back(Side::kRight);
    for (size_t k = 0; k < r.panel_sides_.size(); ++k, x += n) {
      render::Viewport v = fitted;
      v.panel = {x, y, n, n};
      r.viewports_.push_back(v);
    }
  } else {
    r.viewports_.push_back(fitted);
    x += n;
  }
  if (!r.camera_.empty()) {
    r.camera_panel_ = render::Rect{x, y, n, n};
    x += n;
  }
  r.width_ = x;
  r.height_ = y + n;
  r.axis_length_m_ =
      options.axis_length_m > 0 ? options.axis_length_m : render::round_length(0.25 * n / fitted.px_per_m);
  (void)where;
  return r;
}

std::optional<render::Viewport> EpisodeRenderer::viewport(Side side) const {
  if (options_.space == Space::kReference) return viewports_.front();
  for (size_t k = 0; k < panel_sides_.size(); ++k)
    if (panel_sides_[k] == side) return viewports_[k];
  return std::nullopt;
}

Result<render::Image> EpisodeRenderer::frame(int f) const {
  const shard::EpisodeView& e = episode_;
  if (f < 0 || f >= e.num_frames())
    return invalid_argument(fmt::format("frame {} out of range (the episode has {} frames)", f, e.num_frames()),
                            ErrorContext{.episode = e.id(), .frame = f});
  render::Image img(width_, height_, kWhite);
  render::Canvas canvas(&img);

  // label bar: frame, time, invalid sides
  const auto ts = e.timestamps_s();
  int tx = canvas.text(6, 4, fmt::format("frame {}  t = {:.2f} s", f, f < int(ts.size()) ? ts[size_t(f)] : 0.0), kInk);
  std::vector<Side> shown = options_.space == Space::kCommon ? panel_sides_ : std::vector<Side>();
  if (options_.space == Space::kReference)
    for (const Side s : kSides)
      if (e.stores_side(s)) shown.push_back(s);
  std::string invalid;
  for (const Side s : shown)
    if (!e.valid(f, s)) invalid += invalid.empty() ? std::string(to_string(s)) : std::string(", ") + to_string(s);
  if (!invalid.empty()) canvas.text(tx + 10, 4, "invalid: " + invalid, kInvalidInk);

  const Eigen::Matrix3d L = axis_length_m_ * Eigen::Matrix3d::Identity();
  const render::PointStyle style{.radius_px = options_.point_radius_px, .shade_by_depth = true};
  auto colours_of = [&](Side s) {
    const auto parts = e.part_ids(f, s);
    std::vector<Rgb> c(parts.size());
    for (size_t i = 0; i < c.size(); ++i) c[i] = render::side_part_colour(s, parts[i]);
    return c;
  };
  if (options_.space == Space::kCommon) {
    for (size_t k = 0; k < panel_sides_.size(); ++k) {
      const Side s = panel_sides_[k];
      const render::Viewport& v = viewports_[k];
      if (!e.valid(f, s)) {
        cross_out(&img, v.panel);
      } else {
        render::draw_points(&img, v, e.points(f, s), colours_of(s), style);
        render::draw_axes(&img, v, Eigen::Vector3d::Zero(), L);
      }
      render::Canvas(&img, v.panel).text(v.panel.x + 6, v.panel.y + 6, to_string(s), render::side_part_colour(s, 0));
      render::draw_scale_bar(&img, v, axis_length_m_, kInk);
      frame_border(&img, v.panel);
    }
  } else {
    const render::Viewport& v = viewports_.front();
    std::vector<float> xyz;
    std::vector<Rgb> colours;
    for (const Side s : kSides) {
      if (!e.valid(f, s)) continue;
      const auto p = placed_points(e, options_.space, f, s);
      const auto c = colours_of(s);
      xyz.insert(xyz.end(), p.begin(), p.end());
      colours.insert(colours.end(), c.begin(), c.end());
    }
    if (xyz.empty()) {
      cross_out(&img, v.panel);
    } else {
      render::draw_points(&img, v, xyz, colours, style);
      for (const Side s : kSides) {
        if (!e.valid(f, s)) continue;
        const Eigen::Isometry3d T = placement(e, options_.space, f, s);
        render::draw_axes(&img, v, T.translation(), T.rotation() * L);
      }
    }
    render::Canvas(&img, v.panel)
        .text(v.panel.x + 6, v.panel.y + 6, fmt::format("{} frame", e.info().pose_frame), kInk);
    render::draw_scale_bar(&img, v, axis_length_m_, kInk);
    frame_border(&img, v.panel);
  }

  if (camera_panel_) {
    const render::Rect& r = *camera_panel_;
    GALA_ASSIGN_OR_RETURN(const std::string_view jpeg, e.image(camera_, f));
    if (jpeg.empty()) {
      canvas.fill(r.x, r.y, r.x + r.width, r.y + r.height, kInvalidFill);
      canvas.text(r.x + 6, r.y + r.height / 2, "no image", kInk);
    } else {
      auto decoded = render::decode_image(jpeg);
      if (!decoded.is_ok())
        return invalid_argument(decoded.status().message(),
                                ErrorContext{.episode = e.id(), .frame = f, .field = "images/" + camera_});
      const render::Image& cam = *decoded;
      const double s = std::min(double(r.width) / cam.width, double(r.height) / cam.height);
      const int w = std::max(1, int(std::lround(cam.width * s))), h = std::max(1, int(std::lround(cam.height * s)));
      render::paste(&img, render::resized(cam, w, h), r.x + (r.width - w) / 2, r.y + (r.height - h) / 2);
    }
    render::Canvas(&img, r).text(r.x + 6, r.y + 6, camera_, kWhite);
    frame_border(&img, r);
  }
  return img;
}

Result<render::Image> episode_sheet(const shard::EpisodeView& e, const SheetOptions& options) {
  if (options.columns < 1) return invalid_argument("a sheet needs at least one column", ErrorContext{.field = "columns"});
  std::vector<int> frames = options.frames;
  if (frames.empty()) {
    if (options.count < 1) return invalid_argument("a sheet needs at least one frame", ErrorContext{.field = "count"});
    const int n = std::min(options.count, e.num_frames());
    for (int k = 0; k < n; ++k)
      frames.push_back(n == 1 ? 0 : int(std::lround(double(k) * (e.num_frames() - 1) / (n - 1))));
  }
  GALA_ASSIGN_OR_RETURN(const EpisodeRenderer r, EpisodeRenderer::create(e, options.picture));
  const int cols = std::min<int>(options.columns, int(frames.size()));
  const int rows = (int(frames.size()) + cols - 1) / cols;
  render::Image sheet(cols * r.width(), kTitlePx + rows * r.height(), kWhite);
  render::Canvas canvas(&sheet);
  std::string title = fmt::format("{}: {} ({}), {} frames at {:g} Hz", e.id(), e.embodiment(), e.embodiment_kind(),
                                  e.num_frames(), e.info().fps);
  if (!e.info().language.empty()) title += ", \"" + e.info().language + "\"";
  canvas.text(6, 7, title, kInk, 10);
  canvas.line({0, kTitlePx - 1.0}, {sheet.width - 1.0, kTitlePx - 1.0}, kBorder);
  for (size_t k = 0; k < frames.size(); ++k) {
    GALA_ASSIGN_OR_RETURN(const render::Image cell, r.frame(frames[k]));
    render::paste(&sheet, cell, int(k % size_t(cols)) * r.width(), kTitlePx + int(k / size_t(cols)) * r.height());
  }
  return sheet;
}

Result<int> episode_video(const shard::EpisodeView& e, const std::filesystem::path& path, const VideoOptions& options) {
  const int last = options.last < 0 ? e.num_frames() - 1 : options.last;
  if (options.first < 0 || last >= e.num_frames() || options.first > last)
    return invalid_argument(fmt::format("frames {} to {} outside the episode's 0 to {}", options.first, last,
                                        e.num_frames() - 1),
                            ErrorContext{.episode = e.id(), .field = "frames"});
  std::vector<int> frames(size_t(last - options.first + 1));
  std::iota(frames.begin(), frames.end(), options.first);
  GALA_ASSIGN_OR_RETURN(const EpisodeRenderer r, EpisodeRenderer::create(e, options.picture, frames));
  const double fps = options.fps > 0 ? options.fps : (e.info().fps > 0 ? e.info().fps : 10.0);
  const int w = r.width() + r.width() % 2, h = r.height() + r.height() % 2;  // the encoder wants even sizes
  GALA_ASSIGN_OR_RETURN(render::VideoWriter video, render::VideoWriter::open(path, w, h, fps));
  Progress progress("gala-render: video frames", int64_t(frames.size()), "frames", options.progress);
  render::Image padded(w, h, kWhite);
  for (const int f : frames) {
    GALA_ASSIGN_OR_RETURN(const render::Image img, r.frame(f));
    render::paste(&padded, img, 0, 0);
    GALA_RETURN_IF_ERROR(video.write(padded));
    progress.add();
  }
  GALA_RETURN_IF_ERROR(video.close());
  progress.finish();
  return video.frames_written();
}

Result<Grid> dataset_grid(const shard::Dataset& dataset, const GridOptions& options) {
  GALA_RETURN_IF_ERROR(check_picture_options(options.picture));
  if (dataset.num_episodes() == 0) return invalid_argument("the dataset has no episodes", ErrorContext{.path = dataset.root()});
  // the first episode of each embodiment, at its frame with the most valid sides nearest the middle
  Grid grid;
  for (int64_t i = 0; i < dataset.num_episodes(); ++i) {
    GALA_ASSIGN_OR_RETURN(const shard::EpisodeSummary s, dataset.episode_summary(i));
    if (std::any_of(grid.cells.begin(), grid.cells.end(),
                    [&](const GridCell& c) { return c.embodiment == s.info->embodiment; }))
      continue;
    const int T = s.info->num_frames;
    int best = 0, best_valid = -1;
    for (int f = 0; f < T; ++f) {
      const int n = int(s.is_valid(f, Side::kLeft)) + int(s.is_valid(f, Side::kRight));
      if (n > best_valid || (n == best_valid && std::abs(2 * f - (T - 1)) < std::abs(2 * best - (T - 1)))) {
        best = f;
        best_valid = n;
      }
    }
    grid.cells.push_back({.embodiment = s.info->embodiment, .episode = i, .frame = best});
  }
  std::vector<EpisodeRenderer> renderers;
  int cell_w = 0, cell_h = 0;
  for (const GridCell& c : grid.cells) {
    GALA_ASSIGN_OR_RETURN(const shard::EpisodeView e, dataset.episode(c.episode));
    GALA_ASSIGN_OR_RETURN(EpisodeRenderer r, EpisodeRenderer::create(e, options.picture, {c.frame}));
    cell_w = std::max(cell_w, r.width());
    cell_h = std::max(cell_h, kCaptionPx + r.height());
    renderers.push_back(std::move(r));
  }
  const int n = int(grid.cells.size());
  const int cols = options.columns > 0 ? std::min(options.columns, n) : int(std::ceil(std::sqrt(double(n)) - 1e-9));
  const int rows = (n + cols - 1) / cols;
  grid.image = render::Image(cols * cell_w, kTitlePx + rows * cell_h, kWhite);
  render::Canvas canvas(&grid.image);
  canvas.text(6, 7,
              fmt::format("{}: one frame per embodiment ({} embodiments, {} episodes)",
                          dataset.root().empty() ? std::string("dataset") : std::filesystem::path(dataset.root()).filename().string(),
                          n, dataset.num_episodes()),
              kInk, 10);
  canvas.line({0, kTitlePx - 1.0}, {grid.image.width - 1.0, kTitlePx - 1.0}, kBorder);
  for (int k = 0; k < n; ++k) {
    GridCell& c = grid.cells[size_t(k)];
    const EpisodeRenderer& r = renderers[size_t(k)];
    const int x = (k % cols) * cell_w, y = kTitlePx + (k / cols) * cell_h;
    canvas.text(x + 6, y + 3,
                fmt::format("{} ({}), {}", c.embodiment, r.episode().embodiment_kind(), r.episode().id()), kInk);
    GALA_ASSIGN_OR_RETURN(const render::Image img, r.frame(c.frame));
    render::paste(&grid.image, img, x, y + kCaptionPx);
    c.rect = {x, y + kCaptionPx, img.width, img.height};
    for (const Side s : kSides)
      if (auto v = r.viewport(s)) {
        v->panel.x += x;
        v->panel.y += y + kCaptionPx;
        c.viewport[index_of(s)] = *v;
      }
  }
  return grid;
}

}  // namespace gala::preview
