// Mesh validation, areas, transforms and the primitives' counts, areas, volumes and
// outward counter-clockwise orientation.
#include "geometry/mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <utility>

namespace gala::geometry {
namespace {

Eigen::Vector3d v(const TriangleMesh& m, int i) { return m.vertices.row(i).transpose(); }

// signed enclosed volume (divergence theorem): positive when faces are CCW from outside
double signed_volume(const TriangleMesh& m) {
  double vol = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    vol += v(m, m.faces(f, 0)).dot(v(m, m.faces(f, 1)).cross(v(m, m.faces(f, 2)))) / 6.0;
  }
  return vol;
}

// every face normal points away from `centre` (true for convex solids around it)
void expect_outward(const TriangleMesh& m, const Eigen::Vector3d& centre = Eigen::Vector3d::Zero()) {
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = v(m, m.faces(f, 0)), b = v(m, m.faces(f, 1)), c = v(m, m.faces(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    ASSERT_GT(n.dot((a + b + c) / 3.0 - centre), 0) << "face " << f;
  }
}

// closed and consistently oriented: every directed edge appears once, its reverse once
void expect_watertight(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> directed;
  for (int f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) ++directed[{m.faces(f, k), m.faces(f, (k + 1) % 3)}];
  }
  for (const auto& [edge, count] : directed) {
    ASSERT_EQ(count, 1) << edge.first << "-" << edge.second;
    ASSERT_EQ(directed.count({edge.second, edge.first}), 1u) << edge.first << "-" << edge.second;
  }
  // Euler characteristic of a sphere
  EXPECT_EQ(m.num_vertices() - int(directed.size()) / 2 + m.num_faces(), 2);
}

TEST(MeshTest, BoxAreaVolumeAndOrientation) {
  const double a = 0.1, b = 0.2, c = 0.3;
  const TriangleMesh box = TriangleMesh::box({a, b, c});
  EXPECT_EQ(box.num_vertices(), 8);
  EXPECT_EQ(box.num_faces(), 12);
  EXPECT_TRUE(box.validate().is_ok());
  EXPECT_NEAR(box.area(), 2 * (a * b + b * c + c * a), 1e-15);
  EXPECT_NEAR(signed_volume(box), a * b * c, 1e-15);
  EXPECT_EQ(box.vertices.colwise().maxCoeff(), Eigen::RowVector3d(a / 2, b / 2, c / 2));
  EXPECT_EQ(box.vertices.colwise().minCoeff(), Eigen::RowVector3d(-a / 2, -b / 2, -c / 2));
  expect_outward(box);
  expect_watertight(box);
  // two triangles per side, each half of that side
  const Eigen::VectorXd areas = box.face_areas();
  std::map<long, int> per_area;
  for (int f = 0; f < 12; ++f) ++per_area[std::lround(areas[f] * 1e6)];
  EXPECT_EQ(per_area[std::lround(a * b / 2 * 1e6)], 4);
  EXPECT_EQ(per_area[std::lround(b * c / 2 * 1e6)], 4);
  EXPECT_EQ(per_area[std::lround(c * a / 2 * 1e6)], 4);
}

TEST(MeshTest, CylinderIsClosedPolygonalPrism) {
  const double r = 0.02, len = 0.1;
  const int n = 16;
  const TriangleMesh cyl = TriangleMesh::cylinder(r, len, n);
  EXPECT_EQ(cyl.num_vertices(), 2 * n + 2);
  EXPECT_EQ(cyl.num_faces(), 4 * n);
  EXPECT_TRUE(cyl.validate().is_ok());
  const double chord = 2 * r * std::sin(std::numbers::pi / n);
  const double cap = 0.5 * n * r * r * std::sin(2 * std::numbers::pi / n);
  EXPECT_NEAR(cyl.area(), n * chord * len + 2 * cap, 1e-14);
  EXPECT_NEAR(signed_volume(cyl), cap * len, 1e-15);
  EXPECT_NEAR(cyl.vertices.col(2).minCoeff(), -len / 2, 1e-15);
  EXPECT_NEAR(cyl.vertices.col(2).maxCoeff(), len / 2, 1e-15);
  expect_outward(cyl);
  expect_watertight(cyl);
  // too few segments are raised to 3
  EXPECT_EQ(TriangleMesh::cylinder(r, len, 1).num_faces(), 12);
}

TEST(MeshTest, SphereIsSubdividedIcosahedron) {
  const double r = 0.05;
  for (int s = 0; s <= 3; ++s) {
    const TriangleMesh sph = TriangleMesh::sphere(r, s);
    const int p = 1 << (2 * s);  // 4^s
    EXPECT_EQ(sph.num_faces(), 20 * p);
    EXPECT_EQ(sph.num_vertices(), 10 * p + 2);
    EXPECT_TRUE(sph.validate().is_ok());
    for (int i = 0; i < sph.num_vertices(); ++i) ASSERT_NEAR(v(sph, i).norm(), r, 1e-15);
    expect_outward(sph);
    expect_watertight(sph);
    // inscribed polyhedron: a little below the sphere's area and volume
    EXPECT_LT(sph.area(), 4 * std::numbers::pi * r * r);
    EXPECT_LT(signed_volume(sph), 4.0 / 3.0 * std::numbers::pi * r * r * r);
  }
  // icosahedron with circumradius 1: edge 4/sqrt(10 + 2 sqrt 5), area 5 sqrt(3) edge²
  const double edge = 4.0 / std::sqrt(10 + 2 * std::sqrt(5.0));
  EXPECT_NEAR(TriangleMesh::sphere(1.0, 0).area(), 5 * std::sqrt(3.0) * edge * edge, 1e-12);
  EXPECT_NEAR(TriangleMesh::sphere(1.0, 3).area() / (4 * std::numbers::pi), 1.0, 0.01);
  EXPECT_EQ(TriangleMesh::sphere(1.0, -1).num_faces(), 20);
}

TEST(MeshTest, ValidateNamesFirstBadVertexOrFace) {
  TriangleMesh m = TriangleMesh::box({1, 1, 1});
  m.vertices(5, 1) = std::nan("");
  Status s = m.validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "vertex 5 is not finite");

  m = TriangleMesh::box({1, 1, 1});
  m.faces(3, 2) = 8;
  s = m.validate();
  EXPECT_EQ(s.message(), "face 3 has vertex index 8 outside [0, 8)");
  m.faces(3, 2) = -1;
  EXPECT_EQ(m.validate().message(), "face 3 has vertex index -1 outside [0, 8)");

  EXPECT_TRUE(TriangleMesh{}.validate().is_ok());
  EXPECT_TRUE(TriangleMesh{}.empty());
}

TEST(MeshTest, TransformedMovesVerticesAndKeepsArea) {
  const TriangleMesh box = TriangleMesh::box({0.1, 0.2, 0.3});
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(1, -2, 0.5);
  const TriangleMesh moved = box.transformed(T);
  EXPECT_EQ(moved.faces, box.faces);
  for (int i = 0; i < 8; ++i) EXPECT_LT((v(moved, i) - T * v(box, i)).norm(), 1e-15);
  EXPECT_NEAR(moved.area(), box.area(), 1e-14);
  expect_outward(moved, T.translation());
}

TEST(MeshTest, AppendShiftsIndices) {
  TriangleMesh m = TriangleMesh::box({1, 1, 1});
  const TriangleMesh cyl = TriangleMesh::cylinder(0.5, 1, 8);
  m.append(cyl);
  EXPECT_EQ(m.num_vertices(), 8 + cyl.num_vertices());
  EXPECT_EQ(m.num_faces(), 12 + cyl.num_faces());
  EXPECT_TRUE((m.faces.row(12).array() == cyl.faces.row(0).array() + 8).all());
  EXPECT_TRUE(m.validate().is_ok());
  EXPECT_NEAR(m.area(), 6 + cyl.area(), 1e-12);
  // appending itself doubles everything
  m.append(m);
  EXPECT_EQ(m.num_faces(), 2 * (12 + cyl.num_faces()));
  EXPECT_TRUE(m.validate().is_ok());
  EXPECT_NEAR(m.area(), 2 * (6 + cyl.area()), 1e-12);
}

TEST(MeshTest, ScalePerAxisAndMirror) {
  TriangleMesh m = TriangleMesh::box({1, 1, 1});
  m.scale({0.1, 0.2, 0.3});
  EXPECT_NEAR(m.area(), 2 * (0.02 + 0.06 + 0.03), 1e-15);
  EXPECT_NEAR(signed_volume(m), 0.006, 1e-15);
  // a mirror keeps the faces counter-clockwise from outside
  m.scale({-1, 1, 1});
  EXPECT_NEAR(signed_volume(m), 0.006, 1e-15);
  expect_outward(m);
  m.scale({-1, -1, 1});
  EXPECT_NEAR(signed_volume(m), 0.006, 1e-15);
  expect_outward(m);
}

}  // namespace
}  // namespace gala::geometry
