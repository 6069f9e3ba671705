// MP4 (or any FFMPEG-readable video) → resized JPEG frames, through OpenCV.
#include "io/video.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>

namespace gala::io {

std::pair<int, int> scaled_size(int source_width, int source_height, int width) {
  if (width <= 0 || source_width <= 0) return {source_width, source_height};
  const int h = int(std::lround(double(width) * source_height / source_width));
  return {width, std::max(1, h)};
}

shard::CameraIntrinsics scale_intrinsics(const shard::CameraIntrinsics& k, int source_width, int source_height,
                                         int width, int height) {
  if (source_width <= 0 || source_height <= 0) return k;
  const double sx = double(width) / source_width, sy = double(height) / source_height;
  return {k.fx * sx, k.fy * sy, (k.cx + 0.5) * sx - 0.5, (k.cy + 0.5) * sy - 0.5};
}

Result<VideoJpeg> read_video_jpeg(const std::filesystem::path& path, const VideoJpegOptions& o) {
  const std::string p = path.string();
  if (o.jpeg_quality < 1 || o.jpeg_quality > 100)
    return invalid_argument("JPEG quality " + std::to_string(o.jpeg_quality) + " is not in 1..100", {.path = p});
  if (o.width < 0) return invalid_argument("image width must not be negative", {.path = p});
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return not_found("video file not found", {.path = p});
  cv::VideoCapture cap(p, cv::CAP_FFMPEG);
  if (!cap.isOpened()) return invalid_argument("cannot open video (OpenCV, FFMPEG backend)", {.path = p});
  VideoJpeg out;
  out.fps = cap.get(cv::CAP_PROP_FPS);
  if (!std::isfinite(out.fps) || out.fps < 0) out.fps = 0;
  const std::vector<int> params = {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality};
  cv::Mat frame, resized;
  std::vector<uchar> buf;
  while (o.max_frames < 0 || int64_t(out.jpeg.size()) < o.max_frames) {
    if (!cap.read(frame) || frame.empty()) break;
    if (out.jpeg.empty()) {
      out.source_width = frame.cols;
      out.source_height = frame.rows;
      std::tie(out.width, out.height) = scaled_size(frame.cols, frame.rows, o.width);
    } else if (frame.cols != out.source_width || frame.rows != out.source_height) {
      return invalid_argument("frame " + std::to_string(out.jpeg.size()) + " changes size to " +
                                  std::to_string(frame.cols) + "x" + std::to_string(frame.rows),
                              {.path = p, .frame = int64_t(out.jpeg.size())});
    }
    const cv::Mat* img = &frame;
    if (out.width != frame.cols || out.height != frame.rows) {
      const int interp = out.width < frame.cols ? cv::INTER_AREA : cv::INTER_LINEAR;
      cv::resize(frame, resized, cv::Size(out.width, out.height), 0, 0, interp);
      img = &resized;
    }
    if (!cv::imencode(".jpg", *img, buf, params))
      return internal_error("JPEG encoding failed", {.path = p, .frame = int64_t(out.jpeg.size())});
    out.jpeg.emplace_back(reinterpret_cast<const char*>(buf.data()), buf.size());
  }
  if (out.jpeg.empty() && o.max_frames != 0) return invalid_argument("video has no decodable frames", {.path = p});
  return out;
}

}  // namespace gala::io
