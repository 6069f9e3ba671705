// Cloud-frames per second on one core for an arm-mounted hand: the xArm7 + Ability
// assembly (dex-urdf, test data outside the repository: $GALA_TEST_MODELS, else
// <source>/../shared/models), one URDF from the arm base to the fingertips, the cloud from
// the 12 hand links only. Sample-once: FK of the whole model + one transform per hand
// link; with the wrist pose: also T_base_wrist per frame. items_per_second = cloud-frames/s.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <fstream>
#include <vector>

#include "../../tests/support/temp_dir.h"
#include "core/rng.h"
#include "embodiment/embodiment.h"

namespace gala::embodiment {
namespace {

namespace fs = std::filesystem;

fs::path assembly_urdf() {
  const char* env = std::getenv("GALA_TEST_MODELS");
  const fs::path models = env && *env ? fs::path(env) : fs::path(GALA_TEST_MODELS_DEFAULT);
  return models / "dex-urdf/robots/assembly/xarm7_ability/xarm7_ability_right_hand.urdf";
}

// the embodiment, loaded once; null (with `why`) when the models are absent
std::shared_ptr<const Embodiment> xarm7_ability(std::string* why) {
  static std::string error;
  static const std::shared_ptr<const Embodiment> e = []() -> std::shared_ptr<const Embodiment> {
    const fs::path urdf = assembly_urdf();
    if (!fs::exists(urdf)) {
      error = "xArm7 + Ability assembly not found at " + urdf.string() + " (set GALA_TEST_MODELS)";
      return nullptr;
    }
    const fs::path dir = test_support::scratch_dir("arm_hand_bench");
    std::ofstream(dir / "embodiment.yaml") << "name: xarm7_ability_right\nkind: dexterous_hand\nmodel: "
                                           << urdf.string() << R"(
sides:
  right:
    root_link: base
    links: [base, thumb_base, thumb_L1, thumb_L2, index_L1, index_L2, middle_L1, middle_L2,
            ring_L1, ring_L2, pinky_L1, pinky_L2]
    frame: {x_axis: [0, 0, 1], z_axis: [0, 1, 0]}
    wrist_pose: {from: kinematics, base_link: link_base}
)";
    auto loaded = Embodiment::load(dir);
    if (!loaded.is_ok()) {
      error = loaded.status().to_string();
      return nullptr;
    }
    return *loaded;
  }();
  *why = error;
  return e;
}

// 256 random joint vectors within limits (arm and fingers), cycled through
std::vector<std::vector<double>> random_frames(const Embodiment& e) {
  Rng rng(1, "arm_hand_bench", -1, 1, Purpose::kSynthetic);
  std::vector<std::vector<double>> qs(256, e.neutral());
  for (auto& q : qs)
    for (int i = 0; i < e.model().num_positions(); ++i) {
      const JointInfo& j = e.model().position_joint(i);
      if (j.limited) q[i] = rng.uniform(j.lower, j.upper);
    }
  return qs;
}

void run(benchmark::State& state, bool wrist) {
  std::string why;
  const auto e = xarm7_ability(&why);
  if (!e) {
    state.SkipWithError(why.c_str());
    return;
  }
  const auto qs = random_frames(*e);
  auto ws = e->make_workspace();
  std::vector<float> xyz(e->num_points() * 3);
  std::vector<uint8_t> parts(e->num_points());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  size_t k = 0;
  for (auto _ : state) {
    (void)e->compute_cloud(qs[k++ & 255], Side::kRight, *ws, xyz, parts);
    if (wrist) T = e->T_base_common(Side::kRight, *ws);
    benchmark::DoNotOptimize(xyz.data());
    benchmark::DoNotOptimize(T.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["links"] = e->model().num_links();
  state.counters["cloud_links"] = e->cloud(Side::kRight).num_parts();
  state.counters["points"] = e->num_points();
}

// forward kinematics of the whole model alone (the part of a frame the arm adds to)
void BM_ForwardOnly_XArm7Ability(benchmark::State& state) {
  std::string why;
  const auto e = xarm7_ability(&why);
  if (!e) {
    state.SkipWithError(why.c_str());
    return;
  }
  const auto qs = random_frames(*e);
  auto ws = e->make_workspace();
  size_t k = 0;
  for (auto _ : state) {
    e->forward(qs[k++ & 255], *ws);
    benchmark::DoNotOptimize(ws->kinematics->T_model_link.data());
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_SampleOnce_XArm7Ability(benchmark::State& s) { run(s, false); }
void BM_SampleOnceWithWristPose_XArm7Ability(benchmark::State& s) { run(s, true); }

BENCHMARK(BM_SampleOnce_XArm7Ability);
BENCHMARK(BM_SampleOnceWithWristPose_XArm7Ability);
BENCHMARK(BM_ForwardOnly_XArm7Ability);

}  // namespace
}  // namespace gala::embodiment
