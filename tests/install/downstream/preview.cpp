// gala::preview from an installed gala: the picture options are checked.
#include <cstdio>

#include "all_headers.h"

int main() {
  gala::preview::PictureOptions o;
  const bool ok_default = gala::preview::check_picture_options(o).is_ok();
  o.panel_px = 8;
  const bool refused = !gala::preview::check_picture_options(o).is_ok();
  std::printf("preview: default options %s, an 8 px panel %s\n", ok_default ? "ok" : "refused",
              refused ? "refused" : "accepted");
  return ok_default && refused ? 0 : 1;
}
