// Mesh files for link geometry: URI resolution (package://, file://, relative) against
// a search path, and loading STL/OBJ/DAE/PLY through assimp into a TriangleMesh.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"
#include "geometry/mesh.h"

namespace gala::embodiment {

/// Resolves a mesh URI from a model file: "package://pkg/rel" is tried as
/// <dir>/pkg/rel and <dir>/rel for each search dir (then the model's folder and its
/// parents); "file:///abs" and absolute paths are used as is; a relative path is tried
/// against `model_dir`, then each search dir. Errors: not_found listing the URI and
/// every path tried.
/// `tried_first`, when set, receives the paths tried before the one found.
Result<std::filesystem::path> resolve_mesh_uri(const std::string& uri, const std::filesystem::path& model_dir,
                                               const std::vector<std::filesystem::path>& search_path,
                                               std::vector<std::filesystem::path>* tried_first = nullptr);

/// Loads every triangle of a mesh file (node transforms applied, Collada up-axis
/// ignored as ROS does), in the file's units (URDF meshes are metres). Errors:
/// io_error/invalid_argument with assimp's message and the path; invalid_argument
/// when the file has no triangles.
Result<geometry::TriangleMesh> load_mesh_file(const std::filesystem::path& path);

}  // namespace gala::embodiment
