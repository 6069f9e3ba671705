// Human-hand throughput on one core: MANO skinning + 1024 fixed barycentric samples in the
// wrist frame (hand-frames/s), plain skinning, and keypoint fitting (frames/s).
#include <benchmark/benchmark.h>

#include "bench_params.h"
#include "human/hand_cloud.h"
#include "human/mano_fit.h"
#include "core/rng.h"
#include "human/mano_synthetic.h"

namespace gala::human {
namespace {

const ManoModel& model() {
  static const ManoModel m = value_or_throw(make_synthetic_mano(Side::kRight));
  return m;
}

ManoParams params(double phase) { return bench_params(model(), phase); }

// the converter's per-frame work: FK, hand frame, pose blend shapes, skinning in the
// wrist frame, interpolation of 1024 samples, keypoints and native action
void BM_HandFrame(benchmark::State& state) {
  HandCloudOptions o;
  o.lbs.pose_blend_shapes = state.range(0) != 0;
  o.fps_oversample = int(state.range(1));
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(model(), 1, "bench", o));
  ManoWorkspace ws(model());
  HandFrame f = s.make_frame();
  std::vector<ManoParams> ps;
  for (int i = 0; i < 64; ++i) ps.push_back(params(0.1 * i));
  size_t i = 0;
  for (auto _ : state) {
    s.compute(ps[i & 63], &ws, &f, int64_t(i));
    ++i;
    benchmark::DoNotOptimize(f.points.data());
  }
  state.counters["hand_frames/s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_HandFrame)->Args({1, 0})->Args({0, 0})->Args({1, 4})->ArgNames({"pose_blend", "fps_oversample"});

// BM_HandFrame's work for `batch` frames per compute_batch call (batch 1 is compute()),
// cycling through the same 64 frames; hand-frames/s
void BM_HandFrameBatch(benchmark::State& state) {
  const size_t B = size_t(state.range(0));
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(model(), 1, "bench"));
  std::vector<ManoWorkspace> ws;
  std::vector<HandFrame> f;
  for (size_t b = 0; b < B; ++b) ws.emplace_back(model()), f.push_back(s.make_frame());
  std::vector<ManoParams> ps;
  for (int i = 0; i < 64; ++i) ps.push_back(params(0.1 * i));
  std::vector<const ManoParams*> batch(B);
  std::vector<int64_t> frames(B);
  int64_t i = 0;
  for (auto _ : state) {
    for (size_t b = 0; b < B; ++b, ++i) batch[b] = &ps[size_t(i & 63)], frames[b] = i;
    s.compute_batch(batch, frames, ws, f);
    benchmark::DoNotOptimize(f[0].points.data());
  }
  state.counters["hand_frames/s"] =
      benchmark::Counter(double(state.iterations()) * double(B), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_HandFrameBatch)->Arg(1)->Arg(4)->Arg(8)->Arg(16)->ArgName("batch");

// a whole 64-frame sequence per call, as the converters run it (compute_hand_sequence on
// one thread: batches of kHandSequenceBatch frames, output arrays for the episode); the
// peer of the numpy script's whole-sequence form
void BM_HandSequence(benchmark::State& state) {
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(model(), 1, "bench"));
  std::vector<ManoParams> ps;
  for (int i = 0; i < 64; ++i) ps.push_back(params(0.1 * i));
  for (auto _ : state) {
    const HandSequence q = value_or_throw(compute_hand_sequence(s, ps, {}, 1));
    benchmark::DoNotOptimize(q.points.data());
  }
  state.counters["hand_frames/s"] = benchmark::Counter(double(state.iterations()) * 64.0, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_HandSequence)->Unit(benchmark::kMicrosecond);

void BM_Skinning(benchmark::State& state) {
  ManoWorkspace ws(model());
  std::vector<ManoParams> ps;
  for (int i = 0; i < 64; ++i) ps.push_back(params(0.1 * i));
  size_t i = 0;
  for (auto _ : state) {
    mano_forward(model(), ps[i++ & 63], {}, &ws);
    benchmark::DoNotOptimize(ws.vertices.data());
  }
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Skinning);

// per-frame fit, warm-started from the previous frame of a smooth sequence (shape fixed)
void BM_FitFrameWarm(benchmark::State& state) {
  const ManoFitter fitter(model());
  std::vector<HandObservation> obs;
  for (int i = 0; i < 64; ++i) {
    HandObservation o;
    o.keypoints = mano_keypoints(model(), params(0.05 * i));
    obs.push_back(o);
  }
  const Eigen::Matrix<double, kNumBetas, 1> betas = params(0).betas;
  FrameFit last = fitter.fit_frame(obs[0], betas, nullptr);
  size_t i = 1;
  double iterations = 0, residual = 0;
  for (auto _ : state) {
    const size_t k = i++ & 63;
    last = fitter.fit_frame(obs[k], betas, k == 0 ? nullptr : &last.params);
    iterations += last.iterations;
    residual += last.residual_mm;
    benchmark::DoNotOptimize(last.residual_mm);
  }
  state.counters["frames/s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["lm_iterations"] = iterations / double(state.iterations());
  state.counters["residual_mm"] = residual / double(state.iterations());
}
BENCHMARK(BM_FitFrameWarm);

// the synthetic model with real MANO's tip structure: each tip vertex skinned by three
// joints and moved by all 135 pose blend shape entries (the synthetic tips have one joint
// and the blend shapes of that joint only), so the fit's normal equations couple the fingers
const ManoModel& dense_tip_model() {
  static const ManoModel m = [] {
    ManoArrays a = make_synthetic_mano_arrays(Side::kRight);
    const ManoArrays plain = a;
    Rng rng(2, "dense", -1, 1, Purpose::kSynthetic);
    for (int v : kSmplxTipVertices) {
      int j = 0;
      while (plain.weights(v, j) != 1.0) ++j;
      a.weights.row(v).setZero();
      a.weights(v, j) = 0.6;
      a.weights(v, kManoParents[size_t(j)]) = 0.3;
      a.weights(v, 0) += 0.1;
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < kNumPoseFeatures; ++k) a.posedirs(3 * v + c, k) = 0.003 * rng.uniform(-1, 1);
    }
    return value_or_throw(ManoModel::create(a, Side::kRight));
  }();
  return m;
}

// a whole 120-frame episode: unit detection, shape fit (12 frames), all frames
// (Arg 1: dense_tip_model)
void BM_FitSequence(benchmark::State& state) {
  const ManoModel& m = state.range(0) ? dense_tip_model() : model();
  const ManoFitter fitter(m);
  std::vector<HandObservation> obs;
  for (int i = 0; i < 120; ++i) {
    HandObservation o;
    o.keypoints = mano_keypoints(m, bench_params(m, 0.05 * i));
    obs.push_back(o);
  }
  for (auto _ : state) {
    SequenceFit f = value_or_throw(fitter.fit_sequence(obs));
    benchmark::DoNotOptimize(f.frames.data());
  }
  state.counters["frames/s"] = benchmark::Counter(120.0 * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FitSequence)->Arg(0)->Arg(1)->ArgName("dense_tips")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gala::human
