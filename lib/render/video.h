// MP4 videos of Images (OpenCV's VideoWriter, MPEG-4 part 2 "mp4v" through its FFMPEG
// backend), written under a temporary name and renamed when closed.
#pragma once

#include <filesystem>
#include <memory>

#include "core/status.h"
#include "render/image.h"

namespace gala::render {

class VideoWriter {
 public:
  /// Opens `path` (.mp4) for frames of width × height pixels (both even, at least 2) at
  /// `fps` frames per second (> 0). Errors: invalid_argument for a bad size or rate,
  /// io_error naming the path when OpenCV cannot open the encoder.
  static Result<VideoWriter> open(const std::filesystem::path& path, int width, int height, double fps);
  VideoWriter(VideoWriter&&) noexcept;
  VideoWriter& operator=(VideoWriter&&) noexcept;
  /// Removes the unfinished file unless close() succeeded.
  ~VideoWriter();

  /// Appends one frame (its size must be the video's). Errors: invalid_argument for
  /// another size, io_error after close().
  Status write(const Image& frame);
  /// Finishes the file and renames it to the path given to open(). Errors: io_error.
  Status close();
  int frames_written() const;

 private:
  struct Impl;
  explicit VideoWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace gala::render
