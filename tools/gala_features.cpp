// gala-features: writes feature sidecars (.glf, docs/formats/features.md) of the
// study's baselines; `native` is the native-kinematics baseline (joint-state change
// per transition). The work is gala::eval (lib/eval/native_features.h).
#include <fmt/format.h>

#include <iostream>

#include "eval/native_features.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Feature files (.glf) of the study's baselines, scored by gala-probe and gala-retrieval --features",
               "gala-features"};
  app.require_subcommand(1);
  CLI::App* native = app.add_subcommand(
      "native",
      "native kinematics: each transition's feature is the joint-state change q(goal) - q(start) over the union of "
      "the dataset's state names");
  std::string dataset, annotations, out;
  gala::eval::NativeFeatureOptions o;
  native->add_option("dataset", dataset, "dataset folder, manifest or shard")->required();
  native->add_option("--horizon", o.horizon,
                     "dense: every pair (s, s + H) with a side valid at both ends; with --annotations, the goal of "
                     "lines without one")
      ->check(CLI::PositiveNumber);
  native->add_option("--annotations", annotations,
                     "JSON Lines of annotated transitions {episode, start, goal, ...}: one row per distinct one");
  native->add_flag("--standardise", o.standardise,
                   "z-score each column over the rows that have the entry (absent entries stay 0)");
  native->add_option("-o,--output", out, "the feature file to write")->required();
  return gala::tools::run_tool(app, argc, argv, [&] {
    if (o.horizon <= 0 && annotations.empty())
      throw gala::StatusError(gala::usage_error("give --horizon H (dense) or --annotations FILE"));
    const auto ds = gala::value_or_throw(gala::shard::Dataset::open(dataset));
    gala::pairs::FeatureTable table;
    if (annotations.empty()) {
      table = gala::value_or_throw(gala::eval::native_features(ds, o));
    } else {
      const auto rows = gala::value_or_throw(gala::eval::load_retrieval_annotations(annotations));
      table = gala::value_or_throw(gala::eval::native_features(ds, rows, o, annotations));
    }
    gala::throw_if_error(gala::pairs::write_features(out, table));
    std::cout << fmt::format("{}: {} rows of {} values (native{}{}) from {} episodes\n", out, table.keys.size(),
                             table.dim,
                             annotations.empty() ? fmt::format(", horizon {}", o.horizon) : std::string(", annotated"),
                             o.standardise ? ", standardised" : "", table.episodes.size());
    return 0;
  });
}
