// libFuzzer entry points over a harness. `-gala_seeds=DIR` writes the harness's seed
// corpus into DIR and exits (libFuzzer ignores the unknown flag).
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "fuzz_util.h"

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  for (int i = 1; i < *argc; ++i)
    if (std::strncmp((*argv)[i], "-gala_seeds=", 12) == 0) {
      gala::fuzz::write_seeds((*argv)[i] + 12);
      std::exit(0);
    }
  gala::fuzz::init();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  gala::fuzz::run_one(data, size);
  return 0;
}
