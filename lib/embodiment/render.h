// Orthographic pictures of an embodiment's clouds (gala-embodiment --render): three views
// of the common frame side by side, points coloured by part id, the common frame's axes
// and a metric scale bar, written as PNG. The drawing is gala::render's (lib/render/).
#pragma once

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"
#include "embodiment/describe.h"
#include "embodiment/embodiment.h"
#include "render/image.h"
#include "render/palette.h"
#include "render/view.h"

namespace gala::embodiment {

/// An 8-bit RGB image, rows top to bottom, 3 bytes per pixel (gala::render's).
using render::Image;

/// The three panels, left to right. Each maps the common frame onto the image with
/// image-right and image-up axes; the viewer sits on the side of `right × up`.
enum class View {
  kTop,    ///< from +z (into the palm): x right, y up
  kSide,   ///< from −y: x right, z up
  kFront,  ///< from +x (facing the fingertips): y right, z up
};
const char* to_string(View view);

struct RenderOptions {
  int panel_px = 400;   ///< side of each square panel, pixels (64–4096)
  int legend_px = 240;  ///< width of the legend column at the right, pixels
  int title_px = 24;    ///< height of the title bar at the top, pixels
  int point_radius_px = 2;  ///< points are discs of this radius (0: one pixel)
  std::array<uint8_t, 3> background = {255, 255, 255};
};

/// The metric layout shared by every picture of one side: the same centre and pixels per
/// metre in every panel and pose, so pictures of different poses compare directly.
struct RenderLayout {
  RenderOptions options;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< common frame point at each panel's centre, metres
  double px_per_m = 1000;
  double scale_bar_m = 0.05;  ///< length of the scale bar and of each drawn axis, metres
  int width() const { return 3 * options.panel_px + options.legend_px; }
  int height() const { return options.title_px + options.panel_px; }
  /// Pixel (column, row from the top-left, pixel centres at integers) where the common-frame
  /// point `p` (metres) lands in panel `view`.
  Eigen::Vector2d project(View view, const Eigen::Vector3d& p) const { return viewport(view).project(p); }
  /// Panel `view` as a gala::render viewport.
  render::Viewport viewport(View view) const;
};

/// A layout in which every point of `clouds` and the common origin fit every panel with a
/// margin of 32 pixels; the scale bar is the largest 1, 2 or 5 × 10^k m not over a quarter
/// of a panel. Errors: invalid_argument for a panel size outside 64–4096.
Result<RenderLayout> fit_layout(const std::vector<const PosedCloud*>& clouds, const RenderOptions& options = {});

/// Colour of part id `part` (a 20-colour palette, repeating), RGB.
using render::part_colour;

/// Draws `cloud` into a layout.width() × layout.height() image: a title bar (`title`),
/// the three panels (a point's colour is part_colour(part) shaded by depth, nearer points
/// drawn over farther ones), the common frame's axes from its origin (x red, y green,
/// z blue, each scale_bar_m long; an axis along the line of sight is a circle, with a dot
/// when it points at the viewer and a cross when it points away), a scale bar with its
/// length in each panel, and a legend of part ids, link names and colours.
Image render_cloud(const PosedCloud& cloud, const std::vector<std::string>& part_names, const RenderLayout& layout,
                   const std::string& title);

/// PNG bytes of `image` (8-bit RGB, lossless; OpenCV's encoder). Errors: internal_error
/// when OpenCV refuses it.
using render::encode_png;

/// One picture that --render wrote.
struct RenderedFile {
  std::filesystem::path path;
  Side side = Side::kRight;
  ReferencePose pose = ReferencePose::kZero;
  RenderLayout layout;
};

/// Renders every side of `embodiment` at the zero, mid and limit poses (reference_pose)
/// into `dir` (created if missing) as `<name>-<side>-<pose>.png`, e.g.
/// `xhand_right-right-mid.png`; the three poses of a side share one layout. Errors:
/// io_error naming a file that cannot be written.
Result<std::vector<RenderedFile>> render_embodiment(const Embodiment& embodiment, const std::filesystem::path& dir,
                                                    const RenderOptions& options = {});

}  // namespace gala::embodiment
