// Drawing into an Image: filled rectangles, lines, circles, arrows and text (OpenCV's
// cv::line, cv::circle and cv::putText on the image's own pixels), clipped to a
// rectangle such as one panel of a picture.
#pragma once

#include <Eigen/Core>

#include <string>

#include "render/image.h"

namespace gala::render {

/// A pixel rectangle: columns [x, x + width), rows [y, y + height).
struct Rect {
  int x = 0, y = 0, width = 0, height = 0;
  bool contains(int px, int py) const { return px >= x && py >= y && px < x + width && py < y + height; }
};

/// Draws into `image` (which must outlive it); everything is clipped to `clip`.
/// Coordinates are image pixels (column, row from the top-left), pixel centres at
/// integers; positions are rounded to the nearest pixel. Lines and circles are drawn
/// without anti-aliasing, so a line's pixels carry exactly its colour; text is
/// anti-aliased.
class Canvas {
 public:
  explicit Canvas(Image* image);
  Canvas(Image* image, Rect clip);
  Image& image() { return *image_; }
  const Rect& clip() const { return clip_; }

  /// Fills columns [x0, x1) and rows [y0, y1).
  void fill(int x0, int y0, int x1, int y1, Rgb colour);
  /// A line `thickness` pixels wide from `a` to `b`.
  void line(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb colour, int thickness = 1);
  /// A circle of `radius_px` (thickness < 0: a filled disc; radius 0: one pixel).
  void circle(const Eigen::Vector2d& centre, int radius_px, Rgb colour, int thickness = 1);
  /// A line from `a` to `b` with an open arrow head at `b` (`head_px` long).
  void arrow(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb colour, int thickness = 2, double head_px = 8);
  /// Text with its top-left corner at (x, y), capital letters `height_px` tall
  /// (OpenCV's Hershey simplex font). Returns the x after the text.
  int text(int x, int y, const std::string& s, Rgb colour, double height_px = 9);

 private:
  Image* image_;
  Rect clip_;
};

/// Width in pixels of `s` drawn by Canvas::text at `height_px`.
int text_width(const std::string& s, double height_px = 9);

}  // namespace gala::render
