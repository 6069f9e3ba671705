// The native-kinematics baseline: joint-state changes laid out over the union of state
// names, dense and annotated, standardised, against values worked out by hand; and
// gala-features as a program (its file scored by gala-probe and gala-retrieval).
#include "eval/native_features.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/file.h"
#include "pairs/features.h"
#include "shard/synthetic.h"
#include "shard/writer.h"
#include "temp_dir.h"
#include "tool_run.h"

namespace gala::eval {
namespace {

// a gripper "grip" (8 state entries: joint_1..7, gripper_position) whose entry k at frame
// f is 0.01 (k + 1) f², right side invalid on frame 3; a hand "hand" (14 entries,
// left_* then right_*) whose every entry is −0.02 f; 10 frames each
void write_dataset(const std::string& dir) {
  shard::SyntheticOptions o;
  o.num_frames = 10;
  o.num_points = 16;
  shard::Episode g = shard::synthetic_gripper_episode("grip", o);
  for (int f = 0; f < 10; ++f)
    for (size_t k = 0; k < 8; ++k) g.state[size_t(f) * 8 + k] = float(0.01 * double(k + 1) * f * f);
  g.valid[shard::Episode::slot(3, Side::kRight)] = 0;
  std::ranges::fill(g.points_at(3, Side::kRight), 0.f);
  std::ranges::fill(g.part_ids_at(3, Side::kRight), 0);
  std::ranges::fill(g.pose_at(3, Side::kRight), 0.0);
  shard::Episode h = shard::synthetic_hand_episode("hand", o);
  for (int f = 0; f < 10; ++f)
    for (size_t k = 0; k < 14; ++k) h.state[size_t(f) * 14 + k] = float(-0.02 * f);
  auto w = value_or_throw(shard::DatasetWriter::create(dir));
  throw_if_error(w.add(g));
  throw_if_error(w.add(h));
  throw_if_error(w.finish().status());
}

TEST(NativeFeaturesTest, DenseRowsAreTheJointStateChange) {
  const auto dir = test_support::scratch_dir("native_dense");
  write_dataset((dir / "data").string());
  const auto ds = value_or_throw(shard::Dataset::open((dir / "data").string()));
  const auto names = value_or_throw(native_state_names(ds));
  ASSERT_EQ(names.size(), 22u);
  EXPECT_EQ(names[0], "joint_1");
  EXPECT_EQ(names[7], "gripper_position");
  EXPECT_EQ(names[8], "left_wrist_x");
  EXPECT_EQ(names[21], "right_flexion");

  NativeFeatureOptions o;
  o.horizon = 2;
  const pairs::FeatureTable t = value_or_throw(native_features(ds, o));
  EXPECT_EQ(t.dim, 22);
  EXPECT_EQ(t.episodes, (std::vector<std::string>{"grip", "hand"}));
  EXPECT_EQ(t.description["method"], "native");
  EXPECT_EQ(t.description["horizon"], 2);
  EXPECT_EQ(t.description["state_names"], names);
  // grip: s = 0..7 but for s = 1 and 3 (frame 3 invalid): 6 rows; hand: 8 rows (right always valid)
  ASSERT_EQ(t.keys.size(), 14u);
  const std::vector<int> grip_starts = {0, 2, 4, 5, 6, 7};
  for (size_t r = 0; r < 6; ++r) {
    EXPECT_EQ(t.keys[r].episode, 0);
    EXPECT_EQ(t.keys[r].start, grip_starts[r]);
    EXPECT_EQ(t.keys[r].goal, grip_starts[r] + 2);
  }
  // grip row (s, s + 2), entry k: 0.01 (k + 1) ((s + 2)² − s²) = 0.01 (k + 1) (4 s + 4); hand entries 0
  const pairs::FeatureIndex index(t);
  const float* row = index.row(index.find("grip", 5, 7));
  for (int k = 0; k < 8; ++k) EXPECT_NEAR(row[k], 0.01 * (k + 1) * 24, 1e-5) << k;
  for (int k = 8; k < 22; ++k) EXPECT_EQ(row[k], 0.f) << k;
  // hand row: −0.04 in every hand entry, 0 in the gripper's
  row = index.row(index.find("hand", 3, 5));
  for (int k = 0; k < 8; ++k) EXPECT_EQ(row[k], 0.f) << k;
  for (int k = 8; k < 22; ++k) EXPECT_NEAR(row[k], -0.04, 1e-6) << k;

  // standardised: a gripper column over its 6 rows is 0.01 (k + 1) · {4, 12, 20, 24, 28, 32}:
  // mean 20, population sd √(544 / 6) in those units, so row s = 0 is −16 / √(544 / 6) ≈ −1.6803
  // whatever k; the hand columns are constant over the hand rows (−0.04): they become 0,
  // and absent entries stay 0
  o.standardise = true;
  const pairs::FeatureTable z = value_or_throw(native_features(ds, o));
  const pairs::FeatureIndex zi(z);
  const double sd = std::sqrt(544.0 / 6.0);
  for (int k = 0; k < 8; ++k) {
    EXPECT_NEAR(zi.row(zi.find("grip", 0, 2))[k], -16 / sd, 1e-5) << k;
    EXPECT_NEAR(zi.row(zi.find("grip", 7, 9))[k], 12 / sd, 1e-5) << k;
    EXPECT_EQ(zi.row(zi.find("hand", 0, 2))[k], 0.f) << k;
  }
  for (int k = 8; k < 22; ++k) EXPECT_EQ(zi.row(zi.find("hand", 4, 6))[k], 0.f) << k;
  EXPECT_EQ(z.description["standardised"], true);
  EXPECT_NEAR(z.description["mean"][0].get<double>(), 0.2, 1e-6);
  EXPECT_NEAR(z.description["std"][1].get<double>(), 0.02 * sd, 1e-6);
  // deterministic
  EXPECT_EQ(value_or_throw(native_features(ds, o)).values, z.values);
  EXPECT_FALSE(native_features(ds, NativeFeatureOptions{}).is_ok());  // no horizon
}

TEST(NativeFeaturesTest, AnnotatedTransitionsOfAnySpan) {
  const auto dir = test_support::scratch_dir("native_annotated");
  write_dataset((dir / "data").string());
  const auto ds = value_or_throw(shard::Dataset::open((dir / "data").string()));
  const std::string path = (dir / "a.jsonl").string();
  const auto load = [&](const std::string& text) {
    throw_if_error(write_file_atomic(path, text));
    return value_or_throw(load_retrieval_annotations(path));
  };
  const auto ann = load(
      "{\"episode\": \"hand\", \"start\": 1, \"goal\": 7, \"label\": \"lift\"}\n"
      "{\"episode\": \"grip\", \"start\": 0, \"goal\": 9, \"label\": \"grasp\"}\n"
      "{\"episode\": \"grip\", \"start\": 0, \"goal\": 9, \"label\": \"hold\"}\n"  // the same transition again
      "{\"episode\": \"grip\", \"start\": 2, \"goal\": 3, \"label\": \"grasp\"}\n"  // frame 3 invalid: kept
      "{\"episode\": \"grip\", \"start\": 4, \"label\": \"grasp\"}\n");            // goal 4 + horizon 3
  NativeFeatureOptions o;
  o.horizon = 3;
  const pairs::FeatureTable t = value_or_throw(native_features(ds, ann, o, path));
  // distinct transitions by (episode, start, goal): grip 0→9, 2→3, 4→7, hand 1→7
  ASSERT_EQ(t.keys.size(), 4u);
  EXPECT_FALSE(t.description.contains("horizon"));  // not dense
  const pairs::FeatureIndex index(t);
  for (int k = 0; k < 8; ++k) {
    EXPECT_NEAR(index.row(index.find("grip", 0, 9))[k], 0.01 * (k + 1) * 81, 1e-5);
    EXPECT_NEAR(index.row(index.find("grip", 2, 3))[k], 0.01 * (k + 1) * 5, 1e-5);
    EXPECT_NEAR(index.row(index.find("grip", 4, 7))[k], 0.01 * (k + 1) * 33, 1e-5);
  }
  EXPECT_NEAR(index.row(index.find("hand", 1, 7))[10], -0.12, 1e-6);
  EXPECT_EQ(t.keys[3].episode, 1);  // hand last: episode order

  const auto error_of = [&](const std::string& line, int horizon = 0) {
    NativeFeatureOptions h;
    h.horizon = horizon;
    return native_features(ds, load(line + "\n"), h, path).status();
  };
  Status s = error_of("{\"episode\": \"nope\", \"start\": 1, \"goal\": 2, \"label\": \"x\"}");
  EXPECT_EQ(s.message(), "line 1: episode 'nope' is not in the dataset");
  EXPECT_EQ(s.where().path, path);
  EXPECT_EQ(error_of("{\"episode\": \"grip\", \"start\": 4, \"label\": \"x\"}").message(),
            "line 1: no goal: the line gives no \"goal\" and no horizon is given");
  EXPECT_EQ(error_of("{\"episode\": \"grip\", \"start\": 4, \"goal\": 4, \"label\": \"x\"}").message(),
            "line 1: goal 4 is not after start 4");
  EXPECT_EQ(error_of("{\"episode\": \"grip\", \"start\": 4, \"goal\": 10, \"label\": \"x\"}").message(),
            "line 1: transition 4 -> 10 is outside episode 'grip' (frames 0 to 9)");
  EXPECT_EQ(error_of("{\"episode\": \"grip\", \"start\": 8, \"label\": \"x\"}", 2).message(),
            "line 1: transition 8 -> 10 is outside episode 'grip' (frames 0 to 9)");
}

TEST(FeaturesCliTest, NativeFilesAreScoredByProbeAndRetrieval) {
  const auto dir = test_support::scratch_dir("features_cli");
  const std::string data = (dir / "data").string(), out = (dir / "native.glf").string();
  write_dataset(data);
  auto r = test_support::run_tool("gala-features native " + data + " --horizon 2 -o " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find(out + ": 14 rows of 22 values (native, horizon 2) from 2 episodes"), std::string::npos)
      << r.out;
  const pairs::FeatureTable t = value_or_throw(pairs::read_features(out));
  EXPECT_EQ(t.keys.size(), 14u);
  EXPECT_EQ(t.description["horizon"], 2);
  EXPECT_EQ(t.description["standardised"], false);

  // annotated, standardised; then retrieval on it (robot-only drops the hand)
  const std::string ann = (dir / "a.jsonl").string(), ann_out = (dir / "ann.glf").string();
  std::string text;
  for (int s = 0; s < 4; ++s)
    text += fmt::format("{{\"episode\": \"grip\", \"start\": {}, \"goal\": {}, \"label\": \"{}\"}}\n", s, s + 5,
                        s % 2 ? "a" : "b");
  text += "{\"episode\": \"hand\", \"start\": 0, \"goal\": 5, \"label\": \"a\"}\n";
  text += "{\"episode\": \"hand\", \"start\": 1, \"goal\": 3, \"label\": \"b\"}\n";
  throw_if_error(write_file_atomic(ann, text));
  r = test_support::run_tool("gala-features native " + data + " --annotations " + ann + " --standardise -o " + ann_out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("6 rows of 22 values (native, annotated, standardised)"), std::string::npos) << r.out;
  r = test_support::run_tool("gala-retrieval --annotations " + ann + " --features " + ann_out + " --dataset " + data +
                             " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(r.out)["pairs"].size(), 2u);
  r = test_support::run_tool("gala-retrieval --annotations " + ann + " --features " + ann_out + " --dataset " + data +
                             " --track robot-only");
  EXPECT_EQ(r.code, 1) << r.out;  // one robot embodiment left
  EXPECT_NE(r.out.find("the robot-only track keeps synthetic_gripper (2 human items dropped)"), std::string::npos)
      << r.out;

  // the probe takes the dense file: a "native" block of 22 values, horizon from the file
  // (split seed 1 puts grip in train and hand in test: 6 / 0 / 11 examples)
  r = test_support::run_tool("gala-probe -q " + data + " --features " + out +
                             " --split 0.5,0 --split-seed 1 --epochs 2 --hidden 4 --seeds 1 --json " +
                             (dir / "p.json").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("horizon 2: 6 / 0 / 11 examples"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(value_or_throw(read_file((dir / "p.json").string())));
  EXPECT_EQ(j["horizon"], 2);
  EXPECT_EQ(j["inputs"]["blocks"].back()["name"], "native");
  EXPECT_EQ(j["inputs"]["blocks"].back()["size"], 22);

  // usage and bad input
  r = test_support::run_tool("gala-features native " + data + " -o " + out);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("gala-features: error: give --horizon H (dense) or --annotations FILE"), std::string::npos)
      << r.out;
  r = test_support::run_tool("gala-features");
  EXPECT_EQ(r.code, 2) << r.out;
  r = test_support::run_tool("gala-features native " + (dir / "absent").string() + " --horizon 2 -o " + out);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("gala-features: error:"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace gala::eval
