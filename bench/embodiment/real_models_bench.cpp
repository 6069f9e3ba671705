// Cloud-frames per second on one core for the real models of the dex-urdf collection
// (test data outside the repository: $GALA_TEST_MODELS, else <source>/../shared/models),
// loaded through the specs of tests/fixtures/dex_urdf with --model-dir's library form.
// Sample-once: forward kinematics of the whole model + one transform per cloud link; the
// xArm7 + Ability assembly (one URDF from the arm base to the fingertips, the cloud from
// the 12 hand links) also with T_base_wrist per frame, and its forward kinematics alone.
// items_per_second = cloud-frames/s.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <vector>

#include "core/rng.h"
#include "embodiment/embodiment.h"
#include "random_frames.h"

namespace gala::embodiment {
namespace {

namespace fs = std::filesystem;

fs::path dex_urdf() {
  const char* env = std::getenv("GALA_TEST_MODELS");
  return (env && *env ? fs::path(env) : fs::path(GALA_TEST_MODELS_DEFAULT)) / "dex-urdf";
}

struct Loaded {
  std::shared_ptr<const Embodiment> e;
  std::string why;  ///< why `e` is null
};

// tests/fixtures/dex_urdf/<fixture>, loaded once
const Loaded& fixture(const std::string& name) {
  static std::map<std::string, Loaded> loaded;
  auto [it, inserted] = loaded.try_emplace(name);
  if (!inserted) return it->second;
  if (!fs::is_directory(dex_urdf())) {
    it->second.why = "the dex-urdf models are not at " + dex_urdf().string() + " (set GALA_TEST_MODELS)";
    return it->second;
  }
  LoadOptions options;
  options.model_dir = dex_urdf();
  auto e = Embodiment::load(fs::path(GALA_SOURCE_DIR) / "tests/fixtures/dex_urdf" / name, options);
  if (e.is_ok())
    it->second.e = *e;
  else
    it->second.why = e.status().to_string();
  return it->second;
}

std::vector<std::vector<double>> random_frames(const Embodiment& e) { return bench::random_frames(e, "real_models_bench"); }

enum class Work { kCloud, kCloudAndWristPose, kForwardOnly };

void run(benchmark::State& state, const std::string& name, Work work) {
  const Loaded& l = fixture(name);
  if (!l.e) {
    state.SkipWithError(l.why.c_str());
    return;
  }
  const Embodiment& e = *l.e;
  const Side side = e.has_side(Side::kRight) ? Side::kRight : Side::kLeft;
  const auto qs = random_frames(e);
  auto ws = e.make_workspace();
  std::vector<float> xyz(e.num_points() * 3);
  std::vector<uint8_t> parts(e.num_points());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  size_t k = 0;
  for (auto _ : state) {
    if (work == Work::kForwardOnly) {
      e.forward(qs[k++ & 255], *ws);
      benchmark::DoNotOptimize(ws->kinematics->T_model_link.data());
      continue;
    }
    (void)e.compute_cloud(qs[k++ & 255], side, *ws, xyz, parts);
    if (work == Work::kCloudAndWristPose) T = e.T_base_common(side, *ws);
    benchmark::DoNotOptimize(xyz.data());
    benchmark::DoNotOptimize(T.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["links"] = e.model().num_links();
  state.counters["cloud_links"] = e.cloud(side).num_parts();
  state.counters["points"] = e.num_points();
}

BENCHMARK_CAPTURE(run, SampleOnce_ShadowRight, std::string("shadow_hand_right"), Work::kCloud);
BENCHMARK_CAPTURE(run, SampleOnce_AllegroRight, std::string("allegro_hand_right"), Work::kCloud);
BENCHMARK_CAPTURE(run, SampleOnce_InspireRight, std::string("inspire_hand_right"), Work::kCloud);
BENCHMARK_CAPTURE(run, SampleOnce_XArm7Ability, std::string("xarm7_ability_right"), Work::kCloud);
BENCHMARK_CAPTURE(run, SampleOnceWithWristPose_XArm7Ability, std::string("xarm7_ability_right"),
                  Work::kCloudAndWristPose);
BENCHMARK_CAPTURE(run, ForwardOnly_XArm7Ability, std::string("xarm7_ability_right"), Work::kForwardOnly);

}  // namespace
}  // namespace gala::embodiment
