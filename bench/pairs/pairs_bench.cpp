// Pair sampler throughput: batch assembly of 1024-point pairs on one core (make_batch)
// and through the prefetching loader. items_per_second is pairs per second.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/camera_render.h"
#include "pairs/image.h"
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

// The pair stream of one data-parallel rank of R (gala-train's split: a global batch of
// 64, this rank's 64 / R pairs per step, loader batches r, r + R, r + 2R, …), one worker
// thread. Each rank assembles only its own pairs, so its pairs/s should not fall with R;
// with a core per rank the job's stream is R times it ("job_pairs_per_s").
void BM_LoaderRank(benchmark::State& state) {
  const int ranks = int(state.range(0));
  const auto s = value_or_throw(pairs::PairSampler::create(dataset(), {}));
  pairs::PairLoader loader(
      s, {.batch_size = 64 / ranks, .first_batch = ranks - 1, .batch_stride = ranks, .threads = 1, .capacity = 8});
  for (auto _ : state) benchmark::DoNotOptimize(loader.next().is_ok());
  const double pairs = double(state.iterations()) * (64 / ranks);
  state.counters["rank_pairs_per_s"] = benchmark::Counter(pairs, benchmark::Counter::kIsRate);
  state.counters["job_pairs_per_s"] = benchmark::Counter(pairs * ranks, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_LoaderRank)->Arg(1)->Arg(2)->Arg(4)->Arg(8)->Unit(benchmark::kMicrosecond)->UseRealTime();

// one camera frame to a 64 × 64 model input: a 1280 × 720 JPEG (quality 90) through
// decode_square_rgb (reduced-scale decode when the frame is large) against decoding the
// whole frame and area-resizing its square (what the reduction saves)
const std::string& large_jpeg() {
  static const std::string bytes = [] {
    cv::Mat m(720, 1280, CV_8UC3);
    cv::randu(m, cv::Scalar::all(0), cv::Scalar::all(255));
    cv::GaussianBlur(m, m, cv::Size(0, 0), 3);  // camera-like content, not white noise
    std::vector<uchar> buf;
    cv::imencode(".jpg", m, buf, {cv::IMWRITE_JPEG_QUALITY, 90});
    return std::string(buf.begin(), buf.end());
  }();
  return bytes;
}

void BM_DecodeSquare(benchmark::State& state) {
  std::vector<uint8_t> out(64 * 64 * 3);
  for (auto _ : state) benchmark::DoNotOptimize(pairs::decode_square_rgb(large_jpeg(), 64, out.data()).is_ok());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DecodeSquare)->Unit(benchmark::kMicrosecond);

void BM_DecodeWholeFrame(benchmark::State& state) {
  const std::string& b = large_jpeg();
  cv::Mat small;
  for (auto _ : state) {
    const cv::Mat full =
        cv::imdecode(cv::Mat(1, int(b.size()), CV_8UC1, const_cast<char*>(b.data())), cv::IMREAD_COLOR);
    cv::resize(full(cv::Rect(280, 0, 720, 720)), small, cv::Size(64, 64), 0, 0, cv::INTER_AREA);
    benchmark::DoNotOptimize(small.data);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DecodeWholeFrame)->Unit(benchmark::kMicrosecond);

}  // namespace
