// Camera frames for the visual branch: stored JPEG → centre square → size × size RGB.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/status.h"

namespace gala::pairs {

/// Decodes `jpeg`, crops the centred square of side min(width, height) (the left/top
/// margin is floor((width − side) / 2)), resizes it to `size` × `size` (area averaging
/// when shrinking, bilinear when enlarging) and writes it to `out` as rows of RGB bytes
/// (size · size · 3). A JPEG whose square side is at least 2, 4 or 8 times `size` is
/// decoded at that reduced scale r first (libjpeg's DCT scaling, itself an average; the
/// crop then starts within r/2 source pixels of the exact centre);
/// other formats OpenCV reads (PNG in tests) are decoded whole. Errors: data_loss when
/// the bytes do not decode, invalid_argument for size < 1.
Status decode_square_rgb(std::string_view jpeg, int size, uint8_t* out);

/// Width and height from a JPEG's frame header (SOFn), without decoding; false when
/// `bytes` is not a JPEG or no frame header comes before the scan.
bool jpeg_size(std::string_view bytes, int* width, int* height);

}  // namespace gala::pairs
