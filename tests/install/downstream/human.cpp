// gala::human from an installed gala: a synthetic MANO model.
#include <cstdio>

#include "all_headers.h"

int main() {
  auto m = gala::human::make_synthetic_mano(gala::human::Side::kRight);
  if (!m.is_ok()) {
    std::fprintf(stderr, "%s\n", m.status().to_string().c_str());
    return 1;
  }
  std::printf("human: synthetic %s MANO model\n", std::string(gala::human::side_name(gala::human::Side::kRight)).c_str());
  return 0;
}
