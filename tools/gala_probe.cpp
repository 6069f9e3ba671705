// gala-probe: the fine-grained motion probe (paper Sec. IV-A) over a dataset and the
// latent-code sidecars of frozen models and feature files; the work is gala::eval
// (lib/eval/probe.h).
#include <iostream>
#include <sstream>

#include "core/file.h"
#include "eval/probe.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{
      "Fine-grained motion probe: an MLP predicts [dp, dR, dq_finger] of start-goal pairs from the start "
      "state and frozen latent codes; position (cm), rotation (deg) and finger (deg) errors on held-out episodes",
      "gala-probe"};
  std::string dataset, json_out, split = "0.7,0.15";
  std::vector<std::string> codes, features;
  bool no_state = false, quiet = false;
  int num_seeds = 3;
  gala::eval::ProbeInputOptions in;
  gala::eval::MlpOptions mlp;
  app.add_option("dataset", dataset, "dataset folder, manifest or shard")->required();
  app.add_option("--codes", codes, "latent-code sidecar (repeatable): its codes are probe inputs")
      ->allow_extra_args(false);
  app.add_option("--features", features,
                 "feature file, .glf (repeatable): its row (episode, s, s + H) is a probe input, after the codes")
      ->allow_extra_args(false);
  app.add_flag("--no-state", no_state, "leave the start-frame state out of the input");
  app.add_option("--finger-joints", in.finger_joints,
                 "regex (ECMAScript, case-insensitive) picking the finger or gripper "
                 "joints among the state names")
      ->capture_default_str();
  app.add_option("--gripper-scale", in.gripper_rad_per_unit, "radians per unit of a gripper position entry")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--horizon", in.horizon,
                 "frames from start to goal (default: the sidecars' or a dense feature file's; required without them)")
      ->check(CLI::PositiveNumber);
  app.add_option("--split", split, "train,validation fractions of episodes (the rest is test)")->capture_default_str();
  app.add_option("--split-seed", in.split.seed, "seed of the episode split")->capture_default_str();
  app.add_option("--seeds", num_seeds, "MLP seeds 0..N-1 to average over")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--hidden", mlp.hidden, "width of the two hidden layers")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--epochs", mlp.epochs, "most epochs")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--batch", mlp.batch_size, "mini-batch size")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--lr", mlp.learning_rate, "Adam learning rate")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--weight-decay", mlp.weight_decay, "decoupled weight decay")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--patience", mlp.patience, "early-stopping patience, epochs")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  int threads = 0;
  app.add_option("--threads", threads, "seeds trained at once (0: GALA_THREADS or every core)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--json", json_out, "also write the report as JSON to this file");
  app.add_flag("-q,--quiet", quiet, "no progress, only the table and warnings");
  return gala::tools::run_tool(app, argc, argv, [&] {
    if (quiet) gala::log::set_level(gala::log::Level::kWarning);
    {
      std::istringstream s(split);
      char comma = 0;
      if (!(s >> in.split.train >> comma >> in.split.validation) || comma != ',' || !(s >> std::ws).eof())
        throw gala::StatusError(
            gala::usage_error("--split must be two fractions 'train,validation', got '" + split + "'"));
    }
    in.use_state = !no_state;
    const auto ds = gala::value_or_throw(gala::shard::Dataset::open(dataset));
    std::vector<gala::eval::LatentSource> sources;
    for (const auto& c : codes) {
      sources.push_back(gala::value_or_throw(gala::eval::load_latent_source(c)));
      if (sources.back().one_hot)
        gala::log::warn("{} has no codebook in its description: its codes enter the probe one-hot ({} values each)", c,
                        sources.back().codes.codebook_size);
    }
    std::vector<gala::eval::FeatureSource> feature_sources;
    for (const auto& f : features) feature_sources.push_back(gala::value_or_throw(gala::eval::load_feature_source(f)));
    gala::log::info("building probe examples from {} episodes", ds.num_episodes());
    const auto ex = gala::value_or_throw(gala::eval::build_probe_examples(ds, sources, in, feature_sources));
    gala::log::info(
        "{} examples from {} pairs ({} without a side valid at both ends, {} without codes) in {:.2f} s: "
        "{:.0f} examples/s",
        ex.size(), ex.pairs_considered, ex.pairs_no_side, ex.pairs_no_code, ex.build_seconds,
        ex.build_seconds > 0 ? double(ex.size()) / ex.build_seconds : 0.0);
    if (ex.finger_slots == 0) gala::log::warn("no state entry matches the finger-joint regex: no finger error");
    std::vector<uint64_t> seeds;
    for (int i = 0; i < num_seeds; ++i) seeds.push_back(uint64_t(i));
    const int64_t train_n = ex.count(gala::eval::ProbeSplit::kTrain);
    const auto report = gala::value_or_throw(gala::eval::run_probe(
        ex, mlp, seeds,
        [&](const gala::eval::ProbeSeedResult& r) {
          gala::log::info(
              "seed {}: {} epochs (best {}) in {:.2f} s, {:.0f} examples/s; test pos {:.3f} cm, rot {:.3f} deg, "
              "finger {:.3f} deg",
              r.seed, r.fit.epochs_run, r.fit.best_epoch, r.train_seconds,
              r.train_seconds > 0 ? double(train_n) * r.fit.epochs_run / r.train_seconds : 0.0, r.test.position_cm,
              r.test.rotation_deg, r.test.finger_deg);
        },
        threads));
    std::cout << report.to_text();
    if (!json_out.empty()) gala::throw_if_error(gala::write_file_atomic(json_out, report.to_json().dump(1) + "\n"));
    return 0;
  });
}
