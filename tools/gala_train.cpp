// gala-train: trains the reference latent-action model from a YAML configuration
// (docs/tools/gala-train.md); the work is gala::train::Trainer.
#include <fmt/format.h>

#include "tool_main.h"
#include "train/distributed.h"
#include "train/trainer.h"

int main(int argc, char** argv) {
  CLI::App app{"Train the reference geometric latent-action model (UEMR) on gala shards", "gala-train"};
  std::string config, dataset, output, resume, device, dist_file;
  int64_t steps = -1;
  int threads = 0;
  std::vector<std::string> settings;
  bool quiet = false, bind_cores = false;
  app.add_option("config", config, "YAML configuration")->required();
  app.add_option("--dataset", dataset,
                 "dataset (replaces the configuration's data.dataset, data.datasets or data.fixed_pairs)");
  app.add_option("--output", output, "run folder (overrides output)");
  app.add_option("--resume", resume, "continue from this checkpoint");
  app.add_option("--steps", steps, "total steps (overrides train.steps)")->check(CLI::NonNegativeNumber);
  app.add_option("--device", device, "cpu, cuda or auto (overrides device)")
      ->check(CLI::IsMember({"cpu", "cuda", "auto"}));
  app.add_option("--threads", threads, "torch threads (overrides threads)")->check(CLI::PositiveNumber);
  app.add_option("--set", settings, "KEY=VALUE: override one configuration key (dotted path, YAML value); repeatable")
      ->allow_extra_args(false);
  app.add_option("--dist-file", dist_file,
                 "data-parallel rendezvous through this file on a shared folder (as GALA_DIST_FILE; ranks from "
                 "RANK/WORLD_SIZE or Slurm, docs/distributed.md)");
  app.add_flag("--bind-cores", bind_cores,
               "bind this rank to its own share of the CPUs it may run on, split among the job's processes on "
               "this machine (LOCAL_WORLD_SIZE; docs/distributed.md); not with a launcher that binds itself");
  app.add_flag("-q,--quiet", quiet, "no progress lines");
  return gala::tools::run_tool(app, argc, argv, [&] {
    gala::train::tune_allocator_for_training();
    nlohmann::json patch = nlohmann::json::object();
    for (const auto& s : settings) gala::throw_if_error(gala::train::merge_setting(s, &patch));
    if (!dataset.empty()) {
      // one data source: the merge patch's nulls remove the configuration's others
      patch["data"]["dataset"] = dataset;
      patch["data"]["datasets"] = nullptr;
      patch["data"]["fixed_pairs"] = nullptr;
    }
    if (!output.empty()) patch["output"] = output;
    if (steps >= 0) patch["train"]["steps"] = steps;
    if (!device.empty()) patch["device"] = device;
    if (threads > 0) patch["threads"] = threads;
    const auto cfg = gala::value_or_throw(gala::train::load_config(config, patch));
    // a data-parallel job's ranks from torchrun's or Slurm's environment (one process otherwise)
    if (!dist_file.empty()) ::setenv("GALA_DIST_FILE", dist_file.c_str(), 1);
    const auto dist = gala::value_or_throw(gala::train::distributed_from_environment());
    if (bind_cores) {
      // before the trainer starts its threads, which inherit the binding
      const auto cpus = gala::value_or_throw(gala::train::bind_to_cores(dist));
      if (!quiet && dist.rank == 0)
        gala::log::info("rank 0 bound to CPUs {} (local rank 0 of {})", fmt::join(cpus, ","), dist.local_world_size);
      if (cfg.threads > int(cpus.size()))
        gala::log::warn("rank {}: {} torch threads share the {} CPUs it is bound to (--threads {} fits them)", dist.rank,
                        cfg.threads, cpus.size(), cpus.size());
    }
    auto trainer = gala::value_or_throw(gala::train::Trainer::create(cfg, dist));
    if (!resume.empty()) gala::throw_if_error(trainer->resume(resume));
    return gala::tools::report(trainer->run(quiet));
  });
}
