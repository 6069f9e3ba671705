// gala-convert: raw datasets → shards, one subcommand per input format; batch runs split
// with --part i/N and merged with `gala-convert merge`; `gala-convert rewrite` brings a
// dataset to the current shard format; `gala-convert combine` makes one dataset of several.
#include "convert_common.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Convert raw datasets into gala shards (one subcommand per format)", "gala-convert"};
  app.require_subcommand(1);
  std::vector<gala::tools::ConvertCommand> commands = {
      gala::tools::add_synthetic_command(app), gala::tools::add_mano_command(app),
      gala::tools::add_egodex_command(app),    gala::tools::add_droid_command(app),
      gala::tools::add_joints_command(app),    gala::tools::add_merge_command(app),
      gala::tools::add_rewrite_command(app),   gala::tools::add_combine_command(app),
  };
#ifdef GALA_HAVE_LEROBOT
  commands.push_back(gala::tools::add_lerobot_command(app));  // built with Arrow (docs/building.md)
#endif
  return gala::tools::run_tool(app, argc, argv, [&] {
    for (const auto& c : commands)
      if (c.app->parsed()) return c.run();
    return 2;
  });
}
