// Triangle mesh validation, areas, transforms and the box/cylinder/sphere primitives.
#include "geometry/mesh.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <unordered_map>
#include <vector>

namespace gala::geometry {
namespace {

Eigen::Vector3d vertex(const Points3d& v, int i) { return v.row(i).transpose(); }

}  // namespace

Status TriangleMesh::validate() const {
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    if (!vertices.row(i).allFinite()) {
      return invalid_argument("vertex " + std::to_string(i) + " is not finite", {.field = "vertices"});
    }
  }
  const int64_t nv = vertices.rows();
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int64_t idx = faces(f, c);
      if (idx < 0 || idx >= nv) {
        return invalid_argument("face " + std::to_string(f) + " has vertex index " + std::to_string(idx) +
                                    " outside [0, " + std::to_string(nv) + ")",
                                {.field = "faces"});
      }
    }
  }
  return Status::ok();
}

Eigen::VectorXd TriangleMesh::face_areas() const {
  Eigen::VectorXd areas(faces.rows());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d v0 = vertex(vertices, faces(f, 0));
    const Eigen::Vector3d e1 = vertex(vertices, faces(f, 1)) - v0;
    const Eigen::Vector3d e2 = vertex(vertices, faces(f, 2)) - v0;
    areas[f] = 0.5 * e1.cross(e2).norm();
  }
  return areas;
}

double TriangleMesh::area() const { return face_areas().sum(); }

TriangleMesh TriangleMesh::transformed(const Eigen::Isometry3d& T_new_old) const {
  TriangleMesh out;
  out.faces = faces;
  out.vertices.resize(vertices.rows(), 3);
  const Eigen::Matrix3d R = T_new_old.linear();
  const Eigen::Vector3d t = T_new_old.translation();
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    out.vertices.row(i) = (R * vertices.row(i).transpose() + t).transpose();
  }
  return out;
}

void TriangleMesh::append(const TriangleMesh& other) {
  // copy first: `other` may be *this
  const Points3d other_vertices = other.vertices;
  const Faces other_faces = other.faces;
  const int32_t offset = int32_t(vertices.rows());
  const Eigen::Index v0 = vertices.rows(), f0 = faces.rows();
  vertices.conservativeResize(v0 + other_vertices.rows(), 3);
  vertices.bottomRows(other_vertices.rows()) = other_vertices;
  faces.conservativeResize(f0 + other_faces.rows(), 3);
  faces.bottomRows(other_faces.rows()) = other_faces.array() + offset;
}

void TriangleMesh::scale(const Eigen::Vector3d& factors) {
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    vertices.row(i) = vertices.row(i).cwiseProduct(factors.transpose());
  }
  // a mirroring scale turns the surface inside out: restore counter-clockwise from outside
  if (factors.prod() < 0) faces.col(1).swap(faces.col(2));
}

TriangleMesh TriangleMesh::box(const Eigen::Vector3d& size) {
  TriangleMesh m;
  const Eigen::Vector3d h = 0.5 * size;
  // corner c has coordinate a at +h[a] when bit a of c is set, else -h[a]
  m.vertices.resize(8, 3);
  for (int c = 0; c < 8; ++c) {
    for (int a = 0; a < 3; ++a) m.vertices(c, a) = (c >> a & 1) ? h[a] : -h[a];
  }
  m.faces.resize(12, 3);
  int row = 0;
  for (int a = 0; a < 3; ++a) {
    // u × v = a for the cyclic successors, so (u-,v-) (u+,v-) (u+,v+) (u-,v+) runs
    // counter-clockwise seen from +a
    const int u = (a + 1) % 3, v = (a + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      const int base = side << a;
      int q[4] = {base, base | 1 << u, base | 1 << u | 1 << v, base | 1 << v};
      if (side == 0) std::swap(q[1], q[3]);  // seen from -a the order reverses
      m.faces.row(row++) << q[0], q[1], q[2];
      m.faces.row(row++) << q[0], q[2], q[3];
    }
  }
  return m;
}

TriangleMesh TriangleMesh::cylinder(double radius, double length, int segments) {
  const int n = std::max(segments, 3);
  TriangleMesh m;
  m.vertices.resize(2 * n + 2, 3);
  const double z0 = -0.5 * length, z1 = 0.5 * length;
  for (int i = 0; i < n; ++i) {
    const double theta = 2.0 * std::numbers::pi * i / n;
    const double x = radius * std::cos(theta), y = radius * std::sin(theta);
    m.vertices.row(i) << x, y, z0;      // bottom ring
    m.vertices.row(n + i) << x, y, z1;  // top ring
  }
  const int bottom_centre = 2 * n, top_centre = 2 * n + 1;
  m.vertices.row(bottom_centre) << 0, 0, z0;
  m.vertices.row(top_centre) << 0, 0, z1;
  m.faces.resize(4 * n, 3);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.faces.row(4 * i + 0) << i, j, n + j;
    m.faces.row(4 * i + 1) << i, n + j, n + i;
    m.faces.row(4 * i + 2) << top_centre, n + i, n + j;
    m.faces.row(4 * i + 3) << bottom_centre, j, i;
  }
  return m;
}

TriangleMesh TriangleMesh::sphere(double radius, int subdivisions) {
  // icosahedron: the cyclic permutations of (0, ±1, ±φ), edge length 2
  const double phi = 0.5 * (1.0 + std::sqrt(5.0));
  std::vector<Eigen::Vector3d> verts;
  for (int a = 0; a < 3; ++a) {
    for (double s1 : {-1.0, 1.0}) {
      for (double s2 : {-phi, phi}) {
        Eigen::Vector3d p;
        p[a] = 0;
        p[(a + 1) % 3] = s1;
        p[(a + 2) % 3] = s2;
        verts.push_back(p);
      }
    }
  }
  std::vector<Eigen::Vector3i> tris;
  auto is_edge = [&](int i, int j) { return std::abs((verts[i] - verts[j]).squaredNorm() - 4.0) < 1e-9; };
  for (int i = 0; i < 12; ++i) {
    for (int j = i + 1; j < 12; ++j) {
      if (!is_edge(i, j)) continue;
      for (int k = j + 1; k < 12; ++k) {
        if (!is_edge(i, k) || !is_edge(j, k)) continue;
        // orient counter-clockwise seen from outside (the solid is convex about 0)
        const Eigen::Vector3d n = (verts[j] - verts[i]).cross(verts[k] - verts[i]);
        if (n.dot(verts[i] + verts[j] + verts[k]) > 0) {
          tris.emplace_back(i, j, k);
        } else {
          tris.emplace_back(i, k, j);
        }
      }
    }
  }
  for (auto& v : verts) v.normalize();

  // each subdivision splits a triangle in four at its edge midpoints, pushed to the sphere
  for (int level = 0; level < subdivisions; ++level) {
    std::unordered_map<uint64_t, int> midpoint;
    auto mid = [&](int i, int j) {
      const uint64_t key = uint64_t(std::min(i, j)) << 32 | uint64_t(std::max(i, j));
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      verts.push_back((verts[i] + verts[j]).normalized());
      const int idx = int(verts.size()) - 1;
      midpoint.emplace(key, idx);
      return idx;
    };
    std::vector<Eigen::Vector3i> next;
    next.reserve(tris.size() * 4);
    for (const auto& t : tris) {
      const int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
      next.emplace_back(t[0], ab, ca);
      next.emplace_back(t[1], bc, ab);
      next.emplace_back(t[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    tris = std::move(next);
  }

  TriangleMesh m;
  m.vertices.resize(Eigen::Index(verts.size()), 3);
  for (size_t i = 0; i < verts.size(); ++i) m.vertices.row(Eigen::Index(i)) = radius * verts[i].transpose();
  m.faces.resize(Eigen::Index(tris.size()), 3);
  for (size_t f = 0; f < tris.size(); ++f) m.faces.row(Eigen::Index(f)) = tris[f].transpose().cast<int32_t>();
  return m;
}

}  // namespace gala::geometry
