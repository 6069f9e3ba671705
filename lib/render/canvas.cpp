// Canvas: OpenCV's drawing functions on a cv::Mat header over the Image's pixels, with
// the clip rectangle as a region of interest (so OpenCV does the clipping).
#include "render/canvas.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace gala::render {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
// Hershey simplex capitals are 21 units tall at scale 1 (cv::getTextSize reports 22)
double font_scale(double height_px) { return height_px / 22.0; }

cv::Scalar scalar(Rgb c) { return cv::Scalar(c[0], c[1], c[2]); }  // channel order = the Image's (RGB)

cv::Point pt(const Eigen::Vector2d& p, const Rect& clip) {
  // clamp far-away coordinates so that OpenCV's integer clipping cannot overflow
  const double lim = 1 << 20;
  return {int(std::lround(std::clamp(p.x(), -lim, lim))) - clip.x, int(std::lround(std::clamp(p.y(), -lim, lim))) - clip.y};
}

cv::Mat roi(Image* image, const Rect& clip) {
  cv::Mat m(image->height, image->width, CV_8UC3, image->rgb.data());
  return m(cv::Rect(clip.x, clip.y, clip.width, clip.height));
}

Rect clamp_rect(const Rect& r, const Image& image) {
  const int x0 = std::clamp(r.x, 0, image.width), y0 = std::clamp(r.y, 0, image.height);
  const int x1 = std::clamp(r.x + r.width, 0, image.width), y1 = std::clamp(r.y + r.height, 0, image.height);
  return {x0, y0, x1 - x0, y1 - y0};
}

}  // namespace

Canvas::Canvas(Image* image) : Canvas(image, Rect{0, 0, image->width, image->height}) {}
Canvas::Canvas(Image* image, Rect clip) : image_(image), clip_(clamp_rect(clip, *image)) {}

void Canvas::fill(int x0, int y0, int x1, int y1, Rgb colour) {
  const Rect r = clamp_rect({x0, y0, x1 - x0, y1 - y0}, *image_);
  const int cx0 = std::max(r.x, clip_.x), cy0 = std::max(r.y, clip_.y);
  const int cx1 = std::min(r.x + r.width, clip_.x + clip_.width), cy1 = std::min(r.y + r.height, clip_.y + clip_.height);
  for (int y = cy0; y < cy1; ++y)
    for (int x = cx0; x < cx1; ++x) image_->set(x, y, colour);
}

void Canvas::line(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb colour, int thickness) {
  if (clip_.width <= 0 || clip_.height <= 0) return;
  cv::Mat m = roi(image_, clip_);
  cv::line(m, pt(a, clip_), pt(b, clip_), scalar(colour), std::max(1, thickness), cv::LINE_8);
}

void Canvas::circle(const Eigen::Vector2d& centre, int radius_px, Rgb colour, int thickness) {
  if (clip_.width <= 0 || clip_.height <= 0) return;
  if (radius_px <= 0) {
    const cv::Point p = pt(centre, clip_);
    if (p.x >= 0 && p.y >= 0 && p.x < clip_.width && p.y < clip_.height) image_->set(p.x + clip_.x, p.y + clip_.y, colour);
    return;
  }
  cv::Mat m = roi(image_, clip_);
  cv::circle(m, pt(centre, clip_), radius_px, scalar(colour), thickness < 0 ? cv::FILLED : thickness, cv::LINE_8);
}

void Canvas::arrow(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb colour, int thickness, double head_px) {
  line(a, b, colour, thickness + 1);
  const Eigen::Vector2d d = b - a;
  if (d.norm() < 1e-9) return;
  const Eigen::Vector2d dir = d.normalized(), side(-dir.y(), dir.x());
  line(b, b - head_px * dir + 0.5 * head_px * side, colour, thickness);
  line(b, b - head_px * dir - 0.5 * head_px * side, colour, thickness);
}

int Canvas::text(int x, int y, const std::string& s, Rgb colour, double height_px) {
  if (clip_.width <= 0 || clip_.height <= 0 || s.empty()) return x;
  cv::Mat m = roi(image_, clip_);
  const int h = int(std::lround(height_px));
  cv::putText(m, s, cv::Point(x - clip_.x, y + h - clip_.y), kFont, font_scale(height_px), scalar(colour), 1,
              cv::LINE_AA);
  return x + text_width(s, height_px);
}

int text_width(const std::string& s, double height_px) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, font_scale(height_px), 1, &baseline).width;
}

}  // namespace gala::render
