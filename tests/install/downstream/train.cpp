// gala::train from an installed gala: asks for a checkpoint that does not exist (the call
// lives with the libtorch code, so libtorch must link).
#include <cstdio>

#include "all_headers.h"

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  auto info = gala::train::read_checkpoint_info(std::string(argv[1]) + "/no-such-checkpoint.pt");
  if (info.is_ok()) return 1;
  std::printf("train: expected error: %s\n", info.status().to_string().c_str());
  return 0;
}
