// gala::core from an installed gala: hashing (xxHash, linked privately by the library).
#include <cstdio>

#include "all_headers.h"

int main() {
  const std::string h = gala::hex64(gala::xxh64("gala"));
  std::printf("core: xxh64(gala) = %s\n", h.c_str());
  return h.size() == 16 ? 0 : 1;
}
