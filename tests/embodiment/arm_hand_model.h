// A small arm-mounted hand written by the tests (tests/embodiment/arm_hand_test.cpp,
// tests/embodiment/mjcf3_test.cpp, tests/io/arm_hand_log_test.cpp): an arm of three
// revolute joints with box links (and one arm link whose mesh file does not exist), a
// fixed mount to the palm (the hand's root link), two fingers, and a leg branch off the
// base with a missing mesh, as URDF and as its MJCF twin; plus the forward kinematics of
// the arm computed independently of gala, from the numbers below.
#pragma once

#include <Eigen/Geometry>

#include <filesystem>
#include <fstream>
#include <string>

namespace gala::test_support {

/// finger2's geometry: a box, or a mesh file that does not exist.
enum class Finger2 { kBox, kMissingMesh };

inline std::string arm_hand_urdf(Finger2 finger2 = Finger2::kBox) {
  const std::string f2 = finger2 == Finger2::kBox
                             ? R"(<geometry><box size="0.04 0.015 0.015"/></geometry><origin xyz="0.02 0 0"/>)"
                             : R"(<geometry><mesh filename="meshes/finger2_missing.obj"/></geometry>)";
  return R"(<?xml version="1.0"?>
<robot name="toy_arm_hand">
  <link name="base"><visual><geometry><box size="0.1 0.1 0.05"/></geometry></visual></link>
  <joint name="a1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="link1"><visual><origin xyz="0 0 0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></visual></link>
  <joint name="a2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3" rpy="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <link name="link2"><visual><origin xyz="0.125 0 0"/><geometry><box size="0.25 0.04 0.04"/></geometry></visual></link>
  <joint name="a3" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0.25 0 0" rpy="0 0.2 -0.1"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="link3"><visual><geometry><mesh filename="meshes/arm_cover_missing.obj"/></geometry></visual></link>
  <joint name="mount" type="fixed"><parent link="link3"/><child link="palm"/>
    <origin xyz="0.05 0 0" rpy="0.1 -0.2 0.3"/></joint>
  <link name="palm"><visual><origin xyz="0.02 0 0"/><geometry><box size="0.04 0.08 0.02"/></geometry></visual></link>
  <joint name="f1" type="revolute"><parent link="palm"/><child link="finger1"/>
    <origin xyz="0.04 0.02 0"/><axis xyz="0 1 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
  <link name="finger1"><visual><origin xyz="0.02 0 0"/><geometry><box size="0.04 0.015 0.015"/></geometry></visual></link>
  <joint name="f2" type="revolute"><parent link="palm"/><child link="finger2"/>
    <origin xyz="0.04 -0.02 0"/><axis xyz="0 1 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
  <link name="finger2"><visual>)" +
         f2 + R"(</visual></link>
  <joint name="f2_tip" type="fixed"><parent link="finger2"/><child link="finger2_tip"/><origin xyz="0.04 0 0"/></joint>
  <link name="finger2_tip"/>
  <joint name="leg" type="revolute"><parent link="base"/><child link="leg_link"/>
    <origin xyz="0 0 -0.05"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="leg_link"><visual><geometry><mesh filename="meshes/leg_missing.stl"/></geometry></visual></link>
</robot>
)";
}

/// The same robot as MJCF (MuJoCo 3): bodies for links, the fixed joints welded bodies
/// (the palm on link3, finger2_tip on finger2), URDF origins as body pos and euler with
/// eulerseq="XYZ" (fixed axes: R = Rz Ry Rx, URDF's rpy), box sizes halved; the arm and leg
/// mesh assets name files that do not exist. `f2_follows_leg`: f2 = 0.5 leg by a joint
/// equality (the twin of a URDF <mimic joint="leg" multiplier="0.5"/> on f2).
inline std::string arm_hand_mjcf(bool f2_follows_leg = false) {
  return std::string(R"(<mujoco model="toy_arm_hand">
  <compiler angle="radian" eulerseq="XYZ" meshdir="meshes" autolimits="true"/>
  <asset>
    <mesh name="arm_cover" file="arm_cover_missing.obj"/>
    <mesh name="leg_mesh" file="leg_missing.stl"/>
  </asset>
  <worldbody>
    <body name="base">
      <geom type="box" size="0.05 0.05 0.025"/>
      <body name="link1" pos="0 0 0.1">
        <joint name="a1" axis="0 0 1" range="-3 3"/>
        <geom type="box" size="0.025 0.025 0.15" pos="0 0 0.15"/>
        <body name="link2" pos="0 0 0.3" euler="0.3 0 0">
          <joint name="a2" axis="0 1 0" range="-2 2"/>
          <geom type="box" size="0.125 0.02 0.02" pos="0.125 0 0"/>
          <body name="link3" pos="0.25 0 0" euler="0 0.2 -0.1">
            <joint name="a3" axis="1 0 0" range="-3 3"/>
            <geom type="mesh" mesh="arm_cover"/>
            <body name="palm" pos="0.05 0 0" euler="0.1 -0.2 0.3">
              <geom type="box" size="0.02 0.04 0.01" pos="0.02 0 0"/>
              <body name="finger1" pos="0.04 0.02 0">
                <joint name="f1" axis="0 1 0" range="0 1.5"/>
                <geom type="box" size="0.02 0.0075 0.0075" pos="0.02 0 0"/>
              </body>
              <body name="finger2" pos="0.04 -0.02 0">
                <joint name="f2" axis="0 1 0" range="0 1.5"/>
                <geom type="box" size="0.02 0.0075 0.0075" pos="0.02 0 0"/>
                <body name="finger2_tip" pos="0.04 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="leg_link" pos="0 0 -0.05">
        <joint name="leg" axis="1 0 0" range="-1 1"/>
        <geom type="mesh" mesh="leg_mesh"/>
      </body>
    </body>
  </worldbody>
)") + (f2_follows_leg ? R"(  <equality><joint joint1="f2" joint2="leg" polycoef="0 0.5 0 0 0"/></equality>
)"
                                     : "") +
         "</mujoco>\n";
}

/// The spec's common frame in the palm frame (`frame`) and the palm in the flange frame
/// (`flange_to_root`), as in arm_hand_spec().
inline Eigen::Isometry3d urdf_origin(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = xyz;
  T.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}
inline Eigen::Isometry3d arm_hand_T_root_common() { return urdf_origin({0.01, 0, 0}, {0, 0, 0.2}); }
inline Eigen::Isometry3d arm_hand_T_flange_root() { return urdf_origin({0, 0, 0.02}, {0.1, 0, 0}); }

/// T_base_palm for arm joints a1, a2, a3 (radians), composed from the URDF's numbers.
inline Eigen::Isometry3d arm_hand_T_base_palm(double a1, double a2, double a3) {
  auto joint = [](const Eigen::Vector3d& axis, double q) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(q, axis).toRotationMatrix();
    return T;
  };
  return urdf_origin({0, 0, 0.1}, {0, 0, 0}) * joint(Eigen::Vector3d::UnitZ(), a1) *
         urdf_origin({0, 0, 0.3}, {0.3, 0, 0}) * joint(Eigen::Vector3d::UnitY(), a2) *
         urdf_origin({0.25, 0, 0}, {0, 0.2, -0.1}) * joint(Eigen::Vector3d::UnitX(), a3) *
         urdf_origin({0.05, 0, 0}, {0.1, -0.2, 0.3});
}

/// T_link_base_link7 of the dex-urdf UFactory xArm7 for joint1 … joint7 (radians), from
/// the joint origins of its xarm7.urdf (every axis z), computed independently of gala.
inline Eigen::Isometry3d xarm7_T_base_link7(const double (&q)[7]) {
  struct Origin {
    Eigen::Vector3d xyz, rpy;
  };
  static const Origin joints[7] = {{{0, 0, 0.267}, {0, 0, 0}},          {{0, 0, 0}, {-1.5708, 0, 0}},
                                   {{0, -0.293, 0}, {1.5708, 0, 0}},    {{0.0525, 0, 0}, {1.5708, 0, 0}},
                                   {{0.0775, -0.3425, 0}, {1.5708, 0, 0}}, {{0, 0, 0}, {1.5708, 0, 0}},
                                   {{0.076, 0.097, 0}, {-1.5708, 0, 0}}};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int j = 0; j < 7; ++j)
    T = T * urdf_origin(joints[j].xyz, joints[j].rpy) * Eigen::Isometry3d(Eigen::AngleAxisd(q[j], Eigen::Vector3d::UnitZ()));
  return T;
}

/// The arm-hand spec over `model`; `wrist_pose` is the YAML of the side's wrist_pose
/// block (indented by 4, empty: none).
inline std::string arm_hand_spec(const std::string& name, const std::string& model, const std::string& wrist_pose) {
  return "name: " + name + "\nkind: dexterous_hand\nmodel: " + model + R"(
points: 256
sides:
  right:
    root_link: palm
    links: [palm, finger1, finger2]
    tip_links: [finger2]
    frame: {xyz: [0.01, 0, 0], rpy: [0, 0, 0.2]}
    flange_to_root: {xyz: [0, 0, 0.02], rpy: [0.1, 0, 0]}
)" + wrist_pose;
}

/// Writes robot.urdf and embodiment.yaml into `dir` (arm_hand_spec). Returns the spec's path.
inline std::filesystem::path write_arm_hand(const std::filesystem::path& dir, const std::string& wrist_pose,
                                            Finger2 finger2 = Finger2::kBox, const std::string& name = "toy_arm_hand") {
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "robot.urdf") << arm_hand_urdf(finger2);
  std::ofstream(dir / "embodiment.yaml") << arm_hand_spec(name, "robot.urdf", wrist_pose);
  return dir / "embodiment.yaml";
}

/// Writes the MJCF twin, robot.xml (arm_hand_mjcf), and embodiment.yaml over it into `dir`.
/// Returns the spec's path.
inline std::filesystem::path write_arm_hand_mjcf(const std::filesystem::path& dir, const std::string& wrist_pose,
                                                 bool f2_follows_leg = false,
                                                 const std::string& name = "toy_arm_hand") {
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "robot.xml") << arm_hand_mjcf(f2_follows_leg);
  std::ofstream(dir / "embodiment.yaml") << arm_hand_spec(name, "robot.xml", wrist_pose);
  return dir / "embodiment.yaml";
}

/// Angle of R_aᵀ R_b (radians).
inline double rotation_angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

}  // namespace gala::test_support
