// Training throughput of the default model (and the tiny example model) on the built-in
// example data: steps/s, pairs/s and the share of step time spent waiting for data.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "io/camera_render.h"
#include "shard/synthetic.h"
#include "train/trainer.h"

namespace {

using namespace gala;

const std::string& dataset() {
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() / "gala_bench_train";
    std::filesystem::remove_all(d);
    shard::ExampleDatasetOptions o;
    o.gripper_episodes = 4;
    o.hand_episodes = 4;
    o.episode.num_frames = 120;                                                 // 1024 stored points per cloud
    o.prepare = [](shard::Episode& e) { return io::add_rendered_camera(&e); };  // 96 × 96 JPEG
    value_or_throw(shard::write_example_dataset(d.string(), o));
    return d.string();
  }();
  return dir;
}

// arg 0: 0 = default configuration (every key at its default), 1 = examples/train_tiny.yaml
// sizes, 2 = default with the visual branch at its defaults (64 × 64 images), 3 = the
// image-only ablation at defaults; arg 1: torch threads
void BM_TrainStep(benchmark::State& state) {
  nlohmann::json doc = {{"data", {{"dataset", dataset()}}}, {"threads", state.range(1)}};
  if (state.range(0) >= 2) {
    doc["data"]["camera"] = "synthetic_cam";
    doc["model"]["visual"] = {{"enabled", true}};
    if (state.range(0) == 3) doc["model"]["point_clouds"] = false;
  }
  if (state.range(0) == 1) {
    doc["data"]["num_points"] = 128;
    doc["data"]["interval"] = {{"min", 2}, {"max", 10}};
    doc["model"] = nlohmann::json::parse(R"({"encoder": {"centroids": 16, "neighbours": 16, "width": 32}, "dim": 32,
      "heads": 2, "layers": 1, "latent_tokens": 2, "code_dim": 16, "codebook_size": 32, "decoder_width": 32})");
    doc["train"] = {{"batch_size", 16}};
  }
  train::tune_allocator_for_training();
  auto trainer = value_or_throw(train::Trainer::create(value_or_throw(train::config_from_json(doc, "bench"))));
  for (int i = 0; i < 3; ++i) value_or_throw(trainer->step());  // warm-up
  double step_s = 0, wait_s = 0;
  int64_t pairs = 0;
  for (auto _ : state) {
    const auto s = value_or_throw(trainer->step());
    step_s += s.step_s;
    wait_s += s.data_wait_s;
    pairs += s.batch_size;
  }
  state.counters["steps_per_s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["pairs_per_s"] = benchmark::Counter(double(pairs), benchmark::Counter::kIsRate);
  state.counters["data_wait_share"] = wait_s / step_s;
  state.counters["parameters"] = double(trainer->num_parameters());
}
BENCHMARK(BM_TrainStep)
    ->Args({0, 2})
    ->Args({0, 1})
    ->Args({1, 2})
    ->Args({2, 2})
    ->Args({3, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(5);

}  // namespace
