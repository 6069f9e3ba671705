// Motion probe: targets against hand-computed values, the episode split, the MLP on a
// known function, sidecar features that carry the finger motion, determinism, errors,
// and gala-probe as a program.
#include "eval/probe.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <numbers>

#include "core/file.h"
#include "core/rng.h"
#include "eval/native_features.h"
#include "shard/writer.h"
#include "tool_run.h"

namespace gala::eval {
namespace {

namespace fs = std::filesystem;
using shard::Episode;

constexpr double kDeg = std::numbers::pi / 180.0;

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / ("gala_probe_test_" + std::to_string(::getpid()) + "_" + name)) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string operator/(const std::string& f) const { return (path / f).string(); }
};

Episode blank_episode(const std::string& id, int frames, std::vector<std::string> state_names) {
  Episode e;
  e.id = id;
  e.dataset = "probe_test";
  e.embodiment = "test_hand";
  e.embodiment_kind = "dexterous_hand";
  e.fps = 10;
  e.pose_frame = "world";
  e.num_points = 4;
  e.state_names = std::move(state_names);
  e.resize(frames);
  for (int f = 0; f < frames; ++f) e.timestamps_s[size_t(f)] = f / e.fps;
  return e;
}

void set_pose(Episode* e, int frame, Side side, const Eigen::Matrix3d& R, const Eigen::Vector3d& p) {
  Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> T(e->pose_at(frame, side).data());
  T.setIdentity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = p;
  e->valid[size_t(frame) * 2 + size_t(side)] = 1;
}

void set_state(Episode* e, int frame, const std::string& name, float v) {
  const auto it = std::find(e->state_names.begin(), e->state_names.end(), name);
  ASSERT_NE(it, e->state_names.end());
  e->state[size_t(frame) * e->state_names.size() + size_t(it - e->state_names.begin())] = v;
}

shard::Dataset write_dataset(const std::string& dir, const std::vector<Episode>& eps) {
  auto w = value_or_throw(shard::DatasetWriter::create(dir));
  for (const auto& e : eps) throw_if_error(w.add(e));
  throw_if_error(w.finish().status());
  return value_or_throw(shard::Dataset::open(dir));
}

Eigen::Matrix3d rot(double angle_deg, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle_deg * kDeg, axis.normalized()).toRotationMatrix();
}

// ---------------------------------------------------------------------------------------
// targets

TEST(ProbeTest, TargetsMatchHandComputedValues) {
  TempDir tmp("targets");
  // two hands over 4 frames, horizon 2: pairs (0, 2) and (1, 3)
  Episode a = blank_episode(
      "two-hands", 4, {"left_wrist_x", "left_flexion", "right_flexion", "right_index_joint1", "right_thumb_tip_x"});
  const Eigen::Matrix3d R0 = rot(30, {0, 0, 1}) * rot(10, {0, 1, 0});
  const Eigen::Vector3d p0(0.1, 0.2, 0.3);
  const Eigen::Matrix3d R2 = R0 * rot(20, {1, 0, 0});
  const Eigen::Vector3d p2 = p0 + R0 * Eigen::Vector3d(0.05, -0.02, 0.01);
  set_pose(&a, 0, Side::kRight, R0, p0);
  set_pose(&a, 2, Side::kRight, R2, p2);
  set_pose(&a, 0, Side::kLeft, Eigen::Matrix3d::Identity(), {0, 0, 0});
  set_pose(&a, 2, Side::kLeft, rot(90, {0, 0, 1}), {0.1, 0, 0});  // left start frame = world: dp = (0.1, 0, 0)
  // frame 1: only the right hand, frame 3: nothing → pair (1, 3) has no side
  set_pose(&a, 1, Side::kRight, R0, p0);
  for (int f = 0; f < 4; ++f) {
    set_state(&a, f, "left_wrist_x", 0.5f * f);
    set_state(&a, f, "left_flexion", 0.1f * f);
    set_state(&a, f, "right_flexion", 0.2f * f);
    set_state(&a, f, "right_index_joint1", -0.3f * f);
    set_state(&a, f, "right_thumb_tip_x", 0.01f * f);  // a keypoint position (metres), not a joint
  }
  // a gripper: right side only; the gripper position is scaled to the driver-joint angle
  Episode b = blank_episode("gripper", 3, {"joint_1", "gripper_position"});
  b.embodiment = "test_gripper";
  b.embodiment_kind = "gripper";
  for (int f = 0; f < 3; ++f) set_pose(&b, f, Side::kRight, Eigen::Matrix3d::Identity(), {0, 0, 0.01 * f});
  set_state(&b, 0, "gripper_position", 0.25f);
  set_state(&b, 2, "gripper_position", 0.75f);
  set_state(&b, 0, "joint_1", 1.0f);
  set_state(&b, 2, "joint_1", 2.0f);
  const auto ds = write_dataset(tmp / "data", {a, b});

  ProbeInputOptions o;
  o.horizon = 2;
  const auto ex = value_or_throw(build_probe_examples(ds, {}, o));
  ASSERT_EQ(ex.size(), 3);  // two-hands (0,2) left + right, gripper (0,2) right
  EXPECT_EQ(ex.pairs_considered, 3);
  EXPECT_EQ(ex.pairs_no_side, 1);
  EXPECT_EQ(ex.finger_slots, 2);

  // finger joints: sides from the name prefix, the keypoint and the wrist position left out
  ASSERT_EQ(ex.finger_joints.size(), 2u);
  EXPECT_EQ(ex.finger_joints[0].names[0], (std::vector<std::string>{"left_flexion"}));
  EXPECT_EQ(ex.finger_joints[0].names[1], (std::vector<std::string>{"right_flexion", "right_index_joint1"}));
  EXPECT_EQ(ex.finger_joints[1].names[1], (std::vector<std::string>{"gripper_position"}));
  EXPECT_TRUE(ex.finger_joints[1].names[0].empty());

  // example order: episode, start, left before right
  ASSERT_EQ(ex.side, (std::vector<int>{0, 1, 1}));
  // left: start frame is the world frame
  EXPECT_NEAR(ex.dp[0], 0.1, 1e-12);
  EXPECT_NEAR(ex.dp[1], 0.0, 1e-12);
  const Eigen::Matrix3d dR_left = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(ex.dR.data());
  EXPECT_TRUE(dR_left.isApprox(rot(90, {0, 0, 1}), 1e-12));
  EXPECT_NEAR(ex.dq[0], 0.2, 1e-6);  // left_flexion 0 → 0.2
  EXPECT_EQ(ex.dq_mask[0], 1);
  EXPECT_EQ(ex.dq_mask[1], 0);
  // right: displacement in the start wrist frame and the relative rotation
  EXPECT_NEAR(ex.dp[3], 0.05, 1e-12);
  EXPECT_NEAR(ex.dp[4], -0.02, 1e-12);
  EXPECT_NEAR(ex.dp[5], 0.01, 1e-12);
  const Eigen::Matrix3d dR_right = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(ex.dR.data() + 9);
  EXPECT_TRUE(dR_right.isApprox(rot(20, {1, 0, 0}), 1e-12));
  EXPECT_NEAR(ex.dq[2], 0.4, 1e-6);   // right_flexion 0 → 0.4
  EXPECT_NEAR(ex.dq[3], -0.6, 1e-6);  // right_index_joint1 0 → -0.6
  EXPECT_EQ(ex.dq_mask[2], 1);
  EXPECT_EQ(ex.dq_mask[3], 1);
  // gripper: Δp along +z of the identity start frame, 0.5 · 0.81 rad of gripper closing
  EXPECT_NEAR(ex.dp[8], 0.02, 1e-12);
  EXPECT_NEAR(ex.dq[4], 0.5 * kDefaultGripperRadPerUnit, 1e-6);
  EXPECT_EQ(ex.dq_mask[5], 0);

  // inputs: the union of state names (absent entries 0), embodiment and side one-hot
  ASSERT_EQ(ex.blocks.size(), 3u);
  EXPECT_EQ(ex.blocks[0].name, "state");
  EXPECT_EQ(ex.blocks[0].size, 7);
  EXPECT_EQ(ex.blocks[1].name, "embodiment");
  EXPECT_EQ(ex.blocks[2].name, "side");
  ASSERT_EQ(ex.input_dim, 11);
  const float* x2 = ex.inputs.data() + 2 * 11;  // the gripper example at frame 0
  EXPECT_FLOAT_EQ(x2[5], 1.0f);                 // joint_1
  EXPECT_FLOAT_EQ(x2[6], 0.25f);                // gripper_position
  EXPECT_FLOAT_EQ(x2[0], 0.0f);                 // left_wrist_x: not in this episode
  EXPECT_FLOAT_EQ(x2[8], 1.0f);                 // embodiment test_gripper
  EXPECT_FLOAT_EQ(x2[10], 1.0f);                // right side

  // the override: only the index joint counts
  o.finger_joints = "index";
  const auto ex2 = value_or_throw(build_probe_examples(ds, {}, o));
  EXPECT_EQ(ex2.finger_slots, 1);
  EXPECT_EQ(ex2.dq_mask[0], 0);  // the left hand has no finger joint now
  EXPECT_NEAR(ex2.dq[1], -0.6, 1e-6);
}

TEST(ProbeTest, RotationFrom6dIsOrthonormal) {
  const Eigen::Matrix3d R = rot(40, {1, 2, 3});
  const double six[6] = {R(0, 0), R(1, 0), R(2, 0), R(0, 1), R(1, 1), R(2, 1)};
  EXPECT_TRUE(rotation_from_6d(six).isApprox(R, 1e-12));
  const double skew[6] = {2, 0, 0, 1, 3, 0};  // scaled, not orthogonal → the x-y plane
  EXPECT_TRUE(rotation_from_6d(skew).isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  const double zero[6] = {0, 0, 0, 0, 0, 0};
  EXPECT_TRUE(rotation_from_6d(zero).isApprox(Eigen::Matrix3d::Identity()));
}

// ---------------------------------------------------------------------------------------
// split

TEST(ProbeTest, SplitIsByEpisodeAndStable) {
  SplitOptions so;
  int counts[3] = {0, 0, 0};
  int moved = 0;
  for (int i = 0; i < 2000; ++i) {
    const std::string id = "episode-" + std::to_string(i);
    const ProbeSplit s = probe_split(id, so);
    ++counts[int(s)];
    EXPECT_EQ(probe_split(id, so), s);
    SplitOptions other = so;
    other.seed = 7;
    moved += probe_split(id, other) != s;
  }
  EXPECT_NEAR(counts[0] / 2000.0, 0.70, 0.04);
  EXPECT_NEAR(counts[1] / 2000.0, 0.15, 0.03);
  EXPECT_NEAR(counts[2] / 2000.0, 0.15, 0.03);
  EXPECT_GT(moved, 500);  // another seed is another split
  // fixed values: the rule is xxh64(id, seed) / 2^64 against the cumulative fractions
  EXPECT_EQ(probe_split("episode-0", so), probe_split("episode-0", SplitOptions{0.7, 0.15, 0}));
  SplitOptions all_train{0.999999, 0.0, 0};
  EXPECT_EQ(probe_split("x", all_train), ProbeSplit::kTrain);
}

// ---------------------------------------------------------------------------------------
// a dataset whose finger motion is a random walk: unpredictable from the start state

constexpr int kFrames = 30;
constexpr int kHorizon = 3;
constexpr int kBuckets = 16;
constexpr double kBucketLo = -0.8, kBucketHi = 0.8;

std::vector<Episode> random_walk_episodes(int n) {
  std::vector<Episode> eps;
  for (int i = 0; i < n; ++i) {
    Episode e = blank_episode("walk-" + std::to_string(i), kFrames, {"arm_joint", "right_index_joint1"});
    Rng rng(5, e.id, -1, -1, Purpose::kSynthetic);
    double q = rng.uniform(-0.5, 0.5), arm = 0;
    Eigen::Vector3d p(0, 0, 0);
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    for (int f = 0; f < kFrames; ++f) {
      set_pose(&e, f, Side::kRight, R, p);
      set_state(&e, f, "arm_joint", float(arm));
      set_state(&e, f, "right_index_joint1", float(q));
      q += 0.1 * rng.normal();
      arm += 0.05 * rng.normal();
      p += R * Eigen::Vector3d(0.01, 0.005 * rng.normal(), 0);
      R = R * rot(3, {0, 0, 1});
    }
    eps.push_back(std::move(e));
  }
  return eps;
}

int bucket_of(double dq) {
  const double u = (dq - kBucketLo) / (kBucketHi - kBucketLo);
  return std::clamp(int(u * kBuckets), 0, kBuckets - 1);
}
double bucket_centre(int k) { return kBucketLo + (k + 0.5) * (kBucketHi - kBucketLo) / kBuckets; }

// a "geometric" sidecar whose code is the bucket of the true finger motion and whose
// codebook vectors are the bucket centres
pairs::LatentCodes finger_codes(const std::vector<Episode>& eps, bool with_codebook) {
  pairs::LatentCodes c;
  c.codes_per_frame = 1;
  c.codebook_size = kBuckets;
  c.horizon = kHorizon;
  for (const auto& e : eps) {
    const size_t k = c.add_episode(e.id, e.num_frames());
    for (int s = 0; s + kHorizon < e.num_frames(); ++s) {
      const double dq = e.state[size_t(s + kHorizon) * 2 + 1] - e.state[size_t(s) * 2 + 1];
      c.at(k, s)[0] = bucket_of(dq);
    }
  }
  c.description["branch"] = "geometric";
  if (with_codebook) {
    c.description["code_dim"] = 1;
    nlohmann::json cb = nlohmann::json::array();
    for (int k = 0; k < kBuckets; ++k) cb.push_back({bucket_centre(k)});
    c.description["codebook"] = cb;
  }
  return c;
}

MlpOptions small_mlp() {
  MlpOptions m;
  m.hidden = 32;
  m.epochs = 150;
  m.batch_size = 64;
  m.learning_rate = 3e-3;
  m.patience = 25;
  return m;
}

TEST(ProbeTest, CodesCarryingFingerMotionBeatStateOnly) {
  TempDir tmp("walk");
  const auto eps = random_walk_episodes(48);
  const auto ds = write_dataset(tmp / "data", eps);
  const LatentSource src = value_or_throw(make_latent_source(finger_codes(eps, true), "finger.glc"));
  EXPECT_FALSE(src.one_hot);
  EXPECT_EQ(src.branch, "geometric");
  EXPECT_EQ(src.feature_dim(), 1);

  ProbeInputOptions o;
  o.horizon = kHorizon;
  const auto state_only = value_or_throw(build_probe_examples(ds, {}, o));
  const auto with_codes = value_or_throw(build_probe_examples(ds, {src}, o));
  ASSERT_EQ(state_only.size(), with_codes.size());
  EXPECT_EQ(with_codes.size(), 48 * (kFrames - kHorizon));
  EXPECT_EQ(with_codes.blocks.back().name, "geometric");

  // no episode in two splits; every example carries its episode's split
  for (int64_t i = 0; i < with_codes.size(); ++i) {
    const int64_t e = with_codes.episode[size_t(i)];
    EXPECT_EQ(with_codes.split[size_t(i)], with_codes.episode_split[size_t(e)]);
    EXPECT_EQ(with_codes.episode_split[size_t(e)], probe_split(with_codes.episode_ids[size_t(e)], o.split));
  }
  EXPECT_GT(with_codes.episodes_in(ProbeSplit::kTest), 0);

  const auto r_state = value_or_throw(run_probe(state_only, small_mlp(), {0}));
  const auto r_codes = value_or_throw(run_probe(with_codes, small_mlp(), {0}));
  // Δq over 3 steps of σ 0.1 rad: |Δq| ≈ 0.14 rad ≈ 8 deg without the codes; bucket width 0.1 rad with them
  EXPECT_GT(r_state.mean.finger_deg, 5.0) << r_state.to_text();
  EXPECT_LT(r_codes.mean.finger_deg, 0.5 * r_state.mean.finger_deg) << r_codes.to_text() << r_state.to_text();
  EXPECT_LT(r_codes.mean.finger_deg, 3.0) << r_codes.to_text();
  // the state alone is no better than the training mean for the random walk
  EXPECT_GT(r_state.mean.finger_deg, 0.8 * r_state.baseline.finger_deg);
  EXPECT_EQ(r_codes.mean.finger_examples, r_codes.examples[2]);

  // no codebook: one-hot features, the same information
  const LatentSource hot = value_or_throw(make_latent_source(finger_codes(eps, false), "hot.glc"));
  EXPECT_TRUE(hot.one_hot);
  EXPECT_EQ(hot.feature_dim(), kBuckets);
  std::vector<float> f(kBuckets, -1.f);
  const int32_t code = 5;
  hot.feature(&code, f.data());
  for (int k = 0; k < kBuckets; ++k) EXPECT_EQ(f[size_t(k)], k == 5 ? 1.f : 0.f);
  const auto r_hot = value_or_throw(run_probe(value_or_throw(build_probe_examples(ds, {hot}, o)), small_mlp(), {0}));
  EXPECT_LT(r_hot.mean.finger_deg, 0.5 * r_state.mean.finger_deg) << r_hot.to_text();

  // latents alone (no state), the latent-only setting
  o.use_state = false;
  const auto codes_only = value_or_throw(build_probe_examples(ds, {src}, o));
  EXPECT_EQ(codes_only.blocks.front().name, "side");
  EXPECT_EQ(codes_only.input_dim, 3);
}

TEST(ProbeTest, FeatureFilesEnterTheInputByTheirKey) {
  TempDir tmp("features");
  // one right hand over 5 frames, horizon 2: pairs (0, 2), (1, 3), (2, 4)
  Episode a = blank_episode("ep", 5, {"right_index_joint1"});
  for (int f = 0; f < 5; ++f) set_pose(&a, f, Side::kRight, Eigen::Matrix3d::Identity(), {0.01 * f, 0, 0});
  const auto ds = write_dataset(tmp / "data", {a});
  pairs::FeatureTable t;
  t.episodes = {"other", "ep"};
  t.dim = 2;
  t.keys = {{1, 0, 2}, {1, 1, 3}, {1, 2, 4}, {1, 0, 3}, {0, 0, 2}};  // (0, 3): another span, unused
  t.values = {1, 2, 3, 4, 5, 6, -1, -1, -9, -9};
  t.description = {{"method", "native"}, {"horizon", 2}};
  ProbeInputOptions o;
  o.use_state = false;
  const auto ex = value_or_throw(build_probe_examples(ds, {}, o, {value_or_throw(make_feature_source(t, "f.glf"))}));
  EXPECT_EQ(ex.horizon, 2);  // from the dense file
  ASSERT_EQ(ex.size(), 3);
  ASSERT_EQ(ex.blocks.size(), 2u);
  EXPECT_EQ(ex.blocks[1].name, "native");
  EXPECT_EQ(ex.blocks[1].offset, 2);
  EXPECT_EQ(ex.blocks[1].detail, "2-d features, method native, dense horizon 2");
  // inputs: side one-hot (right) then the row of (ep, s, s + 2)
  EXPECT_EQ(ex.inputs, (std::vector<float>{0, 1, 1, 2, 0, 1, 3, 4, 0, 1, 5, 6}));

  // the branch names the block when there is one
  t.description["branch"] = "geometric";
  EXPECT_EQ(value_or_throw(build_probe_examples(ds, {}, o, {value_or_throw(make_feature_source(t, "f.glf"))}))
                .blocks[1]
                .name,
            "geometric");
  // a horizon that disagrees with the option
  o.horizon = 3;
  auto r = build_probe_examples(ds, {}, o, {value_or_throw(make_feature_source(t, "f.glf"))});
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().message(), "horizon mismatch: f.glf has horizon 2, the horizon option has 3");
  // a file of annotated transitions (no horizon) needs --horizon, then lacks rows
  o.horizon = 0;
  t.description.erase("horizon");
  r = build_probe_examples(ds, {}, o, {value_or_throw(make_feature_source(t, "f.glf"))});
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("no horizon"), std::string::npos) << r.status().to_string();
  o.horizon = 3;  // pairs (0, 3), (1, 4): only (0, 3) has a row
  r = build_probe_examples(ds, {}, o, {value_or_throw(make_feature_source(t, "f.glf"))});
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(r.status().message(),
            "feature file f.glf has no row for episode 'ep' start 1 goal 4 (the pair (s, s + 3), some side valid at "
            "both ends)");
  EXPECT_EQ(r.status().where().path, "f.glf");
  EXPECT_EQ(r.status().where().episode, "ep");
  EXPECT_EQ(r.status().where().frame, 1);
}

TEST(ProbeTest, NativeFeaturesCarryTheFingerMotion) {
  // the joint-state change is the finger target itself: the probe should nearly solve it
  TempDir tmp("native");
  const auto eps = random_walk_episodes(48);
  const auto ds = write_dataset(tmp / "data", eps);
  NativeFeatureOptions no;
  no.horizon = kHorizon;
  const FeatureSource native = value_or_throw(make_feature_source(value_or_throw(native_features(ds, no)), "n.glf"));
  ProbeInputOptions o;
  o.horizon = kHorizon;
  const auto state_only = value_or_throw(build_probe_examples(ds, {}, o));
  const auto with_native = value_or_throw(build_probe_examples(ds, {}, o, {native}));
  ASSERT_EQ(state_only.size(), with_native.size());
  const auto r_state = value_or_throw(run_probe(state_only, small_mlp(), {0}));
  const auto r_native = value_or_throw(run_probe(with_native, small_mlp(), {0}));
  EXPECT_GT(r_state.mean.finger_deg, 5.0) << r_state.to_text();
  EXPECT_LT(r_native.mean.finger_deg, 0.25 * r_state.mean.finger_deg) << r_native.to_text() << r_state.to_text();
}

TEST(ProbeTest, IdenticalSeedsGiveIdenticalReports) {
  TempDir tmp("seeds");
  const auto eps = random_walk_episodes(24);
  const auto ds = write_dataset(tmp / "data", eps);
  const LatentSource src = value_or_throw(make_latent_source(finger_codes(eps, true), "finger.glc"));
  ProbeInputOptions o;
  const auto ex = value_or_throw(build_probe_examples(ds, {src}, o));
  EXPECT_EQ(ex.horizon, kHorizon);  // from the sidecar
  MlpOptions m = small_mlp();
  m.epochs = 20;
  auto strip = [](nlohmann::json j) {
    j.erase("timing");
    for (auto& s : j["seeds"]) s.erase("train_seconds");
    return j;
  };
  const auto a = value_or_throw(run_probe(ex, m, {0, 1, 2}, {}, /*threads=*/1));
  int calls = 0;
  const auto b = value_or_throw(run_probe(
      ex, m, {0, 1, 2}, [&](const ProbeSeedResult&) { ++calls; }, /*threads=*/3));
  EXPECT_EQ(strip(a.to_json()), strip(b.to_json()));  // seeds in parallel: the same report
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(b.seeds[2].seed, 2u);
  ASSERT_EQ(a.seeds.size(), 3u);
  EXPECT_NE(a.seeds[0].test.position_cm, a.seeds[1].test.position_cm);
  // the mean is the mean of the seeds
  EXPECT_NEAR(a.mean.rotation_deg,
              (a.seeds[0].test.rotation_deg + a.seeds[1].test.rotation_deg + a.seeds[2].test.rotation_deg) / 3, 1e-12);
  EXPECT_NE(a.to_text().find("mean"), std::string::npos);
  EXPECT_EQ(a.to_json()["seeds"].size(), 3u);
}

// ---------------------------------------------------------------------------------------
// the MLP alone

TEST(ProbeTest, MlpFitsAKnownFunction) {
  auto make = [](int n, uint64_t seed, Eigen::MatrixXf* x, Eigen::MatrixXf* y) {
    Rng rng(seed, "mlp-data", -1, -1, Purpose::kSynthetic);
    x->resize(n, 2);
    y->resize(n, 2);
    for (int i = 0; i < n; ++i) {
      const double a = rng.uniform(-1, 1), b = rng.uniform(-1, 1);
      (*x)(i, 0) = float(a);
      (*x)(i, 1) = float(b);
      (*y)(i, 0) = float(a * b);
      (*y)(i, 1) = float(std::sin(2 * a) + 0.5 * b);
    }
  };
  Eigen::MatrixXf x, y, xv, yv, xt, yt;
  make(2000, 1, &x, &y);
  make(400, 2, &xv, &yv);
  make(400, 3, &xt, &yt);
  const Eigen::MatrixXf ones = Eigen::MatrixXf::Ones(x.rows(), 2), ones_v = Eigen::MatrixXf::Ones(xv.rows(), 2);
  MlpOptions o;
  o.hidden = 64;
  o.epochs = 300;
  o.batch_size = 64;
  o.learning_rate = 3e-3;
  o.patience = 40;
  Mlp net(2, o.hidden, 2, 0);
  const Mlp untrained = net;
  const MlpFit fit = fit_mlp(&net, x, y, ones, xv, yv, ones_v, o, 0);
  const Eigen::MatrixXf ones_t = Eigen::MatrixXf::Ones(xt.rows(), 2);
  const double before = masked_mse(untrained.predict(xt), yt, ones_t);
  const double after = masked_mse(net.predict(xt), yt, ones_t);
  EXPECT_LT(after, 2e-3) << "before " << before << ", epochs " << fit.epochs_run;
  EXPECT_LT(after, 0.01 * before);
  EXPECT_GE(fit.best_epoch, 1);
  EXPECT_LE(fit.best_epoch, fit.epochs_run);
  // the mask: a column that is never counted does not move the loss
  Eigen::MatrixXf half = ones_t;
  half.col(1).setZero();
  EXPECT_NEAR(masked_mse(net.predict(xt), yt, half), (net.predict(xt) - yt).col(0).squaredNorm() / xt.rows(), 1e-6);
}

// ---------------------------------------------------------------------------------------
// errors

TEST(ProbeTest, BadInputsGiveClearErrors) {
  TempDir tmp("errors");
  const auto eps = random_walk_episodes(6);
  const auto ds = write_dataset(tmp / "data", eps);
  ProbeInputOptions o;

  // no horizon at all
  auto r = build_probe_examples(ds, {}, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("no horizon"), std::string::npos) << r.status().to_string();

  // a sidecar without one of the dataset's episodes
  std::vector<Episode> fewer(eps.begin(), eps.end() - 1);
  const LatentSource missing = value_or_throw(make_latent_source(finger_codes(fewer, true), "fewer.glc"));
  r = build_probe_examples(ds, {missing}, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("episode 'walk-5' is not in latent-code file fewer.glc"), std::string::npos)
      << r.status().to_string();

  // frame counts differ
  pairs::LatentCodes shorter = finger_codes(eps, true);
  shorter.episode_frames[2] -= 1;
  shorter.codes.resize(shorter.codes.size() - 1);
  for (size_t i = 3; i < shorter.episode_row.size(); ++i) shorter.episode_row[i] -= 1;
  r = build_probe_examples(ds, {value_or_throw(make_latent_source(shorter, "short.glc"))}, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(
      r.status().message().find("episode 'walk-2' has 30 frames in the dataset but 29 in latent-code file short.glc"),
      std::string::npos)
      << r.status().to_string();

  // horizons that disagree: between sidecars, and with the option
  pairs::LatentCodes other = finger_codes(eps, true);
  other.horizon = 5;
  const LatentSource a = value_or_throw(make_latent_source(finger_codes(eps, true), "a.glc"));
  const LatentSource b = value_or_throw(make_latent_source(other, "b.glc"));
  r = build_probe_examples(ds, {a, b}, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("horizon mismatch: b.glc has horizon 5, a.glc has 3"), std::string::npos)
      << r.status().to_string();
  o.horizon = 4;
  r = build_probe_examples(ds, {a}, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("horizon mismatch: a.glc has horizon 3, the horizon option has 4"),
            std::string::npos)
      << r.status().to_string();
  o.horizon = 0;

  // a file that is not a sidecar
  throw_if_error(write_file_atomic(tmp / "not-codes.glc", std::string(200, 'x')));
  auto l = load_latent_source(tmp / "not-codes.glc");
  ASSERT_FALSE(l.is_ok());
  EXPECT_NE(l.status().message().find("not a gala latent-code file"), std::string::npos) << l.status().to_string();
  l = load_latent_source(tmp / "absent.glc");
  ASSERT_FALSE(l.is_ok());

  // a codebook of the wrong size, a code_dim that disagrees
  pairs::LatentCodes cb = finger_codes(eps, true);
  cb.description["codebook"].erase(0);
  l = make_latent_source(cb, "cb.glc");
  ASSERT_FALSE(l.is_ok());
  EXPECT_EQ(l.status().where().field, "description.codebook");
  EXPECT_NE(l.status().message().find("codebook has 15 rows, the header says 16 codes"), std::string::npos);
  cb = finger_codes(eps, true);
  cb.description["code_dim"] = 2;
  l = make_latent_source(cb, "cb.glc");
  ASSERT_FALSE(l.is_ok());
  EXPECT_EQ(l.status().where().field, "description.code_dim");

  // a code outside the codebook
  pairs::LatentCodes big = finger_codes(eps, true);
  big.at(1, 4)[0] = 99;
  r = build_probe_examples(ds, {value_or_throw(make_latent_source(big, "big.glc"))}, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(r.status().where().episode, "walk-1");
  EXPECT_EQ(r.status().where().frame, 4);

  // a bad regex; nothing to probe with
  o.horizon = 3;
  o.finger_joints = "(";
  r = build_probe_examples(ds, {}, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("finger-joint regex '(' is invalid"), std::string::npos);
  o.finger_joints = kDefaultFingerJoints;
  o.use_state = false;
  r = build_probe_examples(ds, {}, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("no probe input"), std::string::npos);
  o.use_state = true;

  // every episode in train: no test split to score
  o.split = {0.99999999, 0.0, 0};
  const auto ex = value_or_throw(build_probe_examples(ds, {}, o));
  const auto t = train_probe(ex, small_mlp(), 0);
  ASSERT_FALSE(t.is_ok());
  EXPECT_NE(t.status().message().find("needs train and test examples"), std::string::npos) << t.status().to_string();
  EXPECT_NE(t.status().message().find("(6 / 0 / 0 episodes)"), std::string::npos) << t.status().to_string();
}

// ---------------------------------------------------------------------------------------
// the tool

TEST(ProbeCliTest, RunsAndFailsAsAProgram) {
  TempDir tmp("cli");
  const auto eps = random_walk_episodes(24);
  (void)write_dataset(tmp / "data", eps);
  throw_if_error(pairs::write_latent_codes(tmp / "geo.glc", finger_codes(eps, true)));
  throw_if_error(pairs::write_latent_codes(tmp / "hot.glc", finger_codes(eps, false)));

  auto r = test_support::run_tool("gala-probe " + tmp / "data" + " --codes " + tmp / "geo.glc" + " --codes " +
                                  tmp / "hot.glc" + " --epochs 10 --hidden 16 --seeds 2 --json " + tmp / "r.json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("mean"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("train mean"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("examples/s"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("has no codebook in its description"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(value_or_throw(read_file(tmp / "r.json")));
  EXPECT_EQ(j["seeds"].size(), 2u);
  EXPECT_EQ(j["horizon"], kHorizon);
  EXPECT_EQ(j["inputs"]["blocks"].size(), 4u);  // state, side, geometric, geometric (one-hot)
  EXPECT_TRUE(j["mean"]["finger_deg"].is_number());

  r = test_support::run_tool("gala-probe -q " + tmp / "data" + " --horizon 2 --epochs 5 --hidden 8 --seeds 1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("examples/s"), std::string::npos) << r.out;  // quiet: the table only

  r = test_support::run_tool("gala-probe");
  EXPECT_EQ(r.code, 2) << r.out;
  r = test_support::run_tool("gala-probe " + tmp / "data" + " --horizon 2 --split 0.7");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("gala-probe: error: --split must be two fractions"), std::string::npos) << r.out;
  r = test_support::run_tool("gala-probe " + tmp / "data" + " --codes " + tmp / "absent.glc");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("gala-probe: error:"), std::string::npos) << r.out;
  r = test_support::run_tool("gala-probe " + tmp / "data");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("no horizon"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace gala::eval
