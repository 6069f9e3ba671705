// Spec parsing and the messages of broken specs and models: missing key, wrong type,
// unknown joint, missing mesh (with the paths tried), malformed URDF, limits.
#include "embodiment/spec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <regex>

#include "core/json_schema.h"

#include "test_util.h"

namespace gala::embodiment {
namespace {

using ::testing::HasSubstr;
using testing::shipped;
using testing::TempDir;

constexpr const char* kUrdf = R"(<?xml version="1.0"?>
<robot name="mini">
  <link name="palm"><visual><geometry><box size="0.08 0.06 0.02"/></geometry></visual></link>
  <link name="finger"><visual><origin xyz="0.02 0 0"/><geometry><box size="0.04 0.01 0.01"/></geometry></visual></link>
  <joint name="j1" type="revolute">
    <parent link="palm"/><child link="finger"/><origin xyz="0.04 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.5" effort="1" velocity="1"/>
  </joint>
</robot>
)";

constexpr const char* kSpec = R"(name: mini
kind: dexterous_hand
model: hand.urdf
sides:
  right:
    root_link: palm
    frame: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
    links: [palm, finger]
)";

TEST(SpecTest, ShippedSpecsParse) {
  for (const char* name :
       {"robotiq_2f85", "xhand_left", "xhand_right", "xhand_right_mjcf", "fourier_hand_left", "fourier_hand_right"}) {
    auto spec = load_spec(shipped(name));
    ASSERT_TRUE(spec.is_ok()) << name << ": " << spec.status().to_string();
    EXPECT_EQ(spec->name, name);
    EXPECT_EQ(spec->points, 1024);
    EXPECT_TRUE(std::filesystem::exists(spec->model_path)) << spec->model_path;
  }
  auto g = load_spec(shipped("robotiq_2f85"));
  ASSERT_TRUE(g.is_ok());
  EXPECT_EQ(g->kind, Kind::kGripper);
  EXPECT_FALSE(g->has_side(Side::kLeft));
  ASSERT_TRUE(g->gripper.has_value());
  EXPECT_EQ(g->gripper->joints[0].joint, "finger_joint");
  EXPECT_DOUBLE_EQ(g->gripper->joints[0].closed, 0.81);
  EXPECT_NEAR(g->side(Side::kRight).T_flange_root.translation().z(), 0.011, 1e-12);
  // x_axis/z_axis frames: common +x is the base's +z
  EXPECT_TRUE(g->side(Side::kRight).T_root_common.linear().col(0).isApprox(Eigen::Vector3d::UnitZ()));
  auto x = load_spec(shipped("xhand_right_mjcf"));
  ASSERT_TRUE(x.is_ok());
  EXPECT_EQ(x->model_format, ModelFormat::kMjcf);
  EXPECT_EQ(x->state_names.size(), 12u);  // YAML alias
}

TEST(SpecTest, MissingKeyNamesFileKeyAndLine) {
  TempDir dir("spec_missing");
  const auto path = dir.write("embodiment.yaml",
                              "name: mini\nkind: gripper\nmodel: hand.urdf\nsides:\n  right:\n"
                              "    links: [palm]\n    frame: {}\n");
  auto spec = load_spec(dir.path());
  ASSERT_FALSE(spec.is_ok());
  const std::string msg = spec.status().to_string();
  EXPECT_THAT(msg, HasSubstr("/sides/right"));
  EXPECT_THAT(msg, HasSubstr("root_link"));
  EXPECT_THAT(msg, HasSubstr("line 5"));
  EXPECT_EQ(spec.status().where().path, path.string());
  EXPECT_EQ(spec.status().where().field, "/sides/right");
}

TEST(SpecTest, WrongTypeNamesKeyAndExpectation) {
  TempDir dir("spec_type");
  dir.write("embodiment.yaml", std::string(kSpec) + "points: many\n");
  auto spec = load_spec(dir.path());
  ASSERT_FALSE(spec.is_ok());
  EXPECT_THAT(spec.status().message(), HasSubstr("/points"));
  EXPECT_THAT(spec.status().message(), HasSubstr("expected integer, found string \"many\""));
  // an unknown kind lists what was expected
  dir.write("embodiment.yaml", "name: x\nkind: robot\nmodel: a.urdf\nsides: {}\n");
  auto kind = load_spec(dir.path());
  ASSERT_FALSE(kind.is_ok());
  EXPECT_THAT(kind.status().message(), HasSubstr("/kind"));
}

TEST(SpecTest, TextThatIsNotUtf8IsRefusedWithItsLine) {
  // found by fuzzing: invalid UTF-8 reached the schema messages, which cannot print it
  TempDir dir("spec_utf8");
  dir.write("embodiment.yaml", "name: x\nkind: grip\xe4\xffper\n");
  auto spec = load_spec(dir.path());
  ASSERT_FALSE(spec.is_ok());
  EXPECT_THAT(spec.status().message(), HasSubstr("embodiment spec is not valid UTF-8 text: line 2, column 7"));
}

TEST(SpecTest, YamlSyntaxErrorHasLine) {
  TempDir dir("spec_yaml");
  dir.write("embodiment.yaml", "name: x\nkind: [gripper\n");
  auto spec = load_spec(dir.path());
  ASSERT_FALSE(spec.is_ok());
  EXPECT_THAT(spec.status().message(), HasSubstr("not valid YAML"));
  EXPECT_THAT(spec.status().message(), HasSubstr("line"));
}

TEST(SpecTest, MissingSpecFile) {
  auto spec = load_spec("/nonexistent/folder");
  ASSERT_FALSE(spec.is_ok());
  EXPECT_EQ(spec.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(spec.status().to_string(), HasSubstr("/nonexistent/folder/embodiment.yaml"));
}

TEST(SpecTest, BothRpyAndAxesRejected) {
  TempDir dir("spec_pose");
  std::string s = kSpec;
  s.replace(s.find("rpy: [0, 0, 0]"), 14, "rpy: [0, 0, 0], x_axis: [1, 0, 0], z_axis: [0, 0, 1]");
  dir.write("embodiment.yaml", s);
  auto spec = load_spec(dir.path());
  ASSERT_FALSE(spec.is_ok());
  EXPECT_THAT(spec.status().message(), HasSubstr("/sides/right/frame"));
}

TEST(SpecTest, UnknownJointAndLinkNamed) {
  TempDir dir("spec_joint");
  dir.write("hand.urdf", kUrdf);
  dir.write("embodiment.yaml",
            std::string(kSpec) + "joint_map:\n  - {source: a, joint: j1}\n  - {source: b, joint: nope}\n");
  auto e = Embodiment::load(dir.path());
  ASSERT_FALSE(e.is_ok());
  EXPECT_THAT(e.status().message(), HasSubstr("/joint_map/1/joint"));
  EXPECT_THAT(e.status().message(), HasSubstr("unknown joint 'nope'"));
  EXPECT_THAT(e.status().message(), HasSubstr("j1"));  // lists the model's joints
  EXPECT_EQ(e.status().where().path, (dir.path() / "embodiment.yaml").string());

  std::string s = kSpec;
  s.replace(s.find("[palm, finger]"), 14, "[palm, fingr]");
  dir.write("embodiment.yaml", s);
  auto l = Embodiment::load(dir.path());
  ASSERT_FALSE(l.is_ok());
  EXPECT_THAT(l.status().message(), HasSubstr("/sides/right/links/1"));
  EXPECT_THAT(l.status().message(), HasSubstr("unknown link 'fingr'"));
}

TEST(SpecTest, MissingMeshListsPathsTried) {
  TempDir dir("spec_mesh");
  std::string urdf = kUrdf;
  urdf.replace(urdf.find("<box size=\"0.04 0.01 0.01\"/>"), 28,
               "<mesh filename=\"package://mini/meshes/finger.stl\"/>");
  dir.write("hand.urdf", urdf);
  dir.write("embodiment.yaml", std::string(kSpec) + "mesh_search_path: [extra]\n");
  auto e = Embodiment::load(dir.path());
  ASSERT_FALSE(e.is_ok());
  const std::string msg = e.status().to_string();
  EXPECT_EQ(e.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(msg, HasSubstr("package://mini/meshes/finger.stl"));
  EXPECT_THAT(msg, HasSubstr((dir.path() / "extra" / "mini" / "meshes" / "finger.stl").string()));
  EXPECT_THAT(msg, HasSubstr((dir.path() / "meshes" / "finger.stl").string()));
  EXPECT_THAT(msg, HasSubstr("link finger"));
}

TEST(SpecTest, MalformedUrdfCarriesParserMessage) {
  TempDir dir("spec_urdf");
  std::string urdf = kUrdf;
  urdf.replace(urdf.find("<parent link=\"palm\"/>"), 21, "<parent link=\"palmm\"/>");
  dir.write("hand.urdf", urdf);
  dir.write("embodiment.yaml", kSpec);
  auto e = Embodiment::load(dir.path());
  ASSERT_FALSE(e.is_ok());
  EXPECT_THAT(e.status().message(), HasSubstr("malformed URDF"));
  EXPECT_THAT(e.status().message(), HasSubstr("palmm"));  // urdfdom's own words name the link
  EXPECT_EQ(e.status().where().path, (dir.path() / "hand.urdf").string());

  dir.write("hand.urdf", "<robot name=\"x\"><link name=\"a\">");
  auto x = Embodiment::load(dir.path());
  ASSERT_FALSE(x.is_ok());
  EXPECT_THAT(x.status().message(), HasSubstr("malformed URDF"));
}

TEST(SpecTest, MalformedMjcfCarriesMujocoMessage) {
  TempDir dir("spec_mjcf");
  const auto p =
      dir.write("bad.xml", "<mujoco><worldbody><body name=\"a\"><geom type=\"box\"/></body></worldbody></mujoco>");
  auto m = load_mjcf(p);
  ASSERT_FALSE(m.is_ok());
  EXPECT_THAT(m.status().message(), HasSubstr("malformed MJCF"));
  EXPECT_THAT(m.status().message(), HasSubstr("size"));
}

TEST(SpecTest, LimitsReported) {
  auto e = Embodiment::load(shipped("xhand_right"));
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  auto q =
      testing::set_joints(**e, (*e)->neutral(), {{"right_hand_index_joint1", 2.5}, {"right_hand_mid_joint2", -0.3}});
  const auto v = (*e)->limit_violations(q);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].joint, "right_hand_index_joint1");
  EXPECT_DOUBLE_EQ(v[0].upper, 1.92);
  const Status s = (*e)->check_limits(q);
  EXPECT_THAT(s.message(), HasSubstr("joint 'right_hand_index_joint1' = 2.5 outside [0, 1.92]"));
  EXPECT_EQ(s.where().field, "right_hand_index_joint1");
  EXPECT_EQ((*e)->clamp_to_limits(q), 2);
  EXPECT_TRUE((*e)->check_limits(q).is_ok());
  EXPECT_DOUBLE_EQ(q[(*e)->model().find_position("right_hand_index_joint1")], 1.92);
}

TEST(SpecTest, NonFiniteValuesReported) {
  auto e = Embodiment::load(shipped("xhand_right"));
  ASSERT_TRUE(e.is_ok());
  auto q = testing::set_joints(**e, (*e)->neutral(), {{"right_hand_ring_joint1", std::nan("")}});
  ASSERT_EQ((*e)->limit_violations(q).size(), 1u);
  EXPECT_THAT((*e)->check_limits(q).message(), HasSubstr("right_hand_ring_joint1' = nan"));
  EXPECT_EQ((*e)->clamp_to_limits(q), 1);
  EXPECT_EQ(q[(*e)->model().find_position("right_hand_ring_joint1")], 0.0);
}

TEST(SpecTest, MimicJointCannotBeMappedOrCoupledTwice) {
  auto spec = load_spec(shipped("fourier_hand_right"));
  ASSERT_TRUE(spec.is_ok());
  EmbodimentSpec s = *spec;
  s.joint_map.push_back({"x", "R_index_intermediate_joint", 1, 0});
  auto e = Embodiment::from_spec(s);
  ASSERT_FALSE(e.is_ok());
  EXPECT_THAT(e.status().message(), HasSubstr("/joint_map/6/joint: joint 'R_index_intermediate_joint' follows "
                                              "'R_index_proximal_joint' (mimic)"));
  s = *spec;
  s.couplings.push_back({"R_index_proximal_joint", "R_middle_proximal_joint", 1, 0});
  auto c = Embodiment::from_spec(s);
  ASSERT_FALSE(c.is_ok());
  EXPECT_THAT(c.status().message(), HasSubstr("/couplings/0/joint"));
  s = *spec;
  s.joint_map.push_back(s.joint_map[0]);
  auto d = Embodiment::from_spec(s);
  ASSERT_FALSE(d.is_ok());
  EXPECT_THAT(d.status().message(), HasSubstr("already mapped by /joint_map/0"));
}

TEST(SpecTest, BindReportsMissingSources) {
  auto e = Embodiment::load(shipped("fourier_hand_right"));
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  auto b = (*e)->bind({"time", "right_hand.0", "right_hand.1"});
  ASSERT_FALSE(b.is_ok());
  EXPECT_THAT(b.status().message(), HasSubstr("right_hand.2, right_hand.3, right_hand.4, right_hand.5"));
  // a full binding applies scale -1 (logs are positive, the URDF ranges negative)
  auto ok =
      (*e)->bind({"right_hand.5", "right_hand.4", "right_hand.3", "right_hand.2", "right_hand.1", "right_hand.0"});
  ASSERT_TRUE(ok.is_ok());
  std::vector<double> q((*e)->model().num_positions());
  ok->apply(std::vector<double>{0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, q);
  EXPECT_DOUBLE_EQ(q[(*e)->model().find_position("R_thumb_proximal_yaw_joint")], -0.1);
  EXPECT_DOUBLE_EQ(q[(*e)->model().find_position("R_pinky_proximal_joint")], -0.6);
}

}  // namespace
}  // namespace gala::embodiment

namespace gala::embodiment {
namespace {

// docs/embodiments.md documents every key of the schema (the schema is the source of truth)
TEST(SpecDocsTest, EveryKeyIsDocumented) {
  std::ifstream in(std::filesystem::path(GALA_SOURCE_DIR) / "docs" / "embodiments.md");
  ASSERT_TRUE(in) << "docs/embodiments.md";
  const std::string docs((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto schema = nlohmann::json::parse(embedded_schema("embodiment.schema.json"));
  for (const auto& [key, _] : schema["properties"].items())
    EXPECT_NE(docs.find("`/" + key + "`"), std::string::npos) << "undocumented key /" << key;
  for (const auto& [key, _] : schema["definitions"]["side"]["properties"].items())
    EXPECT_NE(docs.find("`/sides/<side>/" + key + "`"), std::string::npos) << "undocumented key /sides/<side>/" << key;
  // keys nested in items and poses are named in the syntax column
  std::vector<std::string> nested;
  for (const char* list : {"joint_map", "couplings"})
    for (const auto& [key, _] : schema["properties"][list]["items"]["properties"].items()) nested.push_back(key);
  for (const auto& [key, _] : schema["properties"]["gripper"]["properties"]["joints"]["items"]["properties"].items())
    nested.push_back(key);
  for (const auto& [key, _] : schema["definitions"]["pose"]["properties"].items()) nested.push_back(key);
  for (const auto& key : nested)
    EXPECT_TRUE(std::regex_search(docs, std::regex("[{ ,`]" + key + "[ =,}`]"))) << "undocumented key " << key;
}

}  // namespace
}  // namespace gala::embodiment
