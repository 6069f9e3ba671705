// Real third-party robot models of the dex-urdf collection through the tools, as a user
// would run them: the specs of tests/fixtures/dex_urdf/ (model paths relative to the
// collection, given with --model-dir) pass gala-embodiment --check; a closing motion
// written as a joint log converts with gala-convert joints and passes gala-check --strict;
// in the shard the palm stays put while the fingers close toward +z, and the cloud has
// the model's size in metres. Right and left hands. The xArm7 alone: its flange cloud and a wrist pose equal to
// the arm's forward kinematics to 1e-9 m. Skips, naming the folder, without the models.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "../embodiment/arm_hand_model.h"
#include "../embodiment/tiny_hand.h"
#include "geometry/transform.h"
#include "shard/reader.h"
#include "temp_dir.h"
#include "tool_run.h"

namespace gala {
namespace {

namespace fs = std::filesystem;
namespace ts = gala::test_support;
using ts::run_tool;
using ts::ToolRun;

const fs::path kFixtures = fs::path(GALA_SOURCE_DIR) / "tests/fixtures/dex_urdf";

fs::path dex_urdf() { return embodiment::testing::test_models_dir() / "dex-urdf"; }

#define SKIP_WITHOUT_MODEL(relative)                                                                   \
  if (!fs::is_regular_file(dex_urdf() / (relative)))                                                   \
  GTEST_SKIP() << "the dex-urdf test models are missing: no " << (dex_urdf() / (relative)).string() \
               << " (set GALA_TEST_MODELS to the folder holding dex-urdf/)"

/// One log column moving linearly from `open` to `closed` over the episode (every column
/// moves: gala-check --strict flags a constant state dimension).
struct Motion {
  std::string column;
  double open = 0, closed = 0;  // radians, metres, or the gripper's 0 … 1
};

struct RealModel {
  std::string fixture;  ///< folder under tests/fixtures/dex_urdf
  std::string model;    ///< the URDF, relative to the collection
  std::string palm;     ///< a part rigid with the root link (the palm)
  /// The root link → middle fingertip frame (grippers: the TCP) along common +x at the
  /// zero pose, metres, composed from the URDF's joint origins (the cloud reaches there
  /// give or take the fingertip's own size).
  double reach_m = 0;
  std::vector<std::string> finger_tips;  ///< parts that close toward +z (hands; not the thumb)
  std::vector<Motion> motion;
  Side side = Side::kRight;
};

void PrintTo(const RealModel& m, std::ostream* os) { *os << m.fixture; }

std::vector<Motion> each(const std::vector<std::string>& columns, double open, double closed) {
  std::vector<Motion> out;
  for (const auto& c : columns) out.push_back({c, open, closed});
  return out;
}
std::vector<Motion> operator+(std::vector<Motion> a, const std::vector<Motion>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<RealModel> real_models() {
  std::vector<RealModel> out;
  std::vector<Motion> allegro;
  for (int finger : {0, 4, 8})  // index, middle, ring: spread a little, flex three joints
    allegro = allegro + std::vector<Motion>{{fmt::format("joint_{}.0", finger), 0, 0.1},
                                            {fmt::format("joint_{}.0", finger + 1), 0, 1.0},
                                            {fmt::format("joint_{}.0", finger + 2), 0, 1.0},
                                            {fmt::format("joint_{}.0", finger + 3), 0, 0.8}};
  allegro = allegro + std::vector<Motion>{{"joint_12.0", 0.3, 1.2}, {"joint_13.0", 0, 0.5},
                                          {"joint_14.0", 0, 0.6},   {"joint_15.0", 0, 0.6}};
  // the wrist frame lies 0.095 m below base_link; the middle tip 0.1482 m above it
  out.push_back({"allegro_hand_right", "robots/hands/allegro_hand/allegro_hand_right.urdf", "base_link", 0.2432,
                 {"link_3.0_tip", "link_7.0_tip", "link_11.0_tip"}, allegro});
  out.push_back({"inspire_hand_right", "robots/hands/inspire_hand/inspire_hand_right.urdf", "hand_base_link", 0.2171,
                 {"index_intermediate", "middle_intermediate", "ring_intermediate", "pinky_intermediate"},
                 each({"index_proximal_joint", "middle_proximal_joint", "ring_proximal_joint", "pinky_proximal_joint"},
                      0, 1.2) +
                     std::vector<Motion>{{"thumb_proximal_yaw_joint", 0.9, 1.1}, {"thumb_proximal_pitch_joint", 0, 0.5}}});
  out.push_back({"ability_hand_right", "robots/hands/ability_hand/ability_hand_right.urdf", "base", 0.1688,
                 {"index_L2", "middle_L2", "ring_L2", "pinky_L2"},
                 each({"index_q1", "middle_q1", "ring_q1", "pinky_q1"}, 0, 1.5) +
                     std::vector<Motion>{{"thumb_q1", 0, -1.0}, {"thumb_q2", 0, 1.0}}});
  std::vector<Motion> shadow;
  for (const char* f : {"FF", "MF", "RF", "LF"})
    shadow = shadow + std::vector<Motion>{{fmt::format("{}J4", f), 0, 0.1},
                                          {fmt::format("{}J3", f), 0, 1.2},
                                          {fmt::format("{}J2", f), 0, 1.0},
                                          {fmt::format("{}J1", f), 0, 0.8}};
  shadow = shadow + std::vector<Motion>{{"LFJ5", 0, 0.2}, {"THJ5", 0, 0.5}, {"THJ4", 0, 1.0},
                                        {"THJ3", 0, 0.1}, {"THJ2", 0, 0.2},   {"THJ1", 0, 0.6}};
  out.push_back({"shadow_hand_right", "robots/hands/shadow_hand/shadow_hand_right.urdf", "palm", 0.195,
                 {"ffdistal", "mfdistal", "rfdistal", "lfdistal"}, shadow});
  // the left hands: the same joints, frames and reach (the mirrored models keep their axes)
  for (size_t i = 0, n = out.size(); i < n; ++i) {
    RealModel left = out[i];
    for (std::string* name : {&left.fixture, &left.model}) name->replace(name->find("_right"), 6, "_left");
    left.side = Side::kLeft;
    out.push_back(left);
  }
  out.push_back({"panda_gripper", "robots/hands/panda_gripper/panda_gripper_glb.urdf", "panda_hand", 0.1034, {},
                 {{"gripper_position", 0, 1}}});
  return out;
}

constexpr int kFrames = 10;

std::string closing_log(const std::vector<Motion>& motion) {
  std::string csv = "time";
  for (const auto& m : motion) csv += "," + m.column;
  csv += "\n";
  for (int f = 0; f < kFrames; ++f) {
    const double s = double(f) / (kFrames - 1);
    csv += fmt::format("{}", 0.1 * f);
    for (const auto& m : motion) csv += fmt::format(",{:.17g}", m.open + s * (m.closed - m.open));
    csv += "\n";
  }
  return csv;
}

int part_index(const shard::EpisodeView& e, const std::string& name) {
  const auto names = e.header().at("part_names").get<std::vector<std::string>>();
  const auto it = std::find(names.begin(), names.end(), name);
  EXPECT_NE(it, names.end()) << "no part " << name;
  return int(it - names.begin());
}

Eigen::Vector3d point(std::span<const float> p, size_t i) { return {p[3 * i], p[3 * i + 1], p[3 * i + 2]}; }

/// The centroid of the points of `parts` at `frame` of `side`, metres, common frame.
Eigen::Vector3d centroid(const shard::EpisodeView& e, int frame, const std::vector<int>& parts, Side side = Side::kRight) {
  const auto p = e.points(frame, side);
  const auto ids = e.part_ids(frame, side);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (size_t i = 0; i < ids.size(); ++i)
    if (std::find(parts.begin(), parts.end(), int(ids[i])) != parts.end()) {
      sum += point(p, i);
      ++n;
    }
  EXPECT_GT(n, 0);
  return sum / std::max(n, 1);
}

class RealModelTest : public ::testing::TestWithParam<RealModel> {
 protected:
  void SetUp() override {
    SKIP_WITHOUT_MODEL(GetParam().model);
    dir_ = ts::scratch_dir("real_model_" + GetParam().fixture);
    spec_ = kFixtures / GetParam().fixture;
  }
  // gala-convert joints over the closing motion, then gala-check --strict
  void convert(const std::string& out, const std::string& extra = "") {
    std::ofstream(dir_ / "closing.csv") << closing_log(GetParam().motion);
    const ToolRun conv = run_tool(fmt::format("gala-convert joints -q --model-dir {} -e {} {} -o {} {}",
                                              dex_urdf().string(), spec_.string(), extra, (dir_ / out).string(),
                                              (dir_ / "closing.csv").string()));
    ASSERT_EQ(conv.code, 0) << conv.out;
    const ToolRun check = run_tool("gala-check -q --strict " + (dir_ / out).string());
    EXPECT_EQ(check.code, 0) << check.out;
    EXPECT_NE(check.out.find("no findings"), std::string::npos) << check.out;
  }
  fs::path dir_, spec_;
};

TEST_P(RealModelTest, SpecPassesTheAxesCheck) {
  const ToolRun r = run_tool(fmt::format("gala-embodiment --check --model-dir {} {}", dex_urdf().string(), spec_.string()));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find(fmt::format("axes check, side {}: pass", to_string(GetParam().side))), std::string::npos) << r.out;
}

TEST_P(RealModelTest, ClosingMotionConvertsWithAStillPalmClosingFingersAndMetricSize) {
  const RealModel& m = GetParam();
  const Side side = m.side;
  ASSERT_NO_FATAL_FAILURE(convert("out"));
  auto ds = shard::Dataset::open((dir_ / "out").string());
  ASSERT_TRUE(ds.is_ok()) << ds.status().to_string();
  ASSERT_EQ(ds->num_episodes(), 1);
  auto ep = ds->episode(0);
  ASSERT_TRUE(ep.is_ok()) << ep.status().to_string();
  const shard::EpisodeView& e = *ep;
  ASSERT_EQ(e.num_frames(), kFrames);
  ASSERT_EQ(e.num_points(), 1024);
  EXPECT_EQ(e.embodiment(), m.fixture);
  EXPECT_TRUE(e.valid(0, side));
  EXPECT_FALSE(e.valid(0, opposite(side)));

  // the palm's points do not move while the fingers do (sample-once, root frame)
  const int palm = part_index(e, m.palm);
  const auto p0 = e.points(0, side);
  const auto ids = e.part_ids(0, side);
  double palm_moved = 0;
  int palm_points = 0;
  for (int f = 1; f < kFrames; ++f) {
    const auto pf = e.points(f, side);
    for (size_t i = 0; i < ids.size(); ++i)
      if (ids[i] == palm) {
        palm_moved = std::max(palm_moved, (point(pf, i) - point(p0, i)).norm());
        palm_points += f == 1;
      }
  }
  EXPECT_GT(palm_points, 50);
  EXPECT_LT(palm_moved, 1e-6);

  // metres: the open cloud reaches the middle fingertip (the TCP) along +x
  double reach = -1;
  for (size_t i = 0; i < ids.size(); ++i) reach = std::max(reach, double(p0[3 * i]));
  EXPECT_NEAR(reach, m.reach_m, 0.012);

  if (!m.finger_tips.empty()) {  // the fingertips close toward +z (out of the palm) and back from +x
    std::vector<int> tips;
    for (const auto& t : m.finger_tips) tips.push_back(part_index(e, t));
    const Eigen::Vector3d moved = centroid(e, kFrames - 1, tips, side) - centroid(e, 0, tips, side);
    EXPECT_GT(moved.z(), 0.02) << moved.transpose();
    EXPECT_LT(moved.x(), -0.02) << moved.transpose();
  } else {  // the gripper: each finger travels 40 mm toward the other along y, nothing else
    const int left = part_index(e, "panda_leftfinger"), right = part_index(e, "panda_rightfinger");
    const Eigen::Vector3d l0 = centroid(e, 0, {left}), l1 = centroid(e, kFrames - 1, {left});
    const Eigen::Vector3d r0 = centroid(e, 0, {right}), r1 = centroid(e, kFrames - 1, {right});
    EXPECT_NEAR(std::abs(l0.y() - r0.y()) - std::abs(l1.y() - r1.y()), 0.08, 1e-5);
    EXPECT_NEAR((l1 - l0).norm(), 0.04, 1e-5);
    EXPECT_NEAR((r1 - r0).norm(), 0.04, 1e-5);
    EXPECT_NEAR(l1.x(), l0.x(), 1e-6);
    EXPECT_NEAR(l1.z(), l0.z(), 1e-6);
  }
}

TEST_P(RealModelTest, HalfPrecisionCompressedOutputPassesTheStrictCheck) {
  ASSERT_NO_FATAL_FAILURE(convert("out_f16", "--points-dtype f16 --codec zstd"));
}

INSTANTIATE_TEST_SUITE_P(DexUrdf, RealModelTest, ::testing::ValuesIn(real_models()),
                         [](const auto& info) { return info.param.fixture; });

// --model-dir that is not a folder fails before any model is read, naming it (no models needed)
TEST(ModelDirTest, MissingFolderIsNamed) {
  const fs::path missing = ts::scratch_dir("real_model_missing_dir") / "no_such_collection";
  for (const std::string tool : {"gala-embodiment --check", "gala-convert joints -q -o /dev/null/out x.csv -e"}) {
    const ToolRun r = run_tool(fmt::format("{} {} --model-dir {}", tool, (kFixtures / "panda_gripper").string(),
                                           missing.string()));
    EXPECT_NE(r.code, 0) << tool;
    EXPECT_NE(r.out.find("model folder not found: " + missing.string() + " (--model-dir)"), std::string::npos)
        << tool << ": " << r.out;
  }
}

// the arm alone: a flange cloud carried by the arm's forward kinematics
TEST(RealModelArmTest, XArm7FlangeWristPoseIsTheArmsForwardKinematics) {
  SKIP_WITHOUT_MODEL("robots/arms/xarm7/xarm7.urdf");
  const fs::path dir = ts::scratch_dir("real_model_xarm7");
  const fs::path spec = kFixtures / "xarm7";
  // every joint moves, within its limits (joint4 >= -0.19 rad, joint6 >= -1.69 rad)
  auto q = [](int f, int j) { return 0.8 * std::sin(0.3 * f + 0.9 * j) + (j == 3 ? 1.2 : 0.0); };
  std::string csv = "time,joint1,joint2,joint3,joint4,joint5,joint6,joint7\n";
  for (int f = 0; f < kFrames; ++f) {
    csv += fmt::format("{}", 0.1 * f);
    for (int j = 0; j < 7; ++j) csv += fmt::format(",{:.17g}", q(f, j));
    csv += "\n";
  }
  std::ofstream(dir / "arm.csv") << csv;
  const ToolRun conv = run_tool(fmt::format("gala-convert joints -q --on-limit reject --model-dir {} -e {} -o {} {}",
                                            dex_urdf().string(), spec.string(), (dir / "out").string(),
                                            (dir / "arm.csv").string()));
  ASSERT_EQ(conv.code, 0) << conv.out;
  const ToolRun check = run_tool("gala-check -q --strict " + (dir / "out").string());
  EXPECT_EQ(check.code, 0) << check.out;

  auto ds = shard::Dataset::open((dir / "out").string());
  ASSERT_TRUE(ds.is_ok()) << ds.status().to_string();
  auto ep = ds->episode(0);
  ASSERT_TRUE(ep.is_ok()) << ep.status().to_string();
  ASSERT_EQ(ep->num_frames(), kFrames);
  for (int f = 0; f < kFrames; ++f) {
    double qf[7];
    for (int j = 0; j < 7; ++j) qf[j] = q(f, j);
    const Eigen::Isometry3d want = ts::xarm7_T_base_link7(qf);
    const Eigen::Isometry3d got = geometry::load_pose(ep->pose(f, Side::kRight));
    EXPECT_LT((got.translation() - want.translation()).norm(), 1e-9) << "frame " << f;
    EXPECT_LT(Eigen::AngleAxisd(got.linear().transpose() * want.linear()).angle(), 1e-9) << "frame " << f;
  }
  // the cloud is link7's mesh in its own frame: the vertices of link7.obj span
  // x ±0.0374, y -0.0516 … 0.0374, z -0.028 … 0 (metres)
  const auto p = ep->points(0, Side::kRight);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (size_t i = 0; i < p.size() / 3; ++i) {
    lo = lo.cwiseMin(point(p, i));
    hi = hi.cwiseMax(point(p, i));
  }
  const Eigen::Vector3d mesh_lo(-0.0374, -0.0516, -0.028), mesh_hi(0.0374, 0.0374, 0.0);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(lo[k], mesh_lo[k], 0.003) << "axis " << k;
    EXPECT_NEAR(hi[k], mesh_hi[k], 0.003) << "axis " << k;
  }
}

}  // namespace
}  // namespace gala
