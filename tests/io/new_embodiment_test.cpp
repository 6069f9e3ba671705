// A new embodiment from files alone, no rebuild: the test writes a small URDF hand with an
// STL and an OBJ mesh and its embodiment.yaml into a temporary folder, converts a CSV
// joint log for it with the gala-convert binary and checks the shard with gala-check.
#include "tool_run.h"
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "shard/reader.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;

using gala::test_support::run_tool;
using gala::test_support::ToolRun;

/// Box corners (±hx, ±hy, ±hz) moved by `o`, as 12 outward triangles.
std::vector<std::array<Eigen::Vector3d, 3>> box_triangles(const Eigen::Vector3d& h, const Eigen::Vector3d& o) {
  std::vector<std::array<Eigen::Vector3d, 3>> tris;
  for (int axis = 0; axis < 3; ++axis)
    for (int sign : {-1, 1}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      Eigen::Vector3d c[4];
      const int su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
      for (int k = 0; k < 4; ++k) {
        c[k][axis] = sign * h[axis];
        c[k][u] = su[k] * h[u];
        c[k][v] = sv[k] * h[v];
        c[k] += o;
      }
      if (sign > 0) {
        tris.push_back({c[0], c[1], c[2]});
        tris.push_back({c[0], c[2], c[3]});
      } else {
        tris.push_back({c[0], c[2], c[1]});
        tris.push_back({c[0], c[3], c[2]});
      }
    }
  return tris;
}

std::string ascii_stl(const Eigen::Vector3d& h, const Eigen::Vector3d& o) {
  std::string s = "solid palm\n";
  for (const auto& t : box_triangles(h, o)) {
    const Eigen::Vector3d n = (t[1] - t[0]).cross(t[2] - t[0]).normalized();
    s += "facet normal " + std::to_string(n.x()) + " " + std::to_string(n.y()) + " " + std::to_string(n.z()) +
         "\n outer loop\n";
    for (const auto& p : t)
      s += "  vertex " + std::to_string(p.x()) + " " + std::to_string(p.y()) + " " + std::to_string(p.z()) + "\n";
    s += " endloop\nendfacet\n";
  }
  return s + "endsolid palm\n";
}

std::string obj(const Eigen::Vector3d& h, const Eigen::Vector3d& o) {
  std::string s, f;
  int k = 1;
  for (const auto& t : box_triangles(h, o)) {
    for (const auto& p : t)
      s += "v " + std::to_string(p.x()) + " " + std::to_string(p.y()) + " " + std::to_string(p.z()) + "\n";
    f += "f " + std::to_string(k) + " " + std::to_string(k + 1) + " " + std::to_string(k + 2) + "\n";
    k += 3;
  }
  return s + f;
}

// palm 8 × 6 × 2 cm (STL); two fingers 4 × 1.5 × 1.5 cm (OBJ) hinged at the palm's far
// edge, flexing toward +z (axis −y), the second one a mimic of the first; a box thumb
const char* kUrdf = R"(<?xml version="1.0"?>
<robot name="tiny_hand">
  <link name="palm"><visual><geometry><mesh filename="package://tiny_hand/meshes/palm.stl"/></geometry></visual></link>
  <link name="finger1"><visual><geometry><mesh filename="meshes/finger.obj"/></geometry></visual></link>
  <link name="finger2"><visual><geometry><mesh filename="meshes/finger.obj"/></geometry></visual></link>
  <link name="thumb"><visual><origin xyz="0.02 0 0"/><geometry><box size="0.04 0.016 0.016"/></geometry></visual></link>
  <joint name="j_finger1" type="revolute">
    <parent link="palm"/><child link="finger1"/><origin xyz="0.08 -0.015 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="1"/>
  </joint>
  <joint name="j_finger2" type="revolute">
    <parent link="palm"/><child link="finger2"/><origin xyz="0.08 0.015 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="1"/><mimic joint="j_finger1" multiplier="1" offset="0"/>
  </joint>
  <joint name="j_thumb" type="revolute">
    <parent link="palm"/><child link="thumb"/><origin xyz="0.02 -0.03 0" rpy="0 0 -0.6"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="1.0" effort="1" velocity="1"/>
  </joint>
</robot>
)";

const char* kSpec = R"(# a hand that gala has never seen: model, meshes and this spec, no code
name: tiny_hand
kind: dexterous_hand
model: ../model/hand.urdf
mesh_search_path: [../model/packages]
sides:
  right:
    root_link: palm
    frame: {xyz: [0, 0, 0]}
    links: [palm, finger1, finger2, thumb]
    tip_links: [finger1, finger2]
joint_map:
  - {source: flex_deg, joint: j_finger1, scale: 0.017453292519943295}
  - {source: thumb, joint: j_thumb}
finger_joints: [j_finger1, j_thumb]
state_names: [flex_deg, thumb]
action_names: [flex_deg, thumb]
)";

class NewEmbodimentTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gala_new_embodiment_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    write("model/hand.urdf", kUrdf);
    write("model/packages/tiny_hand/meshes/palm.stl", ascii_stl({0.04, 0.03, 0.01}, {0.04, 0, 0}));
    write("model/meshes/finger.obj", obj({0.02, 0.0075, 0.0075}, {0.02, 0, 0}));
    write("spec/embodiment.yaml", kSpec);
    // flexion 0 → 90° in degrees, thumb in radians, 10 frames at 20 Hz
    std::string csv = "time,flex_deg,thumb,action.flex_deg,action.thumb\n";
    for (int f = 0; f < 10; ++f)
      csv += std::to_string(0.05 * f) + "," + std::to_string(10.0 * f) + "," + std::to_string(0.05 * f) + "," +
             std::to_string(10.0 * (f + 1)) + "," + std::to_string(0.05 * (f + 1)) + "\n";
    write("logs/episode_0001.csv", csv);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& rel, const std::string& text) {
    fs::create_directories((dir_ / rel).parent_path());
    std::ofstream(dir_ / rel, std::ios::binary) << text;
  }
  std::string at(const std::string& rel) const { return (dir_ / rel).string(); }
  fs::path dir_;
};

TEST_F(NewEmbodimentTest, ConvertsAJointLogAndTheShardChecksClean) {
  const ToolRun conv =
      run_tool("gala-convert joints -q -e " + at("spec") + " -o " + at("out") + " " + at("logs/episode_0001.csv"));
  ASSERT_EQ(conv.code, 0) << conv.out;
  const ToolRun check = run_tool("gala-check -q " + at("out"));
  EXPECT_EQ(check.code, 0) << check.out;
  EXPECT_NE(check.out.find("checked 1 shards, 1 episodes, 10 frames"), std::string::npos) << check.out;
  EXPECT_NE(check.out.find("no findings"), std::string::npos) << check.out;

  auto ds = shard::Dataset::open(at("out"));
  ASSERT_TRUE(ds.is_ok()) << ds.status().to_string();
  ASSERT_EQ(ds->num_episodes(), 1);
  auto e = ds->episode(0);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  EXPECT_EQ(e->id(), "episode_0001");
  EXPECT_EQ(e->embodiment(), "tiny_hand");
  EXPECT_EQ(e->embodiment_kind(), "dexterous_hand");
  EXPECT_EQ(e->num_points(), 1024);
  EXPECT_EQ(e->header().at("part_names"), nlohmann::json({"palm", "finger1", "finger2", "thumb"}));
  EXPECT_EQ(e->state_dims(), 2);
  EXPECT_EQ(e->action_dims(), 2);
  // every part is sampled; the fingers swing from +x (straight) to +z (flexed 90°)
  auto finger_centroid = [&](int frame) {
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    int n = 0;
    const auto p = e->points(frame, Side::kRight);
    const auto ids = e->part_ids(frame, Side::kRight);
    for (int i = 0; i < 1024; ++i)
      if (ids[size_t(i)] == 1) {
        s += Eigen::Vector3d(p[3 * size_t(i)], p[3 * size_t(i) + 1], p[3 * size_t(i) + 2]);
        ++n;
      }
    EXPECT_GT(n, 0);
    return Eigen::Vector3d(s / std::max(n, 1));
  };
  const Eigen::Vector3d straight = finger_centroid(0), flexed = finger_centroid(9);
  EXPECT_NEAR(straight.x(), 0.10, 1e-3);
  EXPECT_NEAR(straight.z(), 0.0, 1e-3);
  EXPECT_NEAR(flexed.x(), 0.08, 1e-3);
  EXPECT_NEAR(flexed.z(), 0.02, 1e-3);
  EXPECT_FALSE(e->valid(0, Side::kLeft));
  EXPECT_FLOAT_EQ(e->state(9)[0], 90.0f);  // the native state as logged (the spec scales degrees)
}

TEST_F(NewEmbodimentTest, MissingMeshAndMalformedModelAreNamed) {
  fs::remove(dir_ / "model/meshes/finger.obj");
  ToolRun r =
      run_tool("gala-convert joints -q -e " + at("spec") + " -o " + at("out") + " " + at("logs/episode_0001.csv"));
  EXPECT_EQ(r.code, 1) << r.out;
  // the URI, every path tried, the model file and the link
  EXPECT_EQ(r.out, "gala-convert: error: mesh 'meshes/finger.obj' not found; tried: " + at("model/meshes/finger.obj") +
                       ", " + at("model/packages/meshes/finger.obj") + ", " + at("model/hand.urdf") +
                       ", field link finger1\n");
  EXPECT_FALSE(fs::exists(dir_ / "out" / "manifest.json"));

  write("model/meshes/finger.obj", obj({0.02, 0.0075, 0.0075}, {0.02, 0, 0}));
  write("model/hand.urdf", std::string(kUrdf).substr(0, 300));
  r = run_tool("gala-convert joints -q -e " + at("spec") + " -o " + at("out") + " " + at("logs/episode_0001.csv"));
  EXPECT_EQ(r.code, 1) << r.out;
  // the parser's message and the model file
  EXPECT_EQ(r.out, "gala-convert: error: malformed URDF: Failed to read Element name, " + at("model/hand.urdf") + "\n");

  write("spec/embodiment.yaml", std::string(kSpec) + "points: many\n");
  r = run_tool("gala-convert joints -q -e " + at("spec") + " -o " + at("out") + " " + at("logs/episode_0001.csv"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("/points"), std::string::npos) << r.out;  // the key
  EXPECT_NE(r.out.find(at("spec/embodiment.yaml")), std::string::npos) << r.out;
}

TEST_F(NewEmbodimentTest, BadLogThroughTheToolIsNamedAndSkipped) {
  write("logs/episode_0002.csv", "time,flex_deg\n0,10\n0.05,nan\n");
  const ToolRun r =
      run_tool("gala-convert joints -q -e " + at("spec") + " -o " + at("out") + " '" + at("logs") + "/*.csv'");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("log lacks 1 joint columns of embodiment 'tiny_hand': thumb, " + at("logs/episode_0002.csv") +
                       ", episode episode_0002, field thumb"),
            std::string::npos)
      << r.out;
  auto ds = shard::Dataset::open(at("out"));
  ASSERT_TRUE(ds.is_ok()) << ds.status().to_string();
  EXPECT_EQ(ds->num_episodes(), 1);  // the good log is written
}

}  // namespace
}  // namespace gala::io
