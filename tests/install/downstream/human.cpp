// gala::human from an installed gala: a synthetic MANO model.
#include <cstdio>

#include "all_headers.h"

int main() {
  auto m = gala::human::make_synthetic_mano(gala::Side::kRight);
  if (!m.is_ok()) {
    std::fprintf(stderr, "%s\n", m.status().to_string().c_str());
    return 1;
  }
  std::printf("human: synthetic %s MANO model\n", gala::to_string(gala::Side::kRight));
  return 0;
}
