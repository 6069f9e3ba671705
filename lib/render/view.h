// Orthographic views of 3-D points: a view's axes (named views and azimuth/elevation),
// viewports that map metres onto a panel's pixels, depth-sorted point splats, a frame's
// axes as arrows and a metric scale bar.
#pragma once

#include <Eigen/Core>

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "render/canvas.h"
#include "render/image.h"

namespace gala::render {

/// An orthographic view: image-right and image-up directions and the direction toward
/// the viewer (`toward` = right × up), unit vectors in the frame the points are in.
struct ViewAxes {
  Eigen::Vector3d right = Eigen::Vector3d::UnitX();
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d toward = Eigen::Vector3d::UnitZ();
};

/// The viewer at azimuth `azimuth_deg` about +z (0 on +x, 90 on +y) and elevation
/// `elevation_deg` above the x–y plane, degrees, looking at the origin with +z up
/// (image right = (−sin az, cos az, 0)). (−90, 90) is the top view (from +z: x right,
/// y up), (−90, 0) the side view (from −y: x right, z up), (0, 0) the front view (from +x:
/// y right, z up).
ViewAxes view_from_angles(double azimuth_deg, double elevation_deg);

/// Named views: "top", "side", "front" (as above) and "oblique" (azimuth −60°, elevation
/// 25°: in front of and above the x–z plane on the −y side). Errors: invalid_argument
/// naming the unknown name.
Result<ViewAxes> named_view(std::string_view name);

/// Where a view's points land in a panel: the point `center` (metres) at the panel's
/// centre, `px_per_m` pixels per metre.
struct Viewport {
  Rect panel;
  ViewAxes axes;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double px_per_m = 1000;
  /// Pixel (column, row from the image's top-left, pixel centres at integers) of `p`.
  Eigen::Vector2d project(const Eigen::Vector3d& p) const;
  /// Distance toward the viewer (larger = nearer), metres.
  double depth(const Eigen::Vector3d& p) const { return p.dot(axes.toward); }
};

/// A viewport of `panel` in which every one of `points` (metres) lies at least
/// `margin_px` inside the panel; the scale is the same along both image axes, and
/// `min_half_extent_m` bounds the half extent from below (so one point or none still
/// gives a usable scale).
Viewport fit_viewport(const Rect& panel, const ViewAxes& axes, std::span<const Eigen::Vector3d> points,
                      int margin_px = 24, double min_half_extent_m = 1e-3);

/// The largest 1, 2 or 5 × 10^k not over `at_most` (> 0): a round scale-bar length.
double round_length(double at_most);
/// "5 mm", "2 cm", "1 m" (metres in, the unit chosen for the size).
std::string length_label(double metres);

/// How draw_points paints.
struct PointStyle {
  int radius_px = 2;          ///< discs of this radius (0: one pixel)
  bool shade_by_depth = true; ///< colour × (0.6 + 0.4 · relative nearness) over this call's points
};

/// Splats `xyz` (N × 3 floats, metres) coloured `colours[i]`, nearest points drawn last
/// (over the farther ones; equal depths keep their order), clipped to the viewport's panel.
/// With shade_by_depth a point's colour is colour × (0.6 + 0.4 (d − d_min) / (d_max − d_min)),
/// truncated, over the depths d of this call's points (1 when they all share one depth).
void draw_points(Image* image, const Viewport& view, std::span<const float> xyz, std::span<const Rgb> colours,
                 const PointStyle& style = {});

/// Colours of the three axes: x red (220, 0, 0), y green (0, 160, 0), z blue (0, 0, 230).
Rgb axis_colour(int axis);

/// A frame's axes from `origin` (metres) to origin + axes.col(k) for k = x, y, z: arrows
/// in the axis colours, 3 pixels wide, labelled "x", "y", "z" at the tips. An axis whose
/// projection is shorter than 0.3 of its length (nearly along the line of sight) is a
/// circle of radius 6 around the origin, with a dot when it points at the viewer and a
/// cross when it points away.
void draw_axes(Image* image, const Viewport& view, const Eigen::Vector3d& origin, const Eigen::Matrix3d& axes,
               double label_height_px = 9);

/// A scale bar of `length_m` (in the points' unit) at the bottom-left of the viewport's
/// panel, labelled `label` (empty: length_label(length_m)), in `ink`.
void draw_scale_bar(Image* image, const Viewport& view, double length_m, Rgb ink, double label_height_px = 9,
                    const std::string& label = "");

}  // namespace gala::render
