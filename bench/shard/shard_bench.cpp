// Shard write, read and check throughput on synthetic episodes (uncompressed and zstd).
// bytes_per_second in the output is shard bytes written or checked per second.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "check/check.h"
#include "shard/reader.h"
#include "shard/synthetic.h"
#include "shard/writer.h"

namespace {

namespace fs = std::filesystem;
using namespace gala;

const std::vector<shard::Episode>& episodes() {
  static const std::vector<shard::Episode> eps = [] {
    std::vector<shard::Episode> out;
    for (int i = 0; i < 8; ++i)
      out.push_back(
          i % 2 ? shard::synthetic_hand_episode("h" + std::to_string(i), {.seed = uint64_t(i), .num_frames = 150})
                : shard::synthetic_gripper_episode("g" + std::to_string(i), {.seed = uint64_t(i), .num_frames = 150}));
    return out;
  }();
  return eps;
}

std::string bench_dir(const std::string& name) {
  const auto d = fs::temp_directory_path() / ("gala_bench_" + name);
  fs::create_directories(d);
  return d.string();
}

// Writes 8 episodes × 150 frames (≈ 29 MB uncompressed) as one shard, fsync included.
void BM_WriteShard(benchmark::State& state) {
  const auto codec = state.range(0) ? shard::Codec::kZstd : shard::Codec::kNone;
  const std::string path = bench_dir("write") + "/w.gshard";
  uint64_t bytes = 0;
  for (auto _ : state) {
    auto w = shard::ShardWriter::create(path, {.codec = codec});
    for (const auto& e : episodes()) (void)w->add(e);
    auto s = w->finish();
    bytes += s->size_bytes;
  }
  state.SetBytesProcessed(int64_t(bytes));
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()) * 8 * 150, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_WriteShard)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

std::string prepared_dataset(bool zstd) {
  const std::string dir = bench_dir(zstd ? "ds_zstd" : "ds_raw");
  if (!fs::exists(dir + "/manifest.json")) {
    shard::DatasetWriteOptions o;
    o.shard.codec = zstd ? shard::Codec::kZstd : shard::Codec::kNone;
    auto w = shard::DatasetWriter::create(dir, o);
    for (int rep = 0; rep < 4; ++rep)
      for (const auto& e : episodes()) {
        shard::Episode c = e;
        c.id += "-" + std::to_string(rep);
        c.timestamps_s[0] -= rep;  // distinct content, so no duplicate findings
        (void)w->add(c);
      }
    (void)w->finish();
  }
  return dir;
}

// gala-check on one core: range(0) = zstd, range(1) = content checks on.
void BM_CheckDataset(benchmark::State& state) {
  const std::string dir = prepared_dataset(state.range(0) != 0);
  check::CheckOptions o;
  o.threads = 1;
  o.content = state.range(1) != 0;
  uint64_t bytes = 0;
  for (auto _ : state) {
    const auto r = check::check_path(dir, o);
    if (!r.findings.empty()) state.SkipWithError(r.findings[0].to_string().c_str());
    bytes += r.bytes;
  }
  state.SetBytesProcessed(int64_t(bytes));
}
BENCHMARK(BM_CheckDataset)->Args({0, 0})->Args({0, 1})->Args({1, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

// Reading every valid cloud of every episode through the episode views.
void BM_ReadAllClouds(benchmark::State& state) {
  const std::string dir = prepared_dataset(state.range(0) != 0);
  int64_t clouds = 0;
  for (auto _ : state) {
    auto d = shard::Dataset::open(dir, {.verify_checksums = state.range(1) != 0});
    double sum = 0;
    for (int64_t i = 0; i < d->num_episodes(); ++i) {
      auto e = d->episode(i);
      for (int f = 0; f < e->num_frames(); ++f)
        for (int s = 0; s < 2; ++s)
          if (e->valid(f, side_at(s))) {
            sum += e->points(f, side_at(s))[0];
            ++clouds;
          }
    }
    benchmark::DoNotOptimize(sum);
  }
  state.counters["clouds/s"] = benchmark::Counter(double(clouds), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReadAllClouds)->Args({0, 0})->Args({0, 1})->Args({1, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
