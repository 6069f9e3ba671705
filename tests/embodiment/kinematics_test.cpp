// Kinematics and clouds: a hand added from files alone, URDF vs MJCF, the Robotiq
// four-bar, mimic rules, determinism across workspaces, FPS mode and buried-point culling.
#include "embodiment/embodiment.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <set>

#include <fmt/format.h>

#include "core/parallel.h"
#include "core/rng.h"
#include "embodiment/mesh_io.h"
#include "embodiment/mesh_repair.h"
#include "test_util.h"

namespace gala::embodiment {
namespace {

using testing::Posed;
using testing::shipped;
using testing::TempDir;

// unit cube corners and outward triangles (counter-clockwise from outside)
const double kCube[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                            {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
const int kCubeFaces[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                               {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};

std::string cube_obj(double half, bool with_degenerate) {
  std::string s = "# cube\n";
  for (const auto& v : kCube) s += fmt::format("v {} {} {}\n", half * v[0], half * v[1], half * v[2]);
  for (const auto& f : kCubeFaces) s += fmt::format("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
  if (with_degenerate) s += "f 1 2 1\n";
  return s;
}

std::string cube_stl(const Eigen::Vector3d& half) {
  std::string s = "solid palm\n";
  for (const auto& f : kCubeFaces) {
    s += "  facet normal 0 0 0\n    outer loop\n";
    for (int k = 0; k < 3; ++k) {
      const auto& v = kCube[f[k]];
      s += fmt::format("      vertex {} {} {}\n", half.x() * v[0], half.y() * v[1], half.z() * v[2]);
    }
    s += "    endloop\n  endfacet\n";
  }
  return s + "endsolid palm\n";
}

// binary STL (MuJoCo 2.2 reads only binary STL)
std::string cube_stl_binary(const Eigen::Vector3d& half) {
  std::string s(80, ' ');
  const uint32_t n = 12;
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (const auto& f : kCubeFaces) {
    float rec[12] = {0, 0, 0};
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) rec[3 + 3 * k + c] = float(half[c] * kCube[f[k]][c]);
    s.append(reinterpret_cast<const char*>(rec), sizeof(rec));
    s.append(2, '\0');
  }
  return s;
}

// palm (STL), finger on j1 (OBJ, scaled), finger2 mimics j1 by tag, finger3 by spec coupling
constexpr const char* kHandUrdf = R"(<?xml version="1.0"?>
<robot name="filehand">
  <link name="wrist"/>
  <link name="palm"><visual><geometry><mesh filename="package://filehand/meshes/palm.stl"/></geometry></visual></link>
  <link name="finger">
    <visual><origin xyz="0.02 0 0"/><geometry><mesh filename="meshes/cube.obj" scale="2 1 1"/></geometry></visual>
  </link>
  <link name="finger2"><visual><origin xyz="0.015 0 0"/><geometry><box size="0.03 0.01 0.01"/></geometry></visual></link>
  <link name="finger3"><visual><geometry><sphere radius="0.006"/></geometry></visual></link>
  <joint name="mount" type="fixed"><parent link="wrist"/><child link="palm"/><origin xyz="0.04 0 0"/></joint>
  <joint name="j1" type="revolute">
    <parent link="palm"/><child link="finger"/><origin xyz="0.04 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="palm"/><child link="finger2"/><origin xyz="0.04 0.025 0"/><axis xyz="0 -1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j1" multiplier="-0.5" offset="0.1"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="palm"/><child link="finger3"/><origin xyz="0 -0.03 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.1" upper="0.1" effort="1" velocity="1"/>
  </joint>
</robot>
)";

constexpr const char* kHandSpec = R"(# written by kinematics_test
name: filehand
kind: dexterous_hand
model: ../urdf/hand.urdf
mesh_search_path: [..]
points: 600
sides:
  right:
    root_link: wrist
    frame: {xyz: [0, 0, 0.01], x_axis: [1, 0, 0], z_axis: [0, 0, 1]}
    links: [palm, finger, finger2, finger3]
joint_map:
  - {source: flex_deg, joint: j1, scale: 0.017453292519943295}
couplings:
  - {joint: j3, follows: j1, multiplier: 0.02, offset: -0.01}
finger_joints: [j1]
)";

struct FileHand {
  TempDir dir{"filehand"};
  std::shared_ptr<const Embodiment> e;
  FileHand() {
    dir.write("urdf/hand.urdf", kHandUrdf);
    dir.write("urdf/meshes/cube.obj", cube_obj(0.01, /*with_degenerate=*/true));
    dir.write("filehand/meshes/palm.stl", cube_stl({0.04, 0.03, 0.01}));
    dir.write("spec/embodiment.yaml", kHandSpec);
    auto loaded = Embodiment::load(dir.path() / "spec");
    EXPECT_TRUE(loaded.is_ok()) << loaded.status().to_string();
    if (loaded.is_ok()) e = *loaded;
  }
};

// |p| inside the axis-aligned box of half sizes h (with tolerance) and on its surface
void expect_on_box(const Eigen::Vector3d& p, const Eigen::Vector3d& h, double tol = 1e-5) {
  const Eigen::Vector3d r = p.cwiseAbs().cwiseQuotient(h);
  EXPECT_LE(r.maxCoeff(), 1 + tol / h.minCoeff()) << p.transpose();
  EXPECT_NEAR(r.maxCoeff(), 1.0, tol / h.minCoeff()) << p.transpose();
}

TEST(KinematicsTest, NewEmbodimentFromFilesAlone) {
  FileHand h;
  ASSERT_TRUE(h.e);
  const Embodiment& e = *h.e;
  EXPECT_EQ(e.num_points(), 600);
  EXPECT_EQ(e.cloud(Side::kRight).num_parts(), 4);
  // the degenerate OBJ face was dropped at load: the finger's area is that of a 4×2×2 cm box
  const LinkInfo& finger = e.model().link(e.model().find_link("finger"));
  EXPECT_NEAR(finger.surface.area(), 2 * (0.04 * 0.02 * 2 + 0.02 * 0.02), 1e-9);
  EXPECT_TRUE(finger.closed);

  auto binding = e.bind({"t", "flex_deg"});
  ASSERT_TRUE(binding.is_ok()) << binding.status().to_string();
  std::vector<double> q(e.model().num_positions());
  binding->apply(std::vector<double>{0.0, 90.0}, q);
  const double a = M_PI / 2;
  EXPECT_NEAR(q[e.model().find_position("j1")], a, 1e-12);
  const Posed p = testing::pose(e, Side::kRight, q);

  // common frame = wrist frame shifted up 1 cm; palm origin at x = 4 cm, finger joint at 8 cm
  const Eigen::Vector3d palm_o(0.04, 0, -0.01), j1_o(0.08, 0, -0.01);
  const Eigen::Matrix3d R1 = Eigen::AngleAxisd(a, -Eigen::Vector3d::UnitY()).toRotationMatrix();
  const double a2 = -0.5 * a + 0.1;  // mimic tag
  const Eigen::Matrix3d R2 = Eigen::AngleAxisd(a2, -Eigen::Vector3d::UnitY()).toRotationMatrix();
  const double d3 = 0.02 * a - 0.01;  // spec coupling on a prismatic joint
  int counts[4] = {0, 0, 0, 0};
  for (int i = 0; i < p.xyz.rows(); ++i) {
    const Eigen::Vector3d x = p.xyz.row(i).cast<double>().transpose();
    ++counts[p.parts[i]];
    switch (p.parts[i]) {
      case 0:
        expect_on_box(x - palm_o, {0.04, 0.03, 0.01});
        break;
      case 1:
        expect_on_box(R1.transpose() * (x - j1_o) - Eigen::Vector3d(0.02, 0, 0), {0.02, 0.01, 0.01});
        break;
      case 2:
        expect_on_box(R2.transpose() * (x - Eigen::Vector3d(0.08, 0.025, -0.01)) - Eigen::Vector3d(0.015, 0, 0),
                      {0.015, 0.005, 0.005});
        break;
      case 3:
        EXPECT_NEAR((x - Eigen::Vector3d(0.04, -0.03, -0.01 + d3)).norm(), 0.006, 2e-4);
        break;
    }
  }
  // allocation by area, exact total
  EXPECT_EQ(counts[0] + counts[1] + counts[2] + counts[3], 600);
  EXPECT_GT(counts[0], counts[1]);
  EXPECT_GT(counts[1], counts[2]);
  // the rotated finger points up (+z) from its joint
  const Eigen::Vector3d c = testing::part_centroid(e, Side::kRight, p, "finger");
  EXPECT_NEAR(c.x(), 0.08, 1e-3);
  EXPECT_NEAR(c.z(), 0.01, 1e-3);
}

TEST(KinematicsTest, MimicFollowsMultiplierAndOffset) {
  FileHand h;
  ASSERT_TRUE(h.e);
  auto ws = h.e->model().make_workspace();
  std::vector<double> q(h.e->model().num_positions(), 0.0);
  q[h.e->model().find_position("j1")] = 0.8;
  q[h.e->model().find_position("j2")] = 123.0;  // ignored: recomputed from j1
  h.e->model().forward(q, *ws);
  EXPECT_DOUBLE_EQ(ws->q[h.e->model().find_position("j2")], -0.5 * 0.8 + 0.1);
  EXPECT_DOUBLE_EQ(ws->q[h.e->model().find_position("j3")], 0.02 * 0.8 - 0.01);

  auto f = Embodiment::load(shipped("fourier_hand_right"));
  ASSERT_TRUE(f.is_ok()) << f.status().to_string();
  const KinematicModel& m = (*f)->model();
  EXPECT_EQ(m.num_positions(), 11);
  int mimic = 0;
  for (int i = 0; i < m.num_positions(); ++i) mimic += m.position_joint(i).mimic_of >= 0;
  EXPECT_EQ(mimic, 5);
  auto fws = m.make_workspace();
  auto fq = testing::set_joints(**f, (*f)->neutral(),
                                {{"R_index_proximal_joint", -1.0}, {"R_thumb_proximal_pitch_joint", -0.5}});
  m.forward(fq, *fws);
  EXPECT_DOUBLE_EQ(fws->q[m.find_position("R_index_intermediate_joint")], -0.975);
  EXPECT_DOUBLE_EQ(fws->q[m.find_position("R_thumb_distal_joint")], -0.53);
}

// forward() multiplies each joint's constant factors out at load (R0, R0·K, R0·K²); this
// checks every link pose against the URDF definition composed directly: T_parent_joint,
// then the rotation about the (oblique, unit) axis or the slide along it.
TEST(KinematicsTest, ForwardEqualsTheJointChainComposedDirectly) {
  const std::string xml = R"(<robot name="chain">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="e"/><link name="f"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0.01 -0.02 0.03" rpy="0.3 -0.2 1.1"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0.05 0 0" rpy="0 0.4 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.1" upper="0.1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="fixed"><parent link="b"/><child link="c"/>
    <origin xyz="0 0.02 -0.01" rpy="-0.7 0.1 0.2"/></joint>
  <joint name="j4" type="continuous"><parent link="c"/><child link="d"/>
    <origin xyz="0.004 0.003 0.02" rpy="0 0 -0.9"/><axis xyz="0 0.6 -0.8"/></joint>
  <joint name="j5" type="revolute"><parent link="base"/><child link="e"/>
    <origin xyz="-0.03 0 0" rpy="1.5 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j6" type="revolute"><parent link="e"/><child link="f"/>
    <origin xyz="0 0.04 0" rpy="0 0 0.25"/><axis xyz="0 0 1"/><mimic joint="j1" multiplier="-0.5" offset="0.1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>)";
  TempDir dir("fk_chain");
  auto m = parse_urdf(xml, dir.path(), "chain.urdf");
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  const KinematicModel& model = **m;
  auto ws = model.make_workspace();
  Rng rng(3, "fk-chain", -1, 0, Purpose::kSynthetic);
  double worst_t = 0, worst_R = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> q(size_t(model.num_positions()));
    for (size_t i = 0; i < q.size(); ++i)
      q[i] = rng.uniform(-3.0, 3.0) * (model.position_joint(int(i)).type == JointType::kPrismatic ? 0.03 : 1.0);
    model.forward(q, *ws);
    std::vector<Eigen::Isometry3d> T(size_t(model.num_links()), Eigen::Isometry3d::Identity());
    for (const JointInfo& j : model.joints()) {
      Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
      if (j.type == JointType::kPrismatic)
        motion.translate(ws->q[size_t(j.position)] * j.axis);
      else if (j.type != JointType::kFixed)
        motion.rotate(Eigen::AngleAxisd(ws->q[size_t(j.position)], j.axis));
      T[size_t(j.child_link)] = T[size_t(j.parent_link)] * j.T_parent_joint * motion;
    }
    for (int l = 0; l < model.num_links(); ++l) {
      const Eigen::Isometry3d& got = ws->T_model_link[size_t(l)];
      worst_t = std::max(worst_t, (got.translation() - T[size_t(l)].translation()).norm());
      worst_R = std::max(worst_R, (got.linear() - T[size_t(l)].linear()).cwiseAbs().maxCoeff());
      const double ortho =
          (got.linear().transpose() * got.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      ASSERT_LT(ortho, 1e-13) << model.link(l).name;
      ASSERT_EQ(got.matrix().row(3), Eigen::RowVector4d(0, 0, 0, 1)) << model.link(l).name;
    }
    EXPECT_DOUBLE_EQ(ws->q[size_t(model.find_position("j6"))], -0.5 * q[size_t(model.find_position("j1"))] + 0.1);
  }
  EXPECT_LT(worst_t, 1e-12);  // metres
  EXPECT_LT(worst_R, 1e-12);
}

TEST(KinematicsTest, UrdfAndMjcfAgree) {
  auto urdf = load_urdf(shipped("xhand_right") / "model.urdf");
  auto mjcf = load_mjcf(shipped("xhand_right") / "model.xml");
  ASSERT_TRUE(urdf.is_ok()) << urdf.status().to_string();
  ASSERT_TRUE(mjcf.is_ok()) << mjcf.status().to_string();
  const KinematicModel& u = **urdf;
  const KinematicModel& m = **mjcf;
  ASSERT_EQ(u.num_positions(), 12);
  ASSERT_EQ(m.num_positions(), 12);
  ASSERT_EQ(u.num_links(), m.num_links());
  auto wu = u.make_workspace();
  auto wm = m.make_workspace();
  Rng rng(7, "urdf-mjcf", -1, 1, Purpose::kSynthetic);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<double> qu(12), qm(12);
    for (int i = 0; i < 12; ++i) {
      const JointInfo& j = u.position_joint(i);
      qu[i] = rng.uniform(j.lower, j.upper);
      const int k = m.find_position(j.name);
      ASSERT_GE(k, 0) << j.name;
      EXPECT_DOUBLE_EQ(m.position_joint(k).lower, j.lower);
      qm[k] = qu[i];
    }
    u.forward(qu, *wu);
    m.forward(qm, *wm);
    for (int l = 0; l < u.num_links(); ++l) {
      const int k = m.find_link(u.link(l).name);
      ASSERT_GE(k, 0) << u.link(l).name;
      const Eigen::Isometry3d& A = wu->T_model_link[l];
      const Eigen::Isometry3d& B = wm->T_model_link[k];
      EXPECT_LT((A.translation() - B.translation()).norm(), 1e-6) << u.link(l).name;
      EXPECT_LT((A.linear() - B.linear()).norm(), 1e-6) << u.link(l).name;
      // geometry in the link frame matches too
      EXPECT_NEAR(u.link(l).surface.area(), m.link(k).surface.area(), 1e-9) << u.link(l).name;
    }
  }
  // the clouds of both models (same name, so the same samples) agree point by point
  auto spec = load_spec(shipped("xhand_right"));
  ASSERT_TRUE(spec.is_ok());
  const SideSpec& side = spec->side(Side::kRight);
  auto cu = EndEffectorCloud::build(u, side, Side::kRight, "xhand_right", 0, 1024);
  auto cm = EndEffectorCloud::build(m, side, Side::kRight, "xhand_right", 0, 1024);
  ASSERT_TRUE(cu.is_ok() && cm.is_ok());
  geometry::Points3f pu(1024, 3), pm(1024, 3);
  EndEffectorCloud::Scratch su, sm;
  (*cu)->pose(*wu, su, pu.data(), nullptr);
  (*cm)->pose(*wm, sm, pm.data(), nullptr);
  EXPECT_LT((pu - pm).cwiseAbs().maxCoeff(), 1e-6);
  // and the spec loads on the MJCF twin unchanged
  auto twin = Embodiment::load(shipped("xhand_right_mjcf"));
  EXPECT_TRUE(twin.is_ok()) << twin.status().to_string();
}

TEST(KinematicsTest, RobotiqPadsCloseMonotonically) {
  auto e = Embodiment::load(shipped("robotiq_2f85"));
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  const Embodiment& g = **e;
  double last = 1e9;
  std::vector<double> q = g.neutral();
  for (int k = 0; k <= 20; ++k) {
    const double s = k / 20.0;
    ASSERT_TRUE(g.apply_gripper(s, q).is_ok());
    EXPECT_TRUE(g.check_limits(q).is_ok()) << s;
    const Posed p = testing::pose(g, Side::kRight, q);
    const Eigen::Vector3d l = testing::part_centroid(g, Side::kRight, p, "left_inner_finger_pad");
    const Eigen::Vector3d r = testing::part_centroid(g, Side::kRight, p, "right_inner_finger_pad");
    const double d = (l - r).norm();
    EXPECT_LT(d, last) << "gripper position " << s;
    last = d;
    if (k == 0) {
      EXPECT_NEAR(d, 0.085 + 0.00635, 1e-3);  // 85 mm stroke between pad faces
    }
    // pads stay parallel and mirrored across the closing axis (link frames, exact)
    auto ws = g.make_workspace();
    g.forward(q, *ws);
    const Eigen::Isometry3d Tl = g.T_common_link(Side::kRight, *ws, g.model().find_link("left_inner_finger_pad"));
    const Eigen::Isometry3d Tr = g.T_common_link(Side::kRight, *ws, g.model().find_link("right_inner_finger_pad"));
    EXPECT_NEAR(Tl.translation().x(), Tr.translation().x(), 1e-9);
    EXPECT_NEAR(Tl.translation().y(), -Tr.translation().y(), 1e-9);
    EXPECT_LT((Tl.linear() - Eigen::Matrix3d(g.cloud(Side::kRight).T_root_common().linear().transpose())).norm(), 1e-9);
  }
  EXPECT_NEAR(last, 0.00635, 1e-3);  // closed: pad faces meet
  // mimic: every four-bar joint follows finger_joint
  auto ws = g.make_workspace();
  g.forward(q, *ws);
  const KinematicModel& m = g.model();
  EXPECT_DOUBLE_EQ(ws->kinematics->q[m.find_position("left_inner_finger_joint")], -0.81);
  EXPECT_DOUBLE_EQ(ws->kinematics->q[m.find_position("right_inner_knuckle_joint")], 0.81);
  // DROID wrist pose: flange ∘ flange_to_root ∘ frame
  EXPECT_NEAR(g.T_flange_common(Side::kRight).translation().z(), 0.011, 1e-12);
}

TEST(KinematicsTest, DeterministicAndParallelIdentical) {
  auto a = Embodiment::load(shipped("xhand_left"));
  auto b = Embodiment::load(shipped("xhand_left"));
  ASSERT_TRUE(a.is_ok() && b.is_ok());
  const auto& pa = (*a)->cloud(Side::kLeft).link_points();
  const auto& pb = (*b)->cloud(Side::kLeft).link_points();
  ASSERT_EQ(pa.size(), pb.size());
  EXPECT_EQ(std::memcmp(pa.data(), pb.data(), sizeof(float) * pa.size()), 0);
  // another seed, other samples (same allocation)
  auto spec = load_spec(shipped("xhand_left"));
  ASSERT_TRUE(spec.is_ok());
  spec->seed = 1;
  auto c = Embodiment::from_spec(*spec);
  ASSERT_TRUE(c.is_ok());
  EXPECT_NE(std::memcmp(pa.data(), (*c)->cloud(Side::kLeft).link_points().data(), sizeof(float) * pa.size()), 0);
  EXPECT_EQ((*a)->cloud(Side::kLeft).allocation(), (*c)->cloud(Side::kLeft).allocation());

  const Embodiment& e = **a;
  const int frames = 64, n = e.num_points(), np = e.model().num_positions();
  std::vector<double> qs(frames * np);
  Rng rng(3, "frames", -1, 0, Purpose::kSynthetic);
  for (int f = 0; f < frames; ++f)
    for (int i = 0; i < np; ++i) {
      const JointInfo& j = e.model().position_joint(i);
      qs[f * np + i] = rng.uniform(j.lower, j.upper);
    }
  std::vector<float> seq(frames * n * 3), par(frames * n * 3);
  auto ws = e.make_workspace();
  for (int f = 0; f < frames; ++f)
    ASSERT_TRUE(
        e.compute_cloud({qs.data() + f * np, size_t(np)}, Side::kLeft, *ws, {seq.data() + f * n * 3, size_t(n) * 3}, {})
            .is_ok());
  parallel_for(
      frames,
      [&](int64_t begin, int64_t end) {
        auto w = e.make_workspace();
        for (int64_t f = begin; f < end; ++f)
          (void)e.compute_cloud({qs.data() + f * np, size_t(np)}, Side::kLeft, *w,
                                {par.data() + f * n * 3, size_t(n) * 3}, {});
      },
      2, 4);
  EXPECT_EQ(std::memcmp(seq.data(), par.data(), sizeof(float) * seq.size()), 0);
  // temporal correspondence: part ids are the same every frame
  const Posed p0 = testing::pose(e, Side::kLeft, e.neutral());
  EXPECT_EQ(p0.parts, e.cloud(Side::kLeft).part_ids());
}

TEST(KinematicsTest, CloudBuffersMustHoldTheCloud) {
  auto e = Embodiment::load(shipped("xhand_left"));
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  const int n = (*e)->num_points();
  auto ws = (*e)->make_workspace();
  std::vector<float> xyz(size_t(n) * 3 - 3);  // one point short
  std::vector<uint8_t> parts(static_cast<size_t>(n), uint8_t{0});
  const Status short_xyz = (*e)->compute_cloud((*e)->neutral(), Side::kLeft, *ws, xyz, parts);
  EXPECT_EQ(short_xyz.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(short_xyz.message().find("the left cloud has " + std::to_string(n) + " points"), std::string::npos)
      << short_xyz.to_string();
  xyz.resize(size_t(n) * 3);
  parts.resize(size_t(n) + 1);
  EXPECT_FALSE((*e)->compute_cloud((*e)->neutral(), Side::kLeft, *ws, xyz, parts).is_ok());
  EXPECT_TRUE((*e)->compute_cloud((*e)->neutral(), Side::kLeft, *ws, xyz, {}).is_ok());
  // the embodiment has no right side
  EXPECT_FALSE((*e)->compute_cloud((*e)->neutral(), Side::kRight, *ws, xyz, {}).is_ok());
}

TEST(KinematicsTest, FarthestPointModeKeepsExactCount) {
  LoadOptions opt;
  opt.cloud.mode = CloudMode::kFarthestPoint;
  opt.points = 256;
  auto e = Embodiment::load(shipped("xhand_right"), opt);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  const Posed a = testing::pose(**e, Side::kRight, (*e)->neutral());
  const Posed b = testing::pose(**e, Side::kRight, (*e)->neutral());
  EXPECT_EQ(a.xyz.rows(), 256);
  EXPECT_TRUE(a.xyz == b.xyz);
  // farthest-point spacing beats the sample-once cloud's closest pair
  auto once = Embodiment::load(shipped("xhand_right"), LoadOptions{.points = 256});
  ASSERT_TRUE(once.is_ok());
  const Posed c = testing::pose(**once, Side::kRight, (*once)->neutral());
  auto min_gap = [](const geometry::Points3f& x) {
    float best = 1e9f;
    for (int i = 0; i < x.rows(); ++i)
      for (int k = i + 1; k < x.rows(); ++k) best = std::min(best, (x.row(i) - x.row(k)).norm());
    return best;
  };
  EXPECT_GT(min_gap(a.xyz), min_gap(c.xyz));
  std::set<uint8_t> parts(a.parts.begin(), a.parts.end());
  EXPECT_GT(parts.size(), 10u);
}

TEST(KinematicsTest, BuriedPointsCulledAndRefilled) {
  // the fingertip spheres sit half inside the distal boxes
  auto count_buried = [](const Embodiment& e) {
    const Posed p = testing::pose(e, Side::kRight, e.neutral());
    const auto& names = e.cloud(Side::kRight).part_names();
    const int tip = int(std::find(names.begin(), names.end(), "right_hand_mid_tip") - names.begin());
    auto ws = e.make_workspace();
    e.forward(e.neutral(), *ws);
    const Eigen::Isometry3d T_link_common =
        e.T_common_link(Side::kRight, *ws, e.model().find_link("right_hand_mid_link2")).inverse();
    int inside = 0, n = 0;
    for (int i = 0; i < p.xyz.rows(); ++i) {
      if (p.parts[i] != tip) continue;
      ++n;
      const Eigen::Vector3d x = T_link_common * p.xyz.row(i).cast<double>().transpose();
      if (std::abs(x.x() - 0.016) < 0.016 - 1e-5 && std::abs(x.y()) < 0.0075 - 1e-5 && std::abs(x.z()) < 0.007 - 1e-5)
        ++inside;
    }
    EXPECT_GT(n, 0);
    return inside;
  };
  auto plain = Embodiment::load(shipped("xhand_right"));
  LoadOptions opt;
  opt.cloud.cull_buried = true;
  opt.cloud.cull_reserve = 2;
  auto culled = Embodiment::load(shipped("xhand_right"), opt);
  ASSERT_TRUE(plain.is_ok() && culled.is_ok()) << culled.status().to_string();
  EXPECT_GT(count_buried(**plain), 0);
  EXPECT_EQ(count_buried(**culled), 0);
  EXPECT_EQ((*culled)->num_points(), 1024);
}

TEST(KinematicsTest, MjcfMeshAndPrimitiveGeoms) {
  // a mesh geom (MuJoCo re-centres mesh vertices; the geom pose must undo that), a
  // capsule and a cylinder on a hinge and a slide joint
  TempDir dir("mjcf_mesh");
  dir.write("meshes/block.stl", cube_stl_binary({0.03, 0.02, 0.01}));
  const auto path = dir.write("hand.xml", R"(<mujoco model="m">
  <compiler angle="radian" meshdir="meshes" autolimits="true"/>
  <asset><mesh name="block" file="block.stl"/></asset>
  <worldbody>
    <body name="base" pos="0.1 0 0">
      <geom type="mesh" mesh="block" pos="0.05 0 0"/>
      <body name="arm" pos="0.1 0 0">
        <joint name="hinge" type="hinge" axis="0 0 1" range="-1 1"/>
        <geom type="capsule" size="0.01 0.02" pos="0.03 0 0" euler="0 1.5707963267948966 0"/>
        <body name="slider" pos="0.06 0 0">
          <joint name="slide" type="slide" axis="1 0 0" range="0 0.05"/>
          <geom type="cylinder" size="0.01 0.005"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
)");
  auto loaded = load_mjcf(path);
  ASSERT_TRUE(loaded.is_ok()) << loaded.status().to_string();
  const KinematicModel& m = **loaded;
  ASSERT_EQ(m.num_links(), 3);
  ASSERT_EQ(m.num_positions(), 2);
  EXPECT_EQ(m.position_joint(1).type, JointType::kPrismatic);
  const geometry::TriangleMesh& block = m.link(m.find_link("base")).surface;
  EXPECT_NEAR(block.area(), 2 * (0.06 * 0.04 + 0.06 * 0.02 + 0.04 * 0.02), 1e-9);
  EXPECT_TRUE(m.link(m.find_link("base")).closed);  // CGAL merged the STL's per-facet vertices
  const Eigen::Vector3d lo = block.vertices.colwise().minCoeff(), hi = block.vertices.colwise().maxCoeff();
  EXPECT_LT((lo - Eigen::Vector3d(0.02, -0.02, -0.01)).norm(), 1e-6);
  EXPECT_LT((hi - Eigen::Vector3d(0.08, 0.02, 0.01)).norm(), 1e-6);
  const double r = 0.01;
  EXPECT_NEAR(m.link(m.find_link("arm")).surface.area(), 4 * M_PI * r * r + 2 * M_PI * r * 0.04, 2e-5);
  EXPECT_NEAR(m.link(m.find_link("slider")).surface.area(), 2 * M_PI * r * r + 2 * M_PI * r * 0.01, 2e-5);
  auto ws = m.make_workspace();
  m.forward(std::vector<double>{M_PI / 2, 0.03}, *ws);
  // slider: base (0.1) + arm (0.1) + rotate 90° about z, then 0.06 + 0.03 along the new x (= y)
  EXPECT_LT((ws->T_model_link[m.find_link("slider")].translation() - Eigen::Vector3d(0.2, 0.09, 0)).norm(), 1e-9);
}

TEST(KinematicsTest, MjcfJointEqualityBecomesMimic) {
  TempDir dir("mjcf_eq");
  const auto path = dir.write("m.xml", R"(<mujoco model="eq">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="base">
      <geom type="box" size="0.01 0.01 0.01"/>
      <body name="a" pos="0.02 0 0"><joint name="ja" axis="0 0 1" range="-1 1"/><geom type="sphere" size="0.005"/></body>
      <body name="b" pos="-0.02 0 0"><joint name="jb" axis="0 0 1" range="-1 1"/><geom type="sphere" size="0.005"/></body>
    </body>
  </worldbody>
  <equality><joint joint1="jb" joint2="ja" polycoef="0.1 -0.5 0 0 0"/></equality>
</mujoco>
)");
  auto loaded = load_mjcf(path);
  ASSERT_TRUE(loaded.is_ok()) << loaded.status().to_string();
  const KinematicModel& m = **loaded;
  EXPECT_EQ(m.position_joint(m.find_position("jb")).mimic_of, m.find_position("ja"));
  auto ws = m.make_workspace();
  std::vector<double> q(2, 0.0);
  q[m.find_position("ja")] = 0.6;
  m.forward(q, *ws);
  EXPECT_DOUBLE_EQ(ws->q[m.find_position("jb")], 0.1 - 0.5 * 0.6);
  // ball and free joints have no position: held at the model's pose (qpos0), so x stays
  // where the model puts it and y turns only by its hinge; y's parent is still x
  const auto ball = dir.write("ball.xml", R"(<mujoco><compiler angle="radian"/><worldbody>
    <body name="x" pos="0.1 0 0"><freejoint name="fj"/><geom type="sphere" size="0.01"/>
      <body name="y" pos="0 0.2 0"><joint name="h" axis="0 0 1"/><joint name="bj" type="ball"/>
        <geom type="sphere" size="0.01"/>
        <body name="z" pos="0.3 0 0"><geom type="sphere" size="0.01"/></body></body></body></worldbody></mujoco>)");
  auto held = load_mjcf(ball);
  ASSERT_TRUE(held.is_ok()) << held.status().to_string();
  const KinematicModel& h = **held;
  ASSERT_EQ(h.num_positions(), 1);
  EXPECT_EQ(h.position_joint(0).name, "h");
  EXPECT_EQ(h.find_joint("bj"), -1);
  EXPECT_EQ(h.find_joint("fj"), -1);
  EXPECT_EQ(h.parent_link(h.find_link("y")), h.find_link("x"));
  EXPECT_EQ(h.parent_link(h.find_link("z")), h.find_link("y"));
  EXPECT_EQ(h.parent_link(h.find_link("x")), -1);
  auto hws = h.make_workspace();
  const std::vector<double> turn = {M_PI / 2};
  h.forward(turn, *hws);
  EXPECT_LT((hws->T_model_link[h.find_link("y")].translation() - Eigen::Vector3d(0.1, 0.2, 0)).norm(), 1e-12);
  EXPECT_LT((hws->T_model_link[h.find_link("z")].translation() - Eigen::Vector3d(0.1, 0.5, 0)).norm(), 1e-12);
}

TEST(KinematicsTest, PlyMeshLoads) {
  TempDir dir("ply");
  std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 12\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : kCube) ply += fmt::format("{} {} {}\n", 0.5 * v[0], 0.5 * v[1], 0.5 * v[2]);
  for (const auto& f : kCubeFaces) ply += fmt::format("3 {} {} {}\n", f[0], f[1], f[2]);
  const auto path = dir.write("cube.ply", ply);
  auto mesh = load_mesh_file(path);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  EXPECT_NEAR(mesh->area(), 6.0, 1e-6);
  auto bad = load_mesh_file(dir.write("bad.stl", "solid x\nnonsense\n"));
  EXPECT_FALSE(bad.is_ok());
  EXPECT_THAT(bad.status().to_string(), ::testing::HasSubstr("bad.stl"));
}

TEST(MeshRepairTest, DegenerateAndFlippedFacesRepaired) {
  geometry::TriangleMesh m;
  m.vertices.resize(8, 3);
  for (int v = 0; v < 8; ++v) m.vertices.row(v) << kCube[v][0], kCube[v][1], kCube[v][2];
  m.faces.resize(13, 3);
  for (int f = 0; f < 12; ++f) m.faces.row(f) << kCubeFaces[f][0], kCubeFaces[f][1], kCubeFaces[f][2];
  m.faces.row(3) << kCubeFaces[3][0], kCubeFaces[3][2], kCubeFaces[3][1];  // flipped
  m.faces.row(12) << 0, 1, 1;                                              // degenerate
  MeshRepairReport r;
  auto fixed = repair_mesh(m, &r);
  ASSERT_TRUE(fixed.is_ok()) << fixed.status().to_string();
  EXPECT_EQ(r.degenerate_faces_removed, 1);
  EXPECT_TRUE(r.orientation_fixed);
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.outward);
  EXPECT_EQ(fixed->num_faces(), 12);
  EXPECT_NEAR(fixed->area(), 24.0, 1e-12);
  // an open surface is reported as such
  geometry::TriangleMesh open = m;
  open.faces.conservativeResize(11, 3);
  open.faces.row(3) << kCubeFaces[3][0], kCubeFaces[3][1], kCubeFaces[3][2];
  open.faces.conservativeResize(10, 3);
  ASSERT_TRUE(repair_mesh(open, &r).is_ok());
  EXPECT_FALSE(r.closed);
}

}  // namespace
}  // namespace gala::embodiment
