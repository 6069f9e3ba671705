// Embodiment loading (spec names checked against the model), joint binding, limits and
// per-frame clouds.
#include "embodiment/embodiment.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include <Eigen/SVD>
#include <fmt/format.h>

#include "embodiment/model_builder.h"
#include "embodiment/startup_cache.h"

namespace gala::embodiment {

namespace {

std::string joint_list(const KinematicModel& m) {
  std::string out;
  for (int i = 0; i < m.num_positions(); ++i) out += (i ? ", " : "") + m.position_joint(i).name;
  return out;
}

std::string link_list(const KinematicModel& m) {
  std::string out;
  for (int i = 0; i < m.num_links(); ++i) out += (i ? ", " : "") + m.link(i).name;
  return out;
}

Status spec_error(const EmbodimentSpec& spec, const std::string& field, const std::string& what) {
  ErrorContext w;
  w.path = spec.spec_path.string();
  w.field = field;
  return invalid_argument("invalid embodiment spec: " + field + ": " + what, w);
}

// the spec's model, with the spec's path on errors that name no file; from the cache
// entry when it has one, else loaded and recorded for the entry
Result<std::shared_ptr<KinematicModel>> load_spec_model(const EmbodimentSpec& spec, const LoadOptions& options,
                                                        const std::optional<CachedEmbodiment>& cached,
                                                        StartupCache& cache) {
  if (cached) return cached->model;
  ModelOptions mo;
  mo.geometry = spec.geometry;
  mo.mesh_search_path = spec.mesh_search_path;
  mo.repair_meshes = options.repair_meshes;
  if (!options.all_link_geometry) {
    // only the cloud links get surfaces; the rest of a whole-robot model is kinematics
    std::vector<std::string> links;
    for (const Side s : kSides)
      if (spec.has_side(s)) links.insert(links.end(), spec.side(s).links.begin(), spec.side(s).links.end());
    mo.surface_links = std::move(links);
  }
  LoadInputs inputs;
  if (cache.enabled()) mo.inputs = &inputs;
  LoadMessages messages;
  auto loaded = load_model(spec.model_path, spec.model_format, mo);
  if (!loaded.is_ok()) {
    Status s = loaded.status();
    if (s.where().path.empty()) s.with_path(spec.model_path.string());
    return s;
  }
  cache.begin_store(**loaded, inputs, messages.messages());
  return std::move(loaded).value();
}

// the joint exists and is not fixed
Status check_movable(const EmbodimentSpec& spec, const KinematicModel& m, const std::string& joint,
                     const std::string& field) {
  const int j = m.find_joint(joint);
  if (j < 0) return spec_error(spec, field, "unknown joint '" + joint + "' (model joints: " + joint_list(m) + ")");
  if (m.joints()[j].position < 0) return spec_error(spec, field, "joint '" + joint + "' is fixed");
  return Status::ok();
}

// a joint driven by a mimic tag (or a coupling, checked below) cannot also be set from the log
Status check_not_driven(const EmbodimentSpec& spec, const KinematicModel& m, const std::string& joint,
                        const std::string& field) {
  const JointInfo& j = m.joints()[m.find_joint(joint)];
  if (j.mimic_of >= 0)
    return spec_error(spec, field,
                      "joint '" + joint + "' follows '" + m.position_joint(j.mimic_of).name +
                          "' (mimic); map the joint it follows instead");
  return Status::ok();
}

// each mapped joint moves, follows no other and is mapped once
Status check_joint_map(const EmbodimentSpec& spec, const KinematicModel& m) {
  for (size_t i = 0; i < spec.joint_map.size(); ++i) {
    const std::string field = fmt::format("/joint_map/{}/joint", i);
    GALA_RETURN_IF_ERROR(check_movable(spec, m, spec.joint_map[i].joint, field));
    GALA_RETURN_IF_ERROR(check_not_driven(spec, m, spec.joint_map[i].joint, field));
    for (size_t k = 0; k < i; ++k)
      if (spec.joint_map[k].joint == spec.joint_map[i].joint)
        return spec_error(
            spec, field,
            "joint '" + spec.joint_map[i].joint + "' is already mapped by /joint_map/" + std::to_string(k));
  }
  return Status::ok();
}

// couplings between movable joints that the log does not set
Status add_couplings(const EmbodimentSpec& spec, KinematicModel& model) {
  const KinematicModel& m = model;
  for (size_t i = 0; i < spec.couplings.size(); ++i) {
    const Coupling& c = spec.couplings[i];
    GALA_RETURN_IF_ERROR(check_movable(spec, m, c.joint, fmt::format("/couplings/{}/joint", i)));
    GALA_RETURN_IF_ERROR(check_movable(spec, m, c.follows, fmt::format("/couplings/{}/follows", i)));
    for (size_t k = 0; k < spec.joint_map.size(); ++k)
      if (spec.joint_map[k].joint == c.joint)
        return spec_error(spec, fmt::format("/couplings/{}/joint", i),
                          "joint '" + c.joint + "' is set from the log by /joint_map/" + std::to_string(k) +
                              " and cannot also follow '" + c.follows + "'");
    Status s = model.add_coupling(c.joint, c.follows, c.multiplier, c.offset);
    if (!s.is_ok()) return spec_error(spec, fmt::format("/couplings/{}", i), s.message());
  }
  return Status::ok();
}

// the model positions of the gripper's joints (none without a gripper mapping)
Result<std::vector<int>> gripper_positions(const EmbodimentSpec& spec, const KinematicModel& m) {
  std::vector<int> out;
  if (spec.gripper) {
    for (size_t i = 0; i < spec.gripper->joints.size(); ++i) {
      const std::string field = fmt::format("/gripper/joints/{}/joint", i);
      GALA_RETURN_IF_ERROR(check_movable(spec, m, spec.gripper->joints[i].joint, field));
      GALA_RETURN_IF_ERROR(check_not_driven(spec, m, spec.gripper->joints[i].joint, field));
      out.push_back(m.find_position(spec.gripper->joints[i].joint));
    }
  }
  return out;
}

// a side's root, links (each with a surface) and tip links exist in the model; `base` is its pointer
Status check_side_links(const EmbodimentSpec& spec, const KinematicModel& m, const SideSpec& side,
                        const std::string& base) {
  if (m.find_link(side.root_link) < 0)
    return spec_error(spec, base + "/root_link",
                      "unknown link '" + side.root_link + "' (model links: " + link_list(m) + ")");
  for (size_t i = 0; i < side.links.size(); ++i) {
    const int l = m.find_link(side.links[i]);
    const std::string field = fmt::format("{}/links/{}", base, i);
    if (l < 0)
      return spec_error(spec, field, "unknown link '" + side.links[i] + "' (model links: " + link_list(m) + ")");
    if (m.link(l).surface.empty())
      return spec_error(spec, field,
                        "link '" + side.links[i] + "' has no " +
                            (spec.geometry == GeometrySource::kVisual ? "visual" : "collision") + " geometry in " +
                            spec.model_path.string());
  }
  for (size_t i = 0; i < side.tip_links.size(); ++i)
    if (std::find(side.links.begin(), side.links.end(), side.tip_links[i]) == side.links.end())
      return spec_error(spec, fmt::format("{}/tip_links/{}", base, i),
                        "tip link '" + side.tip_links[i] + "' is not one of the side's links");
  return Status::ok();
}

// the links from `link` up to the top of its tree (the root link; MJCF: a body on the
// world), `link` first
std::vector<int> links_to_top(const KinematicModel& m, int link) {
  std::vector<int> out;
  for (int guard = 0; link >= 0 && guard <= m.num_links(); ++guard) {
    out.push_back(link);
    link = m.parent_link(link);
  }
  return out;
}

// Which joints move one link relative to another: those of the links on one link's path
// to the top of the tree but not on the other's. A link's joints are every joint whose
// child it is: one per URDF link (its parent joint), any number per MJCF body (several
// hinges or slides all move it; a welded body has none, its parent link is still
// followed). Ball and free joints (MJCF) have no position: one on such a path is an error.
class JointsBetween {
 public:
  JointsBetween(const EmbodimentSpec& spec, const KinematicModel& m)
      : spec_(spec), m_(m), link_joints_(size_t(m.num_links())), held_(mjcf_held_joints(m)),
        needed_(m.joints().size(), 0) {
    for (size_t j = 0; j < m.joints().size(); ++j) link_joints_[size_t(m.joints()[j].child_link)].push_back(int(j));
  }

  // marks the joints between links a and b; `field` and `what` name a and b in errors
  Status mark(int a, int b, const std::string& field, const std::string& what) {
    const std::vector<int> pa = links_to_top(m_, a), pb = links_to_top(m_, b);
    for (const auto& [path, other] : {std::pair{&pa, &pb}, std::pair{&pb, &pa}})
      for (int l : *path) {
        if (std::find(other->begin(), other->end(), l) != other->end()) continue;  // a common ancestor
        for (int j : link_joints_[size_t(l)]) needed_[size_t(j)] = 1;
        for (const HeldJoint& h : held_)
          if (h.link == l)
            return spec_error(spec_, field,
                              fmt::format("{} through {} joint '{}' (body '{}'), which gala holds at the model's pose: "
                                          "it reads hinge and slide joints only",
                                          what, h.type, h.name, m_.link(l).name));
      }
    return Status::ok();
  }

  // per position: its joint was marked, or it is the source of a marked one's mimic rule
  // or coupling (closed transitively)
  std::vector<char> positions() const {
    std::vector<char> out(size_t(m_.num_positions()), 0);
    for (int p = 0; p < m_.num_positions(); ++p)
      out[size_t(p)] = needed_[size_t(&m_.position_joint(p) - m_.joints().data())];
    for (bool changed = true; changed;) {
      changed = false;
      for (int p = 0; p < m_.num_positions(); ++p) {
        const int src = m_.position_joint(p).mimic_of;
        if (out[size_t(p)] && src >= 0 && !out[size_t(src)]) {
          out[size_t(src)] = 1;
          changed = true;
        }
      }
    }
    return out;
  }

 private:
  const EmbodimentSpec& spec_;
  const KinematicModel& m_;
  std::vector<std::vector<int>> link_joints_;  // per link: the joints whose child it is
  std::vector<HeldJoint> held_;
  std::vector<char> needed_;  // per joint
};

// per position whether it moves a cloud link relative to its root link or the root link
// relative to a kinematic wrist pose's base, closed over mimic sources and couplings.
// Errors: a ball or free joint (held at the model's pose) moves one of them.
Result<std::vector<char>> needed_positions(const EmbodimentSpec& spec, const KinematicModel& m,
                                           const int base_link[2]) {
  JointsBetween between(spec, m);
  for (const Side s : kSides) {
    if (!spec.has_side(s)) continue;
    const SideSpec& side = spec.side(s);
    const std::string base = std::string("/sides/") + to_string(s);
    const int root = m.find_link(side.root_link);
    for (size_t i = 0; i < side.links.size(); ++i)
      GALA_RETURN_IF_ERROR(
          between.mark(m.find_link(side.links[i]), root, fmt::format("{}/links/{}", base, i),
                       fmt::format("link '{}' moves relative to root link '{}'", side.links[i], side.root_link)));
    if (side.wrist_pose && side.wrist_pose->from == WristPoseSpec::From::kKinematics) {
      const int b = base_link[size_t(index_of(s))];
      GALA_RETURN_IF_ERROR(between.mark(
          b, root, base + "/wrist_pose" + (side.wrist_pose->base_link.empty() ? "" : "/base_link"),
          fmt::format("root link '{}' moves relative to the wrist pose's base link '{}'", side.root_link,
                      m.link(b).name)));
    }
  }
  return between.positions();
}

// a side's wrist pose base link (model root without one), checked against the model
Result<int> wrist_base(const EmbodimentSpec& spec, const KinematicModel& m, const SideSpec& side,
                       const std::string& base) {
  if (!side.wrist_pose || side.wrist_pose->base_link.empty()) return 0;
  const int l = m.find_link(side.wrist_pose->base_link);
  if (l < 0)
    return spec_error(spec, base + "/wrist_pose/base_link",
                      "unknown link '" + side.wrist_pose->base_link + "' (model links: " + link_list(m) + ")");
  return l;
}

}  // namespace

Result<std::shared_ptr<const Embodiment>> Embodiment::load(const std::filesystem::path& path,
                                                           const LoadOptions& options) {
  GALA_ASSIGN_OR_RETURN(EmbodimentSpec spec, load_spec(path, options.model_dir));
  return from_spec(std::move(spec), options);
}

Result<std::shared_ptr<const Embodiment>> Embodiment::from_spec(EmbodimentSpec spec, const LoadOptions& options) {
  const int num_points = options.points > 0 ? options.points : spec.points;
  StartupCache cache(spec, options, num_points);
  const std::optional<CachedEmbodiment> cached = cache.lookup();
  GALA_ASSIGN_OR_RETURN(std::shared_ptr<KinematicModel> model, load_spec_model(spec, options, cached, cache));
  const KinematicModel& m = *model;

  GALA_RETURN_IF_ERROR(check_joint_map(spec, m));
  GALA_RETURN_IF_ERROR(add_couplings(spec, *model));
  Embodiment e;
  GALA_ASSIGN_OR_RETURN(e.gripper_position_, gripper_positions(spec, m));
  for (size_t i = 0; i < spec.finger_joints.size(); ++i)
    GALA_RETURN_IF_ERROR(check_movable(spec, m, spec.finger_joints[i], fmt::format("/finger_joints/{}", i)));

  e.num_points_ = num_points;
  for (const Side s : kSides) {
    if (!spec.has_side(s)) continue;
    const SideSpec& side = spec.side(s);
    const std::string base = std::string("/sides/") + to_string(s);
    GALA_RETURN_IF_ERROR(check_side_links(spec, m, side, base));
    GALA_ASSIGN_OR_RETURN(e.base_link_[size_t(index_of(s))], wrist_base(spec, m, side, base));
  }
  GALA_ASSIGN_OR_RETURN(e.needed_position_, needed_positions(spec, m, e.base_link_));
  for (const Side s : kSides) {
    if (!spec.has_side(s)) continue;
    const SideSpec& side = spec.side(s);
    const std::string base = std::string("/sides/") + to_string(s);
    auto& slot = e.clouds_[size_t(index_of(s))];
    if (cached && cached->clouds[size_t(index_of(s))]) {
      slot = cached->clouds[size_t(index_of(s))];
      continue;
    }
    auto cloud = EndEffectorCloud::build(m, side, s, spec.name, spec.seed, e.num_points_, options.cloud);
    if (!cloud.is_ok()) return spec_error(spec, base, cloud.status().message());
    slot = std::move(cloud).value();
  }
  if (!cached) cache.finish_store({e.clouds_[0], e.clouds_[1]});
  e.model_ = std::move(model);
  e.spec_ = std::move(spec);
  return std::make_shared<const Embodiment>(std::move(e));
}

std::vector<JointSource> Embodiment::joint_sources() const {
  if (!spec_.joint_map.empty()) return spec_.joint_map;
  std::vector<JointSource> out;
  const bool gripper = spec_.gripper && !spec_.gripper->source.empty();
  auto by_gripper = [&](const std::string& joint) {
    return gripper && std::any_of(spec_.gripper->joints.begin(), spec_.gripper->joints.end(),
                                  [&](const GripperJoint& g) { return g.joint == joint; });
  };
  if (gripper)
    for (const GripperJoint& g : spec_.gripper->joints)
      out.push_back({spec_.gripper->source, g.joint, g.closed - g.open, g.open});
  for (int p = 0; p < model_->num_positions(); ++p) {
    const JointInfo& j = model_->position_joint(p);
    if (j.mimic_of < 0 && !by_gripper(j.name) && position_needed(p)) out.push_back({j.name, j.name, 1.0, 0.0});
  }
  return out;
}

bool Embodiment::reads_gripper_scalar(const JointSource& entry) const {
  return spec_.joint_map.empty() && spec_.gripper && !spec_.gripper->source.empty() &&
         entry.source == spec_.gripper->source;
}

std::vector<std::string> Embodiment::required_sources() const {
  std::vector<std::string> out;
  for (const JointSource& e : joint_sources())
    if (std::find(out.begin(), out.end(), e.source) == out.end()) out.push_back(e.source);
  return out;
}

Result<JointBinding> Embodiment::bind(const std::vector<std::string>& names) const {
  JointBinding b;
  b.neutral_ = neutral();
  const std::vector<JointSource> entries = joint_sources();
  std::vector<std::string> missing;
  for (const auto& e : entries) {
    const auto it = std::find(names.begin(), names.end(), e.source);
    if (it == names.end()) {
      if (std::find(missing.begin(), missing.end(), e.source) == missing.end()) missing.push_back(e.source);
      continue;
    }
    b.column_.push_back(int(it - names.begin()));
    b.position_.push_back(model_->find_position(e.joint));
    b.scale_.push_back(e.scale);
    b.offset_.push_back(e.offset);
  }
  if (!missing.empty()) {
    ErrorContext w;
    w.path = spec_.spec_path.string();
    return not_found(
        fmt::format("joint sources missing from the log for embodiment '{}': {}", spec_.name, fmt::join(missing, ", ")),
        w);
  }
  return b;
}

void JointBinding::apply(std::span<const double> values, std::span<double> q) const {
  std::copy(neutral_.begin(), neutral_.end(), q.begin());
  for (size_t i = 0; i < column_.size(); ++i) q[position_[i]] = scale_[i] * values[column_[i]] + offset_[i];
}

Status Embodiment::apply_gripper(double s, std::span<double> q) const {
  if (!spec_.gripper) return invalid_argument("embodiment '" + spec_.name + "' has no gripper mapping");
  for (size_t i = 0; i < gripper_position_.size(); ++i) {
    const GripperJoint& g = spec_.gripper->joints[i];
    q[gripper_position_[i]] = g.open + s * (g.closed - g.open);
  }
  return Status::ok();
}

std::vector<LimitViolation> Embodiment::limit_violations(std::span<const double> q, double tolerance) const {
  std::vector<LimitViolation> out;
  for (int p = 0; p < model_->num_positions(); ++p) {
    const JointInfo& j = model_->position_joint(p);
    if (j.mimic_of >= 0) continue;
    if (!std::isfinite(q[p])) {
      out.push_back({j.name, q[p], j.limited ? j.lower : -INFINITY, j.limited ? j.upper : INFINITY});
    } else if (j.limited && !(q[p] >= j.lower - tolerance && q[p] <= j.upper + tolerance)) {
      out.push_back({j.name, q[p], j.lower, j.upper});
    }
  }
  return out;
}

Status Embodiment::check_limits(std::span<const double> q, double tolerance) const {
  const auto v = limit_violations(q, tolerance);
  if (v.empty()) return Status::ok();
  std::string msg;
  for (size_t i = 0; i < std::min<size_t>(v.size(), 3); ++i)
    msg += fmt::format("{}joint '{}' = {:.6g} outside [{:.6g}, {:.6g}]", i ? "; " : "", v[i].joint, v[i].value,
                       v[i].lower, v[i].upper);
  if (v.size() > 3) msg += fmt::format(" (and {} more)", v.size() - 3);
  ErrorContext w;
  w.field = v[0].joint;
  return invalid_argument(msg, w);
}

int Embodiment::clamp_to_limits(std::span<double> q) const {
  int changed = 0;
  for (int p = 0; p < model_->num_positions(); ++p) {
    const JointInfo& j = model_->position_joint(p);
    if (j.mimic_of >= 0 || (!j.limited && std::isfinite(q[p]))) continue;
    const double lo = j.limited ? j.lower : 0.0, hi = j.limited ? j.upper : 0.0;
    const double c = std::isnan(q[p]) ? std::clamp(0.0, lo, hi) : std::clamp(q[p], lo, hi);
    if (c != q[p]) {
      q[p] = c;
      ++changed;
    }
  }
  return changed;
}

std::unique_ptr<Embodiment::FrameWorkspace> Embodiment::make_workspace() const {
  auto ws = std::make_unique<FrameWorkspace>();
  ws->kinematics = model_->make_workspace();
  return ws;
}

void Embodiment::forward(std::span<const double> q, FrameWorkspace& ws) const { model_->forward(q, *ws.kinematics); }

Status Embodiment::cloud_points(Side side, FrameWorkspace& ws, std::span<float> xyz, std::span<uint8_t> parts) const {
  if (!has_side(side)) return invalid_argument("embodiment '" + spec_.name + "' has no " + to_string(side) + " side");
  const size_t n = size_t(num_points_);
  if (xyz.size() != 3 * n || (!parts.empty() && parts.size() != n))
    return invalid_argument(fmt::format("cloud buffers hold {} floats and {} part ids, the {} cloud has {} points",
                                        xyz.size(), parts.size(), to_string(side), n));
  cloud(side).pose(*ws.kinematics, ws.scratch, xyz.data(), parts.empty() ? nullptr : parts.data());
  return Status::ok();
}

Status Embodiment::compute_cloud(std::span<const double> q, Side side, FrameWorkspace& ws, std::span<float> xyz,
                                 std::span<uint8_t> parts) const {
  forward(q, ws);
  return cloud_points(side, ws, xyz, parts);
}

Eigen::Isometry3d Embodiment::T_common_link(Side side, const FrameWorkspace& ws, int link) const {
  const EndEffectorCloud& c = cloud(side);
  const auto& T = ws.kinematics->T_model_link;
  return (T[c.root_link()] * c.T_root_common()).inverse() * T[link];
}

Eigen::Isometry3d Embodiment::T_flange_common(Side side) const {
  return spec_.side(side).T_flange_root * spec_.side(side).T_root_common;
}

}  // namespace gala::embodiment

namespace gala::embodiment {

const WristPoseSpec* Embodiment::wrist_pose(Side side) const {
  if (!spec_.has_side(side) || !spec_.side(side).wrist_pose) return nullptr;
  return &*spec_.side(side).wrist_pose;
}

Eigen::Isometry3d Embodiment::T_base_common(Side side, const FrameWorkspace& ws) const {
  const EndEffectorCloud& c = cloud(side);
  const auto& T = ws.kinematics->T_model_link;
  return T[size_t(wrist_base_link(side))].inverse() * T[size_t(c.root_link())] * c.T_root_common();
}

Result<WristPoseBinding> Embodiment::bind_wrist_pose(Side side, const std::vector<std::string>& names) const {
  const WristPoseSpec* w = wrist_pose(side);
  const std::string base = std::string("/sides/") + to_string(side) + "/wrist_pose";
  if (!w || w->from != WristPoseSpec::From::kColumns)
    return invalid_argument(fmt::format("embodiment '{}' has no {} with from: columns", spec_.name, base));
  WristPoseBinding b;
  b.spec_ = *w;
  auto bind = [&](const std::vector<std::string>& cols, const std::string& key) -> Status {
    for (size_t i = 0; i < cols.size(); ++i) {
      const auto it = std::find(names.begin(), names.end(), cols[i]);
      if (it == names.end())
        return not_found(fmt::format("log lacks wrist pose column '{}' of embodiment '{}' ({}{}/{})", cols[i],
                                     spec_.name, base, key, i),
                         {.field = cols[i]});
      b.columns_.push_back(int(it - names.begin()));
      b.names_.push_back(cols[i]);
    }
    return Status::ok();
  };
  if (!w->matrix.empty()) {
    GALA_RETURN_IF_ERROR(bind(w->matrix, "/matrix/columns"));
    const bool wide = w->matrix.size() == 16;
    const std::array<int, 3> at = !w->column_major ? std::array<int, 3>{3, 7, 11}
                                  : wide           ? std::array<int, 3>{12, 13, 14}
                                                   : std::array<int, 3>{9, 10, 11};
    for (int k : at) b.length_columns_.push_back(b.columns_[size_t(k)]);
  } else {
    GALA_RETURN_IF_ERROR(bind(w->position, "/position/columns"));
    GALA_RETURN_IF_ERROR(bind(w->rotation_columns, "/rotation/columns"));
    b.length_columns_.assign(b.columns_.begin(), b.columns_.begin() + 3);
  }
  const SideSpec& s = spec_.side(side);
  b.T_x_common_ = w->of == WristPoseSpec::Of::kFlange     ? s.T_flange_root * s.T_root_common
                  : w->of == WristPoseSpec::Of::kRootLink ? s.T_root_common
                                                          : Eigen::Isometry3d::Identity();
  return b;
}

namespace {

// the closest rotation to `M` when it is one within `tol` (max |MᵀM − I|, det > 0)
Result<Eigen::Matrix3d> checked_rotation(const Eigen::Matrix3d& M, double tol, const std::string& what,
                                         const std::string& field) {
  const double err = (M.transpose() * M - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = M.determinant();
  if (!(err <= tol) || !(det > 0))
    return invalid_argument(
        fmt::format("wrist pose {} is not a rotation (max |RᵀR − I| = {:.3g}, det {:.6g}; tolerance {:.3g})", what,
                    err, det, tol),
        {.field = field});
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose());
}

}  // namespace

Result<Eigen::Isometry3d> WristPoseBinding::T_ref_wrist(std::span<const double> values) const {
  const size_t n = columns_.size();
  double v[16] = {};
  for (size_t i = 0; i < n; ++i) {
    v[i] = values[size_t(columns_[i])];
    if (!std::isfinite(v[i]))
      return invalid_argument(fmt::format("wrist pose value is not finite ({})", v[i]), {.field = names_[i]});
  }
  const double tol = spec_.tolerance, scale = spec_.position_scale;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (!spec_.matrix.empty()) {
    const int rows_of_storage = n == 16 ? 4 : 3;
    auto at = [&](int r, int c) { return spec_.column_major ? v[rows_of_storage * c + r] : v[4 * r + c]; };
    auto index = [&](int r, int c) { return spec_.column_major ? rows_of_storage * c + r : 4 * r + c; };
    if (n == 16)
      for (int c = 0; c < 4; ++c)
        if (!(std::abs(at(3, c) - (c == 3 ? 1.0 : 0.0)) <= tol))
          return invalid_argument(
              fmt::format("wrist pose matrix: last row is not 0 0 0 1 (entry {} = {:.6g}; tolerance {:.3g})", c,
                          at(3, c), tol),
              {.field = names_[size_t(index(3, c))]});
    Eigen::Matrix3d M;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) M(r, c) = at(r, c);
    GALA_ASSIGN_OR_RETURN(T.linear(), checked_rotation(M, tol, "matrix", names_[0]));
    T.translation() = scale * Eigen::Vector3d(at(0, 3), at(1, 3), at(2, 3));
    return T * T_x_common_;
  }
  T.translation() = scale * Eigen::Vector3d(v[0], v[1], v[2]);
  const double* r = v + 3;
  const std::string& field = names_[3];
  switch (spec_.rotation) {
    case RotationType::kQuaternion: {
      const Eigen::Quaterniond q = spec_.quaternion_wxyz ? Eigen::Quaterniond(r[0], r[1], r[2], r[3])
                                                         : Eigen::Quaterniond(r[3], r[0], r[1], r[2]);
      const double norm = q.norm();
      if (!(std::abs(norm - 1.0) <= tol))
        return invalid_argument(
            fmt::format("wrist pose quaternion ({}, {}, {}, {}) has norm {:.6g}, not 1 (tolerance {:.3g})", names_[3],
                        names_[4], names_[5], names_[6], norm, tol),
            {.field = field});
      T.linear() = q.normalized().toRotationMatrix();
      break;
    }
    case RotationType::kRotvec: {
      const Eigen::Vector3d w(r[0], r[1], r[2]);
      const double angle = w.norm();
      if (angle > 0) T.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
      break;
    }
    case RotationType::kRot6d: {
      const Eigen::Vector3d a(r[0], r[1], r[2]), b(r[3], r[4], r[5]);
      if (!(a.norm() > 1e-9) || !(b.norm() > 1e-9))
        return invalid_argument("wrist pose 6D rotation has a zero vector", {.field = field});
      const Eigen::Vector3d c1 = a.normalized();
      const Eigen::Vector3d b_ortho = b - c1.dot(b) * c1;
      if (!(b_ortho.norm() > 1e-9 * b.norm()))
        return invalid_argument("wrist pose 6D rotation: its two vectors are parallel", {.field = field});
      Eigen::Matrix3d M;
      M.col(0) = c1;
      M.col(1) = b_ortho.normalized();
      M.col(2) = M.col(0).cross(M.col(1));
      T.linear() = spec_.rot6d_rows ? Eigen::Matrix3d(M.transpose()) : M;
      break;
    }
    case RotationType::kMatrix: {
      Eigen::Matrix3d M;
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) M(i, k) = spec_.column_major ? r[3 * k + i] : r[3 * i + k];
      GALA_ASSIGN_OR_RETURN(T.linear(), checked_rotation(M, tol, "rotation matrix", field));
      break;
    }
  }
  return T * T_x_common_;
}

}  // namespace gala::embodiment
