// Image encoding, decoding and copying with OpenCV; an Image's pixels are wrapped, not
// copied, by a cv::Mat header (OpenCV's BGR order matters only at the codecs).
#include "render/image.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>

#include "core/file.h"

namespace gala::render {

Image::Image(int w, int h, Rgb background) : width(w), height(h) {
  rgb.resize(size_t(std::max(w, 0)) * size_t(std::max(h, 0)) * 3);
  for (size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = background[0];
    rgb[i + 1] = background[1];
    rgb[i + 2] = background[2];
  }
}

namespace {
cv::Mat wrap(const Image& image) {
  return cv::Mat(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.rgb.data()));
}
}  // namespace

Result<std::string> encode_png(const Image& image) {
  if (image.empty()) return internal_error("cannot encode an empty image as PNG");
  cv::Mat bgr;
  cv::cvtColor(wrap(image), bgr, cv::COLOR_RGB2BGR);
  std::vector<uchar> png;
  if (!cv::imencode(".png", bgr, png)) return internal_error("OpenCV could not encode a PNG");
  return std::string(png.begin(), png.end());
}

Status write_png(const std::filesystem::path& path, const Image& image) {
  GALA_ASSIGN_OR_RETURN(const std::string png, encode_png(image));
  return write_file_atomic(path.string(), png);
}

Result<Image> decode_image(std::string_view bytes) {
  const cv::Mat raw(1, int(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  const cv::Mat bgr = bytes.empty() ? cv::Mat() : cv::imdecode(raw, cv::IMREAD_COLOR);
  if (bgr.empty()) return invalid_argument("the image bytes do not decode (not a JPEG or PNG)");
  Image out(bgr.cols, bgr.rows, {0, 0, 0});
  cv::Mat dst = wrap(out);
  cv::cvtColor(bgr, dst, cv::COLOR_BGR2RGB);
  return out;
}

Image resized(const Image& image, int width, int height) {
  Image out(width, height, {0, 0, 0});
  if (image.empty() || out.empty()) return out;
  cv::Mat dst = wrap(out);
  const bool shrink = width < image.width || height < image.height;
  cv::resize(wrap(image), dst, dst.size(), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

void paste(Image* dst, const Image& src, int x, int y) {
  const int x0 = std::max(x, 0), y0 = std::max(y, 0);
  const int x1 = std::min(x + src.width, dst->width), y1 = std::min(y + src.height, dst->height);
  if (x1 <= x0 || y1 <= y0) return;
  cv::Mat d = wrap(*dst);
  wrap(src)(cv::Rect(x0 - x, y0 - y, x1 - x0, y1 - y0)).copyTo(d(cv::Rect(x0, y0, x1 - x0, y1 - y0)));
}

}  // namespace gala::render
