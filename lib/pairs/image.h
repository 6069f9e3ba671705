// Camera frames for the visual branch: stored JPEG → centre square → size × size RGB.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/status.h"

namespace gala::pairs {

/// Decodes `jpeg`, crops the centred square of side min(width, height) (the left/top
/// margin is floor((width − side) / 2)), resizes it to `size` × `size` (area averaging
/// when shrinking, bilinear when enlarging) and writes it to `out` as rows of RGB bytes
/// (size · size · 3). Errors: data_loss when the bytes do not decode, invalid_argument
/// for size < 1.
Status decode_square_rgb(std::string_view jpeg, int size, uint8_t* out);

}  // namespace gala::pairs
