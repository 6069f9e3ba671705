// gala-inspect: summarises a dataset, a shard or an episode, and exports a frame's
// clouds to PLY or PCD.
#include <iostream>

#include "io/cloud_export.h"
#include "shard/summary.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Summarise gala datasets, shards and episodes; export frame clouds to PLY/PCD", "gala-inspect"};
  std::string input, episode, export_path, side = "both";
  int frame = 0;
  bool json = false, ascii = false;
  double left_offset = 0.0;
  app.add_option("input", input, "dataset folder, manifest.json or .gshard file")->required();
  app.add_option("-e,--episode", episode, "episode id (or #N for the N-th episode of the input)");
  app.add_option("-f,--frame", frame, "frame index for --export")->capture_default_str();
  app.add_option("--export", export_path, "write the frame's clouds to this .ply or .pcd file (needs --episode)");
  app.add_option("--side", side, "side to export")
      ->check(CLI::IsMember({"left", "right", "both"}))
      ->capture_default_str();
  app.add_option("--left-offset", left_offset, "shift left-hand points by this much along +y when exporting both (m)");
  app.add_flag("--ascii", ascii, "ASCII instead of binary PLY/PCD");
  app.add_flag("--json", json, "print the summary as JSON");
  return gala::tools::run_tool(app, argc, argv, [&]() -> int {
    if (!export_path.empty() && episode.empty()) {
      gala::log::error("--export needs --episode");
      return 2;
    }
    const auto dataset = gala::value_or_throw(gala::shard::Dataset::open(input));
    if (episode.empty()) {
      const auto d = gala::shard::describe_dataset(dataset);
      std::cout << (json ? d.dump(1) + "\n" : gala::shard::format_dataset_summary(d));
      return 0;
    }
    int64_t index = -1;
    if (episode.size() > 1 && episode[0] == '#') {
      index = std::stoll(episode.substr(1));
      if (index < 0 || index >= dataset.num_episodes()) {
        gala::log::error("episode {} out of range (the input has {} episodes)", episode, dataset.num_episodes());
        return 2;
      }
    } else {
      index = dataset.find(episode);
      if (index < 0) {
        gala::log::error("no episode '{}', {}", episode, input);
        return 1;
      }
    }
    const auto view = gala::value_or_throw(dataset.episode(index));
    if (!export_path.empty()) {
      gala::io::ExportOptions o;
      if (side != "both") o.side = gala::parse_side(side).value();
      o.binary = !ascii;
      o.left_offset_y_m = left_offset;
      if (const auto s = gala::io::export_frame_clouds(view, frame, export_path, o); !s.is_ok())
        return gala::tools::report(s);
      gala::log::info("wrote frame {} of episode {} to {}", frame, view.id(), export_path);
      return 0;
    }
    const auto d = gala::shard::describe_episode(view);
    std::cout << (json ? d.dump(1) + "\n" : gala::shard::format_episode_summary(d));
    return 0;
  });
}
