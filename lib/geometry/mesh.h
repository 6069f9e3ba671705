// Triangle meshes: storage, validation, areas, primitives (box, cylinder, sphere) and
// rigid transforms. Meshes are in their own frame, metres.
#pragma once

#include <string>

#include "core/status.h"
#include "geometry/types.h"

namespace gala::geometry {

struct TriangleMesh {
  Points3d vertices;  ///< V×3, metres, in the mesh's own frame
  Faces faces;        ///< F×3 indices into vertices, counter-clockwise seen from outside

  int num_vertices() const { return int(vertices.rows()); }
  int num_faces() const { return int(faces.rows()); }
  bool empty() const { return faces.rows() == 0; }

  /// Ok when every index is in range and every vertex is finite; otherwise an
  /// invalid_argument naming the first bad face or vertex.
  Status validate() const;
  /// Area of each face, m².
  Eigen::VectorXd face_areas() const;
  /// Total surface area, m².
  double area() const;
  /// The mesh with every vertex mapped by `T_new_old`.
  TriangleMesh transformed(const Eigen::Isometry3d& T_new_old) const;
  /// Appends `other` (indices shifted).
  void append(const TriangleMesh& other);
  /// Scales vertices per axis (e.g. a URDF mesh scale). A mirroring scale (odd number of
  /// negative factors) also reverses every face, so faces stay counter-clockwise from outside.
  void scale(const Eigen::Vector3d& factors);

  /// Axis-aligned box centred at the origin, `size` = full edge lengths (m): 12 triangles.
  static TriangleMesh box(const Eigen::Vector3d& size);
  /// Cylinder along z centred at the origin, closed with caps: `segments` (at least 3, smaller
  /// values are raised to 3) vertices per ring, 4·segments triangles.
  static TriangleMesh cylinder(double radius, double length, int segments = 32);
  /// Sphere centred at the origin (subdivided icosahedron, vertices on the sphere):
  /// 20·4^subdivisions triangles; a negative value means 0 (the icosahedron).
  static TriangleMesh sphere(double radius, int subdivisions = 2);
};

}  // namespace gala::geometry
