// URDF → KinematicModel through urdfdom; urdfdom's console messages are captured so
// that a malformed file's error carries the parser's own words.
#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include <fmt/format.h>

#include "embodiment/kinematics.h"
#include "embodiment/mesh_io.h"
#include "embodiment/model_builder.h"

namespace gala::embodiment {

namespace fs = std::filesystem;

namespace {

// collects urdfdom's error and warning lines while one parse runs
class CaptureHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) lines.push_back(text);
  }
  std::vector<std::string> lines;
};

urdf::ModelInterfaceSharedPtr parse_captured(const std::string& xml, std::vector<std::string>* messages) {
  static std::mutex mutex;  // console_bridge's handler is global
  std::lock_guard lock(mutex);
  CaptureHandler handler;
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    handler.lines.push_back(e.what());
  }
  console_bridge::restorePreviousOutputHandler();
  *messages = std::move(handler.lines);
  return model;
}

Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  T.linear() =
      Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).normalized().toRotationMatrix();
  return T;
}

// meshes by resolved path and scale, loaded and checked once per model
using MeshCache = std::map<std::string, CheckedMesh>;

Result<CheckedMesh> geometry_mesh(const urdf::Geometry& g, const fs::path& base_dir, const ModelOptions& options,
                                  const std::string& link, MeshCache* cache, std::string* source) {
  switch (g.type) {
    case urdf::Geometry::BOX: {
      const auto& b = static_cast<const urdf::Box&>(g);
      *source = "box";
      return CheckedMesh{geometry::TriangleMesh::box({b.dim.x, b.dim.y, b.dim.z}), true};
    }
    case urdf::Geometry::CYLINDER: {
      const auto& c = static_cast<const urdf::Cylinder&>(g);
      *source = "cylinder";
      return CheckedMesh{geometry::TriangleMesh::cylinder(c.radius, c.length), true};
    }
    case urdf::Geometry::SPHERE: {
      const auto& s = static_cast<const urdf::Sphere&>(g);
      *source = "sphere";
      return CheckedMesh{geometry::TriangleMesh::sphere(s.radius), true};
    }
    case urdf::Geometry::MESH: {
      const auto& m = static_cast<const urdf::Mesh&>(g);
      GALA_ASSIGN_OR_RETURN(const fs::path file, resolve_mesh_uri(m.filename, base_dir, options.mesh_search_path,
                                                                  options.inputs ? &options.inputs->absent : nullptr));
      if (options.inputs) options.inputs->read.push_back(file);
      *source = file.string();
      const std::string key = fmt::format("{}|{}|{}|{}", file.string(), m.scale.x, m.scale.y, m.scale.z);
      if (auto it = cache->find(key); it != cache->end()) return it->second;
      GALA_ASSIGN_OR_RETURN(geometry::TriangleMesh mesh, load_mesh_file(file));
      mesh.scale({m.scale.x, m.scale.y, m.scale.z});
      CheckedMesh checked = check_mesh(std::move(mesh), link, file.string(), options.repair_meshes);
      cache->emplace(key, checked);
      return checked;
    }
  }
  return unsupported("unknown URDF geometry type");
}

// urdfdom's model of `xml`, or its own words on why it rejected the file
Result<urdf::ModelInterfaceSharedPtr> parse_urdf_xml(const std::string& xml, const ErrorContext& where) {
  std::vector<std::string> messages;
  const urdf::ModelInterfaceSharedPtr urdf_model = parse_captured(xml, &messages);
  if (!urdf_model) {
    std::string msg = "malformed URDF";
    for (const auto& m : messages) msg += ": " + m;
    if (messages.empty()) msg += ": urdfdom rejected the file without a message";
    return invalid_argument(msg, where);
  }
  return urdf_model;
}

// appends the joint above `info` (its parent is already in `link_index`)
Status add_parent_joint(const urdf::Joint& uj, const std::map<std::string, int>& link_index, const ErrorContext& where,
                        ModelBuilder& b, LinkInfo& info) {
  JointInfo j;
  j.name = uj.name;
  j.parent_link = link_index.at(uj.parent_link_name);
  j.child_link = int(b.links().size());
  j.T_parent_joint = to_isometry(uj.parent_to_joint_origin_transform);
  j.axis = Eigen::Vector3d(uj.axis.x, uj.axis.y, uj.axis.z);
  switch (uj.type) {
    case urdf::Joint::REVOLUTE:
      j.type = JointType::kRevolute;
      break;
    case urdf::Joint::CONTINUOUS:
      j.type = JointType::kContinuous;
      break;
    case urdf::Joint::PRISMATIC:
      j.type = JointType::kPrismatic;
      break;
    case urdf::Joint::FIXED:
      j.type = JointType::kFixed;
      break;
    default: {
      ErrorContext w = where;
      w.field = "joint " + uj.name;
      return unsupported("URDF joint '" + uj.name + "' has an unsupported type (floating or planar)", w);
    }
  }
  if (j.type != JointType::kFixed) {
    if (j.axis.norm() < 1e-12) {
      ErrorContext w = where;
      w.field = "joint " + uj.name;
      return invalid_argument("URDF joint '" + uj.name + "' has a zero axis", w);
    }
    j.axis.normalize();
    j.position = int(b.position_joint().size());
    b.position_joint().push_back(int(b.joints().size()));
    if (uj.limits && j.type != JointType::kContinuous) {
      j.limited = true;
      j.lower = uj.limits->lower;
      j.upper = uj.limits->upper;
    }
  }
  info.parent_joint = int(b.joints().size());
  b.joints().push_back(j);
  return Status::ok();
}

// the link's visual or collision geometry, in the link frame, as its surface
Status add_link_geometry(const urdf::Link& link, const fs::path& base_dir, const ModelOptions& options,
                         const ErrorContext& where, MeshCache& cache, LinkInfo& info) {
  const auto& elements_visual = link.visual_array;
  const auto& elements_collision = link.collision_array;
  auto add = [&](const urdf::GeometrySharedPtr& g, const urdf::Pose& origin) -> Status {
    if (!g) return Status::ok();
    std::string source;
    auto mesh = geometry_mesh(*g, base_dir, options, info.name, &cache, &source);
    if (!mesh.is_ok()) {
      Status s = mesh.status();
      ErrorContext w = where;
      w.field = "link " + info.name;
      return s.with(w);
    }
    add_link_surface(info, mesh->mesh.transformed(to_isometry(origin)), source, mesh->closed);
    return Status::ok();
  };
  if (options.geometry == GeometrySource::kVisual) {
    for (const auto& v : elements_visual)
      if (v) GALA_RETURN_IF_ERROR(add(v->geometry, v->origin));
  } else {
    for (const auto& c : elements_collision)
      if (c) GALA_RETURN_IF_ERROR(add(c->geometry, c->origin));
  }
  return Status::ok();
}

// mimic tags, once every joint has its position index
Status apply_mimics(const urdf::ModelInterface& urdf_model, const ErrorContext& where, ModelBuilder& b) {
  for (auto& j : b.joints()) {
    const urdf::JointConstSharedPtr uj = urdf_model.getJoint(j.name);
    if (!uj || !uj->mimic || j.position < 0) continue;
    const int src = b.m.find_position(uj->mimic->joint_name);
    if (src < 0) {
      ErrorContext w = where;
      w.field = "joint " + j.name;
      return invalid_argument(
          "URDF joint '" + j.name + "' mimics unknown or fixed joint '" + uj->mimic->joint_name + "'", w);
    }
    j.mimic_of = src;
    j.multiplier = uj->mimic->multiplier;
    j.offset = uj->mimic->offset;
  }
  return Status::ok();
}

}  // namespace

Result<std::shared_ptr<KinematicModel>> parse_urdf(const std::string& xml, const fs::path& base_dir,
                                                   const std::string& display_path, const ModelOptions& options) {
  ErrorContext where;
  where.path = display_path;
  MeshWarnings warnings(display_path);
  GALA_ASSIGN_OR_RETURN(const urdf::ModelInterfaceSharedPtr urdf_model, parse_urdf_xml(xml, where));
  auto model = std::make_shared<KinematicModel>();
  ModelBuilder b{*model};
  b.format() = ModelFormat::kUrdf;
  b.source_path() = display_path;

  // breadth-first from the root: parents before children
  std::map<std::string, int> link_index;
  MeshCache cache;
  std::deque<urdf::LinkConstSharedPtr> queue{urdf_model->getRoot()};
  if (!queue.front()) return invalid_argument("malformed URDF: no root link", where);
  while (!queue.empty()) {
    const urdf::LinkConstSharedPtr link = queue.front();
    queue.pop_front();
    LinkInfo info;
    info.name = link->name;
    if (link->parent_joint) GALA_RETURN_IF_ERROR(add_parent_joint(*link->parent_joint, link_index, where, b, info));
    // links outside the cloud are kinematics only: their meshes are never looked at
    const bool surface = !options.surface_links || std::find(options.surface_links->begin(),
                                                             options.surface_links->end(),
                                                             info.name) != options.surface_links->end();
    if (surface) GALA_RETURN_IF_ERROR(add_link_geometry(*link, base_dir, options, where, cache, info));
    link_index[info.name] = int(b.links().size());
    b.links().push_back(std::move(info));
    for (const auto& child : link->child_links) queue.push_back(child);
  }
  GALA_RETURN_IF_ERROR(apply_mimics(*urdf_model, where, b));
  Status s = b.finalize();
  if (!s.is_ok()) return s.with(where);
  return model;
}

Result<std::shared_ptr<KinematicModel>> load_urdf(const fs::path& path, const ModelOptions& options) {
  ErrorContext where;
  where.path = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return not_found("URDF model not found", where);
  std::ifstream in(path, std::ios::binary);
  if (!in) return io_error("cannot open URDF model", where);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_urdf(buffer.str(), fs::absolute(path, ec).parent_path(), path.string(), options);
}

}  // namespace gala::embodiment
