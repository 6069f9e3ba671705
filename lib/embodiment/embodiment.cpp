// Embodiment loading (spec names checked against the model), joint binding, limits and
// per-frame clouds.
#include "embodiment/embodiment.h"

#include <cmath>
#include <optional>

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

}  // namespace

Result<std::shared_ptr<const Embodiment>> Embodiment::load(const std::filesystem::path& path,
                                                           const LoadOptions& options) {
  GALA_ASSIGN_OR_RETURN(EmbodimentSpec spec, load_spec(path));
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
    if (j.mimic_of < 0 && !by_gripper(j.name)) out.push_back({j.name, j.name, 1.0, 0.0});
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
