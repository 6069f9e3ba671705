// MJCF → KinematicModel through MuJoCo 3 (the pinned wheel, cmake/FindGalaMuJoCo.cmake):
// bodies are links, hinge and slide joints positions (ball and free joints held at
// qpos0), geoms their surfaces, linear joint and tendon equalities mimic rules, and
// forward() runs mj_kinematics in a per-workspace mjData.
#include <mujoco/mujoco.h>

// older releases write major * 100 + minor * 10 + patch (2.2.2: 222), newer ones
// major * 1000000 + minor * 1000 + patch (3.17.0: 3017000)
#if !defined(mjVERSION_HEADER) || mjVERSION_HEADER < 300
#error "gala needs the MuJoCo 3 headers (Debian's libmujoco-dev is 2.2.2): run scripts/setup.sh, see docs/building.md"
#endif

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "core/log.h"
#include "embodiment/kinematics.h"
#include "embodiment/model_builder.h"

namespace gala::embodiment {

namespace fs = std::filesystem;

namespace {

class MjcfWorkspace : public Workspace {
 public:
  explicit MjcfWorkspace(const mjModel* m) : data(mj_makeData(m)) {}
  ~MjcfWorkspace() override { mj_deleteData(data); }
  MjcfWorkspace(const MjcfWorkspace&) = delete;
  MjcfWorkspace& operator=(const MjcfWorkspace&) = delete;
  mjData* data;
};

class MjcfModel : public KinematicModel {
 public:
  explicit MjcfModel(mjModel* m) : m_(m) {}
  ~MjcfModel() override { mj_deleteModel(m_); }
  MjcfModel(const MjcfModel&) = delete;
  MjcfModel& operator=(const MjcfModel&) = delete;

  std::unique_ptr<Workspace> make_workspace() const override {
    auto ws = std::make_unique<MjcfWorkspace>(m_);
    ws->q.assign(num_positions(), 0.0);
    ws->T_model_link.assign(num_links(), Eigen::Isometry3d::Identity());
    return ws;
  }

  void forward(std::span<const double> q, Workspace& ws_base) const override {
    auto& ws = dynamic_cast<MjcfWorkspace&>(ws_base);
    ws.q.assign(q.begin(), q.end());
    ws.q.resize(num_positions(), 0.0);
    apply_mimic(ws.q);
    mjData* d = ws.data;
    for (int i = 0; i < m_->nq; ++i) d->qpos[i] = m_->qpos0[i];
    for (int p = 0; p < num_positions(); ++p) d->qpos[qpos_adr_[p]] = ws.q[p];
    mj_kinematics(m_, d);
    ws.T_model_link.resize(num_links());
    for (int b = 1; b < m_->nbody; ++b) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation() = Eigen::Vector3d(d->xpos[3 * b], d->xpos[3 * b + 1], d->xpos[3 * b + 2]);
      T.linear() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->xmat + 9 * b);
      ws.T_model_link[b - 1] = T;
    }
  }

  // MuJoCo's body tree: a welded body (no joint) still has its parent body
  int parent_link(int link) const override { return m_->body_parentid[link + 1] - 1; }

  mjModel* m_;
  std::vector<int> qpos_adr_;  // per position
};

// ball and free joints have no position: forward() leaves them at qpos0
bool held(const mjModel* m, int j) { return m->jnt_type[j] == mjJNT_FREE || m->jnt_type[j] == mjJNT_BALL; }

Eigen::Isometry3d pose_of(const mjtNum* pos, const mjtNum* quat) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(pos[0], pos[1], pos[2]);
  T.linear() = Eigen::Quaterniond(quat[0], quat[1], quat[2], quat[3]).normalized().toRotationMatrix();
  return T;
}

// a closed capsule: sphere halves pushed apart along z by the half-length
geometry::TriangleMesh capsule(double radius, double half_length) {
  geometry::TriangleMesh s = geometry::TriangleMesh::sphere(radius, 3);
  for (int v = 0; v < s.num_vertices(); ++v) s.vertices(v, 2) += s.vertices(v, 2) >= 0 ? half_length : -half_length;
  return s;
}

Result<geometry::TriangleMesh> geom_mesh(const mjModel* m, int g, std::string* source) {
  const mjtNum* size = m->geom_size + 3 * g;
  switch (m->geom_type[g]) {
    case mjGEOM_SPHERE:
      *source = "sphere";
      return geometry::TriangleMesh::sphere(size[0]);
    case mjGEOM_CAPSULE:
      *source = "capsule";
      return capsule(size[0], size[1]);
    case mjGEOM_ELLIPSOID: {
      *source = "ellipsoid";
      geometry::TriangleMesh s = geometry::TriangleMesh::sphere(1.0, 3);
      s.scale({size[0], size[1], size[2]});
      return s;
    }
    case mjGEOM_CYLINDER:
      *source = "cylinder";
      return geometry::TriangleMesh::cylinder(size[0], 2 * size[1]);
    case mjGEOM_BOX:
      *source = "box";
      return geometry::TriangleMesh::box({2 * size[0], 2 * size[1], 2 * size[2]});
    case mjGEOM_MESH: {
      const int id = m->geom_dataid[g];
      const char* name = m->names + m->name_meshadr[id];
      *source = std::string("mesh ") + name;
      geometry::TriangleMesh mesh;
      const int nv = m->mesh_vertnum[id], nf = m->mesh_facenum[id];
      mesh.vertices.resize(nv, 3);
      const float* vert = m->mesh_vert + 3 * m->mesh_vertadr[id];
      for (int v = 0; v < nv; ++v) mesh.vertices.row(v) << vert[3 * v], vert[3 * v + 1], vert[3 * v + 2];
      mesh.faces.resize(nf, 3);
      const int* face = m->mesh_face + 3 * m->mesh_faceadr[id];
      for (int f = 0; f < nf; ++f) mesh.faces.row(f) << face[3 * f], face[3 * f + 1], face[3 * f + 2];
      return mesh;
    }
    default:
      return geometry::TriangleMesh{};  // planes and height fields have no end-effector surface
  }
}

std::string name_of(const mjModel* m, int adr) { return std::string(m->names + adr); }

// bodies other than the world are links, in MuJoCo's order (parents first)
void add_bodies(const mjModel* m, ModelBuilder& b) {
  for (int body = 1; body < m->nbody; ++body) {
    LinkInfo info;
    info.name = name_of(m, m->name_bodyadr[body]);
    if (info.name.empty()) info.name = "body" + std::to_string(body);
    b.links().push_back(std::move(info));
  }
}

std::string joint_name(const mjModel* m, int j) {
  const std::string name = name_of(m, m->name_jntadr[j]);
  return name.empty() ? "joint" + std::to_string(j) : name;
}

// hinge and slide joints, one position each, in MuJoCo's order; a body with several has
// one JointInfo per joint (all with that body as child link; the link's parent_joint is
// the first). Ball and free joints get none: they are held at qpos0 (a floating base
// moves its whole tree rigidly, so it moves no link relative to another of that tree; a
// ball joint is noted here and refused by Embodiment where it moves a cloud). Returns,
// per MuJoCo joint, its JointInfo index (-1 for held joints).
std::vector<int> add_joints(const mjModel* m, const fs::path& path, MjcfModel& model, ModelBuilder& b) {
  std::vector<int> index(size_t(m->njnt), -1);
  for (int j = 0; j < m->njnt; ++j) {
    const int type = m->jnt_type[j];
    const int body = m->jnt_bodyid[j];
    if (held(m, j)) {
      if (type == mjJNT_BALL)
        load_message(log::Level::kInfo,
                     fmt::format("{}: ball joint '{}' of body '{}' is held at the model's pose (gala reads hinge and "
                                 "slide joints)",
                                 path.string(), joint_name(m, j), b.links()[size_t(body - 1)].name));
      continue;
    }
    JointInfo info;
    info.name = joint_name(m, j);
    info.type = type == mjJNT_SLIDE ? JointType::kPrismatic
                                    : (m->jnt_limited[j] ? JointType::kRevolute : JointType::kContinuous);
    info.child_link = body - 1;
    info.parent_link = m->body_parentid[body] - 1;
    info.T_parent_joint = pose_of(m->body_pos + 3 * body, m->body_quat + 4 * body);
    info.T_parent_joint.translate(Eigen::Vector3d(m->jnt_pos[3 * j], m->jnt_pos[3 * j + 1], m->jnt_pos[3 * j + 2]));
    info.axis = Eigen::Vector3d(m->jnt_axis[3 * j], m->jnt_axis[3 * j + 1], m->jnt_axis[3 * j + 2]).normalized();
    info.limited = m->jnt_limited[j] != 0;
    info.lower = m->jnt_range[2 * j];
    info.upper = m->jnt_range[2 * j + 1];
    info.position = int(b.position_joint().size());
    index[size_t(j)] = int(b.joints().size());
    if (b.links()[body - 1].parent_joint < 0) b.links()[body - 1].parent_joint = int(b.joints().size());
    b.position_joint().push_back(int(b.joints().size()));
    model.qpos_adr_.push_back(m->jnt_qposadr[j]);
    b.joints().push_back(info);
  }
  return index;
}

// geoms: visual = no contacts (contype = conaffinity = 0), collision = the rest; if the
// model has none of the asked kind, all geoms are used
Status add_geoms(const mjModel* m, const fs::path& path, const ModelOptions& options, ModelBuilder& b) {
  auto is_visual = [&](int g) { return m->geom_contype[g] == 0 && m->geom_conaffinity[g] == 0; };
  bool any = false;
  for (int g = 0; g < m->ngeom; ++g)
    any |= m->geom_bodyid[g] > 0 && is_visual(g) == (options.geometry == GeometrySource::kVisual);
  if (!any)
    load_message(log::Level::kInfo, fmt::format("{}: no {} geoms, using all geoms", path.string(),
                                                options.geometry == GeometrySource::kVisual ? "visual" : "collision"));
  std::map<int, CheckedMesh> mesh_cache;  // by mesh asset: checked once
  for (int g = 0; g < m->ngeom; ++g) {
    const int body = m->geom_bodyid[g];
    if (body == 0) continue;
    if (any && is_visual(g) != (options.geometry == GeometrySource::kVisual)) continue;
    LinkInfo& link = b.links()[body - 1];
    if (options.surface_links && std::find(options.surface_links->begin(), options.surface_links->end(), link.name) ==
                                     options.surface_links->end())
      continue;  // kinematics only (compile_cloud_links made its geoms placeholders)
    std::string source;
    CheckedMesh checked;
    if (m->geom_type[g] == mjGEOM_MESH) {
      const int id = m->geom_dataid[g];
      auto it = mesh_cache.find(id);
      if (it == mesh_cache.end()) {
        GALA_ASSIGN_OR_RETURN(geometry::TriangleMesh mesh, geom_mesh(m, g, &source));
        it = mesh_cache
                 .emplace(id, check_mesh(std::move(mesh), link.name, path.string() + " (" + source + ")",
                                         options.repair_meshes))
                 .first;
      }
      source = std::string("mesh ") + (m->names + m->name_meshadr[id]);
      checked = it->second;
    } else {
      GALA_ASSIGN_OR_RETURN(checked.mesh, geom_mesh(m, g, &source));
      checked.closed = true;
    }
    add_link_surface(link, checked.mesh.transformed(pose_of(m->geom_pos + 3 * g, m->geom_quat + 4 * g)), source,
                     checked.closed);
  }
  return Status::ok();
}

// the linear part of an equality's polynomial (eq_data holds its 5 coefficients first);
// a warning when the higher terms are not zero
double linear_part(const mjtNum* c, const fs::path& path, const std::string& what) {
  if (c[2] != 0 || c[3] != 0 || c[4] != 0)
    load_message(log::Level::kWarning,
                 fmt::format("{}: {} is not linear; using its linear part", path.string(), what));
  return c[1];
}

// follower = multiplier * leader + offset, in model positions; `index` maps MuJoCo joint
// ids to JointInfo indices (MuJoCo couples only hinge and slide joints, which all have one)
void set_mimic(ModelBuilder& b, const std::vector<int>& index, int follower_mj, int leader_mj, double multiplier,
               double offset) {
  const int follower_joint = index[size_t(follower_mj)], leader_joint = index[size_t(leader_mj)];
  if (follower_joint < 0 || leader_joint < 0) return;
  JointInfo& follower = b.joints()[follower_joint];
  follower.mimic_of = b.joints()[leader_joint].position;
  follower.multiplier = multiplier;
  follower.offset = offset;
}

// the joints and coefficients of a fixed tendon (length = sum coef_i q_i); false for a
// spatial tendon (sites, geoms, pulleys)
bool fixed_tendon(const mjModel* m, int t, std::vector<std::pair<int, double>>* joints) {
  joints->clear();
  for (int w = m->tendon_adr[t]; w < m->tendon_adr[t] + m->tendon_num[t]; ++w) {
    if (m->wrap_type[w] != mjWRAP_JOINT) return false;
    joints->emplace_back(m->wrap_objid[w], m->wrap_prm[w]);
  }
  return true;
}

// linear joint equalities become mimic rules: (q1 - q1_0) = c0 + c1 (q2 - q2_0)
void add_joint_equality(const mjModel* m, int e, const fs::path& path, const std::vector<int>& index,
                        ModelBuilder& b) {
  const int j1 = m->eq_obj1id[e], j2 = m->eq_obj2id[e];
  if (j2 < 0) return;  // a joint held at a constant: not a coupling
  const mjtNum* c = m->eq_data + mjNEQDATA * e;
  const double c1 = linear_part(c, path, "joint equality on '" + joint_name(m, j1) + "'");
  const double q1_0 = m->qpos0[m->jnt_qposadr[j1]], q2_0 = m->qpos0[m->jnt_qposadr[j2]];
  set_mimic(b, index, j1, j2, c1, c[0] + q1_0 - c1 * q2_0);
}

// tendon equalities over fixed tendons, (L1 - L1_0) = c0 + c1 (L2 - L2_0), become mimic
// rules where they couple two joints: two one-joint tendons (tendon1's joint follows
// tendon2's), or tendon1 alone over two joints (held at its length: the second joint
// follows the first). Other tendon equalities are not read: state them as couplings.
void add_tendon_equality(const mjModel* m, int e, const fs::path& path, const std::vector<int>& index,
                         ModelBuilder& b) {
  const int t1 = m->eq_obj1id[e], t2 = m->eq_obj2id[e];
  const std::string name = name_of(m, m->name_tendonadr[t1]);
  const mjtNum* c = m->eq_data + mjNEQDATA * e;
  auto q0 = [&](int j) { return m->qpos0[m->jnt_qposadr[j]]; };
  std::vector<std::pair<int, double>> a, l;
  const bool fixed = fixed_tendon(m, t1, &a) && (t2 < 0 || fixed_tendon(m, t2, &l));
  if (fixed && t2 >= 0 && a.size() == 1 && l.size() == 1 && a[0].second != 0) {
    // a (q1 - q1_0) = c0 + c1 b (q2 - q2_0)
    const auto [j1, ca] = a[0];
    const auto [j2, cb] = l[0];
    const double mult = linear_part(c, path, "tendon equality on '" + name + "'") * cb / ca;
    set_mimic(b, index, j1, j2, mult, q0(j1) + c[0] / ca - mult * q0(j2));
  } else if (fixed && t2 < 0 && a.size() == 2 && a[1].second != 0) {
    // ca (qa - qa_0) + cb (qb - qb_0) = c0
    const auto [ja, ca] = a[0];
    const auto [jb, cb] = a[1];
    set_mimic(b, index, jb, ja, -ca / cb, q0(jb) + c[0] / cb + ca / cb * q0(ja));
  } else {
    load_message(log::Level::kWarning,
                 fmt::format("{}: tendon equality on '{}' does not couple two joints through fixed tendons; "
                             "not read (state the coupling in the spec's couplings)",
                             path.string(), name));
  }
}

// active joint and tendon equalities; connect and weld constraints close loops that
// forward kinematics does not solve: the spec's couplings state them
void add_equality_mimics(const mjModel* m, const fs::path& path, const std::vector<int>& index, ModelBuilder& b) {
  for (int e = 0; e < m->neq; ++e) {
    if (!m->eq_active0[e]) continue;
    if (m->eq_type[e] == mjEQ_JOINT) add_joint_equality(m, e, path, index, b);
    if (m->eq_type[e] == mjEQ_TENDON) add_tendon_equality(m, e, path, index, b);
  }
}

}  // namespace

namespace {

std::string text_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// `name="value"` or `name='value'` attributes of an XML text, in order
std::vector<std::pair<std::string, std::string>> path_attributes(const std::string& xml) {
  static const std::regex kAttribute(R"re((^|[\s<])(file|meshdir|assetdir)\s*=\s*("([^"]*)"|'([^']*)'))re");
  std::vector<std::pair<std::string, std::string>> out;
  for (std::sregex_iterator it(xml.begin(), xml.end(), kAttribute), end; it != end; ++it)
    out.emplace_back((*it)[2].str(), (*it)[4].matched ? (*it)[4].str() : (*it)[5].str());
  return out;
}

}  // namespace

Status mjcf_inputs(const fs::path& model_path, LoadInputs* inputs) {
  const fs::path model_dir = fs::absolute(model_path).parent_path();
  std::vector<fs::path> dirs{model_dir};  // meshdir/assetdir values seen so far, then the model's folder
  std::vector<fs::path> queue{fs::absolute(model_path)};
  std::error_code ec;
  for (size_t next = 0; next < queue.size() && next < 256; ++next) {
    const fs::path file = queue[next];
    for (const auto& [name, value] : path_attributes(text_of(file))) {
      if (name != "file") {
        dirs.push_back(fs::path(value).is_absolute() ? fs::path(value) : model_dir / value);
        continue;
      }
      std::vector<fs::path> candidates{file.parent_path() / value};
      for (const auto& d : dirs) candidates.push_back(d / value);
      bool found = false;
      for (const auto& c : candidates) {
        const fs::path p = c.lexically_normal();
        const bool exists = fs::is_regular_file(p, ec);
        found |= exists;
        auto& list = exists ? inputs->read : inputs->absent;
        if (std::find(list.begin(), list.end(), p) == list.end()) list.push_back(p);
        // an included model is scanned too (meshes, further includes)
        if (exists && p.extension() == ".xml" && std::find(queue.begin(), queue.end(), p) == queue.end())
          queue.push_back(p);
      }
      if (!found) return not_found("MJCF file '" + value + "' not found", {.path = file.string()});
    }
  }
  return Status::ok();
}

std::string mjcf_binary(const KinematicModel& model) {
  const auto* m = dynamic_cast<const MjcfModel*>(&model);
  if (!m) return {};
  std::string out(size_t(mj_sizeModel(m->m_)), '\0');
  mj_saveModel(m->m_, nullptr, out.data(), mjtSize(out.size()));
  return out;
}

Result<std::shared_ptr<KinematicModel>> mjcf_from_binary(std::string_view bytes) {
  if (bytes.size() > size_t(std::numeric_limits<mjtSize>::max())) return invalid_argument("cached MuJoCo model too large");
  mjModel* raw = mj_loadModelBuffer(bytes.data(), mjtSize(bytes.size()));
  if (!raw) return invalid_argument(std::string("MuJoCo ") + mj_versionString() + " rejected the cached model");
  auto model = std::make_shared<MjcfModel>(raw);
  ModelBuilder{*model}.format() = ModelFormat::kMjcf;
  for (int j = 0; j < raw->njnt; ++j)  // per position, as add_joints made them
    if (!held(raw, j)) model->qpos_adr_.push_back(raw->jnt_qposadr[j]);
  return std::shared_ptr<KinematicModel>(model);
}

std::vector<HeldJoint> mjcf_held_joints(const KinematicModel& model) {
  std::vector<HeldJoint> out;
  const auto* mm = dynamic_cast<const MjcfModel*>(&model);
  if (!mm) return out;
  const mjModel* m = mm->m_;
  for (int j = 0; j < m->njnt; ++j)
    if (held(m, j))
      out.push_back({joint_name(m, j), m->jnt_type[j] == mjJNT_FREE ? "free" : "ball", m->jnt_bodyid[j] - 1});
  return out;
}

namespace {

std::string mj_string(const mjString* s) {
  const char* c = s ? mjs_getString(s) : nullptr;
  return c ? c : "";
}

// the asset name a geom's meshname refers to: the mesh's name, else its file's stem
std::string mesh_asset_name(mjsElement* mesh_element) {
  const std::string name = mj_string(mjs_getName(mesh_element));
  return name.empty() ? fs::path(mj_string(mjs_asMesh(mesh_element)->file)).stem().string() : name;
}

// MuJoCo's model for kinematics and the cloud links only: the geoms of every other body
// become 5 mm spheres (keeping mass for MuJoCo's checks; body frames do not depend on
// geoms) and mesh assets that no remaining geom or site uses are dropped before compiling,
// so their files are never read: a missing leg or arm mesh is harmless.
mjModel* compile_cloud_links(const fs::path& path, const std::vector<std::string>& surface_links, char* error,
                             int error_size) {
  mjSpec* spec = mj_parseXML(path.string().c_str(), nullptr, error, error_size);
  if (!spec) return nullptr;
  mjsBody* world = mjs_findBody(spec, "world");
  std::vector<std::string> used;  // mesh names still referenced
  for (mjsElement* el = mjs_firstChild(world, mjOBJ_GEOM, 1); el; el = mjs_nextChild(world, el, 1)) {
    mjsGeom* g = mjs_asGeom(el);
    const mjsBody* body = mjs_getParent(el);
    const std::string body_name = body ? mj_string(mjs_getName(body->element)) : "";
    if (body != world && std::find(surface_links.begin(), surface_links.end(), body_name) != surface_links.end()) {
      used.push_back(mj_string(g->meshname));
      continue;
    }
    g->type = mjGEOM_SPHERE;
    g->size[0] = 0.005;
    g->fromto[0] = std::numeric_limits<double>::quiet_NaN();  // unset: spheres take no fromto
    mjs_setString(g->meshname, "");
    mjs_setString(g->hfieldname, "");
  }
  for (mjsElement* el = mjs_firstChild(world, mjOBJ_SITE, 1); el; el = mjs_nextChild(world, el, 1))
    used.push_back(mj_string(mjs_asSite(el)->meshname));
  std::vector<mjsElement*> unused;
  for (mjsElement* el = mjs_firstElement(spec, mjOBJ_MESH); el; el = mjs_nextElement(spec, el))
    if (std::find(used.begin(), used.end(), mesh_asset_name(el)) == used.end()) unused.push_back(el);
  for (mjsElement* el : unused) mjs_delete(spec, el);
  mjModel* m = mj_compile(spec, nullptr);
  if (!m) std::snprintf(error, size_t(error_size), "%s", mjs_getError(spec));
  mj_deleteSpec(spec);
  return m;
}

}  // namespace

Result<std::shared_ptr<KinematicModel>> load_mjcf(const fs::path& path, const ModelOptions& options) {
  ErrorContext where;
  where.path = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return not_found("MJCF model not found", where);
  if (options.inputs && !mjcf_inputs(path, options.inputs).is_ok()) options.inputs->complete = false;
  char error[1024] = {0};
  mjModel* raw = options.surface_links ? compile_cloud_links(path, *options.surface_links, error, sizeof(error))
                                       : mj_loadXML(path.string().c_str(), nullptr, error, sizeof(error));
  // MuJoCo's own words, with the version that refused the model (a model written for a
  // newer MuJoCo fails on an unknown attribute)
  if (!raw) return invalid_argument(fmt::format("malformed MJCF (MuJoCo {}): {}", mj_versionString(), error), where);
  auto model = std::make_shared<MjcfModel>(raw);
  const mjModel* m = raw;
  ModelBuilder b{*model};
  b.format() = ModelFormat::kMjcf;
  b.source_path() = path;

  add_bodies(m, b);
  const std::vector<int> joint_index = add_joints(m, path, *model, b);
  GALA_RETURN_IF_ERROR(add_geoms(m, path, options, b));
  add_equality_mimics(m, path, joint_index, b);
  Status s = b.finalize();
  if (!s.is_ok()) return s.with(where);
  return std::shared_ptr<KinematicModel>(model);
}

}  // namespace gala::embodiment
