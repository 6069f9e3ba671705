// 8-bit RGB images, the unit every gala picture is drawn into, and their PNG encoding,
// JPEG/PNG decoding, resizing and pasting (OpenCV underneath).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace gala::render {

/// An RGB colour, 8 bits per channel.
using Rgb = std::array<uint8_t, 3>;

/// An 8-bit RGB image, rows top to bottom, 3 bytes per pixel (R, G, B).
struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;

  Image() = default;
  /// A width × height image filled with `background`.
  Image(int width, int height, Rgb background);
  bool empty() const { return width <= 0 || height <= 0; }
  Rgb pixel(int x, int y) const {
    const size_t i = (size_t(y) * size_t(width) + size_t(x)) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
  void set(int x, int y, Rgb c) {
    if (x < 0 || y < 0 || x >= width || y >= height) return;
    const size_t i = (size_t(y) * size_t(width) + size_t(x)) * 3;
    rgb[i] = c[0];
    rgb[i + 1] = c[1];
    rgb[i + 2] = c[2];
  }
};

/// PNG bytes of `image` (lossless; OpenCV's encoder). Errors: internal_error when
/// OpenCV refuses it (e.g. an empty image).
Result<std::string> encode_png(const Image& image);
/// encode_png written to `path` atomically (temporary name, then rename). Errors:
/// io_error naming the path.
Status write_png(const std::filesystem::path& path, const Image& image);
/// Decodes JPEG or PNG bytes to RGB. Errors: invalid_argument when they do not decode.
Result<Image> decode_image(std::string_view bytes);
/// `image` resized to width × height (area interpolation when shrinking, linear when
/// enlarging).
Image resized(const Image& image, int width, int height);
/// Copies `src` into `dst` with its top-left corner at (x, y), clipped to `dst`.
void paste(Image* dst, const Image& src, int x, int y);

}  // namespace gala::render
