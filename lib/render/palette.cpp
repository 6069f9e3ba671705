// The part and side palettes.
#include "render/palette.h"

namespace gala::render {

Rgb part_colour(int part) {
  static constexpr Rgb kPalette[20] = {
      {31, 119, 180},  {255, 127, 14},  {44, 160, 44},   {214, 39, 40},   {148, 103, 189},
      {140, 86, 75},   {227, 119, 194}, {127, 127, 127}, {188, 189, 34},  {23, 190, 207},
      {174, 199, 232}, {255, 187, 120}, {152, 223, 138}, {255, 152, 150}, {197, 176, 213},
      {196, 156, 148}, {247, 182, 210}, {199, 199, 199}, {219, 219, 141}, {158, 218, 229}};
  return kPalette[((part % 20) + 20) % 20];
}

Rgb side_part_colour(Side side, int part) {
  static constexpr Rgb kRight[6] = {{220, 50, 40}, {245, 210, 40}, {60, 200, 80},
                                    {215, 70, 205}, {250, 140, 30}, {250, 175, 190}};
  static constexpr Rgb kLeft[6] = {{40, 80, 225}, {60, 215, 235}, {145, 90, 235},
                                   {30, 150, 130}, {150, 190, 250}, {190, 245, 110}};
  const int k = ((part % 6) + 6) % 6;
  return side == Side::kLeft ? kLeft[k] : kRight[k];
}

}  // namespace gala::render
