// JPEG decoding and square resampling with OpenCV (kept out of the public headers).
#include "pairs/image.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace gala::pairs {

Status decode_square_rgb(std::string_view jpeg, int size, uint8_t* out) {
  if (size < 1) return invalid_argument("image size must be at least 1 pixel", ErrorContext{.field = "image_size"});
  if (jpeg.empty()) return data_loss("empty image");
  const cv::Mat bytes(1, int(jpeg.size()), CV_8UC1, const_cast<char*>(jpeg.data()));
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(bytes, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    bgr.release();
  }
  if (bgr.empty()) return data_loss("camera frame does not decode as an image");
  const int side = std::min(bgr.cols, bgr.rows);
  const cv::Mat square = bgr(cv::Rect((bgr.cols - side) / 2, (bgr.rows - side) / 2, side, side));
  // the output buffer is the destination: no copy after the resize and colour swap
  cv::Mat resized;
  if (side == size) {
    resized = square;
  } else {
    cv::resize(square, resized, cv::Size(size, size), 0, 0, side > size ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  cv::Mat rgb(size, size, CV_8UC3, out);
  cv::cvtColor(resized, rgb, cv::COLOR_BGR2RGB);
  return Status::ok();
}

}  // namespace gala::pairs
