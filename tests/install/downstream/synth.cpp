// gala::synth from an installed gala: the timeline of one scripted episode.
#include <cstdio>

#include "all_headers.h"

int main() {
  const gala::synth::EpisodeScript s = gala::synth::make_script(7, "demo-000", 40);
  std::printf("synth: %s, %zu spans\n", gala::synth::instruction(s).c_str(), s.spans.size());
  return s.num_frames == 40 && s.spans.size() >= 7 ? 0 : 1;
}
