// Cloud-frames per second on one core: FK + transform of the cached link samples
// (sample-once), FK alone, the transform alone, buried-point culling and the per-frame
// farthest-point path. items_per_second = cloud-frames/s.
#include <benchmark/benchmark.h>

#include <vector>

#include "core/rng.h"
#include "embodiment/embodiment.h"
#include "random_frames.h"

namespace gala::embodiment {
namespace {

std::shared_ptr<const Embodiment> load(const char* name, LoadOptions options = {}) {
  auto e = Embodiment::load(std::filesystem::path(GALA_SOURCE_DIR) / "embodiments" / name, options);
  if (!e.is_ok()) throw StatusError(e.status());
  return *e;
}

std::vector<std::vector<double>> random_frames(const Embodiment& e) { return bench::random_frames(e, "bench"); }

Side side_of(const Embodiment& e) { return e.has_side(Side::kRight) ? Side::kRight : Side::kLeft; }

void run_clouds(benchmark::State& state, const char* name, LoadOptions options = {}) {
  const auto e = load(name, options);
  const auto qs = random_frames(*e);
  const Side side = side_of(*e);
  auto ws = e->make_workspace();
  std::vector<float> xyz(e->num_points() * 3);
  std::vector<uint8_t> parts(e->num_points());
  size_t k = 0;
  for (auto _ : state) {
    (void)e->compute_cloud(qs[k++ & 255], side, *ws, xyz, parts);
    benchmark::DoNotOptimize(xyz.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["links"] = e->cloud(side).num_parts();
  state.counters["points"] = e->num_points();
}

void BM_SampleOnce_XHand(benchmark::State& s) { run_clouds(s, "xhand_right"); }
void BM_SampleOnce_XHandMjcf(benchmark::State& s) { run_clouds(s, "xhand_right_mjcf"); }
void BM_SampleOnce_Fourier(benchmark::State& s) { run_clouds(s, "fourier_hand_right"); }
void BM_SampleOnce_Robotiq(benchmark::State& s) { run_clouds(s, "robotiq_2f85"); }
void BM_FarthestPoint_XHand(benchmark::State& s) {
  LoadOptions o;
  o.cloud.mode = CloudMode::kFarthestPoint;
  o.cloud.fps_oversample = static_cast<int>(s.range(0));
  run_clouds(s, "xhand_right", o);
}
void BM_CullBuried_XHand(benchmark::State& s) {
  LoadOptions o;
  o.cloud.cull_buried = true;
  run_clouds(s, "xhand_right", o);
}

// the two halves of the sample-once path
void BM_ForwardOnly_XHand(benchmark::State& state) {
  const auto e = load("xhand_right");
  const auto qs = random_frames(*e);
  auto ws = e->make_workspace();
  size_t k = 0;
  for (auto _ : state) {
    e->forward(qs[k++ & 255], *ws);
    benchmark::DoNotOptimize(ws->kinematics->T_model_link.data());
  }
  state.SetItemsProcessed(state.iterations());
}
void BM_TransformOnly_XHand(benchmark::State& state) {
  const auto e = load("xhand_right");
  auto ws = e->make_workspace();
  e->forward(e->neutral(), *ws);
  std::vector<float> xyz(e->num_points() * 3);
  for (auto _ : state) {
    (void)e->cloud_points(Side::kRight, *ws, xyz, {});
    benchmark::DoNotOptimize(xyz.data());
  }
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_SampleOnce_XHand);
BENCHMARK(BM_SampleOnce_XHandMjcf);
BENCHMARK(BM_SampleOnce_Fourier);
BENCHMARK(BM_SampleOnce_Robotiq);
BENCHMARK(BM_ForwardOnly_XHand);
BENCHMARK(BM_TransformOnly_XHand);
BENCHMARK(BM_CullBuried_XHand);
BENCHMARK(BM_FarthestPoint_XHand)->Arg(4)->Arg(8);

}  // namespace
}  // namespace gala::embodiment
