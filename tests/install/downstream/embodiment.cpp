// gala::embodiment from an installed gala: loads a shipped embodiment (URDF, meshes
// through assimp, CGAL mesh check, Embree culling: the library's private dependencies).
#include <cstdio>

#include "all_headers.h"

int main(int argc, char** argv) {
  if (argc < 3) return 2;
  auto e = gala::embodiment::Embodiment::load(std::string(argv[2]) + "/embodiments/robotiq_2f85");
  if (!e.is_ok()) {
    std::fprintf(stderr, "%s\n", e.status().to_string().c_str());
    return 1;
  }
  std::printf("embodiment: loaded %s\n", e.value()->name().c_str());
  return 0;
}
