// Pair sampler throughput: batch assembly of 1024-point pairs on one core (make_batch)
// and through the prefetching loader. items_per_second is pairs per second.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "io/camera_render.h"
#include "pairs/loader.h"
#include "pairs/sampler.h"
#include "shard/synthetic.h"

namespace {

using namespace gala;

const shard::Dataset& dataset() {
  static const shard::Dataset ds = [] {
    const auto dir = std::filesystem::temp_directory_path() / "gala_bench_pairs";
    std::filesystem::remove_all(dir);
    shard::ExampleDatasetOptions o;
    o.gripper_episodes = 4;
    o.hand_episodes = 4;
    o.episode.num_frames = 120;
    // rendered 96 × 96 JPEG frames ("synthetic_cam") for the image variant
    o.prepare = [](shard::Episode& e) { return io::add_rendered_camera(&e); };
    value_or_throw(shard::write_example_dataset(dir.string(), o));
    return value_or_throw(shard::Dataset::open(dir.string()));
  }();
  return ds;
}

// args: points per emitted cloud (0 = all 1024), augmentation on/off, image side (0 = no
// camera; else the two frames of each pair decoded from 96 × 96 JPEG and resized)
void BM_MakeBatch(benchmark::State& state) {
  pairs::SamplerOptions o;
  o.num_points = int(state.range(0));
  o.augment = state.range(1) != 0;
  if (state.range(2) > 0) {
    o.camera = "synthetic_cam";
    o.image_size = int(state.range(2));
  }
  const auto s = value_or_throw(pairs::PairSampler::create(dataset(), o));
  pairs::PairBatch b;
  int64_t next = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(s.make_batch(next, 64, &b).is_ok());
    next += 64;
  }
  state.SetItemsProcessed(state.iterations() * 64);
}
BENCHMARK(BM_MakeBatch)
    ->Args({0, 1, 0})
    ->Args({0, 0, 0})
    ->Args({256, 1, 0})
    ->Args({256, 1, 64})
    ->Args({256, 1, 96})
    ->Unit(benchmark::kMicrosecond);

// the loader with `threads` workers, consumer doing nothing: its ceiling
void BM_Loader(benchmark::State& state) {
  const auto s = value_or_throw(pairs::PairSampler::create(dataset(), {}));
  pairs::PairLoader loader(s, {.batch_size = 64, .threads = int(state.range(0)), .capacity = 8});
  for (auto _ : state) benchmark::DoNotOptimize(loader.next().is_ok());
  state.SetItemsProcessed(state.iterations() * 64);
}
BENCHMARK(BM_Loader)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
