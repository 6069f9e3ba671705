// Writes a GR-1-style LeRobot dataset for bench/lerobot_throughput.sh: EPISODES episodes
// of STEPS frames, 44-value state and 12-value action sliced by meta/modality.json (the
// GR-1 layout), one ego-view MP4 camera, version v2.1 or v3.0 (the test fixture's writer).
//
//   gala_bench_lerobot_raw <root> <episodes> <steps> <v2.1|v3.0> [width height]
#include <cstdio>
#include <cstdlib>
#include <string>

#include "../../tests/io/lerobot_fixture.h"

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: gala_bench_lerobot_raw <root> <episodes> <steps> <v2.1|v3.0> [width height]\n");
    return 2;
  }
  namespace ts = gala::test_support;
  ts::LrSpec s;
  s.version = argv[4];
  s.state_dims = 44;
  s.action_dims = 12;
  s.state = [](int64_t e, int f, int i) { return 0.05 + 0.01 * (i % 13) + 0.3 * (0.5 + 0.5 * std::sin(0.1 * f + e)); };
  s.action = [](int64_t e, int f, int i) { return 0.05 + 0.01 * (i % 6) + 0.3 * (0.5 + 0.5 * std::sin(0.1 * f + e)); };
  s.modality = R"({"state": {"left_arm": {"start": 0, "end": 7}, "left_hand": {"start": 7, "end": 13},
    "left_leg": {"start": 13, "end": 19}, "neck": {"start": 19, "end": 22}, "right_arm": {"start": 22, "end": 29},
    "right_hand": {"start": 29, "end": 35}, "right_leg": {"start": 35, "end": 41}, "waist": {"start": 41, "end": 44}},
    "action": {"left_hand": {"start": 0, "end": 6}, "right_hand": {"start": 6, "end": 12}}})";
  s.video = true;
  s.video_w = argc > 6 ? std::atoi(argv[5]) : 256;
  s.video_h = argc > 6 ? std::atoi(argv[6]) : 256;
  s.row_group = 1000;
  s.episodes_per_file = 20;
  const int episodes = std::atoi(argv[2]), steps = std::atoi(argv[3]);
  for (int e = 0; e < episodes; ++e) s.episodes.push_back({e, steps, "pick up the pear", 0});
  try {
    ts::write_lerobot(argv[1], s);
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "gala_bench_lerobot_raw: error: %s\n", ex.what());
    return 1;
  }
  return 0;
}
