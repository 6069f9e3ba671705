// The renderer behind gala-embodiment --render: orthographic splats with a depth buffer,
// lines and 5×7 bitmap text drawn straight into an RGB buffer, and a PNG encoder (zlib
// stream, fixed-Huffman deflate with matches one pixel back or one row up).
#include "embodiment/render.h"

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <system_error>

#include "core/file.h"

namespace gala::embodiment {
namespace {

using Rgb = std::array<uint8_t, 3>;

// ---- text: a 5×7 font (ASCII letters, digits, some punctuation; others print as '?'),
// rows top to bottom, bit 4 = leftmost column ----

struct Glyph {
  char c;
  uint8_t rows[7];
};

constexpr Glyph kFont[] = {
    {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}}, {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}}, {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
    {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}}, {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
    {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}}, {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}}, {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
    {'a', {0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F}}, {'b', {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E}},
    {'c', {0x00, 0x00, 0x0E, 0x10, 0x10, 0x11, 0x0E}}, {'d', {0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F}},
    {'e', {0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E}}, {'f', {0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08}},
    {'g', {0x00, 0x0F, 0x11, 0x11, 0x0F, 0x01, 0x0E}}, {'h', {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11}},
    {'i', {0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E}}, {'j', {0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0C}},
    {'k', {0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12}}, {'l', {0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'m', {0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11}}, {'n', {0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11}},
    {'o', {0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E}}, {'p', {0x00, 0x00, 0x1E, 0x11, 0x1E, 0x10, 0x10}},
    {'q', {0x00, 0x00, 0x0D, 0x13, 0x0F, 0x01, 0x01}}, {'r', {0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10}},
    {'s', {0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E}}, {'t', {0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06}},
    {'u', {0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D}}, {'v', {0x00, 0x00, 0x11, 0x11, 0x11, 0x0A, 0x04}},
    {'w', {0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0A}}, {'x', {0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11}},
    {'y', {0x00, 0x00, 0x11, 0x11, 0x0F, 0x01, 0x0E}}, {'z', {0x00, 0x00, 0x1F, 0x02, 0x04, 0x08, 0x1F}},
    {'A', {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}}, {'B', {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E}},
    {'C', {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}}, {'D', {0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C}},
    {'E', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}}, {'F', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10}},
    {'G', {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}}, {'H', {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'I', {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}}, {'J', {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C}},
    {'K', {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}}, {'L', {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F}},
    {'M', {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}}, {'N', {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11}},
    {'O', {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}}, {'P', {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10}},
    {'Q', {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}}, {'R', {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11}},
    {'S', {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}}, {'T', {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04}},
    {'U', {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}}, {'V', {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04}},
    {'W', {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}}, {'X', {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11}},
    {'Y', {0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04}}, {'Z', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}},
    {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C}}, {',', {0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08}},
    {'-', {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00}}, {'+', {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00}},
    {':', {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00}}, {'/', {0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00}},
    {'(', {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02}}, {')', {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}},
    {'_', {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F}}, {'=', {0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00}},
    {'?', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04}}, {' ', {0, 0, 0, 0, 0, 0, 0}},
};
constexpr int kAdvance = 6;  // pixels per character

const uint8_t* glyph(char c) {
  for (const auto& g : kFont)
    if (g.c == c) return g.rows;
  for (const auto& g : kFont)
    if (g.c == '?') return g.rows;
  return nullptr;
}

class Canvas {
 public:
  explicit Canvas(Image& img) : img_(img) {}
  void set(int x, int y, const Rgb& c) {
    if (x < 0 || y < 0 || x >= img_.width || y >= img_.height) return;
    uint8_t* p = &img_.rgb[(size_t(y) * size_t(img_.width) + size_t(x)) * 3];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
  }
  void fill(int x0, int y0, int x1, int y1, const Rgb& c) {
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) set(x, y, c);
  }
  // a line `thickness` pixels wide between two points
  void line(Eigen::Vector2d a, Eigen::Vector2d b, const Rgb& c, int thickness = 1) {
    const double len = (b - a).norm();
    const int steps = std::max(1, int(std::ceil(len * 2)));
    const int r0 = -(thickness - 1) / 2, r1 = thickness / 2;
    for (int s = 0; s <= steps; ++s) {
      const Eigen::Vector2d p = a + (b - a) * (double(s) / steps);
      const int x = int(std::lround(p.x())), y = int(std::lround(p.y()));
      for (int dy = r0; dy <= r1; ++dy)
        for (int dx = r0; dx <= r1; ++dx) set(x + dx, y + dy, c);
    }
  }
  void circle(Eigen::Vector2d c, double r, const Rgb& col) {
    const int steps = std::max(16, int(r * 8));
    for (int s = 0; s < steps; ++s) {
      const double a0 = 2 * std::numbers::pi * s / steps, a1 = 2 * std::numbers::pi * (s + 1) / steps;
      line(c + r * Eigen::Vector2d(std::cos(a0), std::sin(a0)), c + r * Eigen::Vector2d(std::cos(a1), std::sin(a1)),
           col, 2);
    }
  }
  // text with its top-left corner at (x, y); returns the x after the last character
  int text(int x, int y, const std::string& s, const Rgb& c) {
    for (char ch : s) {
      const uint8_t* rows = glyph(ch);
      for (int r = 0; r < 7 && rows; ++r)
        for (int k = 0; k < 5; ++k)
          if (rows[r] & (0x10 >> k)) set(x + k, y + r, c);
      x += kAdvance;
    }
    return x;
  }

 private:
  Image& img_;
};

struct ViewBasis {
  Eigen::Vector3d right, up, toward;
  const char* label;
};

ViewBasis basis(View v) {
  switch (v) {
    case View::kTop:
      return {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(), "top, from +z: x right, y up"};
    case View::kSide:
      return {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitY(),
              "side, from -y: x right, z up"};
    case View::kFront:
      return {Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(),
              "front, from +x: y right, z up"};
  }
  return {};
}

constexpr View kViews[3] = {View::kTop, View::kSide, View::kFront};
constexpr int kMarginPx = 32;

std::string length_label(double m) {
  if (m < 0.01 - 1e-12) return fmt::format("{:g} mm", m * 1000);
  if (m < 1 - 1e-12) return fmt::format("{:g} cm", m * 100);
  return fmt::format("{:g} m", m);
}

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

Eigen::Vector2d RenderLayout::project(View view, const Eigen::Vector3d& p) const {
  const ViewBasis b = basis(view);
  const int panel = int(view);
  const double cx = panel * options.panel_px + 0.5 * (options.panel_px - 1);
  const double cy = options.title_px + 0.5 * (options.panel_px - 1);
  const Eigen::Vector3d d = p - center;
  return {cx + px_per_m * d.dot(b.right), cy - px_per_m * d.dot(b.up)};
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
  const double quarter_m = 0.25 * options.panel_px / layout.px_per_m;
  double bar = std::pow(10.0, std::floor(std::log10(quarter_m)));
  for (double m : {5.0, 2.0, 1.0})
    if (bar * m <= quarter_m * (1 + 1e-9)) {
      bar *= m;
      break;
    }
  layout.scale_bar_m = bar;
  return layout;
}

std::array<uint8_t, 3> part_colour(int part) {
  static constexpr Rgb kPalette[20] = {
      {31, 119, 180},  {255, 127, 14},  {44, 160, 44},   {214, 39, 40},   {148, 103, 189},
      {140, 86, 75},   {227, 119, 194}, {127, 127, 127}, {188, 189, 34},  {23, 190, 207},
      {174, 199, 232}, {255, 187, 120}, {152, 223, 138}, {255, 152, 150}, {197, 176, 213},
      {196, 156, 148}, {247, 182, 210}, {199, 199, 199}, {219, 219, 141}, {158, 218, 229}};
  return kPalette[((part % 20) + 20) % 20];
}

Image render_cloud(const PosedCloud& cloud, const std::vector<std::string>& part_names, const RenderLayout& layout,
                   const std::string& title) {
  const RenderOptions& o = layout.options;
  Image img;
  img.width = layout.width();
  img.height = layout.height();
  img.rgb.resize(size_t(img.width) * size_t(img.height) * 3);
  for (size_t i = 0; i < img.rgb.size(); i += 3) {
    img.rgb[i] = o.background[0];
    img.rgb[i + 1] = o.background[1];
    img.rgb[i + 2] = o.background[2];
  }
  Canvas cv(img);
  const Rgb kInk = {30, 30, 30}, kFrame = {180, 180, 180};
  const Rgb kAxis[3] = {{220, 0, 0}, {0, 160, 0}, {0, 0, 230}};
  const char* kAxisName[3] = {"x", "y", "z"};

  cv.text(6, (o.title_px - 7) / 2, title, kInk);
  cv.line({0, double(o.title_px - 1)}, {double(img.width - 1), double(o.title_px - 1)}, kFrame);

  // depth range of the cloud, for shading: nearer points brighter
  for (int v = 0; v < 3; ++v) {
    const View view = kViews[v];
    const ViewBasis b = basis(view);
    const int x0 = v * o.panel_px, y0 = o.title_px;
    double dmin = std::numeric_limits<double>::infinity(), dmax = -dmin;
    for (const auto& p : cloud.points) {
      const double d = p.cast<double>().dot(b.toward);
      dmin = std::min(dmin, d);
      dmax = std::max(dmax, d);
    }
    const double drange = std::max(dmax - dmin, 1e-9);
    std::vector<float> depth(size_t(o.panel_px) * size_t(o.panel_px), -std::numeric_limits<float>::infinity());
    const int r = std::max(0, o.point_radius_px);
    for (size_t i = 0; i < cloud.points.size(); ++i) {
      const Eigen::Vector3d p = cloud.points[i].cast<double>();
      const Eigen::Vector2d px = layout.project(view, p);
      const double d = p.dot(b.toward);
      const double shade = 0.6 + 0.4 * (d - dmin) / drange;
      const Rgb base = part_colour(cloud.parts[i]);
      const Rgb c = {uint8_t(base[0] * shade), uint8_t(base[1] * shade), uint8_t(base[2] * shade)};
      const int cx = int(std::lround(px.x())), cy = int(std::lround(px.y()));
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          if (dx * dx + dy * dy > r * r) continue;
          const int x = cx + dx, y = cy + dy;
          if (x < x0 || x >= x0 + o.panel_px || y < y0 || y >= y0 + o.panel_px) continue;
          float& z = depth[size_t(y - y0) * size_t(o.panel_px) + size_t(x - x0)];
          if (float(d) < z) continue;
          z = float(d);
          cv.set(x, y, c);
        }
    }

    // the common frame's axes, each scale_bar_m long, drawn over the points
    const Eigen::Vector2d origin = layout.project(view, Eigen::Vector3d::Zero());
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector3d e = Eigen::Vector3d::Unit(a);
      const Eigen::Vector2d tip = layout.project(view, layout.scale_bar_m * e);
      const double along = e.dot(b.toward);
      if (std::abs(along) > 0.5) {  // along the line of sight
        cv.circle(origin, 6, kAxis[a]);
        if (along > 0) {
          cv.fill(int(origin.x()) - 1, int(origin.y()) - 1, int(origin.x()) + 2, int(origin.y()) + 2, kAxis[a]);
        } else {
          cv.line(origin + Eigen::Vector2d(-4, -4), origin + Eigen::Vector2d(4, 4), kAxis[a], 2);
          cv.line(origin + Eigen::Vector2d(-4, 4), origin + Eigen::Vector2d(4, -4), kAxis[a], 2);
        }
        cv.text(int(origin.x()) + 8, int(origin.y()) + 6, kAxisName[a], kAxis[a]);
        continue;
      }
      cv.line(origin, tip, kAxis[a], 3);
      const Eigen::Vector2d dir = (tip - origin).normalized();
      const Eigen::Vector2d side(-dir.y(), dir.x());
      cv.line(tip, tip - 8 * dir + 4 * side, kAxis[a], 2);
      cv.line(tip, tip - 8 * dir - 4 * side, kAxis[a], 2);
      const Eigen::Vector2d label = tip + 8 * dir;
      cv.text(int(label.x()) - 2, int(label.y()) - 3, kAxisName[a], kAxis[a]);
    }

    // panel label, scale bar, border
    cv.text(x0 + 6, y0 + 6, b.label, kInk);
    const int bar_px = int(std::lround(layout.scale_bar_m * layout.px_per_m));
    const int by = y0 + o.panel_px - 14;
    cv.line({double(x0 + 10), double(by)}, {double(x0 + 10 + bar_px), double(by)}, kInk, 2);
    cv.line({double(x0 + 10), double(by - 4)}, {double(x0 + 10), double(by + 4)}, kInk, 2);
    cv.line({double(x0 + 10 + bar_px), double(by - 4)}, {double(x0 + 10 + bar_px), double(by + 4)}, kInk, 2);
    cv.text(x0 + 16 + bar_px, by - 3, length_label(layout.scale_bar_m), kInk);
    cv.line({double(x0 + o.panel_px - 1), double(y0)}, {double(x0 + o.panel_px - 1), double(img.height - 1)}, kFrame);
  }

  // legend: part id, colour, link; then the axes' colours and length
  const int lx = 3 * o.panel_px + 8;
  int ly = o.title_px + 8;
  cv.text(lx, ly, "parts (id link):", kInk);
  ly += 12;
  const int max_rows = std::max(0, (img.height - ly - 40) / 10);
  for (size_t p = 0; p < part_names.size(); ++p) {
    if (int(p) >= max_rows && p + 1 < part_names.size()) {
      cv.text(lx, ly, fmt::format("... {} more", part_names.size() - p), kInk);
      ly += 10;
      break;
    }
    cv.fill(lx, ly, lx + 8, ly + 8, part_colour(int(p)));
    cv.text(lx + 12, ly, fmt::format("{} {}", p, part_names[p]), kInk);
    ly += 10;
  }
  ly = img.height - 30;
  int tx = cv.text(lx, ly, "axes: ", kInk);
  for (int a = 0; a < 3; ++a) tx = cv.text(tx, ly, std::string(kAxisName[a]) + " ", kAxis[a]);
  cv.text(lx, ly + 12, "axis length " + length_label(layout.scale_bar_m), kInk);
  return img;
}

Result<std::string> encode_png(const Image& image) {
  // OpenCV keeps pixels in BGR order
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<uchar> png;
  if (!cv::imencode(".png", bgr, png)) return internal_error("OpenCV could not encode a PNG");
  return std::string(png.begin(), png.end());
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
      GALA_ASSIGN_OR_RETURN(const std::string png, encode_png(img));
      GALA_RETURN_IF_ERROR(write_file_atomic(path.string(), png));
      out.push_back({path, s, poses[k], layout});
    }
  }
  return out;
}

}  // namespace gala::embodiment
