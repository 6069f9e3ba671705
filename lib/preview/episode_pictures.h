// Pictures of episodes: one frame as a row of panels (each stored side's cloud in its
// common frame, or both sides placed by their wrist poses, plus the camera frame), a
// contact sheet of frames, an MP4 video of every frame, and a grid of one frame per
// embodiment of a dataset.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/status.h"
#include "render/image.h"
#include "render/view.h"
#include "shard/reader.h"

namespace gala::preview {

/// Where the clouds are drawn.
enum class Space {
  kCommon,     ///< each stored side in its own panel, in its common frame (wrist at the origin)
  kReference,  ///< every valid side in one panel, placed by T_ref_wrist in the episode's pose_frame
};

struct PictureOptions {
  /// The view. Unset: "oblique" (render::named_view), except in Space::kReference for an
  /// episode whose pose_frame is "camera", which is seen as its camera sees it (image
  /// right +x, image up −y).
  std::optional<render::ViewAxes> view;
  Space space = Space::kCommon;
  int panel_px = 240;        ///< side of each square panel, pixels (64–2048)
  int point_radius_px = 1;   ///< points are discs of this radius, pixels (0–16)
  /// Camera stream shown in a panel beside the clouds: "" = the episode's first camera
  /// (none when it has none), "none" = no camera panel, else that stream (an error when the
  /// episode lacks it).
  std::string camera;
  /// Length of each drawn axis of the common frame, metres; 0 = a round length of at most a
  /// quarter of a panel.
  double axis_length_m = 0;
};

/// Checks the options (invalid_argument naming the field).
Status check_picture_options(const PictureOptions& options);

/// Draws frames of one episode, every frame at one scale so that motion shows: the
/// viewport is fitted to the valid points of `fit_frames` (every frame when empty) and the
/// common frame's origin. A frame picture is a label bar (frame index, time, invalid sides
/// in red) over one panel per stored side (Space::kCommon; left before right; a single-arm
/// episode has one) or one panel (Space::kReference), and the camera panel when a camera
/// is shown. Points are coloured render::side_part_colour(side, part id) and shaded by
/// depth; the common frame's axes are drawn at each valid side's wrist. A side invalid on
/// the frame is marked: its panel (kCommon) greyed, crossed in red corner to corner and
/// labelled "invalid"; in kReference the panel is crossed when no side is valid.
class EpisodeRenderer {
 public:
  static Result<EpisodeRenderer> create(const shard::EpisodeView& episode, const PictureOptions& options,
                                        const std::vector<int>& fit_frames = {});

  int width() const { return width_; }
  int height() const { return height_; }
  const shard::EpisodeView& episode() const { return episode_; }
  /// The camera stream shown, or "" for none.
  const std::string& camera() const { return camera_; }
  /// The panel of `side` (kCommon) or the one cloud panel (kReference, either side), in
  /// the frame picture's pixels. nullopt when `side` has no panel.
  std::optional<render::Viewport> viewport(Side side) const;
  std::optional<render::Rect> camera_panel() const { return camera_panel_; }
  double axis_length_m() const { return axis_length_m_; }
  /// Height of the label bar above the panels, pixels.
  static constexpr int kLabelPx = 18;

  /// The picture of `frame`. Errors: invalid_argument for a frame out of range; the
  /// reader's errors for a camera frame that does not decode.
  Result<render::Image> frame(int frame) const;

 private:
  EpisodeRenderer() = default;
  shard::EpisodeView episode_;
  PictureOptions options_;
  std::string camera_;
  std::vector<Side> panel_sides_;  ///< kCommon: the sides with a panel, in order
  std::vector<render::Viewport> viewports_;
  std::optional<render::Rect> camera_panel_;
  double axis_length_m_ = 0;
  int width_ = 0, height_ = 0;
};

struct SheetOptions {
  PictureOptions picture;
  /// Frames to show; empty: `count` frames evenly spaced from the first to the last.
  std::vector<int> frames;
  int count = 8;
  int columns = 4;  ///< frames per row of the sheet
};

/// A contact sheet: a title bar (episode, embodiment, kind, frames, language) over a grid
/// of EpisodeRenderer frame pictures, `columns` per row, with one scale for the sheet.
/// Errors: invalid_argument for a frame out of range or bad options.
Result<render::Image> episode_sheet(const shard::EpisodeView& episode, const SheetOptions& options);

struct VideoOptions {
  PictureOptions picture;
  double fps = 0;  ///< frames per second; 0 = the episode's fps (10 when it records none)
  int first = 0;   ///< first frame
  int last = -1;   ///< last frame (inclusive); −1 = the episode's last
  ProgressOptions progress{.quiet = true};
};

/// An MP4 video (render::VideoWriter) with one EpisodeRenderer picture per frame from
/// `first` to `last`, at one scale. Returns the number of frames written. Errors:
/// invalid_argument for a bad range or options; io_error naming the file.
Result<int> episode_video(const shard::EpisodeView& episode, const std::filesystem::path& path,
                          const VideoOptions& options);

/// What dataset_grid chose for one embodiment.
struct GridCell {
  std::string embodiment;
  int64_t episode = 0;  ///< dataset ordinal
  int frame = 0;
  render::Rect rect;  ///< where its frame picture lies in the grid
  std::optional<render::Viewport> viewport[2];  ///< its cloud panels (grid pixels), per side
};

struct GridOptions {
  PictureOptions picture;
  int columns = 0;  ///< cells per row; 0 = ceil(sqrt(number of embodiments))
};

struct Grid {
  render::Image image;
  std::vector<GridCell> cells;
};

/// One frame per embodiment of `dataset`, in the order the embodiments first appear: the
/// first episode of each, at the frame with the most valid sides nearest its middle,
/// each cell at its own scale and labelled with the embodiment, its kind, the episode
/// and the frame. Errors: the reader's; invalid_argument for an empty dataset.
Result<Grid> dataset_grid(const shard::Dataset& dataset, const GridOptions& options);

}  // namespace gala::preview
