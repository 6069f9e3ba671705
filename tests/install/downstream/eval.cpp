// gala::eval from an installed gala: average precision of a ranking.
#include <cmath>
#include <cstdio>

#include "all_headers.h"

int main() {
  const double ap = gala::eval::average_precision({1, 0, 1});
  std::printf("eval: average precision %.4f\n", ap);
  return std::abs(ap - (1.0 + 2.0 / 3.0) / 2.0) < 1e-9 ? 0 : 1;
}
