// MP4 (or any FFMPEG-readable video) → resized JPEG frames, through OpenCV.
#include "io/video.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <fmt/format.h>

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

namespace {

/// A decoded frame and its presentation time.
struct TimedFrame {
  cv::Mat image;
  double t = 0;
  int stored = -1;  // index into the encoded frames, -1 until encoded
};

/// Resizes and encodes `f` into `encoded` once; returns its index there.
Result<int> encode_once(TimedFrame& f, const VideoJpeg& v, const std::vector<int>& params,
                        std::vector<std::string>& encoded, const std::string& path) {
  if (f.stored >= 0) return f.stored;
  cv::Mat resized;
  const cv::Mat* img = &f.image;
  if (v.width != f.image.cols || v.height != f.image.rows) {
    const int interp = v.width < f.image.cols ? cv::INTER_AREA : cv::INTER_LINEAR;
    cv::resize(f.image, resized, cv::Size(v.width, v.height), 0, 0, interp);
    img = &resized;
  }
  std::vector<uchar> buf;
  if (!cv::imencode(".jpg", *img, buf, params)) return internal_error("JPEG encoding failed", {.path = path});
  encoded.emplace_back(reinterpret_cast<const char*>(buf.data()), buf.size());
  f.stored = int(encoded.size()) - 1;
  return f.stored;
}

/// Opens `p`, seeking to `seek_s` (seconds) when positive.
Result<cv::VideoCapture> open_at(const std::string& p, double seek_s) {
  cv::VideoCapture cap(p, cv::CAP_FFMPEG);
  if (!cap.isOpened()) return invalid_argument("cannot open video (OpenCV, FFMPEG backend)", {.path = p});
  if (seek_s > 0) cap.set(cv::CAP_PROP_POS_MSEC, seek_s * 1000.0);
  return cap;
}

}  // namespace

Result<VideoJpeg> read_video_jpeg_at(const std::filesystem::path& path, std::span<const double> times,
                                     double tolerance_s, const VideoJpegOptions& o) {
  const std::string p = path.string();
  if (o.jpeg_quality < 1 || o.jpeg_quality > 100)
    return invalid_argument("JPEG quality " + std::to_string(o.jpeg_quality) + " is not in 1..100", {.path = p});
  if (o.width < 0) return invalid_argument("image width must not be negative", {.path = p});
  for (size_t i = 1; i < times.size(); ++i)
    if (!(times[i] >= times[i - 1]))
      return invalid_argument(fmt::format("frame times decrease ({} s after {} s)", times[i], times[i - 1]),
                              {.path = p, .frame = int64_t(i)});
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return not_found("video file not found", {.path = p});
  // start a second early: a seek lands on a key frame at or before the time asked
  const double seek_s = times.empty() ? 0 : times.front() - 1.0;
  GALA_ASSIGN_OR_RETURN(cv::VideoCapture cap, open_at(p, seek_s));
  VideoJpeg out;
  out.fps = cap.get(cv::CAP_PROP_FPS);
  if (!std::isfinite(out.fps) || out.fps < 0) out.fps = 0;
  const std::vector<int> params = {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality};
  std::vector<std::string> encoded;
  std::vector<int> pick(times.size(), -1);
  out.frame_time_s.assign(times.size(), 0);
  TimedFrame prev, cur;
  bool have_prev = false, first = true;
  int64_t decoded = 0;
  size_t j = 0;
  while (j < times.size()) {
    if (!cap.read(cur.image) || cur.image.empty()) break;
    cur.t = cap.get(cv::CAP_PROP_POS_MSEC) / 1000.0;
    cur.stored = -1;
    if (first) {
      first = false;
      if (seek_s > 0 && cur.t > times.front() + tolerance_s) {
        // the container seeked past the first time: decode from the start instead
        GALA_ASSIGN_OR_RETURN(cap, open_at(p, 0));
        first = true;
        continue;
      }
      out.source_width = cur.image.cols;
      out.source_height = cur.image.rows;
      std::tie(out.width, out.height) = scaled_size(cur.image.cols, cur.image.rows, o.width);
    } else if (cur.image.cols != out.source_width || cur.image.rows != out.source_height) {
      return invalid_argument(fmt::format("frame at {} s changes size to {}x{}", cur.t, cur.image.cols, cur.image.rows),
                              {.path = p});
    }
    ++decoded;
    // every time at or before this frame takes the nearer of the previous frame and this one
    for (; j < times.size() && times[j] <= cur.t; ++j) {
      TimedFrame& best = have_prev && times[j] - prev.t < cur.t - times[j] ? prev : cur;
      GALA_ASSIGN_OR_RETURN(pick[j], encode_once(best, out, params, encoded, p));
      out.frame_time_s[j] = best.t;
    }
    prev.image = cur.image.clone();
    prev.t = cur.t;
    prev.stored = cur.stored;
    have_prev = true;
  }
  if (decoded == 0 && !times.empty()) return invalid_argument("video has no decodable frames", {.path = p});
  for (; j < times.size(); ++j) {  // after the last frame: the last frame
    GALA_ASSIGN_OR_RETURN(pick[j], encode_once(prev, out, params, encoded, p));
    out.frame_time_s[j] = prev.t;
  }
  for (size_t i = 0; i < times.size(); ++i)
    if (!(std::abs(out.frame_time_s[i] - times[i]) <= tolerance_s))
      return invalid_argument(fmt::format("no video frame within {} s of {} s (nearest at {} s)", tolerance_s,
                                          times[i], out.frame_time_s[i]),
                              {.path = p, .frame = int64_t(i)});
  out.jpeg.resize(times.size());
  for (size_t i = 0; i < times.size(); ++i) out.jpeg[i] = encoded[size_t(pick[i])];
  return out;
}

}  // namespace gala::io
