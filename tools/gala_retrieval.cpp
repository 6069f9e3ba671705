// gala-retrieval: cross-embodiment retrieval metrics (R@1, P@k, mAP) over annotated
// transitions, given as ready-made items (JSON Lines of {embodiment, label, feature}) or
// as annotations plus the latent-code sidecars of gala-encode and feature files (any
// span); --track robot-only leaves the human items out; the work is gala::eval.
#include <iostream>

#include "eval/retrieval.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Cross-embodiment latent-action retrieval: R@1, P@k and mAP, macro-averaged", "gala-retrieval"};
  std::string input, annotations, dataset, write_items;
  std::vector<std::string> codes, features;
  std::vector<std::string> human;
  std::string track = "all";
  bool json = false;
  gala::eval::RetrievalOptions o;
  app.add_option("items", input, "JSON Lines file: one {embodiment, label, feature} per line");
  app.add_option("--annotations", annotations,
                 "JSON Lines file: one {episode, start, label[, goal, embodiment, side]} per line");
  app.add_option("--codes", codes, "latent-code sidecar (repeatable): the features, concatenated in order")
      ->allow_extra_args(false);
  app.add_option("--features", features,
                 "feature file, .glf (repeatable): its row (episode, start, goal) follows the code blocks; "
                 "without --codes the annotated goal is free")
      ->allow_extra_args(false);
  app.add_option("--track", track, "all items, or robot-only (the human items left out)")
      ->capture_default_str()
      ->check(CLI::IsMember({"all", "robot-only"}));
  app.add_option("--human-embodiment", human,
                 "embodiment taken as human when an item has no embodiment kind from the dataset (repeatable; "
                 "default: mano)")
      ->allow_extra_args(false);
  app.add_flag("--allow-zero-features", o.allow_zero_features,
               "an all-zero feature (no motion) has cosine 0 with every item instead of being an error");
  app.add_option("--dataset", dataset, "dataset folder, manifest or shard: embodiments of unannotated episodes");
  app.add_option("--write-items", write_items, "also write the items built from the annotations (items format)");
  app.add_option("-k", o.precision_k, "k of P@k")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_flag("--json", json, "print the report as JSON");
  return gala::tools::run_tool(app, argc, argv, [&] {
    const auto usage = [](const std::string& what) { throw gala::StatusError(gala::usage_error(what)); };
    const bool from_annotations = !annotations.empty();
    if (input.empty() == !from_annotations)
      usage("give exactly one input: ITEMS.jsonl, or --annotations FILE with --codes or --features files");
    if (from_annotations && codes.empty() && features.empty())
      usage("--annotations needs at least one --codes sidecar or --features file");
    if (!from_annotations && (!codes.empty() || !features.empty() || !dataset.empty() || !write_items.empty()))
      usage("--codes, --features, --dataset and --write-items go with --annotations, not with an items file");
    o.track = track == "robot-only" ? gala::eval::RetrievalTrack::kRobotOnly : gala::eval::RetrievalTrack::kAll;
    if (!human.empty()) o.human_embodiments = human;

    std::vector<gala::eval::RetrievalItem> items;
    if (from_annotations) {
      std::vector<gala::eval::LatentSource> sources;
      for (const auto& c : codes) {
        sources.push_back(gala::value_or_throw(gala::eval::load_latent_source(c)));
        if (sources.back().one_hot)
          gala::log::warn("{} has no codebook in its description: its codes enter the feature one-hot ({} values each)",
                          c, sources.back().codes.codebook_size);
      }
      std::vector<gala::eval::FeatureSource> feature_sources;
      for (const auto& f : features) feature_sources.push_back(gala::value_or_throw(gala::eval::load_feature_source(f)));
      std::optional<gala::shard::Dataset> ds;
      if (!dataset.empty()) ds = gala::value_or_throw(gala::shard::Dataset::open(dataset));
      const auto rows = gala::value_or_throw(gala::eval::load_retrieval_annotations(annotations));
      items = gala::value_or_throw(
          gala::eval::build_retrieval_items(rows, sources, feature_sources, ds ? &*ds : nullptr, annotations));
      if (!write_items.empty()) gala::throw_if_error(gala::eval::write_retrieval_items(write_items, items));
    } else {
      items = gala::value_or_throw(gala::eval::load_retrieval_items(input));
    }
    const auto report = gala::value_or_throw(gala::eval::cross_embodiment_retrieval(items, o));
    std::cout << (json ? report.to_json().dump(1) + "\n" : report.to_text());
    return 0;
  });
}
