// gala::pairs from an installed gala: the sampler's epoch permutation.
#include <cstdio>

#include "all_headers.h"

int main() {
  const uint64_t key = gala::pairs::epoch_key(1, 0);
  const uint64_t i = gala::pairs::permute_index(3, 10, key);
  std::printf("pairs: index 3 of 10 goes to %llu\n", static_cast<unsigned long long>(i));
  return i < 10 ? 0 : 1;
}
