// Robot conversion end to end on one core, in cloud-frames/s (items_per_second): a
// DROID-layout trajectory.h5 without images (read, gripper clouds, poses, state/action),
// the same plus writing the shard, and a two-hand XHand CSV joint log.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "../../tests/support/temp_dir.h"
#include "droid_raw.h"
#include "io/droid.h"
#include "io/joint_log.h"
#include "shard/writer.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;
constexpr int kSteps = 300;  // 20 s at DROID's 15 Hz

// a scratch folder of this process, removed when the benchmark exits
const fs::path& bench_dir() {
  static const fs::path d = test_support::scratch_dir("io_bench");
  return d;
}

/// A DROID raw episode folder (trajectory.h5 + metadata) in the dataset's layout.
fs::path droid_episode() {
  static const fs::path dir = [] {
    const fs::path d = bench_dir() / "droid";
    bench::write_droid_raw_episode(d, kSteps, 0, "bench");
    return d;
  }();
  return dir;
}

std::shared_ptr<const embodiment::Embodiment> load(const char* name) {
  return value_or_throw(embodiment::Embodiment::load(fs::path(GALA_SOURCE_DIR) / "embodiments" / name));
}

void BM_DroidEpisode(benchmark::State& state) {
  DroidOptions o;
  o.embodiment = load("robotiq_2f85");
  const fs::path ep = droid_episode();
  int64_t frames = 0;
  for (auto _ : state) {
    auto e = read_droid_episode(ep, o);
    if (!e.is_ok()) {
      state.SkipWithError(e.status().to_string().c_str());
      return;
    }
    frames += e->num_frames();
    benchmark::DoNotOptimize(e->points.data());
  }
  state.SetItemsProcessed(frames);
  state.counters["steps"] = kSteps;
}

void BM_DroidEpisodeToShard(benchmark::State& state) {
  DroidOptions o;
  o.embodiment = load("robotiq_2f85");
  const fs::path ep = droid_episode();
  const fs::path out = bench_dir() / "out";
  int64_t frames = 0;
  for (auto _ : state) {
    auto e = read_droid_episode(ep, o);
    if (!e.is_ok()) {
      state.SkipWithError(e.status().to_string().c_str());
      return;
    }
    fs::remove_all(out);
    auto w = shard::DatasetWriter::create(out.string());
    if (!w.is_ok() || !w->add(*e).is_ok() || !w->finish().is_ok()) {
      state.SkipWithError("shard write failed");
      return;
    }
    frames += e->num_frames();
  }
  state.SetItemsProcessed(frames);
}

// Steady state of a batch: 8 episodes converted into one dataset (one shard, one fsync),
// as gala-convert does per group; range(0) = 1 for zstd blocks.
void BM_DroidBatchToShard(benchmark::State& state) {
  DroidOptions o;
  o.embodiment = load("robotiq_2f85");
  const fs::path ep = droid_episode();
  const fs::path out = bench_dir() / "batch";
  shard::DatasetWriteOptions wo;
  if (state.range(0)) wo.shard.codec = shard::Codec::kZstd;
  int64_t frames = 0;
  for (auto _ : state) {
    state.PauseTiming();
    fs::remove_all(out);
    state.ResumeTiming();
    auto w = shard::DatasetWriter::create(out.string(), wo);
    for (int k = 0; k < 8; ++k) {
      auto e = read_droid_episode(ep, o);
      if (!e.is_ok()) {
        state.SkipWithError(e.status().to_string().c_str());
        return;
      }
      e->id += "-" + std::to_string(k);
      if (!w->add(*e).is_ok()) {
        state.SkipWithError("shard write failed");
        return;
      }
      frames += e->num_frames();
    }
    if (!w->finish().is_ok()) state.SkipWithError("shard finish failed");
  }
  state.SetItemsProcessed(frames);
}
BENCHMARK(BM_DroidBatchToShard)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_JointLogCsvTwoHands(benchmark::State& state) {
  JointEpisodeOptions o;
  o.embodiments = {load("xhand_left"), load("xhand_right")};
  const fs::path csv = bench_dir() / "xhand.csv";
  {
    std::string s = "time";
    for (const char* side : {"left", "right"})
      for (const char* j :
           {"thumb_bend_joint", "thumb_rota_joint1", "thumb_rota_joint2", "index_bend_joint", "index_joint1",
            "index_joint2", "mid_joint1", "mid_joint2", "ring_joint1", "ring_joint2", "pinky_joint1", "pinky_joint2"})
        s += fmt::format(",{}_hand_{}", side, j);
    s += "\n";
    for (int t = 0; t < kSteps; ++t) {
      s += fmt::format("{}", 0.05 * t);
      for (int k = 0; k < 24; ++k)
        s += fmt::format(",{:.6f}", k % 12 == 3 ? 0.1 * std::sin(0.1 * t) : 0.6 + 0.5 * std::sin(0.05 * t + k));
      s += "\n";
    }
    std::ofstream(csv) << s;
  }
  int64_t clouds = 0;
  for (auto _ : state) {
    auto e = read_joint_log_episode(csv, {}, o);
    if (!e.is_ok()) {
      state.SkipWithError(e.status().to_string().c_str());
      return;
    }
    clouds += 2 * int64_t(e->num_frames());
    benchmark::DoNotOptimize(e->points.data());
  }
  state.SetItemsProcessed(clouds);
}

BENCHMARK(BM_DroidEpisode)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DroidEpisodeToShard)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_JointLogCsvTwoHands)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gala::io
