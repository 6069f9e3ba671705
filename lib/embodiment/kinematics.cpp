// Tree forward kinematics, mimic rules and name lookups shared by the URDF and MJCF
// models.
#include "embodiment/kinematics.h"

#include <algorithm>
#include <cmath>

#include "core/log.h"
#include "embodiment/mesh_repair.h"
#include "embodiment/model_builder.h"

namespace gala::embodiment {

int KinematicModel::find_link(std::string_view name) const {
  for (int i = 0; i < num_links(); ++i)
    if (links_[i].name == name) return i;
  return -1;
}

int KinematicModel::find_joint(std::string_view name) const {
  for (int i = 0; i < int(joints_.size()); ++i)
    if (joints_[i].name == name) return i;
  return -1;
}

int KinematicModel::parent_link(int link) const {
  const int j = links_[link].parent_joint;
  return j < 0 ? -1 : joints_[j].parent_link;
}

int KinematicModel::find_position(std::string_view name) const {
  const int j = find_joint(name);
  return j < 0 ? -1 : joints_[j].position;
}

std::vector<double> KinematicModel::neutral() const {
  std::vector<double> q(num_positions(), 0.0);
  for (int i = 0; i < num_positions(); ++i) {
    const JointInfo& j = position_joint(i);
    if (j.limited) q[i] = std::clamp(0.0, j.lower, j.upper);
  }
  apply_mimic(q);
  return q;
}

Status KinematicModel::add_coupling(const std::string& joint, const std::string& follows, double multiplier,
                                    double offset) {
  const int j = find_joint(joint), f = find_joint(follows);
  if (j < 0) return not_found("coupling: unknown joint '" + joint + "'");
  if (f < 0) return not_found("coupling: unknown joint '" + follows + "'");
  if (joints_[j].position < 0 || joints_[f].position < 0)
    return invalid_argument("coupling: '" + joint + "' and '" + follows + "' must both be movable joints");
  joints_[j].mimic_of = joints_[f].position;
  joints_[j].multiplier = multiplier;
  joints_[j].offset = offset;
  return finalize();
}

Status KinematicModel::finalize() {
  fk_steps_.clear();
  fk_steps_.reserve(joints_.size());
  for (const JointInfo& j : joints_) {
    FkStep& f = fk_steps_.emplace_back();
    f.R0 = j.T_parent_joint.linear();
    f.t0 = j.T_parent_joint.translation();
    Eigen::Matrix3d K;
    K << 0, -j.axis.z(), j.axis.y(), j.axis.z(), 0, -j.axis.x(), -j.axis.y(), j.axis.x(), 0;
    f.R0K = f.R0 * K;
    f.R0K2 = f.R0K * K;
    f.R0a = f.R0 * j.axis;
    f.parent_link = j.parent_link;
    f.child_link = j.child_link;
    f.position = j.position;
    f.type = j.type;
  }
  // depth-first so that a mimic source is always computed before its followers
  mimic_order_.clear();
  const int n = num_positions();
  std::vector<int> state(n, 0);  // 0 new, 1 visiting, 2 done
  std::vector<int> stack;
  for (int start = 0; start < n; ++start) {
    int p = start;
    stack.clear();
    while (p >= 0 && state[p] == 0) {
      state[p] = 1;
      stack.push_back(p);
      p = position_joint(p).mimic_of;
    }
    if (p >= 0 && state[p] == 1)
      return invalid_argument("mimic/coupling cycle through joint '" + position_joint(p).name + "'");
    for (auto it = stack.rbegin(); it != stack.rend(); ++it) {
      state[*it] = 2;
      if (position_joint(*it).mimic_of >= 0) mimic_order_.push_back(*it);
    }
  }
  return Status::ok();
}

void KinematicModel::apply_mimic(std::vector<double>& q) const {
  for (int p : mimic_order_) {
    const JointInfo& j = position_joint(p);
    q[p] = j.multiplier * q[j.mimic_of] + j.offset;
  }
}

std::unique_ptr<Workspace> KinematicModel::make_workspace() const {
  auto ws = std::make_unique<Workspace>();
  ws->q.assign(num_positions(), 0.0);
  ws->T_model_link.assign(num_links(), Eigen::Isometry3d::Identity());
  return ws;
}

void KinematicModel::forward(std::span<const double> q, Workspace& ws) const {
  ws.q.assign(q.begin(), q.end());
  ws.q.resize(num_positions(), 0.0);
  apply_mimic(ws.q);
  ws.T_model_link.resize(num_links());
  ws.T_model_link[0].setIdentity();
  // T_model_child = T_model_parent * T_parent_joint * motion(q), with the joint's constant
  // factors multiplied out at load (FkStep): one sincos and two 3x3 products per hinge
  for (const FkStep& f : fk_steps_) {
    const Eigen::Isometry3d& P = ws.T_model_link[size_t(f.parent_link)];
    Eigen::Isometry3d& C = ws.T_model_link[size_t(f.child_link)];
    Eigen::Vector3d t = f.t0;
    if (f.position < 0) {
      C.linear().noalias() = P.linear() * f.R0;
    } else if (f.type == JointType::kPrismatic) {
      C.linear().noalias() = P.linear() * f.R0;
      t += ws.q[size_t(f.position)] * f.R0a;
    } else {
      double s = 0, c = 1;
      ::sincos(ws.q[size_t(f.position)], &s, &c);
      const Eigen::Matrix3d R = f.R0 + s * f.R0K + (1.0 - c) * f.R0K2;
      C.linear().noalias() = P.linear() * R;
    }
    C.translation().noalias() = P.linear() * t;
    C.translation() += P.translation();
  }
}

Result<std::shared_ptr<KinematicModel>> load_model(const std::filesystem::path& path, ModelFormat format,
                                                   const ModelOptions& options) {
  MeshWarnings warnings(path.string());  // MJCF mesh warnings too (the URDF loader opens its own)
  return format == ModelFormat::kMjcf ? load_mjcf(path, options) : load_urdf(path, options);
}

namespace {
thread_local std::vector<LoadMessage>* t_load_messages = nullptr;
thread_local MeshWarnings* t_mesh_warnings = nullptr;

// a mesh warning: to the open MeshWarnings, else logged at once
void mesh_warning(const std::string& link, std::string text) {
  if (!MeshWarnings::add(link, text)) load_message(log::Level::kWarning, std::move(text));
}
}  // namespace

MeshWarnings::MeshWarnings(std::string model) : model_(std::move(model)) {
  if (!t_mesh_warnings) {
    t_mesh_warnings = this;
    outermost_ = true;
  }
}

MeshWarnings::~MeshWarnings() {
  if (!outermost_) return;
  t_mesh_warnings = nullptr;
  if (count_ == 0) return;
  const size_t m = links_.size();
  load_message(log::Level::kWarning, fmt::format("{}: {} mesh warning{} in {} link{}, first: {}", model_, count_,
                                                 count_ == 1 ? "" : "s", m, m == 1 ? "" : "s", first_));
}

bool MeshWarnings::add(const std::string& link, std::string text) {
  MeshWarnings* w = t_mesh_warnings;
  if (!w) return false;
  if (std::find(w->links_.begin(), w->links_.end(), link) == w->links_.end()) w->links_.push_back(link);
  if (w->count_++ == 0) w->first_ = text;
  load_message(log::Level::kDebug, std::move(text));
  return true;
}

CheckedMesh check_mesh(geometry::TriangleMesh mesh, const std::string& link, const std::string& source, bool repair) {
  CheckedMesh out;
  if (!repair) {
    out.mesh = std::move(mesh);
    return out;
  }
  MeshRepairReport report;
  auto fixed = repair_mesh(mesh, &report);
  if (!fixed.is_ok()) {
    mesh_warning(link, fmt::format("link '{}': mesh {} could not be repaired ({}); using it as loaded", link, source,
                                   fixed.status().message()));
    out.mesh = std::move(mesh);
    return out;
  }
  if (report.degenerate_faces_removed)
    mesh_warning(link, fmt::format("link '{}': mesh {}: removed {} degenerate faces", link, source,
                                   report.degenerate_faces_removed));
  if (report.orientation_fixed)
    mesh_warning(link, fmt::format("link '{}': mesh {}: faces were not consistently oriented outward; re-oriented",
                                   link, source));
  if (!report.closed)
    mesh_warning(link,
                 fmt::format("link '{}': mesh {}: surface is not closed (border edges); buried-point culling skips it",
                             link, source));
  out.mesh = std::move(fixed).value();
  out.closed = report.closed;
  return out;
}

void load_message(log::Level level, std::string text) {
  if (log::level() <= level) log::write(level, text);
  if (t_load_messages) t_load_messages->push_back({level, std::move(text)});
}

LoadMessages::LoadMessages() : previous_(t_load_messages) { t_load_messages = &messages_; }
LoadMessages::~LoadMessages() { t_load_messages = previous_; }

void add_link_surface(LinkInfo& link, const geometry::TriangleMesh& part, const std::string& source, bool closed) {
  if (part.empty()) return;
  link.surface.append(part);
  link.sources.push_back(source);
  link.closed = link.closed && closed;
}

}  // namespace gala::embodiment
