// CGAL mesh check and repair (the only translation unit that includes CGAL).
#include "embodiment/mesh_repair.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>

#include <array>
#include <map>

namespace gala::embodiment {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;
}  // namespace

Result<geometry::TriangleMesh> repair_mesh(const geometry::TriangleMesh& mesh, MeshRepairReport* report) {
  MeshRepairReport r;
  // merge exactly coincident vertices
  std::vector<Point> points;
  std::vector<size_t> remap(mesh.num_vertices());
  std::map<std::array<double, 3>, size_t> seen;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const std::array<double, 3> key{mesh.vertices(v, 0), mesh.vertices(v, 1), mesh.vertices(v, 2)};
    auto [it, inserted] = seen.emplace(key, points.size());
    if (inserted) {
      points.emplace_back(key[0], key[1], key[2]);
    } else {
      ++r.duplicate_vertices_merged;
    }
    remap[v] = it->second;
  }
  // drop degenerate triangles (repeated index or collinear corners)
  std::vector<std::vector<size_t>> polygons;
  polygons.reserve(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const size_t a = remap[mesh.faces(f, 0)], b = remap[mesh.faces(f, 1)], c = remap[mesh.faces(f, 2)];
    if (a == b || b == c || a == c || CGAL::collinear(points[a], points[b], points[c])) {
      ++r.degenerate_faces_removed;
      continue;
    }
    polygons.push_back({a, b, c});
  }
  if (polygons.empty()) return invalid_argument("mesh has no non-degenerate faces");
  PMP::repair_polygon_soup(points, polygons);
  const auto before = polygons;
  PMP::orient_polygon_soup(points, polygons);
  if (polygons.size() != before.size()) {
    r.orientation_fixed = true;
  } else {
    for (size_t i = 0; i < polygons.size() && !r.orientation_fixed; ++i) r.orientation_fixed = polygons[i] != before[i];
  }
  SurfaceMesh sm;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, sm);
  if (sm.number_of_faces() == 0) return invalid_argument("mesh faces do not form a surface");
  r.closed = CGAL::is_closed(sm);
  if (r.closed) {
    if (!PMP::is_outward_oriented(sm)) {
      PMP::reverse_face_orientations(sm);
      r.orientation_fixed = true;
    }
    r.outward = true;
  }
  auto fccmap = sm.add_property_map<SurfaceMesh::Face_index, std::size_t>("f:cc").first;
  r.components = int(PMP::connected_components(sm, fccmap));

  geometry::TriangleMesh out;
  out.vertices.resize(sm.number_of_vertices(), 3);
  std::vector<int> index(sm.num_vertices(), -1);
  int nv = 0;
  for (auto v : sm.vertices()) {
    const Point& p = sm.point(v);
    index[v.idx()] = nv;
    out.vertices.row(nv++) << p.x(), p.y(), p.z();
  }
  out.faces.resize(sm.number_of_faces(), 3);
  int nf = 0;
  for (auto f : sm.faces()) {
    int k = 0;
    for (auto v : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
      if (k < 3) out.faces(nf, k) = index[v.idx()];
      ++k;
    }
    if (k == 3) ++nf;
  }
  out.faces.conservativeResize(nf, 3);
  if (report) *report = r;
  return out;
}

}  // namespace gala::embodiment
