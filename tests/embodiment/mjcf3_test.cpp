// MJCF in MuJoCo 3 syntax: default classes, position actuators with kp/kv, joint and
// tendon equalities, OBJ and STL mesh assets, through an embodiment spec; the message of
// a refused model; a whole robot whose non-cloud meshes are missing; a floating-base
// humanoid whose log needs only the joints that move the hand (and the arm, for a
// kinematic wrist pose), with bodies of several joints or none, equality-coupled fingers
// and ball joints; the URDF/MJCF twin of the arm-mounted hand; MuJoCo Menagerie's
// Robotiq 2F-85 with the couplings that close its four-bar linkage, checked against
// MuJoCo's own simulation.
#include <mujoco/mujoco.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "arm_hand_model.h"
#include "embodiment/kinematics.h"
#include "embodiment/spec.h"
#include "embodiment/startup_cache.h"
#include "test_util.h"

namespace gala::embodiment {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::TempDir;
namespace ts = gala::test_support;

// a box [x0, x0 + lx] × [-ly/2, ly/2] × [-lz/2, lz/2] as OBJ text (outward faces)
std::string box_obj(double x0, double lx, double ly, double lz) {
  std::string s = "# finger link\n";
  for (int k = 0; k < 8; ++k)
    s += fmt::format("v {} {} {}\n", x0 + ((k & 1) ? lx : 0.0), ((k & 2) ? 0.5 : -0.5) * ly,
                     ((k & 4) ? 0.5 : -0.5) * lz);
  // corners: bit 0 = +x, bit 1 = +y, bit 2 = +z; two triangles per side, counter-clockwise from outside
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& t : f) s += fmt::format("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
  return s;
}

// a binary STL of the box [-hx, hx] × [-hy, hy] × [-hz, hz]
std::string box_stl(double hx, double hy, double hz) {
  const float c[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                         {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
  const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  std::string s(80, ' ');
  const uint32_t n = 12;
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : f) {
    float rec[12] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      rec[3 + 3 * k] = float(hx) * c[t[k]][0];
      rec[4 + 3 * k] = float(hy) * c[t[k]][1];
      rec[5 + 3 * k] = float(hz) * c[t[k]][2];
    }
    s.append(reinterpret_cast<const char*>(rec), sizeof(rec));
    s.append(2, '\0');
  }
  return s;
}

// A two-finger hand in current MuJoCo 3 syntax. The palm is an STL box 80 × 60 × 20 mm;
// each finger is two OBJ links 20 × 10 × 10 mm (x from 0 to 20 mm in the link frame) on
// hinges about y. index_tip follows index by a joint equality (0.5 ×); thumb follows
// index by a tendon equality between two one-joint fixed tendons (2 thumb = 0.8 index,
// so thumb = 0.4 × index); thumb_tip follows thumb through one two-joint tendon held at
// its length (thumb − thumb_tip = 0). The actuators use MuJoCo 3 attributes (position
// kv, which MuJoCo 2.2 refuses) and a default class.
constexpr const char* kHandXml = R"(<mujoco model="mj3hand">
  <compiler angle="radian" meshdir="meshes" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <asset>
    <mesh name="palm" file="palm.stl"/>
    <mesh name="link" file="link.obj"/>
  </asset>
  <default>
    <default class="hand">
      <geom contype="0" conaffinity="0" group="2"/>
      <joint axis="0 1 0" range="0 1.5" damping="0.1" armature="0.001"/>
      <position kp="5" kv="0.2" ctrlrange="0 1.5"/>
      <default class="link">
        <geom type="mesh" mesh="link"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="palm" childclass="hand">
      <geom type="mesh" mesh="palm"/>
      <geom type="box" size="0.04 0.03 0.01" contype="1" conaffinity="1" group="3"/>
      <body name="index" pos="0.04 0.02 0">
        <joint name="index_joint"/>
        <geom class="link"/>
        <body name="index_tip" pos="0.02 0 0">
          <joint name="index_tip_joint"/>
          <geom class="link"/>
        </body>
      </body>
      <body name="thumb" pos="0.04 -0.02 0">
        <joint name="thumb_joint"/>
        <geom class="link"/>
        <body name="thumb_tip" pos="0.02 0 0">
          <joint name="thumb_tip_joint"/>
          <geom class="link"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="thumb_len"><joint joint="thumb_joint" coef="2"/></fixed>
    <fixed name="index_len"><joint joint="index_joint" coef="1"/></fixed>
    <fixed name="thumb_curl"><joint joint="thumb_joint" coef="1"/><joint joint="thumb_tip_joint" coef="-1"/></fixed>
  </tendon>
  <equality>
    <joint joint1="index_tip_joint" joint2="index_joint" polycoef="0 0.5 0 0 0"/>
    <tendon tendon1="thumb_len" tendon2="index_len" polycoef="0 0.8 0 0 0"/>
    <tendon tendon1="thumb_curl"/>
  </equality>
  <actuator>
    <position name="index_act" class="hand" joint="index_joint"/>
    <position name="thumb_act" joint="thumb_joint" kp="3" kv="0.1" ctrlrange="0 1.5"/>
  </actuator>
</mujoco>
)";

constexpr const char* kHandSpec = R"(name: mj3hand
kind: dexterous_hand
model: hand.xml
geometry: visual
points: 2000
sides:
  right:
    root_link: palm
    frame: {xyz: [0, 0, 0]}
    links: [palm, index, index_tip, thumb, thumb_tip]
    tip_links: [index_tip, thumb_tip]
)";

TempDir write_hand() {
  TempDir dir("mjcf3");
  dir.write("meshes/palm.stl", box_stl(0.04, 0.03, 0.01));
  dir.write("meshes/link.obj", box_obj(0.0, 0.02, 0.01, 0.01));
  dir.write("hand.xml", kHandXml);
  dir.write("embodiment.yaml", kHandSpec);
  return dir;
}

// rotation about y by `a` (MuJoCo's hinge: positive is right-handed about the axis)
Eigen::Matrix3d rot_y(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }

TEST(Mjcf3Test, CurrentSyntaxLoadsWithCouplingsFromEqualities) {
  TempDir dir = write_hand();
  auto loaded = Embodiment::load(dir.path());
  ASSERT_TRUE(loaded.is_ok()) << loaded.status().to_string();
  const Embodiment& e = **loaded;
  const KinematicModel& m = e.model();
  ASSERT_EQ(m.num_positions(), 4);
  // the three equalities made three mimic rules: only index_joint is independent
  EXPECT_EQ(m.position_joint(m.find_position("index_tip_joint")).mimic_of, m.find_position("index_joint"));
  EXPECT_EQ(m.position_joint(m.find_position("thumb_joint")).mimic_of, m.find_position("index_joint"));
  EXPECT_EQ(m.position_joint(m.find_position("thumb_tip_joint")).mimic_of, m.find_position("thumb_joint"));
  EXPECT_FALSE(m.link(m.find_link("palm")).surface.faces.rows() == 0);

  const double a = 0.6;  // index, rad
  auto q = testing::set_joints(e, m.neutral(), {{"index_joint", a}});
  auto ws = e.make_workspace();
  testing::Posed posed;
  posed.xyz.resize(e.num_points(), 3);
  posed.parts.resize(e.num_points());
  ASSERT_TRUE(e.compute_cloud(q, Side::kRight, *ws, {posed.xyz.data(), size_t(posed.xyz.size())}, posed.parts).is_ok());
  const std::vector<double>& qc = ws->kinematics->q;
  EXPECT_DOUBLE_EQ(qc[m.find_position("index_tip_joint")], 0.5 * a);
  EXPECT_DOUBLE_EQ(qc[m.find_position("thumb_joint")], 0.4 * a);
  EXPECT_DOUBLE_EQ(qc[m.find_position("thumb_tip_joint")], 0.4 * a);

  // every point lies on its link's box, placed by the geometry of the model written above
  struct Placed {
    Eigen::Vector3d origin;  // link origin in the palm (common) frame, m
    double angle;            // total rotation about y, rad
    Eigen::Vector3d lo, hi;  // the box in the link frame, m
  };
  const Eigen::Vector3d link_lo(0, -0.005, -0.005), link_hi(0.02, 0.005, 0.005);
  const Eigen::Vector3d index0(0.04, 0.02, 0), thumb0(0.04, -0.02, 0);
  const double ai = a, ait = 1.5 * a, at = 0.4 * a, att = 0.8 * a;
  const std::vector<Placed> placed = {
      {Eigen::Vector3d::Zero(), 0.0, Eigen::Vector3d(-0.04, -0.03, -0.01), Eigen::Vector3d(0.04, 0.03, 0.01)},
      {index0, ai, link_lo, link_hi},
      {index0 + rot_y(ai) * Eigen::Vector3d(0.02, 0, 0), ait, link_lo, link_hi},
      {thumb0, at, link_lo, link_hi},
      {thumb0 + rot_y(at) * Eigen::Vector3d(0.02, 0, 0), att, link_lo, link_hi},
  };
  std::vector<Eigen::Vector3d> lo(placed.size(), Eigen::Vector3d::Constant(1e9)),
      hi(placed.size(), Eigen::Vector3d::Constant(-1e9));
  for (int i = 0; i < posed.xyz.rows(); ++i) {
    const int part = posed.parts[i];
    ASSERT_LT(part, int(placed.size()));
    const Placed& p = placed[part];
    const Eigen::Vector3d local = rot_y(p.angle).transpose() * (posed.xyz.row(i).cast<double>().transpose() - p.origin);
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(local[k], p.lo[k] - 1e-5) << "point " << i << " of part " << part;
      ASSERT_LE(local[k], p.hi[k] + 1e-5) << "point " << i << " of part " << part;
    }
    lo[part] = lo[part].cwiseMin(local);
    hi[part] = hi[part].cwiseMax(local);
  }
  // and the samples span each box (within 3 mm: 2000 points over the five surfaces)
  for (size_t part = 0; part < placed.size(); ++part) {
    EXPECT_LT((lo[part] - placed[part].lo).cwiseAbs().maxCoeff(), 3e-3) << part;
    EXPECT_LT((hi[part] - placed[part].hi).cwiseAbs().maxCoeff(), 3e-3) << part;
  }
  // the index fingertip's far end, straight from the chain: 40 + 20 cos(a) + 20 cos(1.5 a) mm along x
  const Eigen::Vector3d tip_end = placed[2].origin + rot_y(ait) * Eigen::Vector3d(0.02, 0, 0);
  EXPECT_NEAR(tip_end.x(), 0.04 + 0.02 * std::cos(a) + 0.02 * std::cos(1.5 * a), 1e-12);
}

TEST(Mjcf3Test, RefusedModelNamesMuJoCoVersionAndFile) {
  TempDir dir("mjcf3_refused");
  // an attribute no MuJoCo knows: the message is MuJoCo's, with its version and the file
  const auto path = dir.write("bad.xml", R"(<mujoco model="bad">
  <worldbody><body name="b"><joint name="j" axis="0 0 1"/><geom type="sphere" size="0.01" shininess_of_moon="1"/></body></worldbody>
</mujoco>
)");
  auto refused = load_mjcf(path);
  ASSERT_FALSE(refused.is_ok());
  const std::string text = refused.status().to_string();
  EXPECT_THAT(text, HasSubstr(fmt::format("malformed MJCF (MuJoCo {}): ", mj_versionString())));
  EXPECT_THAT(text, HasSubstr("shininess_of_moon"));
  EXPECT_THAT(text, HasSubstr(path.string()));
  EXPECT_EQ(std::string(mj_versionString()).substr(0, 2), "3.");  // the build links MuJoCo 3

  // through a spec, the model file is named as well
  dir.write("embodiment.yaml", R"(name: bad
kind: dexterous_hand
model: bad.xml
sides:
  right:
    root_link: b
    frame: {xyz: [0, 0, 0]}
    links: [b]
)");
  auto spec_refused = Embodiment::load(dir.path());
  ASSERT_FALSE(spec_refused.is_ok());
  EXPECT_THAT(spec_refused.status().to_string(), HasSubstr(fmt::format("MuJoCo {}", mj_versionString())));
  EXPECT_THAT(spec_refused.status().to_string(), HasSubstr("bad.xml"));
}

// ---- a whole robot in MJCF: only the cloud bodies' meshes are read -------------------

// An arm (base, a hinge about z, a 0.3 m link whose mesh is an unnamed asset) carrying the
// palm and one finger, plus a leg body off the base; the arm's and the leg's mesh files
// exist only when `with_arm_meshes`. The spec's cloud is the palm and the finger; the
// wrist pose is the arm's forward kinematics from the base.
TempDir write_arm_robot(bool with_arm_meshes) {
  TempDir dir(with_arm_meshes ? "mjcf3_robot_full" : "mjcf3_robot");
  dir.write("meshes/palm.stl", box_stl(0.04, 0.03, 0.01));
  dir.write("meshes/link.obj", box_obj(0.0, 0.02, 0.01, 0.01));
  if (with_arm_meshes) {
    dir.write("meshes/arm_cover.stl", box_stl(0.03, 0.03, 0.15));
    dir.write("meshes/leg.stl", box_stl(0.05, 0.05, 0.2));
  }
  dir.write("robot.xml", R"(<mujoco model="arm_robot">
  <compiler angle="radian" meshdir="meshes" autolimits="true"/>
  <asset>
    <mesh name="palm" file="palm.stl"/>
    <mesh name="link" file="link.obj"/>
    <mesh file="arm_cover.stl"/>
    <mesh name="leg_mesh" file="leg.stl"/>
  </asset>
  <worldbody>
    <body name="base">
      <geom type="box" size="0.1 0.1 0.05"/>
      <body name="leg" pos="0 0 -0.3"><joint name="leg_joint" axis="1 0 0" range="-1 1"/><geom type="mesh" mesh="leg_mesh"/></body>
      <body name="arm" pos="0 0 0.1">
        <joint name="arm_joint" axis="0 0 1" range="-3 3"/>
        <geom type="mesh" mesh="arm_cover" pos="0 0 0.15"/>
        <body name="palm" pos="0 0 0.3" euler="0 1.5707963267948966 0">
          <geom type="mesh" mesh="palm"/>
          <body name="finger" pos="0.04 0 0">
            <joint name="finger_joint" axis="0 1 0" range="0 1.5"/>
            <geom type="mesh" mesh="link"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
)");
  dir.write("embodiment.yaml", R"(name: mj3_arm_robot
kind: dexterous_hand
model: robot.xml
points: 512
sides:
  right:
    root_link: palm
    frame: {xyz: [0, 0, 0]}
    links: [palm, finger]
    wrist_pose: {from: kinematics, base_link: base}
)");
  return dir;
}

TEST(Mjcf3Test, WholeRobotReadsOnlyTheCloudBodiesMeshes) {
  const TempDir robot = write_arm_robot(false);  // arm_cover.stl and leg.stl do not exist
  LoadOptions no_cache;
  no_cache.cache = false;
  auto loaded = Embodiment::load(robot.path(), no_cache);
  ASSERT_TRUE(loaded.is_ok()) << loaded.status().to_string();
  const Embodiment& e = **loaded;
  const KinematicModel& m = e.model();
  for (const char* body : {"base", "arm", "leg"})
    EXPECT_TRUE(m.link(m.find_link(body)).surface.empty()) << body;
  for (const char* body : {"palm", "finger"}) EXPECT_FALSE(m.link(m.find_link(body)).surface.empty()) << body;

  // the same clouds and wrist pose as the model with every mesh present, loaded whole
  const TempDir full = write_arm_robot(true);
  LoadOptions whole = no_cache;
  whole.all_link_geometry = true;
  auto reference = Embodiment::load(full.path(), whole);
  ASSERT_TRUE(reference.is_ok()) << reference.status().to_string();
  EXPECT_FALSE((*reference)->model().link((*reference)->model().find_link("arm")).surface.empty());
  auto ws = e.make_workspace(), ws_ref = (*reference)->make_workspace();
  std::vector<float> xyz(3 * 512), xyz_ref(3 * 512);
  std::vector<uint8_t> parts(512), parts_ref(512);
  for (const double a : {0.0, 0.7, -2.0}) {
    auto q = testing::set_joints(e, e.model().neutral(), {{"arm_joint", a}, {"finger_joint", 0.5}});
    auto q_ref = testing::set_joints(**reference, (*reference)->model().neutral(), {{"arm_joint", a}, {"finger_joint", 0.5}});
    ASSERT_TRUE(e.compute_cloud(q, Side::kRight, *ws, xyz, parts).is_ok());
    ASSERT_TRUE((*reference)->compute_cloud(q_ref, Side::kRight, *ws_ref, xyz_ref, parts_ref).is_ok());
    EXPECT_EQ(xyz, xyz_ref) << "arm at " << a;
    // T_base_palm: up 0.4 m, turned by the arm joint about z, then the palm's 90° about y
    const Eigen::Isometry3d T = e.T_base_common(Side::kRight, *ws);
    EXPECT_LT((T.translation() - Eigen::Vector3d(0, 0, 0.4)).norm(), 1e-9);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                              Eigen::AngleAxisd(1.5707963267948966, Eigen::Vector3d::UnitY()).toRotationMatrix();
    EXPECT_LT((T.linear() - R).norm(), 1e-9) << "arm at " << a;
  }

  // a missing mesh on a cloud body is still an error naming it
  fs::remove(robot.path() / "meshes/link.obj");
  auto broken = Embodiment::load(robot.path(), no_cache);
  ASSERT_FALSE(broken.is_ok());
  EXPECT_THAT(broken.status().to_string(), HasSubstr("link.obj"));
}

// ---- a floating-base humanoid: only the joints that move the hand are needed --------

// A humanoid in MJCF: the pelvis floats (free joint) 1 m above the world; a leg (thigh
// with two hinges, hip_pitch and hip_roll, then a knee hinge); a torso welded to the
// pelvis (no joint); an arm whose upper_arm body carries two hinges (shoulder_pitch about
// y, then shoulder_roll about x), an elbow hinge and a welded wrist_mount; the palm (the
// hand's root link, welded, turned 90° about y) with an index finger whose tip follows it
// (joint equality, 0.5×), a thumb body with two hinges (thumb_yaw about z, then
// thumb_pitch about y), and a pinky driven by a hidden pinky_driver body outside the cloud
// (pinky_joint = 1.2 pinky_drive, pinky_tip_joint = 0.8 pinky_joint). A second top-level
// body after it, the table, is welded to the world. (The pelvis comes first: it is the
// model's root link, the default base of a kinematic wrist pose.)
constexpr const char* kHumanoidXml = R"(<mujoco model="mj3_humanoid">
  <compiler angle="radian" meshdir="meshes" autolimits="true"/>
  <asset>
    <mesh name="palm" file="palm.stl"/>
    <mesh name="link" file="link.obj"/>
  </asset>
  <worldbody>
    <body name="pelvis" pos="0 0 1">
      <freejoint name="floating_base"/>
      <geom type="box" size="0.1 0.15 0.05"/>
      <body name="thigh" pos="0 -0.1 -0.1">
        <joint name="hip_pitch" axis="0 1 0" range="-2 2"/>
        <joint name="hip_roll" axis="1 0 0" range="-1 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.05"/>
        <body name="shin" pos="0 0 -0.4">
          <joint name="knee" axis="0 1 0" range="0 2.5"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.04"/>
        </body>
      </body>
      <body name="torso" pos="0 0 0.3">
        <geom type="box" size="0.1 0.15 0.2"/>
        <body name="upper_arm" pos="0 -0.2 0.15">
          <joint name="shoulder_pitch" axis="0 1 0" range="-3 3"/>
          <joint name="shoulder_roll" axis="1 0 0" range="-2 2"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.25" size="0.03"/>
          <body name="forearm" pos="0 0 -0.25">
            <joint name="elbow" axis="0 1 0" range="-2.5 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.025"/>
            <body name="wrist_mount" pos="0 0 -0.2">
              <body name="palm" euler="0 1.5707963267948966 0">
                <geom type="mesh" mesh="palm"/>
                <body name="index" pos="0.04 0.02 0">
                  <joint name="index_joint" axis="0 1 0" range="0 1.5"/>
                  <geom type="mesh" mesh="link"/>
                  <body name="index_tip" pos="0.02 0 0">
                    <joint name="index_tip_joint" axis="0 1 0" range="0 1.5"/>
                    <geom type="mesh" mesh="link"/>
                  </body>
                </body>
                <body name="thumb" pos="0 -0.03 0">
                  <joint name="thumb_yaw" axis="0 0 1" range="-1 1"/>
                  <joint name="thumb_pitch" axis="0 1 0" range="0 1.5"/>
                  <geom type="mesh" mesh="link"/>
                </body>
                <body name="pinky_driver" pos="-0.02 0.025 0">
                  <joint name="pinky_drive" axis="0 1 0" range="0 1.5"/>
                  <geom type="sphere" size="0.005"/>
                </body>
                <body name="pinky" pos="0.04 -0.005 0">
                  <joint name="pinky_joint" axis="0 1 0" range="0 2"/>
                  <geom type="mesh" mesh="link"/>
                  <body name="pinky_tip" pos="0.02 0 0">
                    <joint name="pinky_tip_joint" axis="0 1 0" range="0 2"/>
                    <geom type="mesh" mesh="link"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="table" pos="1 0 0.4"><geom type="box" size="0.5 0.5 0.02"/></body>
  </worldbody>
  <equality>
    <joint joint1="index_tip_joint" joint2="index_joint" polycoef="0 0.5 0 0 0"/>
    <joint joint1="pinky_joint" joint2="pinky_drive" polycoef="0 1.2 0 0 0"/>
    <joint joint1="pinky_tip_joint" joint2="pinky_joint" polycoef="0 0.8 0 0 0"/>
  </equality>
</mujoco>
)";

// the humanoid with `edit` applied to its MJCF (from → to, each once) and a spec whose
// side has the wrist_pose block `wrist_pose` (indented by 4, empty: none)
TempDir write_humanoid(const std::string& wrist_pose, const std::vector<std::pair<std::string, std::string>>& edit = {}) {
  TempDir dir("mjcf3_humanoid");
  dir.write("meshes/palm.stl", box_stl(0.04, 0.03, 0.01));
  dir.write("meshes/link.obj", box_obj(0.0, 0.02, 0.01, 0.01));
  std::string xml = kHumanoidXml;
  for (const auto& [from, to] : edit) {
    const size_t at = xml.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) xml.replace(at, from.size(), to);
  }
  dir.write("humanoid.xml", xml);
  dir.write("embodiment.yaml", R"(name: mj3_humanoid
kind: dexterous_hand
model: humanoid.xml
points: 512
sides:
  right:
    root_link: palm
    frame: {xyz: [0, 0, 0]}
    links: [palm, index, index_tip, thumb, pinky, pinky_tip]
)" + wrist_pose);
  return dir;
}

constexpr const char* kKinematicWrist = "    wrist_pose: {from: kinematics}\n";

std::shared_ptr<const Embodiment> load_humanoid(const TempDir& dir) {
  LoadOptions o;
  o.cache = false;
  auto e = Embodiment::load(dir.path(), o);
  EXPECT_TRUE(e.is_ok()) << e.status().to_string();
  return e.is_ok() ? *e : nullptr;
}

std::vector<std::string> source_joints(const Embodiment& e) {
  std::vector<std::string> out;
  for (const JointSource& s : e.joint_sources()) out.push_back(s.joint);
  return out;
}

TEST(Mjcf3HumanoidTest, OnlyTheHandsJointsAndTheArmsForAKinematicWristAreNeeded) {
  const TempDir hand_dir = write_humanoid(""), fk_dir = write_humanoid(kKinematicWrist);
  const auto hand = load_humanoid(hand_dir), fk = load_humanoid(fk_dir);
  ASSERT_TRUE(hand && fk);
  const KinematicModel& m = fk->model();
  // the floating base is no position: the pelvis holds its model pose
  EXPECT_EQ(m.find_position("floating_base"), -1);
  EXPECT_EQ(m.num_positions(), 13);
  // the hand: the index (its tip follows it), the thumb's two hinges on one body, and the
  // pinky's hidden driver (the pinky and its tip follow it, transitively); the palm and
  // wrist_mount are welded
  EXPECT_THAT(hand->required_sources(), ElementsAre("index_joint", "thumb_yaw", "thumb_pitch", "pinky_drive"));
  EXPECT_THAT(source_joints(*hand), ElementsAre("index_joint", "thumb_yaw", "thumb_pitch", "pinky_drive"));
  // with a kinematic wrist pose from the model's root (the pelvis): the arm too, both of
  // upper_arm's hinges; the torso is welded to the pelvis; never the leg
  EXPECT_THAT(fk->required_sources(), ElementsAre("shoulder_pitch", "shoulder_roll", "elbow", "index_joint",
                                                  "thumb_yaw", "thumb_pitch", "pinky_drive"));
  EXPECT_EQ(fk->wrist_base_link(Side::kRight), m.find_link("pelvis"));
  for (const char* j : {"hip_pitch", "hip_roll", "knee"}) {
    EXPECT_FALSE(fk->position_needed(m.find_position(j))) << j;
    EXPECT_FALSE(hand->position_needed(m.find_position(j))) << j;
  }
  for (const char* j : {"shoulder_pitch", "shoulder_roll", "elbow"})
    EXPECT_FALSE(hand->position_needed(m.find_position(j))) << j;
  // followers are needed (they move the cloud) but set by their rules, not from the log
  for (const char* j : {"index_tip_joint", "pinky_joint", "pinky_tip_joint"}) {
    EXPECT_TRUE(fk->position_needed(m.find_position(j))) << j;
    EXPECT_GE(m.position_joint(m.find_position(j)).mimic_of, 0) << j;
  }
  // the parent of a welded body is its parent body
  EXPECT_EQ(m.parent_link(m.find_link("palm")), m.find_link("wrist_mount"));
  EXPECT_EQ(m.parent_link(m.find_link("wrist_mount")), m.find_link("forearm"));
  EXPECT_EQ(m.parent_link(m.find_link("torso")), m.find_link("pelvis"));
  EXPECT_EQ(m.parent_link(m.find_link("pelvis")), -1);

  // a wrist pose from upper_arm: its two hinges move the base with the hand, so only the
  // elbow of the arm is needed
  const TempDir arm_dir = write_humanoid("    wrist_pose: {from: kinematics, base_link: upper_arm}\n");
  const auto from_arm = load_humanoid(arm_dir);
  ASSERT_TRUE(from_arm);
  EXPECT_THAT(from_arm->required_sources(),
              ElementsAre("elbow", "index_joint", "thumb_yaw", "thumb_pitch", "pinky_drive"));
}

TEST(Mjcf3HumanoidTest, LogWithOnlyTheNeededColumnsGivesTheSameCloudAndWristPose) {
  const TempDir dir = write_humanoid(kKinematicWrist);
  const auto e = load_humanoid(dir);
  ASSERT_TRUE(e);
  const KinematicModel& m = e->model();
  const std::vector<std::string> needed = e->required_sources();
  ASSERT_THAT(needed, ElementsAre("shoulder_pitch", "shoulder_roll", "elbow", "index_joint", "thumb_yaw",
                                  "thumb_pitch", "pinky_drive"));
  std::vector<std::string> every;  // every joint the log could set, legs included
  for (int p = 0; p < m.num_positions(); ++p)
    if (m.position_joint(p).mimic_of < 0) every.push_back(m.position_joint(p).name);
  ASSERT_EQ(every.size(), 10u);
  auto value = [](const std::string& joint) { return 0.1 + 0.05 * double(joint.size() % 7); };  // in every range
  auto row = [&](const std::vector<std::string>& names) {
    std::vector<double> v;
    for (const auto& n : names) v.push_back(value(n));
    return v;
  };
  auto only = e->bind(needed);
  ASSERT_TRUE(only.is_ok()) << only.status().to_string();
  auto all = e->bind(every);
  ASSERT_TRUE(all.is_ok()) << all.status().to_string();
  std::vector<double> q_only(size_t(m.num_positions())), q_all(size_t(m.num_positions()));
  only->apply(row(needed), q_only);
  all->apply(row(every), q_all);
  EXPECT_EQ(q_only, q_all);
  // the legs moved as well: nothing the embodiment writes changes
  q_all = testing::set_joints(*e, q_all, {{"hip_pitch", -1.3}, {"hip_roll", 0.8}, {"knee", 2.1}});
  auto ws_only = e->make_workspace(), ws_all = e->make_workspace();
  std::vector<float> xyz_only(3 * 512), xyz_all(3 * 512);
  std::vector<uint8_t> parts_only(512), parts_all(512);
  ASSERT_TRUE(e->compute_cloud(q_only, Side::kRight, *ws_only, xyz_only, parts_only).is_ok());
  ASSERT_TRUE(e->compute_cloud(q_all, Side::kRight, *ws_all, xyz_all, parts_all).is_ok());
  EXPECT_EQ(xyz_only, xyz_all);
  EXPECT_EQ(parts_only, parts_all);
  const Eigen::Isometry3d T_only = e->T_base_common(Side::kRight, *ws_only);
  EXPECT_EQ(T_only.matrix(), e->T_base_common(Side::kRight, *ws_all).matrix());
  // T_pelvis_palm from the model's numbers: torso up 0.3, upper_arm at (0, −0.2, 0.15)
  // turned by shoulder_pitch about y then shoulder_roll about x, the elbow 0.25 below
  // about y, the palm 0.2 below it turned 90° about y (the common frame is the palm's)
  auto rot = [](double a, const Eigen::Vector3d& axis) { return Eigen::Isometry3d(Eigen::AngleAxisd(a, axis)); };
  auto shift = [](double x, double y, double z) { return Eigen::Isometry3d(Eigen::Translation3d(x, y, z)); };
  const Eigen::Isometry3d want = shift(0, 0, 0.3) * shift(0, -0.2, 0.15) *
                                 rot(value("shoulder_pitch"), Eigen::Vector3d::UnitY()) *
                                 rot(value("shoulder_roll"), Eigen::Vector3d::UnitX()) * shift(0, 0, -0.25) *
                                 rot(value("elbow"), Eigen::Vector3d::UnitY()) * shift(0, 0, -0.2) *
                                 rot(1.5707963267948966, Eigen::Vector3d::UnitY());
  EXPECT_LT((T_only.translation() - want.translation()).norm(), 1e-9);
  EXPECT_LT(ts::rotation_angle_between(T_only.linear(), want.linear()), 1e-9);
  // the followers took their rules: pinky = 1.2 drive, its tip 0.8 of that
  const double drive = value("pinky_drive");
  EXPECT_DOUBLE_EQ(ws_only->kinematics->q[size_t(m.find_position("pinky_tip_joint"))], 0.8 * 1.2 * drive);
  // a log without a needed joint fails naming it
  std::vector<std::string> no_elbow = needed;
  no_elbow.erase(std::find(no_elbow.begin(), no_elbow.end(), "elbow"));
  auto missing = e->bind(no_elbow);
  ASSERT_FALSE(missing.is_ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("missing from the log for embodiment 'mj3_humanoid': elbow"));
}

TEST(Mjcf3HumanoidTest, CouplingFromTheSpecPullsInItsSource) {
  // the thumb's yaw follows the knee by a spec coupling: the knee becomes a log source
  const TempDir dir = write_humanoid("couplings:\n  - {joint: thumb_yaw, follows: knee, multiplier: 0.3}\n");
  const auto e = load_humanoid(dir);
  ASSERT_TRUE(e);
  EXPECT_THAT(e->required_sources(), ElementsAre("knee", "index_joint", "thumb_pitch", "pinky_drive"));
}

TEST(Mjcf3HumanoidTest, BallJointsAreHeldAndRefusedWhereTheyMoveTheCloud) {
  // a ball knee: held at the model's pose, and not needed
  const TempDir leg_dir = write_humanoid(kKinematicWrist, {{R"(<joint name="knee" axis="0 1 0" range="0 2.5"/>)",
                                                            R"(<joint name="knee" type="ball"/>)"}});
  const auto leg = load_humanoid(leg_dir);
  ASSERT_TRUE(leg);
  EXPECT_EQ(leg->model().find_joint("knee"), -1);
  EXPECT_EQ(leg->model().num_positions(), 12);
  EXPECT_THAT(leg->required_sources(), ElementsAre("shoulder_pitch", "shoulder_roll", "elbow", "index_joint",
                                                   "thumb_yaw", "thumb_pitch", "pinky_drive"));
  // a ball thumb moves a cloud link: refused, naming the joint and the link's key
  const TempDir hand_dir = write_humanoid("", {{R"(<joint name="thumb_pitch" axis="0 1 0" range="0 1.5"/>)",
                                                R"(<joint name="thumb_ball" type="ball"/>)"}});
  LoadOptions o;
  o.cache = false;
  auto hand = Embodiment::load(hand_dir.path(), o);
  ASSERT_FALSE(hand.is_ok());
  EXPECT_EQ(hand.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(hand.status().where().field, "/sides/right/links/3");
  EXPECT_THAT(hand.status().message(),
              HasSubstr("link 'thumb' moves relative to root link 'palm' through ball joint 'thumb_ball' (body "
                        "'thumb'), which gala holds at the model's pose: it reads hinge and slide joints only"));
  // a ball elbow moves the wrist pose: refused under its key
  const TempDir arm_dir = write_humanoid(kKinematicWrist, {{R"(<joint name="elbow" axis="0 1 0" range="-2.5 0"/>)",
                                                            R"(<joint name="elbow" type="ball"/>)"}});
  auto arm = Embodiment::load(arm_dir.path(), o);
  ASSERT_FALSE(arm.is_ok());
  EXPECT_EQ(arm.status().where().field, "/sides/right/wrist_pose");
  EXPECT_THAT(arm.status().message(), HasSubstr("root link 'palm' moves relative to the wrist pose's base link "
                                                "'pelvis' through ball joint 'elbow' (body 'forearm')"));
}

TEST(Mjcf3HumanoidTest, FloatingBaseIsNeededOnlyAcrossTrees) {
  // the wrist pose in the frame of the table, a body welded to the world: the pelvis's
  // free joint now moves the hand relative to it, and it is held, so the spec is refused
  const TempDir dir = write_humanoid("    wrist_pose: {from: kinematics, base_link: table}\n");
  LoadOptions o;
  o.cache = false;
  auto e = Embodiment::load(dir.path(), o);
  ASSERT_FALSE(e.is_ok());
  EXPECT_EQ(e.status().where().field, "/sides/right/wrist_pose/base_link");
  EXPECT_THAT(e.status().message(), HasSubstr("root link 'palm' moves relative to the wrist pose's base link 'table' "
                                              "through free joint 'floating_base' (body 'pelvis')"));
  // without the free joint the pelvis is welded to the world as well: the table is a fine base
  const TempDir welded = write_humanoid("    wrist_pose: {from: kinematics, base_link: table}\n",
                                        {{R"(<freejoint name="floating_base"/>)", ""}});
  const auto ok = load_humanoid(welded);
  ASSERT_TRUE(ok);
  EXPECT_THAT(ok->required_sources(), ElementsAre("shoulder_pitch", "shoulder_roll", "elbow", "index_joint",
                                                  "thumb_yaw", "thumb_pitch", "pinky_drive"));
}

TEST(Mjcf3HumanoidTest, NeededJointsComeFromTheCacheAsWell) {
  // the floating base, and a hinge on the pelvis instead (a joint whose parent is the world)
  for (const bool hinge : {false, true}) {
    const TempDir dir = write_humanoid(
        kKinematicWrist, hinge ? std::vector<std::pair<std::string, std::string>>{{R"(<freejoint name="floating_base"/>)",
                                                                                  R"(<joint name="waist" axis="0 0 1"/>)"}}
                               : std::vector<std::pair<std::string, std::string>>{});
    ::setenv("GALA_CACHE_DIR", (dir.path() / "cache").c_str(), 1);
    auto first = Embodiment::load(dir.path());
    const StartupCacheCounts before = startup_cache_counts();
    auto second = Embodiment::load(dir.path());  // from the entry the first load wrote
    const StartupCacheCounts after = startup_cache_counts();
    ::setenv("GALA_CACHE_DIR", "off", 1);
    ASSERT_TRUE(first.is_ok() && second.is_ok()) << first.status().to_string() << second.status().to_string();
    EXPECT_EQ(after.hits, before.hits + 1) << hinge;
    EXPECT_EQ(after.rejected, before.rejected) << hinge;
    EXPECT_EQ((*first)->required_sources(), (*second)->required_sources()) << hinge;
    const KinematicModel& m = (*second)->model();
    EXPECT_EQ(m.num_positions(), hinge ? 14 : 13);
    EXPECT_EQ(m.parent_link(m.find_link("palm")), m.find_link("wrist_mount"));
    EXPECT_EQ(m.find_position("waist") >= 0, hinge);
    // the waist turns the whole robot: it moves nothing relative to the pelvis
    if (hinge) {
      EXPECT_FALSE((*second)->position_needed(m.find_position("waist")));
    }
  }
}

// ---- the arm-mounted hand as URDF and as MJCF ----------------------------------------

TEST(Mjcf3TwinTest, UrdfAndMjcfOfOneRobotNeedTheSameJoints) {
  for (const bool follows : {false, true}) {
    for (const std::string& wrist : {std::string(kKinematicWrist), std::string()}) {
      TempDir urdf_dir("twin_urdf"), mjcf_dir("twin_mjcf");
      const auto urdf_spec = ts::write_arm_hand(urdf_dir.path(), wrist);
      if (follows) {  // f2 follows the leg: <mimic> in the URDF, a joint equality in the MJCF
        std::string urdf = ts::arm_hand_urdf();
        const std::string f2_limit = R"(<limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
  <link name="finger2">)";
        const size_t at = urdf.find(f2_limit);
        ASSERT_NE(at, std::string::npos);
        urdf.insert(at + f2_limit.find("</joint>"), R"(<mimic joint="leg" multiplier="0.5"/>)");
        std::ofstream(urdf_dir.path() / "robot.urdf") << urdf;
      }
      LoadOptions o;
      o.cache = false;
      auto u = Embodiment::load(urdf_spec, o);
      auto j = Embodiment::load(ts::write_arm_hand_mjcf(mjcf_dir.path(), wrist, follows), o);
      ASSERT_TRUE(u.is_ok()) << u.status().to_string();
      ASSERT_TRUE(j.is_ok()) << j.status().to_string();
      const std::string what = std::string(follows ? "f2 follows leg" : "independent") + (wrist.empty() ? "" : ", fk");
      // the same names (the order is each model's joint order: URDF breadth-first, MJCF as written)
      std::vector<std::string> sources = {"f1", follows ? "leg" : "f2"};
      if (!wrist.empty()) sources.insert(sources.begin(), {"a1", "a2", "a3"});
      EXPECT_EQ((*j)->required_sources(), sources) << what;
      EXPECT_THAT((*u)->required_sources(), ::testing::UnorderedElementsAreArray(sources)) << what;
      if (wrist.empty()) continue;
      // the same robot: the MJCF wrist pose is the URDF's forward kinematics, computed in the test
      auto ws = (*j)->make_workspace();
      const double a[3] = {0.4, -0.3, 0.7};
      (*j)->forward(testing::set_joints(**j, (*j)->neutral(), {{"a1", a[0]}, {"a2", a[1]}, {"a3", a[2]}}), *ws);
      const Eigen::Isometry3d want = ts::arm_hand_T_base_palm(a[0], a[1], a[2]) * ts::arm_hand_T_root_common();
      const Eigen::Isometry3d got = (*j)->T_base_common(Side::kRight, *ws);
      EXPECT_LT((got.translation() - want.translation()).norm(), 1e-9) << what;
      EXPECT_LT(ts::rotation_angle_between(got.linear(), want.linear()), 1e-9) << what;
    }
  }
}

// ---- MuJoCo Menagerie's Robotiq 2F-85 ----------------------------------------------

// the shared test models: $GALA_TEST_MODELS, else <source>/../shared/models
fs::path test_models() {
  const char* env = std::getenv("GALA_TEST_MODELS");
  return env && *env ? fs::path(env) : fs::path(GALA_TEST_MODELS_DEFAULT);
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const fs::path kFixture = fs::path(GALA_SOURCE_DIR) / "tests/fixtures/menagerie_robotiq_2f85/embodiment.yaml";

class Menagerie2f85Test : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test_models() / "menagerie" / "robotiq_2f85";
    if (!fs::is_regular_file(dir_ / "2f85.xml")) return;
    // the fixture spec, resolved as if it lay beside Menagerie's 2f85.xml
    auto spec = parse_spec(read_text(kFixture), dir_, kFixture.string());
    ASSERT_TRUE(spec.is_ok()) << spec.status().to_string();
    auto e = Embodiment::from_spec(std::move(*spec));
    ASSERT_TRUE(e.is_ok()) << e.status().to_string();
    embodiment_ = *e;
  }
  static void TearDownTestSuite() { embodiment_.reset(); }

  void SetUp() override {
    if (!fs::is_regular_file(dir_ / "2f85.xml"))
      GTEST_SKIP() << "MuJoCo Menagerie's Robotiq 2F-85 not found: no " << (dir_ / "2f85.xml").string()
                   << " (set GALA_TEST_MODELS to the folder holding menagerie/robotiq_2f85)";
    ASSERT_TRUE(embodiment_);
  }

  const Embodiment& e() const { return *embodiment_; }
  int position(const std::string& joint) const { return e().model().find_position(joint); }

  // the cloud and link poses at gripper scalar s, or at a driver angle
  testing::Posed at_driver(double driver, Embodiment::FrameWorkspace& ws) const {
    auto q = testing::set_joints(e(), e().model().neutral(), {{"left_driver_joint", driver}});
    testing::Posed p;
    p.xyz.resize(e().num_points(), 3);
    p.parts.resize(e().num_points());
    EXPECT_TRUE(e().compute_cloud(q, Side::kRight, ws, {p.xyz.data(), size_t(p.xyz.size())}, p.parts).is_ok());
    return p;
  }
  double closed_driver() const { return e().spec().gripper->joints[0].closed; }

  static fs::path dir_;
  static std::shared_ptr<const Embodiment> embodiment_;
};
fs::path Menagerie2f85Test::dir_;
std::shared_ptr<const Embodiment> Menagerie2f85Test::embodiment_;

// the part id of a link of the cloud
int part_of(const Embodiment& e, const std::string& link) {
  const auto& names = e.cloud(Side::kRight).part_names();
  return int(std::find(names.begin(), names.end(), link) - names.begin());
}

// common-frame y range of one part's points
std::pair<double, double> y_range(const testing::Posed& p, int part) {
  double lo = 1e9, hi = -1e9;
  for (int i = 0; i < p.xyz.rows(); ++i)
    if (p.parts[i] == part) {
      lo = std::min(lo, double(p.xyz(i, 1)));
      hi = std::max(hi, double(p.xyz(i, 1)));
    }
  return {lo, hi};
}

TEST_F(Menagerie2f85Test, PadsOpenAt85mmAndMeetWhenClosed) {
  auto ws = e().make_workspace();
  const int right_pad = part_of(e(), "right_silicone_pad"), left_pad = part_of(e(), "left_silicone_pad");
  const int base = part_of(e(), "base");
  std::vector<double> q(e().model().num_positions(), 0.0);
  ASSERT_TRUE(e().apply_gripper(0.0, q).is_ok());
  EXPECT_EQ(q[position("left_driver_joint")], 0.0);
  const testing::Posed open = at_driver(q[position("left_driver_joint")], *ws);
  ASSERT_TRUE(e().apply_gripper(1.0, q).is_ok());
  const testing::Posed closed = at_driver(q[position("left_driver_joint")], *ws);

  // right fingers on common -y (base +y), left on +y; the gap between the silicone pads'
  // inner faces (Robotiq's stroke: 85 mm), from the sampled points (within 1 mm)
  auto gap = [&](const testing::Posed& p) { return y_range(p, left_pad).first - y_range(p, right_pad).second; };
  EXPECT_NEAR(gap(open), 0.0854, 1e-3);
  EXPECT_NEAR(gap(closed), 0.0, 1e-3);
  std::cout << "[ 2F-85 ] pad gap open " << gap(open) * 1e3 << " mm, closed " << gap(closed) * 1e3 << " mm\n";

  // the fingers move symmetrically: the left finger is the right one turned half a turn
  // about the approach axis (Menagerie's quat="0 0 0 1"), so each left link origin is the
  // right one's with common y and z negated (exactly, up to rounding), and the sampled
  // pads span mirrored y ranges (within 1 mm: the two pads' samples differ)
  auto ws_sym = e().make_workspace();
  for (double s : {0.0, 0.5, 1.0}) {
    ASSERT_TRUE(e().apply_gripper(s, q).is_ok());
    e().forward(q, *ws_sym);
    for (const char* link : {"driver", "coupler", "spring_link", "follower", "pad", "silicone_pad"}) {
      const Eigen::Vector3d r =
          e().T_common_link(Side::kRight, *ws_sym, e().model().find_link(std::string("right_") + link)).translation();
      const Eigen::Vector3d l =
          e().T_common_link(Side::kRight, *ws_sym, e().model().find_link(std::string("left_") + link)).translation();
      EXPECT_LT((l - Eigen::Vector3d(r.x(), -r.y(), -r.z())).norm(), 1e-9) << link << " at s = " << s;
    }
  }
  for (const testing::Posed* p : {&open, &closed}) {
    EXPECT_NEAR(y_range(*p, right_pad).first, -y_range(*p, left_pad).second, 1e-3);
    EXPECT_NEAR(y_range(*p, right_pad).second, -y_range(*p, left_pad).first, 1e-3);
  }
  // the pads move toward each other and a little forward (the four-bar's arc), not sideways
  const Eigen::Vector3d r_open = testing::part_centroid(e(), Side::kRight, open, "right_silicone_pad");
  const Eigen::Vector3d r_closed = testing::part_centroid(e(), Side::kRight, closed, "right_silicone_pad");
  EXPECT_NEAR(r_closed.y() - r_open.y(), 0.0427, 1e-3);
  EXPECT_GT(r_closed.x() - r_open.x(), 0.005);
  EXPECT_LT(r_closed.x() - r_open.x(), 0.02);
  EXPECT_NEAR(r_closed.z(), r_open.z(), 1e-6);
  // and the pads stay parallel to within 2.5 degrees (rotation about the hinge axis)
  const int pad_link = e().model().find_link("right_silicone_pad");
  ASSERT_TRUE(e().apply_gripper(1.0, q).is_ok());
  e().forward(q, *ws);
  const Eigen::Matrix3d R = e().T_common_link(Side::kRight, *ws, pad_link).linear();
  (void)at_driver(0.0, *ws);
  const Eigen::Matrix3d R0 = e().T_common_link(Side::kRight, *ws, pad_link).linear();
  EXPECT_LT(Eigen::AngleAxisd(R0.transpose() * R).angle(), 2.5 * M_PI / 180);
  std::cout << "[ 2F-85 ] pad tilt closed " << Eigen::AngleAxisd(R0.transpose() * R).angle() * 180 / M_PI << " deg\n";

  // the palm does not move: its points are the same bits open and closed
  for (int i = 0; i < open.xyz.rows(); ++i)
    if (open.parts[i] == base) {
      ASSERT_EQ(open.xyz.row(i), closed.xyz.row(i)) << "base point " << i;
    }
}

// MuJoCo's own model of the linkage, for the checks below
struct MuJoCo2f85 {
  explicit MuJoCo2f85(const fs::path& xml) {
    char error[1024] = {0};
    m = mj_loadXML(xml.string().c_str(), nullptr, error, sizeof(error));
    if (m) d = mj_makeData(m);
    message = error;
  }
  ~MuJoCo2f85() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
  double qpos(const std::string& joint) const { return d->qpos[m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, joint.c_str())]]; }
  int body(const std::string& name) const { return mj_name2id(m, mjOBJ_BODY, name.c_str()); }
  mjModel* m = nullptr;
  mjData* d = nullptr;
  std::string message;
};

TEST_F(Menagerie2f85Test, CouplingsCloseTheFourBarLoop) {
  // each finger's <connect>: the follower's origin (anchor 0 in right_follower) meets a
  // point fixed in the coupler (where it lies at qpos0); the couplings must keep them
  // together at every driver angle: within 0.1 mm over the joint range [0, 0.8] rad
  MuJoCo2f85 mj(dir_ / "2f85.xml");
  ASSERT_TRUE(mj.m) << mj.message;
  auto ws = e().make_workspace();
  const KinematicModel& km = e().model();
  double worst = 0;
  for (int e_id = 0; e_id < mj.m->neq; ++e_id) {
    if (mj.m->eq_type[e_id] != mjEQ_CONNECT) continue;
    const std::string b1 = mj_id2name(mj.m, mjOBJ_BODY, mj.m->eq_obj1id[e_id]);
    const std::string b2 = mj_id2name(mj.m, mjOBJ_BODY, mj.m->eq_obj2id[e_id]);
    const mjtNum* data = mj.m->eq_data + mjNEQDATA * e_id;
    const Eigen::Vector3d anchor1(data[0], data[1], data[2]), anchor2(data[3], data[4], data[5]);
    for (double driver = 0; driver <= 0.8 + 1e-9; driver += 0.05) {
      (void)at_driver(driver, *ws);
      const Eigen::Vector3d p1 = ws->kinematics->T_model_link[km.find_link(b1)] * anchor1;
      const Eigen::Vector3d p2 = ws->kinematics->T_model_link[km.find_link(b2)] * anchor2;
      worst = std::max(worst, (p1 - p2).norm());
      EXPECT_LT((p1 - p2).norm(), 1e-4) << b1 << " to " << b2 << " at driver " << driver;
    }
  }
  EXPECT_GT(worst, 0.0);  // two connects were checked
  std::cout << "[ four-bar ] worst connect gap with the couplings: " << worst * 1e3 << " mm\n";
}

TEST_F(Menagerie2f85Test, CouplingsAgreeWithMuJoCoSimulation) {
  // MuJoCo simulates the equality-constrained linkage (soft constraints, contacts, the
  // spring link's spring): the tendon actuator is commanded, gravity is off, and the
  // state after 6 s is compared with gala's coupled joints for the driver angle MuJoCo
  // reached: joints within 0.01 rad, pad positions within 0.5 mm
  MuJoCo2f85 mj(dir_ / "2f85.xml");
  ASSERT_TRUE(mj.m) << mj.message;
  mj.m->opt.gravity[0] = mj.m->opt.gravity[1] = mj.m->opt.gravity[2] = 0;
  auto ws = e().make_workspace();
  const KinematicModel& km = e().model();
  const int base = mj.body("base");
  const std::vector<std::string> joints = {"right_driver_joint", "right_coupler_joint", "right_spring_link_joint",
                                           "right_follower_joint", "left_coupler_joint",  "left_spring_link_joint",
                                           "left_follower_joint"};
  double worst_joint = 0, worst_pad = 0, driver_full = 0;
  for (double ctrl : {0.0, 50.0, 100.0, 150.0, 200.0, 255.0}) {
    mj.d->ctrl[0] = ctrl;
    for (int step = 0; step < 3000; ++step) mj_step(mj.m, mj.d);
    const double driver = mj.qpos("left_driver_joint");
    driver_full = driver;
    (void)at_driver(driver, *ws);
    const std::vector<double>& q = ws->kinematics->q;
    for (const std::string& j : joints) {
      worst_joint = std::max(worst_joint, std::abs(q[position(j)] - mj.qpos(j)));
      EXPECT_NEAR(q[position(j)], mj.qpos(j), 0.01) << j << " at ctrl " << ctrl << ", driver " << driver;
    }
    // pads in the base frame: MuJoCo's bodies vs gala's links
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R_world_base(mj.d->xmat + 9 * base);
    const Eigen::Vector3d p_world_base(mj.d->xpos + 3 * base);
    const Eigen::Isometry3d T_model_base = ws->kinematics->T_model_link[km.find_link("base")];
    for (const char* pad : {"right_pad", "left_pad"}) {
      const int b = mj.body(pad);
      const Eigen::Vector3d mj_p = R_world_base.transpose() * (Eigen::Vector3d(mj.d->xpos + 3 * b) - p_world_base);
      const Eigen::Vector3d gala_p = T_model_base.inverse() * ws->kinematics->T_model_link[km.find_link(pad)].translation();
      worst_pad = std::max(worst_pad, (mj_p - gala_p).norm());
      EXPECT_LT((mj_p - gala_p).norm(), 5e-4) << pad << " at ctrl " << ctrl;
    }
  }
  // MuJoCo's actuator at full command stops where the pads meet: the spec's closed value
  EXPECT_NEAR(driver_full, closed_driver(), 0.01);
  std::cout << "[ MuJoCo ] worst joint difference " << worst_joint << " rad, worst pad difference " << worst_pad * 1e3
            << " mm, driver at full command " << driver_full << " rad (MuJoCo " << mj_versionString() << ")\n";
}

}  // namespace
}  // namespace gala::embodiment
