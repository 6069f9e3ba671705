// Video files to per-frame JPEG bytes for camera streams in shards (OpenCV with its
// FFMPEG backend): decode, resize keeping the aspect ratio, encode.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "core/status.h"
#include "shard/episode.h"

namespace gala::io {

struct VideoJpegOptions {
  int width = 0;            ///< stored width in pixels (height keeps the aspect ratio); 0 = source size
  int jpeg_quality = 90;    ///< JPEG quality, 1–100
  int64_t max_frames = -1;  ///< stop after this many frames (< 0: every frame)
};

/// The frames of one video as JPEG images.
struct VideoJpeg {
  int source_width = 0, source_height = 0;  ///< decoded frame size, pixels
  int width = 0, height = 0;                ///< stored (resized) size, pixels
  double fps = 0;                           ///< container frame rate, Hz (0 when unknown)
  std::vector<std::string> jpeg;            ///< one JPEG per decoded frame, in order
  /// read_video_jpeg_at: per requested time, the presentation time (s) of the frame
  /// stored for it (empty from read_video_jpeg)
  std::vector<double> frame_time_s;
};

/// Decodes `path` frame by frame, resizes each frame to options.width (area
/// interpolation when shrinking, linear when enlarging) and encodes it as JPEG
/// (colour order as decoded, i.e. the video's colours). Deterministic for a given file.
/// Errors: not_found (no file), invalid_argument (OpenCV cannot open or decode it, or a
/// bad option), with the path.
Result<VideoJpeg> read_video_jpeg(const std::filesystem::path& path, const VideoJpegOptions& options = {});

/// The frames shown at `times_s` (seconds of the video's own clock, from the first
/// frame's presentation time 0; non-decreasing): for each time the decoded frame whose
/// presentation time is nearest, resized and encoded as read_video_jpeg does (a frame
/// picked twice is encoded once). Decodes from a little before the first time (a seek,
/// checked against the frame times and redone from the start when the container seeks
/// late), so one episode of a long concatenated video costs its own frames only.
/// options.max_frames is ignored. Errors: those of read_video_jpeg; invalid_argument
/// naming the path and the index of the time (as frame) when no frame lies within
/// `tolerance_s` of it ("no video frame within 0.0001 s of 2.35 s (nearest at 2.4 s)"),
/// or when the times decrease.
Result<VideoJpeg> read_video_jpeg_at(const std::filesystem::path& path, std::span<const double> times_s,
                                     double tolerance_s, const VideoJpegOptions& options = {});

/// Stored size for a source size and a requested width (0 = keep): height =
/// round(width · source_height / source_width), at least 1.
std::pair<int, int> scaled_size(int source_width, int source_height, int width);

/// Pinhole intrinsics of a source image mapped onto a resized image (pixel-centre
/// convention: u' + 0.5 = s · (u + 0.5)).
shard::CameraIntrinsics scale_intrinsics(const shard::CameraIntrinsics& k, int source_width, int source_height,
                                         int width, int height);

}  // namespace gala::io
