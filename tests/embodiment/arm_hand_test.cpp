// Whole-robot models for arm-mounted hands: the cloud holds only the hand links, links
// outside it are kinematics only (a missing mesh there loads, one on a hand link is an
// error naming the file), the wrist pose by forward kinematics equals FK computed in the
// test, the cloud is wrist-centred (arm motion leaves it alone), only the joints that move
// the cloud or the wrist are log sources, mesh warnings are one line per model, the spec's
// wrist_pose block is checked key by key, and the start-up cache key follows what is loaded.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

#include "arm_hand_model.h"
#include "core/log.h"
#include "embodiment/embodiment.h"
#include "embodiment/startup_cache.h"
#include "test_util.h"

namespace gala::embodiment {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::TempDir;
namespace ts = gala::test_support;

constexpr const char* kKinematicWrist = "    wrist_pose: {from: kinematics}\n";

std::shared_ptr<const Embodiment> load_ok(const std::filesystem::path& spec, LoadOptions o = {}) {
  auto e = Embodiment::load(spec, o);
  EXPECT_TRUE(e.is_ok()) << e.status().to_string();
  return e.is_ok() ? *e : nullptr;
}

std::vector<double> arm_q(const Embodiment& e, double a1, double a2, double a3, double f1, double f2) {
  return testing::set_joints(e, e.neutral(), {{"a1", a1}, {"a2", a2}, {"a3", a3}, {"f1", f1}, {"f2", f2}});
}

TEST(ArmHandTest, CloudHoldsOnlyTheHandLinks) {
  TempDir dir("arm_only_hand");
  const auto e = load_ok(ts::write_arm_hand(dir.path(), kKinematicWrist));
  ASSERT_TRUE(e);
  const EndEffectorCloud& c = e->cloud(Side::kRight);
  EXPECT_THAT(c.part_names(), ElementsAre("palm", "finger1", "finger2"));
  // arm and leg links are kinematics only: no surface was loaded for them
  for (const char* l : {"base", "link1", "link2", "link3", "leg_link"})
    EXPECT_TRUE(e->model().link(e->model().find_link(l)).surface.empty()) << l;
  for (const char* l : {"palm", "finger1", "finger2"})
    EXPECT_FALSE(e->model().link(e->model().find_link(l)).surface.empty()) << l;
  // at rest the whole cloud lies within the hand's extent (palm 4 cm, fingers 4 cm from
  // x = 4 cm, the common frame 1 cm along the palm): |p| < 0.1 m, while the arm reaches 0.6 m
  const testing::Posed p = testing::pose(*e, Side::kRight, arm_q(*e, 0.4, -0.3, 0.7, 0.2, 0.5));
  for (int i = 0; i < p.xyz.rows(); ++i) {
    EXPECT_LT(p.xyz.row(i).norm(), 0.1) << i;
    EXPECT_LT(p.parts[i], 3) << i;
  }
  for (uint8_t part = 0; part < 3; ++part)
    EXPECT_NE(std::find(p.parts.begin(), p.parts.end(), part), p.parts.end()) << int(part);
}

TEST(ArmHandTest, MissingMeshOnAHandLinkIsAnErrorNamingTheFile) {
  TempDir dir("arm_missing_hand_mesh");
  auto e = Embodiment::load(ts::write_arm_hand(dir.path(), kKinematicWrist, ts::Finger2::kMissingMesh));
  ASSERT_FALSE(e.is_ok());
  EXPECT_EQ(e.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(e.status().message(), HasSubstr("mesh 'meshes/finger2_missing.obj' not found"));
  EXPECT_EQ(e.status().where().field, "link finger2");
  EXPECT_THAT(e.status().where().path, HasSubstr("robot.urdf"));
}

TEST(ArmHandTest, AllLinkGeometryLoadsTheArmTooAndThenNeedsItsMeshes) {
  TempDir dir("arm_all_links");
  LoadOptions o;
  o.all_link_geometry = true;
  auto e = Embodiment::load(ts::write_arm_hand(dir.path(), kKinematicWrist), o);
  ASSERT_FALSE(e.is_ok());
  // the first link in breadth-first order with a missing mesh: the leg, off the base
  EXPECT_THAT(e.status().message(), HasSubstr("mesh 'meshes/leg_missing.stl' not found"));
  EXPECT_EQ(e.status().where().field, "link leg_link");
}

TEST(ArmHandTest, KinematicWristPoseEqualsIndependentForwardKinematics) {
  TempDir dir("arm_fk");
  const auto e = load_ok(ts::write_arm_hand(dir.path(), kKinematicWrist));
  ASSERT_TRUE(e);
  auto ws = e->make_workspace();
  const double arms[][3] = {{0, 0, 0}, {0.4, -0.3, 0.7}, {-2.5, 1.9, -2.9}, {1.0, 0.5, 0.25}};
  for (const auto& a : arms) {
    e->forward(arm_q(*e, a[0], a[1], a[2], 0.3, 1.1), *ws);
    const Eigen::Isometry3d expected = ts::arm_hand_T_base_palm(a[0], a[1], a[2]) * ts::arm_hand_T_root_common();
    const Eigen::Isometry3d got = e->T_base_common(Side::kRight, *ws);
    EXPECT_LT((got.translation() - expected.translation()).norm(), 1e-9) << a[0];
    EXPECT_LT(ts::rotation_angle_between(got.linear(), expected.linear()), 1e-9) << a[0];
  }
  EXPECT_EQ(e->wrist_base_link(Side::kRight), e->model().find_link("base"));
}

TEST(ArmHandTest, WristPoseInAnotherBaseLinkFrame) {
  TempDir dir("arm_base_link");
  const auto e = load_ok(ts::write_arm_hand(dir.path(), "    wrist_pose: {from: kinematics, base_link: link1}\n"));
  ASSERT_TRUE(e);
  auto ws = e->make_workspace();
  e->forward(arm_q(*e, 0.9, -0.4, 0.6, 0, 0), *ws);
  const Eigen::Isometry3d T_base_link1 = ts::urdf_origin({0, 0, 0.1}, {0, 0, 0}) *
                                         Eigen::Isometry3d(Eigen::AngleAxisd(0.9, Eigen::Vector3d::UnitZ()));
  const Eigen::Isometry3d expected =
      T_base_link1.inverse() * ts::arm_hand_T_base_palm(0.9, -0.4, 0.6) * ts::arm_hand_T_root_common();
  const Eigen::Isometry3d got = e->T_base_common(Side::kRight, *ws);
  EXPECT_LT((got.translation() - expected.translation()).norm(), 1e-9);
  EXPECT_LT(ts::rotation_angle_between(got.linear(), expected.linear()), 1e-9);
  // a1 moves link1 with the hand: it no longer moves the wrist pose, so it is not a source
  const auto sources = e->required_sources();
  EXPECT_EQ(std::find(sources.begin(), sources.end(), "a1"), sources.end());
}

TEST(ArmHandTest, CloudIsWristCentredArmMotionLeavesItAlone) {
  TempDir dir("arm_wrist_centred");
  const auto e = load_ok(ts::write_arm_hand(dir.path(), kKinematicWrist));
  ASSERT_TRUE(e);
  const testing::Posed rest = testing::pose(*e, Side::kRight, arm_q(*e, 0, 0, 0, 0.6, 0.9));
  const testing::Posed moved = testing::pose(*e, Side::kRight, arm_q(*e, 2.1, -1.7, 2.8, 0.6, 0.9));
  EXPECT_EQ(rest.parts, moved.parts);
  EXPECT_LT((rest.xyz - moved.xyz).cwiseAbs().maxCoeff(), 1e-6);
  // the fingers do move it
  const testing::Posed curled = testing::pose(*e, Side::kRight, arm_q(*e, 0, 0, 0, 1.4, 0.9));
  EXPECT_GT((rest.xyz - curled.xyz).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(ArmHandTest, OnlyJointsThatMoveTheCloudOrTheWristAreSources) {
  TempDir with("arm_sources_fk"), without("arm_sources_none");
  const auto fk = load_ok(ts::write_arm_hand(with.path(), kKinematicWrist));
  const auto hand = load_ok(ts::write_arm_hand(without.path(), ""));
  ASSERT_TRUE(fk && hand);
  // the leg moves neither; without a kinematic wrist pose the arm moves nothing either
  EXPECT_THAT(fk->required_sources(), ElementsAre("a1", "a2", "a3", "f1", "f2"));
  EXPECT_THAT(hand->required_sources(), ElementsAre("f1", "f2"));
  EXPECT_EQ(hand->wrist_pose(Side::kRight), nullptr);
  EXPECT_FALSE(fk->position_needed(fk->model().find_position("leg")));
  EXPECT_TRUE(fk->position_needed(fk->model().find_position("a2")));
}

TEST(ArmHandTest, MimicSourceOfANeededJointIsNeeded) {
  TempDir dir("arm_mimic");
  std::string urdf = ts::arm_hand_urdf();
  // f2 follows the leg joint: the leg becomes a source, f2 itself is not one
  const std::string f2_end = R"(<limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
  <link name="finger2">)";
  const size_t at = urdf.find(f2_end);
  ASSERT_NE(at, std::string::npos);
  urdf.insert(at + f2_end.find("</joint>"), R"(<mimic joint="leg" multiplier="0.5"/>)");
  ts::write_arm_hand(dir.path(), "");
  std::ofstream(dir.path() / "robot.urdf") << urdf;
  const auto e = load_ok(dir.path() / "embodiment.yaml");
  ASSERT_TRUE(e);
  EXPECT_THAT(e->required_sources(), ::testing::UnorderedElementsAre("f1", "leg"));
}

TEST(ArmHandTest, MeshWarningsAreOneLinePerModel) {
  TempDir dir("arm_mesh_warnings");
  // two hand links with open (one-triangle-missing) OBJ boxes: three warnings each would be
  // six lines; one line summarises them
  const std::string open_box =
      "v 0 0 0\nv 0.02 0 0\nv 0.02 0.01 0\nv 0 0.01 0\nv 0 0 0.01\nv 0.02 0 0.01\nv 0.02 0.01 0.01\nv 0 0.01 0.01\n"
      "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\n";
  dir.write("meshes/open_a.obj", open_box);
  dir.write("meshes/open_b.obj", open_box);
  std::string urdf = ts::arm_hand_urdf();
  auto replace = [&](const std::string& from, const std::string& to) {
    const size_t at = urdf.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    urdf.replace(at, from.size(), to);
  };
  replace(R"(<link name="finger1"><visual><origin xyz="0.02 0 0"/><geometry><box size="0.04 0.015 0.015"/>)",
          R"(<link name="finger1"><visual><origin xyz="0.02 0 0"/><geometry><mesh filename="meshes/open_a.obj"/>)");
  replace(R"(<link name="palm"><visual><origin xyz="0.02 0 0"/><geometry><box size="0.04 0.08 0.02"/>)",
          R"(<link name="palm"><visual><origin xyz="0.02 0 0"/><geometry><mesh filename="meshes/open_b.obj"/>)");
  ts::write_arm_hand(dir.path(), "");
  std::ofstream(dir.path() / "robot.urdf") << urdf;
  const log::Level saved = log::level();
  log::set_level(log::Level::kInfo);
  ::testing::internal::CaptureStderr();
  const auto e = Embodiment::load(dir.path() / "embodiment.yaml");
  const std::string err = ::testing::internal::GetCapturedStderr();
  log::set_level(saved);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_THAT(err, ::testing::ContainsRegex("robot.urdf: [0-9]+ mesh warnings in 2 links, first: link 'palm': mesh "));
  EXPECT_THAT(err, HasSubstr("open_b.obj: surface is not closed"));
}

// the spec's wrist_pose block: each bad declaration names its key
TEST(ArmHandTest, WristPoseSpecErrorsNameTheKey) {
  struct Case {
    std::string block, field, message;
  };
  const std::vector<Case> cases = {
      {"{from: columns, position: {columns: [x, y, z]}, rotation: {type: quaternion, columns: [qw, qx, qy, qz]}}",
       "/sides/right/wrist_pose/rotation/order",
       "a quaternion rotation takes order wxyz or xyzw (required: say which)"},
      {"{from: columns, position: {columns: [x, y, z]}, rotation: {type: quaternion, order: wxyz, columns: [a, b, "
       "c]}}",
       "/sides/right/wrist_pose/rotation/columns", "a quaternion takes 4 columns, found 3"},
      {"{from: columns, position: {columns: [x, y]}, rotation: {type: rotvec, columns: [a, b, c]}}",
       "/sides/right/wrist_pose/position/columns", "a position takes 3 columns, found 2"},
      {"{from: columns, matrix: {columns: [a, b, c, d, e, f, g, h, i]}}", "/sides/right/wrist_pose/matrix/columns",
       "a pose matrix (3×4 or 4×4) takes 12 or 16 columns, found 9"},
      {"{from: columns, position: {columns: [x, y, z]}, rotation: {type: rotvec, order: wxyz, columns: [a, b, c]}}",
       "/sides/right/wrist_pose/rotation/order", "a rotvec rotation takes no order"},
      {"{from: columns, position: {columns: [x, y, z]}}", "/sides/right/wrist_pose/rotation",
       "a wrist pose from: columns needs position and rotation (or matrix)"},
      {"{from: kinematics, position: {columns: [x, y, z]}}", "/sides/right/wrist_pose/position",
       "only a wrist pose from: columns takes this key"},
      {"{from: columns, base_link: base, position: {columns: [x, y, z]}, rotation: {type: rotvec, columns: [a, b, "
       "c]}}",
       "/sides/right/wrist_pose/base_link", "only a wrist pose from: kinematics takes this key"},
      {"{from: columns, position: {columns: [x, y, z]}, rotation: {type: rotvec, columns: [x, b, c]}}",
       "/sides/right/wrist_pose", "column 'x' is named twice"},
  };
  for (const Case& c : cases) {
    TempDir dir("arm_spec_errors");
    auto spec = load_spec(ts::write_arm_hand(dir.path(), "    wrist_pose: " + c.block + "\n"));
    ASSERT_FALSE(spec.is_ok()) << c.block;
    EXPECT_EQ(spec.status().where().field, c.field) << c.block;
    EXPECT_THAT(spec.status().message(), HasSubstr(c.field + ": " + c.message)) << c.block;
  }
  // schema: an unknown representation
  TempDir dir("arm_spec_schema");
  auto spec = load_spec(ts::write_arm_hand(
      dir.path(), "    wrist_pose: {from: columns, position: {columns: [x, y, z]}, rotation: {type: euler, columns: "
                  "[a, b, c]}}\n"));
  ASSERT_FALSE(spec.is_ok());
  EXPECT_THAT(spec.status().message(), HasSubstr("/sides/right/wrist_pose/rotation/type"));
  EXPECT_THAT(spec.status().message(), HasSubstr("expected one of quaternion, rotvec, rot6d, matrix"));
}

TEST(ArmHandTest, UnknownBaseLinkNamesTheKey) {
  TempDir dir("arm_bad_base");
  auto e = Embodiment::load(ts::write_arm_hand(dir.path(), "    wrist_pose: {from: kinematics, base_link: torso}\n"));
  ASSERT_FALSE(e.is_ok());
  EXPECT_EQ(e.status().where().field, "/sides/right/wrist_pose/base_link");
  EXPECT_THAT(e.status().message(), HasSubstr("unknown link 'torso' (model links: base, "));
}

TEST(ArmHandTest, ParsedWristPoseKeys) {
  TempDir dir("arm_spec_keys");
  auto spec = load_spec(ts::write_arm_hand(dir.path(), R"(    wrist_pose:
      from: columns
      of: root_link
      pose_frame: camera
      position: {columns: [x, y, z], unit: mm}
      rotation: {type: rot6d, order: rows, columns: [a, b, c, d, e, f]}
      tolerance: 0.01
)"));
  ASSERT_TRUE(spec.is_ok()) << spec.status().to_string();
  const WristPoseSpec& w = *spec->side(Side::kRight).wrist_pose;
  EXPECT_EQ(w.from, WristPoseSpec::From::kColumns);
  EXPECT_EQ(w.of, WristPoseSpec::Of::kRootLink);
  EXPECT_EQ(w.frame, "camera");
  EXPECT_THAT(w.position, ElementsAre("x", "y", "z"));
  EXPECT_DOUBLE_EQ(w.position_scale, 1e-3);
  EXPECT_EQ(w.rotation, RotationType::kRot6d);
  EXPECT_TRUE(w.rot6d_rows);
  EXPECT_DOUBLE_EQ(w.tolerance, 0.01);
}

// what is loaded is part of the start-up cache key
TEST(ArmHandTest, CacheKeyFollowsWhatIsLoaded) {
  TempDir dir("arm_cache_key");
  const auto spec_path = ts::write_arm_hand(dir.path(), kKinematicWrist);
  ::setenv("GALA_CACHE_DIR", (dir.path() / "cache").c_str(), 1);
  auto spec = load_spec(spec_path);
  ASSERT_TRUE(spec.is_ok());
  LoadOptions cloud_only, every_link;
  every_link.all_link_geometry = true;
  const StartupCache a(*spec, cloud_only, 256), b(*spec, every_link, 256), c(*spec, cloud_only, 256);
  ::setenv("GALA_CACHE_DIR", "off", 1);
  ASSERT_TRUE(a.enabled() && b.enabled());
  EXPECT_NE(a.entry_path(), b.entry_path());
  EXPECT_EQ(a.entry_path(), c.entry_path());
}

}  // namespace
}  // namespace gala::embodiment
