// Joint logs of arm-mounted hands: T_ref_wrist from forward kinematics of the arm joints
// (equal to FK composed in the test) with a wrist-centred cloud, also through gala-convert
// over the robot's MJCF twin with only the needed columns, or from pose columns in
// every declared representation (quaternion wxyz and xyzw, rotation vector, 6D by columns
// and rows, 3×3, 3×4 and 4×4 matrices, m and mm) giving the same pose; pose columns in
// the state in metres; bad columns and values named with their frame; an HDF5 (T, 4, 4)
// pose dataset; and the real xArm7 + Ability assembly when its models are present.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <H5Cpp.h>
#include <fmt/format.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "../embodiment/arm_hand_model.h"
#include "core/log.h"
#include "geometry/transform.h"
#include "io/hdf5_util.h"
#include "io/joint_log.h"
#include "shard/reader.h"
#include "temp_dir.h"
#include "tool_run.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;
namespace emb = gala::embodiment;
namespace ts = gala::test_support;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr int kT = 6;

fs::path scratch(const std::string& tag) { return ts::scratch_dir("armlog_" + tag); }

std::shared_ptr<const emb::Embodiment> load_arm_hand(const fs::path& dir, const std::string& wrist_pose) {
  return value_or_throw(emb::Embodiment::load(ts::write_arm_hand(dir, wrist_pose)));
}

// the logged pose of frame f: T_ref_flange, varied, one frame turned by almost π
Eigen::Isometry3d logged_pose(int f) {
  if (f == 4) return ts::urdf_origin({-0.2, 0.5, 0.9}, {3.1, -0.05, 0.02});
  return ts::urdf_origin({0.3 + 0.05 * f, -0.1 * f, 0.4 + 0.02 * f * f}, {0.3 * f - 0.5, 0.2 - 0.15 * f, 0.7 * f});
}

// every representation of logged_pose(f), as named columns (positions in m and mm)
std::vector<std::pair<std::string, double>> pose_columns(int f) {
  const Eigen::Isometry3d T = logged_pose(f);
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d p = T.translation();
  Eigen::Quaterniond q(R);
  if (f == 2) q.coeffs() = -q.coeffs();  // the same rotation with w < 0
  const Eigen::AngleAxisd aa(R);
  const Eigen::Vector3d rv = aa.angle() * aa.axis();
  std::vector<std::pair<std::string, double>> c = {
      {"px", p.x()},          {"py", p.y()},          {"pz", p.z()},          {"px_mm", 1e3 * p.x()},
      {"py_mm", 1e3 * p.y()}, {"pz_mm", 1e3 * p.z()}, {"qw", q.w()},          {"qx", q.x()},
      {"qy", q.y()},          {"qz", q.z()},          {"rv.0", rv.x()},       {"rv.1", rv.y()},
      {"rv.2", rv.z()}};
  // xyzw columns in their own order
  c.insert(c.end(), {{"q_x", q.x()}, {"q_y", q.y()}, {"q_z", q.z()}, {"q_w", q.w()}});
  for (int k = 0; k < 6; ++k) c.push_back({fmt::format("r6c.{}", k), R(k % 3, k / 3)});  // two columns
  for (int k = 0; k < 6; ++k) c.push_back({fmt::format("r6r.{}", k), R(k / 3, k % 3)});  // two rows
  for (int k = 0; k < 9; ++k) c.push_back({fmt::format("R.{}", k), R(k / 3, k % 3)});    // row-major
  for (int k = 0; k < 9; ++k) c.push_back({fmt::format("Rc.{}", k), R(k % 3, k / 3)});   // column-major
  Eigen::Matrix4d M = T.matrix();
  M.block<3, 1>(0, 3) *= 1e3;  // mm
  for (int k = 0; k < 16; ++k) c.push_back({fmt::format("T.{}", k), M(k / 4, k % 4)});  // row-major 4×4, mm
  for (int k = 0; k < 12; ++k)
    c.push_back({fmt::format("Tc.{}", k), T.matrix()(k % 3, k / 3)});  // column-major 3×4, m
  return c;
}

/// A log of kT frames: time, fingers f1 f2, every pose column, action.px_mm (next frame's).
JointLog pose_log() {
  JointLog log;
  log.path = "pose_log.csv";
  log.format = "csv";
  log.time_name = "time";
  log.names = {"f1", "f2"};
  for (const auto& [n, v] : pose_columns(0)) log.names.push_back(n);
  log.names.push_back("action.px_mm");
  for (int f = 0; f < kT; ++f) {
    log.time_s.push_back(0.1 * f);
    log.values.push_back(0.1 + 0.2 * f);
    log.values.push_back(1.2 - 0.1 * f);
    for (const auto& [n, v] : pose_columns(f)) log.values.push_back(v);
    log.values.push_back(1e3 * logged_pose(f + 1).translation().x());
  }
  return log;
}

JointEpisodeOptions options_for(std::shared_ptr<const emb::Embodiment> e) {
  JointEpisodeOptions o;
  o.embodiments = {std::move(e)};
  o.episode_id = "arm";
  return o;
}

void expect_pose_near(const Eigen::Isometry3d& got, const Eigen::Isometry3d& want, const std::string& what) {
  EXPECT_LT((got.translation() - want.translation()).norm(), 1e-9) << what;
  EXPECT_LT(ts::rotation_angle_between(got.linear(), want.linear()), 1e-9) << what;
}

Eigen::Isometry3d stored_pose(const shard::Episode& ep, int f) {
  return geometry::load_pose(ep.pose_at(f, Side::kRight));
}

class QuietLog : public ::testing::Test {  // the pose logs leave most columns unused: one warning each
 protected:
  void SetUp() override {
    saved_ = log::level();
    log::set_level(log::Level::kError);
  }
  void TearDown() override { log::set_level(saved_); }
  log::Level saved_ = log::Level::kInfo;
};

// ---------------------------------------------------------------------------------------
// forward kinematics

TEST(ArmHandLogTest, KinematicWristPoseIsTheArmsForwardKinematics) {
  const fs::path dir = scratch("fk");
  const auto e = load_arm_hand(dir / "spec", "    wrist_pose: {from: kinematics}\n");
  // CSV: the arm moves in every frame, the fingers are still for frames 0–3, then curl
  std::string csv = "time,a1,a2,a3,f1,f2,action.a1\n";
  auto arm = [](int f, int j) { return std::sin(0.9 * f + j) * (j == 1 ? 1.8 : 2.8); };
  auto finger = [](int f, int j) { return f < 4 ? 0.3 + 0.4 * j : 0.3 + 0.4 * j + 0.2 * (f - 3); };
  for (int f = 0; f < kT; ++f)
    csv += fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", 0.05 * f, arm(f, 0), arm(f, 1),
                       arm(f, 2), finger(f, 0), finger(f, 1), arm(f + 1, 0));
  std::ofstream(dir / "log.csv") << csv;
  const JointLog log = value_or_throw(read_joint_csv(dir / "log.csv"));
  const shard::Episode ep = value_or_throw(joint_log_episode(log, options_for(e)));

  EXPECT_EQ(ep.pose_frame, "world");
  EXPECT_THAT(ep.state_names, ElementsAre("a1", "a2", "a3", "f1", "f2"));  // the leg is not needed
  EXPECT_EQ(ep.attributes["wrist_pose"]["right"]["from"], "kinematics");
  EXPECT_EQ(ep.attributes["wrist_pose"]["right"]["base_link"], "base");
  for (int f = 0; f < kT; ++f) {
    const Eigen::Isometry3d want =
        ts::arm_hand_T_base_palm(arm(f, 0), arm(f, 1), arm(f, 2)) * ts::arm_hand_T_root_common();
    expect_pose_near(stored_pose(ep, f), want, fmt::format("frame {}", f));
  }
  // wrist-centred: the arm moved, the fingers did not, the cloud stays
  auto points = [&](int f) {
    const auto p = ep.points_at(f, Side::kRight);
    return std::vector<float>(p.begin(), p.end());
  };
  for (int f = 1; f < 4; ++f) {
    const auto a = points(0), b = points(f);
    double worst = 0;
    for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, double(std::abs(a[i] - b[i])));
    EXPECT_LT(worst, 1e-6) << "frame " << f;
  }
  const auto a = points(0), b = points(5);
  double moved = 0;
  for (size_t i = 0; i < a.size(); ++i) moved = std::max(moved, double(std::abs(a[i] - b[i])));
  EXPECT_GT(moved, 1e-3);
  // in the base frame the points are where the arm put them
  const Eigen::Isometry3d T = stored_pose(ep, 2);
  const auto p = ep.points_at(2, Side::kRight);
  const Eigen::Vector3d first_world = T * Eigen::Vector3d(p[0], p[1], p[2]);
  EXPECT_GT((first_world - Eigen::Vector3d(p[0], p[1], p[2])).norm(), 0.1);
}

// the arm-and-finger log of the tool tests (a1 a2 a3 f1 f2, no leg) converted by
// gala-convert joints over the spec in dir/spec, checked by gala-check; its first episode
shard::EpisodeView convert_arm_log_with_the_tool(const fs::path& dir) {
  std::string csv = "time,a1,a2,a3,f1,f2\n";
  for (int f = 0; f < kT; ++f)
    csv += fmt::format("{},{},{},{},{},{}\n", 0.1 * f, 0.3 * f, -0.2 * f, 0.4 * f, 0.1 * f, 0.7 - 0.1 * f);
  std::ofstream(dir / "log.csv") << csv;
  // gala-check holds datasets to 1024-point clouds
  const auto conv = ts::run_tool("gala-convert joints -q --num-points 1024 -e " + (dir / "spec").string() + " -o " +
                                 (dir / "out").string() + " " + (dir / "log.csv").string());
  EXPECT_EQ(conv.code, 0) << conv.out;
  const auto check = ts::run_tool("gala-check -q " + (dir / "out").string());
  EXPECT_EQ(check.code, 0) << check.out;
  const auto ds = value_or_throw(shard::Dataset::open((dir / "out").string()));
  return value_or_throw(ds.episode(0));
}

// the kinematic wrist pose of every frame: the arm's forward kinematics of the logged joints
void expect_the_arms_wrist_poses(const shard::EpisodeView& ep) {
  for (int f = 0; f < kT; ++f)
    expect_pose_near(geometry::load_pose(ep.pose(f, Side::kRight)),
                     ts::arm_hand_T_base_palm(0.3 * f, -0.2 * f, 0.4 * f) * ts::arm_hand_T_root_common(),
                     fmt::format("frame {}", f));
}

// the same through the tool: gala-convert joints writes the poses, gala-check finds nothing
TEST(ArmHandLogTest, GalaConvertWritesTheKinematicWristPose) {
  const fs::path dir = scratch("tool");
  ts::write_arm_hand(dir / "spec", "    wrist_pose: {from: kinematics}\n");
  const shard::EpisodeView ep = convert_arm_log_with_the_tool(dir);
  EXPECT_EQ(ep.header().at("pose_frame"), "world");
  expect_the_arms_wrist_poses(ep);
}

// the MJCF twin of the robot through the tool: a log with only the arm and finger columns
// (no leg) converts, and the poses are the same forward kinematics
TEST(ArmHandLogTest, GalaConvertOverTheMjcfTwinReadsOnlyTheNeededColumns) {
  const fs::path dir = scratch("tool_mjcf");
  const auto spec = ts::write_arm_hand_mjcf(dir / "spec", "    wrist_pose: {from: kinematics}\n");
  const auto e = value_or_throw(emb::Embodiment::load(spec));
  EXPECT_THAT(e->required_sources(), ElementsAre("a1", "a2", "a3", "f1", "f2"));  // the leg is not needed
  const shard::EpisodeView ep = convert_arm_log_with_the_tool(dir);
  EXPECT_EQ(ep.info().state_names, (std::vector<std::string>{"a1", "a2", "a3", "f1", "f2"}));
  expect_the_arms_wrist_poses(ep);
}

// ---------------------------------------------------------------------------------------
// pose columns

struct Representation {
  const char* name;
  std::string block;
};

std::vector<Representation> representations() {
  const std::string pos_m = "position: {columns: [px, py, pz]}";
  const std::string pos_mm = "position: {columns: [px_mm, py_mm, pz_mm], unit: mm}";
  auto cols = [](const char* prefix, int n) {
    std::string s = "[";
    for (int k = 0; k < n; ++k) s += fmt::format("{}{}.{}", k ? ", " : "", prefix, k);
    return s + "]";
  };
  auto wrap = [](const std::string& body) { return "    wrist_pose: {from: columns, " + body + "}\n"; };
  return {
      {"quaternion wxyz, m", wrap(pos_m + ", rotation: {type: quaternion, order: wxyz, columns: [qw, qx, qy, qz]}")},
      {"quaternion xyzw, mm",
       wrap(pos_mm + ", rotation: {type: quaternion, order: xyzw, columns: [q_x, q_y, q_z, q_w]}")},
      {"rotvec", wrap(pos_m + ", rotation: {type: rotvec, columns: " + cols("rv", 3) + "}")},
      {"6D columns", wrap(pos_mm + ", rotation: {type: rot6d, columns: " + cols("r6c", 6) + "}")},
      {"6D rows", wrap(pos_m + ", rotation: {type: rot6d, order: rows, columns: " + cols("r6r", 6) + "}")},
      {"3x3 row-major", wrap(pos_m + ", rotation: {type: matrix, columns: " + cols("R", 9) + "}")},
      {"3x3 column-major",
       wrap(pos_mm + ", rotation: {type: matrix, order: column_major, columns: " + cols("Rc", 9) + "}")},
      {"4x4 row-major, mm", wrap("matrix: {columns: " + cols("T", 16) + ", unit: mm}")},
      {"3x4 column-major, m", wrap("matrix: {columns: " + cols("Tc", 12) + ", order: column_major}")},
  };
}

class ArmHandPoseColumnsTest : public QuietLog {};

TEST_F(ArmHandPoseColumnsTest, EveryRepresentationGivesTheSameWristPose) {
  const JointLog log = pose_log();
  const Eigen::Isometry3d T_flange_common = ts::arm_hand_T_flange_root() * ts::arm_hand_T_root_common();
  int i = 0;
  for (const auto& r : representations()) {
    const auto e = load_arm_hand(scratch("repr") / std::to_string(i++), r.block);
    auto ep = joint_log_episode(log, options_for(e));
    ASSERT_TRUE(ep.is_ok()) << r.name << ": " << ep.status().to_string();
    EXPECT_EQ(ep->pose_frame, "world") << r.name;
    for (int f = 0; f < kT; ++f)
      expect_pose_near(stored_pose(*ep, f), logged_pose(f) * T_flange_common, fmt::format("{}, frame {}", r.name, f));
    EXPECT_EQ(ep->attributes["wrist_pose"]["right"]["from"], "columns") << r.name;
    EXPECT_EQ(ep->attributes["wrist_pose"]["right"]["of"], "flange") << r.name;
  }
}

TEST_F(ArmHandPoseColumnsTest, PoseOfTheRootLinkOrTheCommonFrameAndTheCameraFrame) {
  const JointLog log = pose_log();
  const std::string rest =
      "position: {columns: [px, py, pz]}, rotation: {type: quaternion, order: wxyz, columns: [qw, qx, qy, qz]}}\n";
  const auto root = load_arm_hand(scratch("of_root"), "    wrist_pose: {from: columns, of: root_link, " + rest);
  const auto common =
      load_arm_hand(scratch("of_common"), "    wrist_pose: {from: columns, of: common, pose_frame: camera, " + rest);
  const shard::Episode a = value_or_throw(joint_log_episode(log, options_for(root)));
  const shard::Episode b = value_or_throw(joint_log_episode(log, options_for(common)));
  EXPECT_EQ(a.pose_frame, "world");
  EXPECT_EQ(b.pose_frame, "camera");
  for (int f = 0; f < kT; ++f) {
    expect_pose_near(stored_pose(a, f), logged_pose(f) * ts::arm_hand_T_root_common(), "root_link");
    expect_pose_near(stored_pose(b, f), logged_pose(f), "common");
  }
}

TEST_F(ArmHandPoseColumnsTest, PoseColumnsJoinTheStateInMetres) {
  const JointLog log = pose_log();
  const auto e = load_arm_hand(scratch("state"), representations()[1].block);  // quaternion xyzw, mm
  const shard::Episode ep = value_or_throw(joint_log_episode(log, options_for(e)));
  EXPECT_THAT(ep.state_names, ElementsAre("f1", "f2", "px_mm", "py_mm", "pz_mm", "q_x", "q_y", "q_z", "q_w"));
  EXPECT_THAT(ep.action_names, ElementsAre("action.px_mm"));
  const size_t ds = ep.state_names.size();
  for (int f = 0; f < kT; ++f) {
    const Eigen::Vector3d p = logged_pose(f).translation();
    for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(ep.state[size_t(f) * ds + 2 + size_t(k)], float(p[k])) << f;
    EXPECT_FLOAT_EQ(ep.action[size_t(f)], float(logged_pose(f + 1).translation().x())) << f;
  }
  // the arm joints are not in this log and not needed: the wrist pose comes from columns
  EXPECT_THAT(e->required_sources(), ElementsAre("f1", "f2"));
}

// ---------------------------------------------------------------------------------------
// bad columns and values

const std::string kQuatWxyz =
    "    wrist_pose: {from: columns, position: {columns: [px, py, pz]}, rotation: {type: quaternion, order: wxyz, "
    "columns: [qw, qx, qy, qz]}}\n";

TEST_F(ArmHandPoseColumnsTest, MissingColumnIsNamedWithItsSpecKey) {
  JointLog log = pose_log();
  log.names[size_t(log.find("qy"))] = "q_y_renamed";
  const auto e = load_arm_hand(scratch("missing"), kQuatWxyz);
  auto ep = joint_log_episode(log, options_for(e));
  ASSERT_FALSE(ep.is_ok());
  EXPECT_EQ(ep.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(ep.status().message(), HasSubstr("log lacks wrist pose column 'qy' of embodiment 'toy_arm_hand' "
                                               "(/sides/right/wrist_pose/rotation/columns/2)"));
  EXPECT_EQ(ep.status().where().field, "qy");
  EXPECT_EQ(ep.status().where().path, "pose_log.csv");
  EXPECT_EQ(ep.status().where().side, Side::kRight);
}

TEST_F(ArmHandPoseColumnsTest, NonUnitQuaternionNamesFrameAndColumn) {
  JointLog log = pose_log();
  const size_t C = log.names.size();
  const auto e = load_arm_hand(scratch("norm"), kQuatWxyz);
  // within the tolerance (1e-3): normalised
  for (const char* c : {"qw", "qx", "qy", "qz"}) log.values[1 * C + size_t(log.find(c))] *= 1.0005;
  auto ok = joint_log_episode(log, options_for(e));
  ASSERT_TRUE(ok.is_ok()) << ok.status().to_string();
  expect_pose_near(stored_pose(*ok, 1), logged_pose(1) * ts::arm_hand_T_flange_root() * ts::arm_hand_T_root_common(),
                   "normalised");
  for (const char* c : {"qw", "qx", "qy", "qz"}) log.values[3 * C + size_t(log.find(c))] *= 0.5;
  auto ep = joint_log_episode(log, options_for(e));
  ASSERT_FALSE(ep.is_ok());
  EXPECT_THAT(ep.status().message(), HasSubstr("wrist pose quaternion (qw, qx, qy, qz) has norm 0.5, not 1"));
  EXPECT_EQ(ep.status().where().frame, 3);
  EXPECT_EQ(ep.status().where().side, Side::kRight);
  EXPECT_EQ(ep.status().where().field, "qw");
}

TEST_F(ArmHandPoseColumnsTest, NanNamesFrameAndColumn) {
  JointLog log = pose_log();
  log.values[2 * log.names.size() + size_t(log.find("py"))] = std::nan("");
  auto ep = joint_log_episode(log, options_for(load_arm_hand(scratch("nan"), kQuatWxyz)));
  ASSERT_FALSE(ep.is_ok());
  EXPECT_THAT(ep.status().message(), HasSubstr("value is not finite (nan)"));
  EXPECT_EQ(ep.status().where().frame, 2);
  EXPECT_EQ(ep.status().where().field, "py");
}

TEST_F(ArmHandPoseColumnsTest, MatricesThatAreNotPosesAreNamed) {
  const auto reps = representations();
  {
    JointLog log = pose_log();
    log.values[4 * log.names.size() + size_t(log.find("R.4"))] *= 2;  // not orthonormal
    auto ep = joint_log_episode(log, options_for(load_arm_hand(scratch("mat3"), reps[5].block)));
    ASSERT_FALSE(ep.is_ok());
    EXPECT_THAT(ep.status().message(), HasSubstr("wrist pose rotation matrix is not a rotation"));
    EXPECT_EQ(ep.status().where().frame, 4);
    EXPECT_EQ(ep.status().where().field, "R.0");
  }
  {
    JointLog log = pose_log();
    log.values[1 * log.names.size() + size_t(log.find("T.13"))] = 0.2;  // last row 0 0.2 0 1
    auto ep = joint_log_episode(log, options_for(load_arm_hand(scratch("mat4"), reps[7].block)));
    ASSERT_FALSE(ep.is_ok());
    EXPECT_THAT(ep.status().message(), HasSubstr("wrist pose matrix: last row is not 0 0 0 1 (entry 1 = 0.2"));
    EXPECT_EQ(ep.status().where().frame, 1);
    EXPECT_EQ(ep.status().where().field, "T.13");
  }
  {
    JointLog log = pose_log();
    const size_t C = log.names.size();
    for (int k = 0; k < 3; ++k)  // second column = first column
      log.values[5 * C + size_t(log.find(fmt::format("r6c.{}", 3 + k)))] =
          log.values[5 * C + size_t(log.find(fmt::format("r6c.{}", k)))];
    auto ep = joint_log_episode(log, options_for(load_arm_hand(scratch("r6"), reps[3].block)));
    ASSERT_FALSE(ep.is_ok());
    EXPECT_THAT(ep.status().message(), HasSubstr("wrist pose 6D rotation: its two vectors are parallel"));
    EXPECT_EQ(ep.status().where().frame, 5);
    EXPECT_EQ(ep.status().where().field, "r6c.0");
  }
}

TEST_F(ArmHandPoseColumnsTest, SidesInDifferentFramesFail) {
  const fs::path dir = scratch("two_frames");
  ts::write_arm_hand(dir, "    wrist_pose: {from: columns, of: common, pose_frame: camera, "
                          "matrix: {columns: [Tc.0, Tc.1, Tc.2, Tc.3, Tc.4, Tc.5, Tc.6, Tc.7, Tc.8, Tc.9, Tc.10, "
                          "Tc.11], order: column_major}}\n");
  // the same hand as a left side too, its wrist pose by forward kinematics (world)
  std::ofstream(dir / "embodiment.yaml", std::ios::app) << R"(  left:
    root_link: palm
    links: [palm, finger1, finger2]
    frame: {}
    wrist_pose: {from: kinematics}
)";
  JointLog log = pose_log();
  for (const char* arm : {"a1", "a2", "a3"}) {  // the left side's arm joints, all zero
    log.names.push_back(arm);
    std::vector<double> widened;
    const size_t C = log.names.size() - 1;
    for (int f = 0; f < kT; ++f) {
      widened.insert(widened.end(), log.values.begin() + f * C, log.values.begin() + (f + 1) * C);
      widened.push_back(0.0);
    }
    log.values = std::move(widened);
  }
  auto ep = joint_log_episode(log, options_for(value_or_throw(emb::Embodiment::load(dir))));
  ASSERT_FALSE(ep.is_ok());
  EXPECT_THAT(ep.status().message(),
              HasSubstr("the wrist poses of side left (world) and side right (camera) are in different frames"));
}

// an HDF5 log whose pose is a (T, 4, 4) dataset: its values are named pose.0 … pose.15, row-major
TEST_F(ArmHandPoseColumnsTest, Hdf5PoseMatrixDataset) {
  const fs::path dir = scratch("h5");
  {
    std::lock_guard lock(hdf5_mutex());
    H5::H5File file((dir / "log.h5").string(), H5F_ACC_TRUNC);
    auto put = [&](const std::string& name, std::vector<hsize_t> shape, const std::vector<double>& v) {
      H5::DataSpace sp(int(shape.size()), shape.data());
      file.createDataSet(name, H5::PredType::IEEE_F64LE, sp).write(v.data(), H5::PredType::NATIVE_DOUBLE);
    };
    std::vector<double> t, hand, pose;
    for (int f = 0; f < kT; ++f) {
      t.push_back(0.1 * f);
      hand.insert(hand.end(), {0.2, 0.3});
      const Eigen::Matrix4d M = logged_pose(f).matrix();
      for (int k = 0; k < 16; ++k) pose.push_back(M(k / 4, k % 4));
    }
    put("time", {kT}, t);
    put("hand", {kT, 2}, hand);
    put("pose", {kT, 4, 4}, pose);
  }
  std::ofstream(dir / "log.json")
      << R"({"time": "time", "columns": [{"dataset": "hand", "names": ["f1", "f2"]}, {"dataset": "pose"}]})";
  std::string cols;
  for (int k = 0; k < 16; ++k) cols += fmt::format("{}pose.{}", k ? ", " : "", k);
  const auto e = load_arm_hand(dir / "spec", "    wrist_pose: {from: columns, of: common, matrix: {columns: [" +
                                                 cols + "]}}\n");
  JointLogReadOptions read;
  read.hdf5 = value_or_throw(load_hdf5_descriptor(dir / "log.json"));
  const shard::Episode ep = value_or_throw(read_joint_log_episode(dir / "log.h5", read, options_for(e)));
  for (int f = 0; f < kT; ++f) expect_pose_near(stored_pose(ep, f), logged_pose(f), fmt::format("frame {}", f));
}

// ---------------------------------------------------------------------------------------
// the real xArm7 + Ability assembly (test data outside the repository)

fs::path models_folder() {
  if (const char* env = std::getenv("GALA_TEST_MODELS"); env && *env) return env;
  return GALA_TEST_MODELS_DEFAULT;
}

const char* kAbilityJoints[] = {"thumb_q1", "thumb_q2", "index_q1", "middle_q1", "ring_q1", "pinky_q1"};

TEST(ArmHandLogTest, XArm7AbilityClosingWhileTheArmMoves) {
  const fs::path folder = models_folder() / "dex-urdf/robots/assembly/xarm7_ability";
  const fs::path urdf = folder / "xarm7_ability_right_hand.urdf";
  if (!fs::exists(urdf))
    GTEST_SKIP() << "the xArm7 + Ability assembly is not at " << folder
                 << " (set GALA_TEST_MODELS to the folder holding dex-urdf/)";
  const fs::path dir = scratch("xarm7_ability");
  emb::LoadOptions load;
  load.model_dir = models_folder() / "dex-urdf";
  const auto e = value_or_throw(
      emb::Embodiment::load(fs::path(GALA_SOURCE_DIR) / "tests/fixtures/dex_urdf/xarm7_ability_right", load));
  // the arm is kinematics only: no arm mesh was read
  for (const char* l : {"link_base", "link3", "link7"})
    EXPECT_TRUE(e->model().link(e->model().find_link(l)).surface.empty()) << l;
  std::vector<std::string> expected_sources = {"joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7"};
  expected_sources.insert(expected_sources.end(), std::begin(kAbilityJoints), std::end(kAbilityJoints));
  EXPECT_THAT(e->required_sources(), ::testing::UnorderedElementsAreArray(expected_sources));

  // a closing motion (0 → half of each finger's range) while every arm joint moves
  constexpr int kFrames = 10;
  // within every arm joint's limits (joint4 ≥ −0.19 rad)
  auto arm = [](int f, int j) { return 0.6 * std::sin(0.4 * f + 0.7 * j) + (j == 3 ? 1.2 : 0.0); };
  auto finger = [](int f, int j) {
    const double s = 0.5 * f / (kFrames - 1);
    return j == 0 ? -2.0943951 * s : 2.0943951 * s;  // thumb_q1 closes toward −2.09
  };
  std::string csv = "time";
  for (int j = 0; j < 7; ++j) csv += fmt::format(",joint{}", j + 1);
  for (const char* n : kAbilityJoints) csv += std::string(",") + n;
  csv += "\n";
  for (int f = 0; f < kFrames; ++f) {
    csv += fmt::format("{}", 0.1 * f);
    for (int j = 0; j < 7; ++j) csv += fmt::format(",{:.17g}", arm(f, j));
    for (int j = 0; j < 6; ++j) csv += fmt::format(",{:.17g}", finger(f, j));
    csv += "\n";
  }
  std::ofstream(dir / "log.csv") << csv;
  JointEpisodeOptions o = options_for(e);
  o.limits.policy = LimitPolicy::kReject;
  const shard::Episode ep = value_or_throw(read_joint_log_episode(dir / "log.csv", {}, o));

  Eigen::Isometry3d T_root_common = Eigen::Isometry3d::Identity();
  T_root_common.linear().col(0) = Eigen::Vector3d::UnitZ();
  T_root_common.linear().col(1) = Eigen::Vector3d::UnitX();
  T_root_common.linear().col(2) = Eigen::Vector3d::UnitY();
  for (int f = 0; f < kFrames; ++f) {
    double q[7];
    for (int j = 0; j < 7; ++j) q[j] = arm(f, j);
    Eigen::Isometry3d T = ts::xarm7_T_base_link7(q);
    T = T * ts::urdf_origin({0, 0, 0.018}, {0, 0, -1.57079}) * T_root_common;  // joint_eef, then the spec's frame
    expect_pose_near(stored_pose(ep, f), T, fmt::format("frame {}", f));
  }
  // the palm (the wrist and palm links) stays put in the common frame; the index finger closes toward +z
  const auto& names = ep.part_names;
  const int base = int(std::find(names.begin(), names.end(), "base") - names.begin());
  const int palm = int(std::find(names.begin(), names.end(), "thumb_base") - names.begin());
  const int index = int(std::find(names.begin(), names.end(), "index_L2") - names.begin());
  const auto parts = ep.part_ids_at(0, Side::kRight);
  double worst = 0;
  Eigen::Vector3d index_first = Eigen::Vector3d::Zero(), index_last = Eigen::Vector3d::Zero();
  int n_index = 0;
  for (size_t i = 0; i < parts.size(); ++i) {
    const auto p0 = ep.points_at(0, Side::kRight), pl = ep.points_at(kFrames - 1, Side::kRight);
    if (parts[i] == base || parts[i] == palm)
      for (int f = 1; f < kFrames; ++f)
        for (int k = 0; k < 3; ++k)
          worst = std::max(worst, double(std::abs(ep.points_at(f, Side::kRight)[3 * i + k] - p0[3 * i + k])));
    if (parts[i] == index) {
      index_first += Eigen::Vector3d(p0[3 * i], p0[3 * i + 1], p0[3 * i + 2]);
      index_last += Eigen::Vector3d(pl[3 * i], pl[3 * i + 1], pl[3 * i + 2]);
      ++n_index;
    }
  }
  EXPECT_LT(worst, 1e-6);
  ASSERT_GT(n_index, 0);
  EXPECT_GT((index_last - index_first).z() / n_index, 0.02);  // toward the palm normal
  EXPECT_LT((index_last - index_first).x() / n_index, -0.02);  // and back from the fingertips' reach
}

}  // namespace
}  // namespace gala::io
