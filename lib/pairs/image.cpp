// JPEG decoding and square resampling with OpenCV (kept out of the public headers).
#include "pairs/image.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace gala::pairs {

bool jpeg_size(std::string_view b, int* width, int* height) {
  const auto u8 = [&](size_t i) { return unsigned(static_cast<unsigned char>(b[i])); };
  if (b.size() < 4 || u8(0) != 0xFF || u8(1) != 0xD8) return false;
  size_t i = 2;
  while (i + 4 <= b.size()) {
    if (u8(i) != 0xFF) return false;
    const unsigned m = u8(i + 1);
    if (m == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD7)) {  // markers without a length
      i += 2;
      continue;
    }
    const size_t len = (u8(i + 2) << 8) | u8(i + 3);
    // start of frame (every SOFn; C4 DHT, C8 JPG and CC DAC are not frames)
    if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) {
      if (i + 9 > b.size()) return false;
      *height = int((u8(i + 5) << 8) | u8(i + 6));
      *width = int((u8(i + 7) << 8) | u8(i + 8));
      return *width > 0 && *height > 0;
    }
    if (m == 0xDA || len < 2) return false;  // scan data before any frame header
    i += 2 + len;
  }
  return false;
}

Status decode_square_rgb(std::string_view jpeg, int size, uint8_t* out) {
  if (size < 1) return invalid_argument("image size must be at least 1 pixel", ErrorContext{.field = "image_size"});
  if (jpeg.empty()) return data_loss("empty image");
  const cv::Mat bytes(1, int(jpeg.size()), CV_8UC1, const_cast<char*>(jpeg.data()));
  // a large JPEG is decoded at 1/2, 1/4 or 1/8 scale (libjpeg's DCT scaling averages, and
  // is several times faster than decoding everything) while its square side stays at
  // least `size`; the area resize below does the rest
  int flags = cv::IMREAD_COLOR;
  int w = 0, h = 0;
  if (jpeg_size(jpeg, &w, &h)) {
    const int side = std::min(w, h);
    if (side >= 8 * size) {
      flags = cv::IMREAD_REDUCED_COLOR_8;
    } else if (side >= 4 * size) {
      flags = cv::IMREAD_REDUCED_COLOR_4;
    } else if (side >= 2 * size) {
      flags = cv::IMREAD_REDUCED_COLOR_2;
    }
  }
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(bytes, flags);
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
