// gala-synth: writes the synthetic multi-embodiment benchmark (raw files in the layouts
// gala-convert reads, annotations.jsonl, synth.json) into a folder.
#include "synth/synth.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Write a synthetic multi-embodiment benchmark in the real raw layouts", "gala-synth"};
  std::string out;
  gala::synth::SynthOptions o;
  std::string embodiments = "embodiments";
  bool quiet = false;
  app.add_option("output", out, "output folder (created)")->required();
  app.add_option("--preset", o.preset, "small (a demo) or large (for the tables)")
      ->check(CLI::IsMember({"small", "large"}))
      ->capture_default_str();
  app.add_option("--seed", o.seed, "seed of every random choice")->capture_default_str();
  app.add_option("--episodes", o.episodes, "episodes per embodiment group (default: the preset's)")
      ->check(CLI::PositiveNumber);
  app.add_option("--frames", o.frames, "frames per episode, at least 24 (default: the preset's)")
      ->check(CLI::Range(24, 100000));
  app.add_flag("--images", o.images, "also write camera videos where each layout keeps them");
  app.add_option("--embodiments", embodiments, "the shipped embodiments folder (specs give joint names and limits)")
      ->capture_default_str();
  app.add_flag("-q,--quiet", quiet, "no progress lines");
  return gala::tools::run_tool(app, argc, argv, [&] {
    o.embodiments_dir = embodiments;
    o.progress.quiet = quiet;
    const auto plan = gala::value_or_throw(gala::synth::write_benchmark(out, o));
    if (!quiet)
      gala::log::info("wrote {} episodes in {} groups ({} annotations) to {}", plan.episodes.size(), plan.groups.size(),
                      plan.annotations().size(), out);
    return 0;
  });
}
