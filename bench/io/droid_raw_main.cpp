// gala_bench_droid_raw OUT EPISODES STEPS: writes OUT/ep-NNNN/trajectory.h5 (+ metadata)
// DROID-layout episodes for whole-process conversion benchmarks (bench/convert_throughput.sh).
#include <cstdio>
#include <cstdlib>
#include <string>

#include <fmt/format.h>

#include "droid_raw.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s OUT EPISODES STEPS\n", argv[0]);
    return 2;
  }
  const std::filesystem::path out = argv[1];
  const int episodes = std::atoi(argv[2]), steps = std::atoi(argv[3]);
  if (episodes < 1 || steps < 2) {
    std::fprintf(stderr, "EPISODES must be ≥ 1 and STEPS ≥ 2\n");
    return 2;
  }
  for (int i = 0; i < episodes; ++i) {
    const std::string name = fmt::format("ep-{:04}", i);
    gala::io::bench::write_droid_raw_episode(out / name, steps, i, name);
  }
  return 0;
}
