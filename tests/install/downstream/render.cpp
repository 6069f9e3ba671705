// gala::render from an installed gala: a point projected and painted, encoded as PNG.
#include <cstdio>

#include "all_headers.h"

int main() {
  gala::render::Image img(32, 32, {255, 255, 255});
  gala::render::Viewport v;
  v.panel = {0, 0, 32, 32};
  v.px_per_m = 100;
  const std::vector<float> xyz = {0.05f, 0.0f, 0.0f};
  gala::render::draw_points(&img, v, xyz, std::vector<gala::render::Rgb>{{200, 0, 0}}, {.radius_px = 0});
  const auto png = gala::render::encode_png(img);
  const bool ok = png.is_ok() && img.pixel(21, 16)[0] == 200;  // 5 px right of the centre (15.5, 15.5)
  std::printf("render: a point at (21, 16), %zu PNG bytes\n", png.is_ok() ? png->size() : size_t(0));
  return ok ? 0 : 1;
}
