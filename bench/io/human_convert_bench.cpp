// Human-hand conversion end to end on one core: a MANO sequence file (read, clouds,
// poses, actions) and an EgoDex file (read, MANO fit per frame, clouds), in hand-frames/s.
#include <benchmark/benchmark.h>
#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "human/egodex.h"
#include "human/mano_fit.h"
#include "io/egodex_file.h"
#include "io/human_convert.h"
#include "io/mano_sequence.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;
constexpr int kFrames = 120;

const HumanModels& models() {
  static const HumanModels m = value_or_throw(HumanModels::synthetic());
  return m;
}

human::ManoParams params(int side, double phase) {
  std::array<double, 48> aa{};
  for (int i = 0; i < 48; ++i) aa[size_t(i)] = 0.25 * std::sin(phase + 0.7 * i + side);
  human::ManoParams p;
  p.pose = value_or_throw(human::ManoPose::from_axis_angle(aa, models().get(side_at(side)), human::HandMean::kFlat));
  p.betas.setConstant(0.2);
  p.trans = Eigen::Vector3d(side ? 0.1 : -0.1, -0.02, 0.5);
  return p;
}

fs::path bench_dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("gala_human_bench_" + std::to_string(::getpid()));
    fs::create_directories(p / "task");
    return p;
  }();
  return d;
}

std::string mano_file() {
  static const std::string path = [] {
    ManoSequence s;
    s.num_frames = kFrames;
    s.fps = 30;
    for (int side = 0; side < 2; ++side) {
      auto& h = s.sides[size_t(side)];
      h.present = true;
      for (int f = 0; f < kFrames; ++f) {
        const human::ManoParams p = params(side, 0.05 * f);
        const auto aa = p.pose.to_axis_angle();
        h.valid.push_back(1);
        h.pose.insert(h.pose.end(), aa.begin(), aa.end());
        h.betas.insert(h.betas.end(), p.betas.data(), p.betas.data() + 10);
        h.trans.insert(h.trans.end(), p.trans.data(), p.trans.data() + 3);
      }
    }
    const std::string out = (bench_dir() / "seq.h5").string();
    throw_if_error(write_mano_sequence(s, out));
    return out;
  }();
  return path;
}

void put_f32(hid_t loc, const std::string& name, std::vector<hsize_t> dims, const std::vector<float>& v) {
  hid_t sp = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
  hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  hid_t ds = H5Dcreate2(loc, name.c_str(), H5T_IEEE_F32LE, sp, lcpl, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Dclose(ds);
  H5Pclose(lcpl);
  H5Sclose(sp);
}

// native layout, camera at the world origin, joints at the MANO keypoints of params()
std::string egodex_file() {
  static const std::string path = [] {
    const std::string out = (bench_dir() / "task" / "0.hdf5").string();
    hid_t f = H5Fcreate(out.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t N = kFrames;
    std::vector<float> eye(N * 16, 0.f);
    for (size_t t = 0; t < N; ++t)
      for (int i = 0; i < 4; ++i) eye[t * 16 + size_t(5 * i)] = 1.f;
    put_f32(f, "transforms/camera", {N, 4, 4}, eye);
    for (int side = 0; side < 2; ++side) {
      const auto names = human::egodex_keypoint_joints(side ? Side::kRight : Side::kLeft);
      std::vector<std::vector<float>> poses(21, eye);
      for (int t = 0; t < kFrames; ++t) {
        const human::Keypoints21 kp = human::mano_keypoints(models().get(side_at(side)), params(side, 0.05 * t));
        for (int k = 0; k < 21; ++k)
          for (int c = 0; c < 3; ++c) poses[size_t(k)][size_t(t) * 16 + size_t(4 * c + 3)] = float(kp(k, c));
      }
      for (int k = 0; k < 21; ++k) {
        put_f32(f, "transforms/" + names[size_t(k)], {N, 4, 4}, poses[size_t(k)]);
        put_f32(f, "confidences/" + names[size_t(k)], {N}, std::vector<float>(N, 0.9f));
      }
    }
    H5Fclose(f);
    return out;
  }();
  return path;
}

void BM_ManoSequenceToEpisode(benchmark::State& state) {
  const std::string path = mano_file();
  HumanConvertOptions o;
  int64_t frames = 0;
  for (auto _ : state) {
    shard::Episode e = value_or_throw(convert_mano_sequence(path, models(), o));
    benchmark::DoNotOptimize(e.points.data());
    frames += 2 * e.num_frames();
  }
  state.counters["hand_frames_per_s"] = benchmark::Counter(double(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ManoSequenceToEpisode)->Unit(benchmark::kMillisecond);

void BM_EgoDexFitToEpisode(benchmark::State& state) {
  const std::string path = egodex_file();
  HumanConvertOptions o;
  EgoDexConvertOptions eo;
  int64_t frames = 0, valid = 0;
  for (auto _ : state) {
    shard::Episode e = value_or_throw(convert_egodex(path, models(), eo, o));
    benchmark::DoNotOptimize(e.points.data());
    frames += 2 * e.num_frames();
    for (uint8_t v : e.valid) valid += v;
  }
  state.counters["hand_frames_per_s"] = benchmark::Counter(double(frames), benchmark::Counter::kIsRate);
  state.counters["valid_fraction"] = frames ? double(valid) / double(frames) : 0.0;
}
BENCHMARK(BM_EgoDexFitToEpisode)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gala::io
