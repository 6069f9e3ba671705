// VideoWriter over cv::VideoWriter: RGB frames converted to OpenCV's BGR, a temporary
// "<name>.tmp-<pid>.mp4" renamed on close.
#include "render/video.h"

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <unistd.h>

#include <system_error>

namespace gala::render {

struct VideoWriter::Impl {
  std::filesystem::path path, tmp;
  int width = 0, height = 0;
  int frames = 0;
  bool closed = false;
  cv::VideoWriter writer;
};

VideoWriter::VideoWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VideoWriter::VideoWriter(VideoWriter&&) noexcept = default;
VideoWriter& VideoWriter::operator=(VideoWriter&&) noexcept = default;

VideoWriter::~VideoWriter() {
  if (!impl_ || impl_->closed) return;
  impl_->writer.release();
  std::error_code ec;
  std::filesystem::remove(impl_->tmp, ec);
}

Result<VideoWriter> VideoWriter::open(const std::filesystem::path& path, int width, int height, double fps) {
  const ErrorContext where{.path = path.string()};
  if (width < 2 || height < 2 || width % 2 || height % 2)
    return invalid_argument(fmt::format("video size {}x{} must be even and at least 2x2 pixels", width, height), where);
  if (!(fps > 0) || fps > 1000) return invalid_argument(fmt::format("video frame rate {} outside (0, 1000] Hz", fps), where);
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->tmp = path;
  impl->tmp.replace_filename(fmt::format("{}.tmp-{}.mp4", path.stem().string(), getpid()));
  impl->width = width;
  impl->height = height;
  if (!impl->writer.open(impl->tmp.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps,
                         cv::Size(width, height), true))
    return io_error("OpenCV cannot open an MP4 (mp4v) encoder for this file", where);
  return VideoWriter(std::move(impl));
}

Status VideoWriter::write(const Image& frame) {
  if (impl_->closed) return io_error("the video is already closed", ErrorContext{.path = impl_->path.string()});
  if (frame.width != impl_->width || frame.height != impl_->height)
    return invalid_argument(fmt::format("frame of {}x{} pixels in a {}x{} video", frame.width, frame.height,
                                        impl_->width, impl_->height),
                            ErrorContext{.path = impl_->path.string(), .frame = impl_->frames});
  const cv::Mat rgb(frame.height, frame.width, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  impl_->writer.write(bgr);
  ++impl_->frames;
  return Status::ok();
}

Status VideoWriter::close() {
  const ErrorContext where{.path = impl_->path.string()};
  if (impl_->closed) return Status::ok();
  impl_->writer.release();
  std::error_code ec;
  std::filesystem::rename(impl_->tmp, impl_->path, ec);
  if (ec) {
    std::filesystem::remove(impl_->tmp, ec);
    return io_error("cannot move the finished video into place: " + ec.message(), where);
  }
  impl_->closed = true;
  return Status::ok();
}

int VideoWriter::frames_written() const { return impl_->frames; }

}  // namespace gala::render
