// Check and repair of link meshes at load (CGAL behind this small header, so that only
// mesh_repair.cpp pays CGAL's compile cost).
#pragma once

#include <string>

#include "core/status.h"
#include "geometry/mesh.h"

namespace gala::embodiment {

/// What repair_mesh found and did.
struct MeshRepairReport {
  int degenerate_faces_removed = 0;   ///< zero-area or repeated-index triangles dropped
  int duplicate_vertices_merged = 0;  ///< exactly coincident vertices merged
  bool orientation_fixed = false;     ///< faces re-oriented consistently / outward
  bool closed = false;                ///< the surface bounds a volume (no border edges)
  bool outward = false;               ///< closed and normals point out
  int components = 0;                 ///< connected components
  bool changed() const { return degenerate_faces_removed || duplicate_vertices_merged || orientation_fixed; }
};

/// Removes degenerate faces, merges duplicate vertices, orients the faces consistently
/// (outward when the surface is closed) and reports whether it is closed. Errors:
/// invalid_argument when nothing is left or the faces cannot be turned into a surface.
Result<geometry::TriangleMesh> repair_mesh(const geometry::TriangleMesh& mesh, MeshRepairReport* report);

}  // namespace gala::embodiment
