// Renders an episode's point clouds into one real JPEG image per frame (a pinhole camera,
// z-buffered point splats coloured by side and part), stored as a camera stream; gives
// synthetic episodes decodable frames that show the end effector's motion.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "core/status.h"
#include "shard/episode.h"

namespace gala::io {

struct RenderOptions {
  std::string camera = "synthetic_cam";  ///< name of the stored stream (replaces one of the same name)
  int width = 96;                        ///< image width, pixels (1–4096)
  int height = 96;                       ///< image height, pixels (1–4096)
  double fov_deg = 90.0;                 ///< recorded camera: horizontal field of view, degrees (0–170, exclusive)
  double virtual_fov_deg = 45.0;         ///< virtual camera: horizontal field of view, degrees (0–170, exclusive)
  int jpeg_quality = 90;                 ///< JPEG quality, 1–100
  int point_radius_px = 1;               ///< splat radius, pixels (0 = one pixel per point; at most 16)
  std::array<uint8_t, 3> background_rgb = {24, 24, 24};  ///< plain background colour
};

/// The camera a rendering uses (chosen by choose_render_camera).
struct RenderCamera {
  bool virtual_view = false;  ///< false: the recorded camera (pose_frame "camera"); true: the virtual camera
  /// Pose of the camera (OpenCV axes: +x right, +y down, +z forward) in the episode's
  /// reference frame (`pose_frame`), row-major 4×4, metres: p_ref = T_ref_camera · p_camera.
  std::array<double, 16> T_ref_camera{};
  shard::CameraIntrinsics intrinsics;  ///< pixels, OpenCV convention, integer pixel coordinates at pixel centres
  int width = 0, height = 0;           ///< pixels
};

/// Checks every option; invalid_argument naming the field (e.g. field "width").
Status check_render_options(const RenderOptions& options);

/// Pinhole intrinsics of a width × height image with a horizontal field of view:
/// fx = fy = (width / 2) / tan(fov_deg / 2), cx = (width − 1) / 2, cy = (height − 1) / 2
/// (square pixels, principal point at the image centre, pixel centres at integers).
shard::CameraIntrinsics pinhole_intrinsics(int width, int height, double fov_deg);

/// The camera rule (docs/frames.md, "Rendered cameras"):
/// - recorded camera: when pose_frame is "camera" and every valid wrist origin
///   (translation of T_ref_wrist) is at least 0.05 m in front of the camera and projects
///   inside the image with fov_deg, the image is taken by that camera (T_ref_camera =
///   identity, intrinsics from fov_deg);
/// - otherwise a virtual camera (intrinsics from virtual_fov_deg) looks at the centre of
///   the axis-aligned box of all valid points of the episode (reference frame, every
///   frame). For pose_frame "camera" it keeps the recorded camera's axes. For "world"
///   (a robot base frame: +x forward, +z up) it looks back at the robot from in front
///   and above: its optical axis points along (−cos 30°, 0, −sin 30°), image right is
///   +y and image up leans toward +z. Its distance from the centre is the smallest at
///   which every valid point of the episode projects inside the central 85% of the
///   image and lies at least 0.05 m in front, but at least 0.1 m.
/// Deterministic. Errors: the episode's shape errors, invalid_argument for bad options.
Result<RenderCamera> choose_render_camera(const shard::Episode& episode, const RenderOptions& options);

/// One frame as JPEG bytes: every valid side's points are mapped to the camera by
/// T_camera_ref · T_ref_wrist, projected with the intrinsics (points less than 0.01 m in
/// front are dropped) and splatted as discs of point_radius_px; the nearest point wins
/// each pixel (ties: the earlier point, left side before right). Colours:
/// render_colour_rgb(side, part id). The image is built in OpenCV's BGR order, so the JPEG
/// decodes to the documented RGB colours (cv::imdecode gives them back as BGR). Errors:
/// invalid_argument for a frame out of range or bad options.
Result<std::string> render_frame_jpeg(const shard::Episode& episode, const RenderCamera& camera, int frame,
                                      const RenderOptions& options);

/// Colour (RGB) of a point of `side` with part id `part`: render::side_part_colour, the
/// palette every gala picture shares (right parts 0–5 red, yellow, green, magenta,
/// orange, pink; left parts 0–5 blue, cyan, violet, teal, light blue, lime; part mod 6).
std::array<uint8_t, 3> render_colour_rgb(Side side, int part);

/// Renders every frame of `episode` with choose_render_camera's camera and stores the
/// stream: name options.camera, the options' size and intrinsics, one JPEG per frame (a
/// frame with no valid side is plain background). A stream of the same name is replaced,
/// others are kept. The chosen camera is recorded in the episode's attributes as
/// attributes["rendered_cameras"][name] = {"view": "recorded" | "virtual",
/// "T_ref_camera": 16 numbers, row-major}. Same episode and options → same bytes.
/// Errors: invalid_argument (null episode, bad options naming the field, bad shapes).
Status add_rendered_camera(shard::Episode* episode, const RenderOptions& options = {});

}  // namespace gala::io
