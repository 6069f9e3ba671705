// assimp mesh loading and URI resolution for link meshes.
#include "embodiment/mesh_io.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/config.h>

namespace gala::embodiment {

namespace fs = std::filesystem;

Result<fs::path> resolve_mesh_uri(const std::string& uri, const fs::path& model_dir,
                                  const std::vector<fs::path>& search_path, std::vector<fs::path>* tried_first) {
  std::vector<fs::path> tried;
  std::error_code ec;
  auto try_path = [&](const fs::path& p) {
    tried.push_back(p.lexically_normal());
    if (!fs::is_regular_file(p, ec)) return false;
    if (tried_first) tried_first->insert(tried_first->end(), tried.begin(), tried.end() - 1);
    return true;
  };
  const std::string kPackage = "package://", kFile = "file://";
  if (uri.rfind(kPackage, 0) == 0) {
    const std::string rest = uri.substr(kPackage.size());
    const auto slash = rest.find('/');
    const std::string rel = slash == std::string::npos ? rest : rest.substr(slash + 1);
    std::vector<fs::path> dirs = search_path;
    // the model's folder and its parents, where a ROS package usually lives
    for (fs::path d = model_dir; !d.empty(); d = d.parent_path()) {
      dirs.push_back(d);
      if (d == d.root_path() || dirs.size() > search_path.size() + 3) break;
    }
    for (const auto& d : dirs) {
      if (try_path(d / rest)) return tried.back();
      if (try_path(d / rel)) return tried.back();
    }
  } else {
    const fs::path p = uri.rfind(kFile, 0) == 0 ? fs::path(uri.substr(kFile.size())) : fs::path(uri);
    if (p.is_absolute()) {
      if (try_path(p)) return tried.back();
    } else {
      if (try_path(model_dir / p)) return tried.back();
      for (const auto& d : search_path)
        if (try_path(d / p)) return tried.back();
    }
  }
  std::string list;
  for (const auto& t : tried) list += (list.empty() ? "" : ", ") + t.string();
  return not_found("mesh '" + uri + "' not found; tried: " + list);
}

namespace {
void collect(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, geometry::TriangleMesh* out) {
  const aiMatrix4x4 T = parent * node->mTransformation;
  for (unsigned m = 0; m < node->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
    geometry::TriangleMesh part;
    part.vertices.resize(mesh->mNumVertices, 3);
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = T * mesh->mVertices[v];
      part.vertices.row(v) << p.x, p.y, p.z;
    }
    int nf = 0;
    part.faces.resize(mesh->mNumFaces, 3);
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines
      part.faces.row(nf++) << int(face.mIndices[0]), int(face.mIndices[1]), int(face.mIndices[2]);
    }
    part.faces.conservativeResize(nf, 3);
    out->append(part);
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) collect(scene, node->mChildren[c], T, out);
}
}  // namespace

Result<geometry::TriangleMesh> load_mesh_file(const fs::path& path) {
  ErrorContext where;
  where.path = path.string();
  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene =
      importer.ReadFile(path.string(), aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (!scene || !scene->mRootNode)
    return invalid_argument(std::string("cannot read mesh: ") + importer.GetErrorString(), where);
  geometry::TriangleMesh mesh;
  collect(scene, scene->mRootNode, aiMatrix4x4(), &mesh);
  if (mesh.empty()) return invalid_argument("mesh has no triangles", where);
  return mesh;
}

}  // namespace gala::embodiment
