// Reading an embodiment back for gala-embodiment: description, printout, JSON, reference
// poses and the axes check of docs/frames.md.
#include "embodiment/describe.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>

#include "geometry/transform.h"

namespace gala::embodiment {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

nlohmann::json matrix_json(const Eigen::Isometry3d& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) row.push_back(T.matrix()(r, c));
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json vec_json(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

// a number short enough to read, exact enough to copy into a spec
std::string num(double v) {
  if (std::abs(v) < 5e-13) v = 0;  // no "-0" or 1e-17 from rotations
  return fmt::format("{:.6g}", v);
}
std::string vec(const Eigen::Vector3d& v) { return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]"; }

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = a.normalized().dot(b.normalized());
  return std::acos(std::clamp(c, -1.0, 1.0)) * kRadToDeg;
}

bool contains_ci(const std::string& s, const std::string& what) {
  std::string lower = s;
  for (char& ch : lower) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  return lower.find(what) != std::string::npos;
}

// centroid of the points whose part is in `parts` (empty Vector when none)
std::optional<Eigen::Vector3d> centroid(const PosedCloud& c, const std::vector<int>& parts) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (size_t i = 0; i < c.points.size(); ++i)
    if (std::find(parts.begin(), parts.end(), int(c.parts[i])) != parts.end()) {
      sum += c.points[i].cast<double>();
      ++n;
    }
  if (n == 0) return std::nullopt;
  return sum / n;
}

// the direction most unit vectors agree on: the mean of those within `limit_deg` of the
// vector that has the most such neighbours (ties: the tighter group)
Eigen::Vector3d consensus_direction(const std::vector<Eigen::Vector3d>& v, double limit_deg, int* count_out) {
  size_t best = 0;
  int best_count = -1;
  double best_spread = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    int count = 0;
    double spread = 0;
    for (const auto& m : v) {
      const double a = angle_deg(v[i], m);
      if (a <= limit_deg) {
        ++count;
        spread += a;
      }
    }
    if (count > best_count || (count == best_count && spread < best_spread)) {
      best = i;
      best_count = count;
      best_spread = spread;
    }
  }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& m : v)
    if (angle_deg(v[best], m) <= limit_deg) sum += m;
  if (count_out) *count_out = best_count;
  return sum.normalized();
}

}  // namespace

const char* to_string(JointType type) {
  switch (type) {
    case JointType::kFixed:
      return "fixed";
    case JointType::kRevolute:
      return "revolute";
    case JointType::kContinuous:
      return "continuous";
    case JointType::kPrismatic:
      return "prismatic";
  }
  return "?";
}

const char* joint_unit(JointType type) {
  switch (type) {
    case JointType::kFixed:
      return "";
    case JointType::kPrismatic:
      return "m";
    default:
      return "rad";
  }
}

const char* to_string(ReferencePose pose) {
  switch (pose) {
    case ReferencePose::kZero:
      return "zero";
    case ReferencePose::kMid:
      return "mid";
    case ReferencePose::kLimit:
      return "limit";
  }
  return "?";
}

EmbodimentDescription describe(const Embodiment& e) {
  const EmbodimentSpec& spec = e.spec();
  const KinematicModel& model = e.model();
  EmbodimentDescription d;
  d.name = spec.name;
  d.kind = to_string(spec.kind);
  d.description = spec.description;
  d.spec_path = spec.spec_path.string();
  d.model_path = spec.model_path.string();
  d.model_format = spec.model_format == ModelFormat::kUrdf ? "urdf" : "mjcf";
  d.geometry = spec.geometry == GeometrySource::kVisual ? "visual" : "collision";
  d.points = e.num_points();
  d.seed = spec.seed;
  d.gripper = spec.gripper;
  d.joint_map = spec.joint_map;

  for (const auto& l : model.links()) d.links.push_back(l.name);
  d.link_parent.assign(d.links.size(), -1);
  d.link_joint.assign(d.links.size(), -1);
  for (size_t i = 0; i < d.links.size(); ++i) d.link_parent[i] = model.parent_link(int(i));  // MJCF: welded too
  const auto& joints = model.joints();
  for (size_t j = 0; j < joints.size(); ++j) {
    const JointInfo& ji = joints[j];
    if (ji.child_link >= 0 && size_t(ji.child_link) < d.links.size() && d.link_joint[ji.child_link] < 0)
      d.link_joint[ji.child_link] = int(j);
    JointDescription jd;
    jd.name = ji.name;
    jd.type = ji.type;
    if (ji.parent_link >= 0) jd.parent = model.link(ji.parent_link).name;
    if (ji.child_link >= 0) jd.child = model.link(ji.child_link).name;
    jd.axis = ji.axis;
    jd.limited = ji.limited;
    jd.lower = ji.lower;
    jd.upper = ji.upper;
    if (ji.position >= 0 && ji.mimic_of >= 0) {
      jd.mimic = true;
      jd.follows = model.position_joint(ji.mimic_of).name;
      jd.multiplier = ji.multiplier;
      jd.offset = ji.offset;
      const bool coupled = std::any_of(spec.couplings.begin(), spec.couplings.end(),
                                       [&](const Coupling& c) { return c.joint == ji.name; });
      jd.rule_source = coupled ? "spec" : "model";
    }
    d.joints.push_back(std::move(jd));
  }

  const std::vector<double> zero = e.neutral();
  for (Side s : {Side::kLeft, Side::kRight}) {
    if (!e.has_side(s)) continue;
    const SideSpec& ss = spec.side(s);
    const EndEffectorCloud& cloud = e.cloud(s);
    SideDescription sd;
    sd.side = s;
    sd.root_link = ss.root_link;
    sd.T_root_common = ss.T_root_common;
    sd.T_flange_root = ss.T_flange_root;
    for (int p = 0; p < cloud.num_parts(); ++p) {
      PartDescription pd;
      pd.part = p;
      pd.link = cloud.part_names()[p];
      pd.points = cloud.allocation()[p];
      pd.tip = std::find(ss.tip_links.begin(), ss.tip_links.end(), pd.link) != ss.tip_links.end();
      sd.parts.push_back(pd);
    }
    auto posed = posed_cloud(e, s, zero);
    if (posed.is_ok() && !posed->points.empty()) {
      sd.extent_min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
      sd.extent_max = -sd.extent_min;
      for (const auto& p : posed->points) {
        sd.extent_min = sd.extent_min.cwiseMin(p.cast<double>());
        sd.extent_max = sd.extent_max.cwiseMax(p.cast<double>());
      }
    }
    d.sides.push_back(std::move(sd));
  }
  return d;
}

nlohmann::json to_json(const EmbodimentDescription& d) {
  nlohmann::json j;
  j["name"] = d.name;
  j["kind"] = d.kind;
  j["description"] = d.description;
  j["spec"] = d.spec_path;
  j["model"] = d.model_path;
  j["model_format"] = d.model_format;
  j["geometry"] = d.geometry;
  j["points"] = d.points;
  j["seed"] = d.seed;
  nlohmann::json links = nlohmann::json::array();
  for (size_t i = 0; i < d.links.size(); ++i) {
    nlohmann::json l;
    l["name"] = d.links[i];
    l["parent"] = d.link_parent[i] >= 0 ? nlohmann::json(d.links[d.link_parent[i]]) : nlohmann::json(nullptr);
    l["joint"] = d.link_joint[i] >= 0 ? nlohmann::json(d.joints[d.link_joint[i]].name) : nlohmann::json(nullptr);
    links.push_back(l);
  }
  j["links"] = links;
  nlohmann::json joints = nlohmann::json::array();
  nlohmann::json mimic = nlohmann::json::array();
  for (const auto& jd : d.joints) {
    nlohmann::json o;
    o["name"] = jd.name;
    o["type"] = to_string(jd.type);
    o["parent"] = jd.parent;
    o["child"] = jd.child;
    if (jd.type != JointType::kFixed) {
      o["axis"] = vec_json(jd.axis);
      o["unit"] = joint_unit(jd.type);
      o["limited"] = jd.limited;
      if (jd.limited) {
        o["lower"] = jd.lower;
        o["upper"] = jd.upper;
      }
    }
    if (jd.mimic) {
      o["mimic"] = {{"follows", jd.follows}, {"multiplier", jd.multiplier}, {"offset", jd.offset},
                    {"source", jd.rule_source}};
      mimic.push_back({{"joint", jd.name},
                       {"follows", jd.follows},
                       {"multiplier", jd.multiplier},
                       {"offset", jd.offset},
                       {"source", jd.rule_source}});
    }
    joints.push_back(o);
  }
  j["joints"] = joints;
  j["mimic"] = mimic;
  if (d.gripper) {
    nlohmann::json g;
    g["source"] = d.gripper->source;
    g["joints"] = nlohmann::json::array();
    for (const auto& gj : d.gripper->joints) g["joints"].push_back({{"joint", gj.joint}, {"open", gj.open}, {"closed", gj.closed}});
    j["gripper"] = g;
  } else {
    j["gripper"] = nullptr;
  }
  nlohmann::json jm = nlohmann::json::array();
  for (const auto& m : d.joint_map)
    jm.push_back({{"source", m.source}, {"joint", m.joint}, {"scale", m.scale}, {"offset", m.offset}});
  j["joint_map"] = jm;
  nlohmann::json sides = nlohmann::json::object();
  for (const auto& sd : d.sides) {
    nlohmann::json s;
    s["root_link"] = sd.root_link;
    s["T_root_common"] = matrix_json(sd.T_root_common);
    s["T_flange_root"] = matrix_json(sd.T_flange_root);
    s["x_axis"] = vec_json(sd.T_root_common.linear().col(0));
    s["z_axis"] = vec_json(sd.T_root_common.linear().col(2));
    s["rpy"] = vec_json(geometry::rpy_from_rotation(sd.T_root_common.linear()));
    nlohmann::json parts = nlohmann::json::array();
    for (const auto& p : sd.parts) parts.push_back({{"part", p.part}, {"link", p.link}, {"points", p.points}, {"tip", p.tip}});
    s["parts"] = parts;
    s["extent"] = {{"pose", "zero"}, {"min", vec_json(sd.extent_min)}, {"max", vec_json(sd.extent_max)}};
    sides[to_string(sd.side)] = s;
  }
  j["sides"] = sides;
  return j;
}

std::string format_description(const EmbodimentDescription& d) {
  std::string out;
  auto line = [&](const std::string& s) { out += s + "\n"; };
  line(fmt::format("embodiment {} ({}){}", d.name, d.kind, d.description.empty() ? "" : ": " + d.description));
  line(fmt::format("  spec   {}", d.spec_path));
  line(fmt::format("  model  {} ({}, {} geometry)", d.model_path, d.model_format, d.geometry));
  line(fmt::format("  cloud  {} points per side, seed {}", d.points, d.seed));

  // link tree: depth-first from every root, children in model order
  line("");
  line(fmt::format("link tree ({} links, {} joints):", d.links.size(), d.joints.size()));
  std::vector<std::vector<int>> children(d.links.size());
  std::vector<int> roots;
  for (size_t i = 0; i < d.links.size(); ++i) {
    if (d.link_parent[i] >= 0)
      children[d.link_parent[i]].push_back(int(i));
    else
      roots.push_back(int(i));
  }
  std::function<void(int, const std::string&, bool, bool)> walk = [&](int link, const std::string& prefix, bool last,
                                                                       bool root) {
    std::string label = d.links[link];
    if (!root && d.link_joint[link] >= 0) {
      const auto& jd = d.joints[d.link_joint[link]];
      label = fmt::format("{} ({}) -> {}", jd.name, to_string(jd.type), d.links[link]);
    } else if (!root) {
      label = "(welded) -> " + d.links[link];
    }
    line("  " + prefix + (root ? "" : (last ? "`-- " : "|-- ")) + label);
    const std::string next = root ? prefix : prefix + (last ? "    " : "|   ");
    for (size_t k = 0; k < children[link].size(); ++k) walk(children[link][k], next, k + 1 == children[link].size(), false);
  };
  // the first root is the model's; MJCF: every other body on the world is a root too
  for (const int r : roots) walk(r, "", true, true);

  // joints with limits
  line("");
  int movable = 0;
  for (const auto& jd : d.joints) movable += jd.type != JointType::kFixed;
  line(fmt::format("joints ({} movable):", movable));
  size_t width = 4;
  for (const auto& jd : d.joints)
    if (jd.type != JointType::kFixed) width = std::max(width, jd.name.size());
  for (const auto& jd : d.joints) {
    if (jd.type == JointType::kFixed) continue;
    std::string limits = jd.limited ? fmt::format("[{}, {}] {}", num(jd.lower), num(jd.upper), joint_unit(jd.type))
                                    : fmt::format("unlimited ({})", joint_unit(jd.type));
    std::string note = jd.mimic ? fmt::format("  mimic of {}", jd.follows) : "";
    line(fmt::format("  {:<{}}  {:<10}  {:<28}  axis {}{}", jd.name, width, to_string(jd.type), limits, vec(jd.axis),
                     note));
  }

  // mimic and coupling rules
  line("");
  int rules = 0;
  for (const auto& jd : d.joints) rules += jd.mimic;
  if (rules == 0) {
    line("mimic and coupling rules: none");
  } else {
    line(fmt::format("mimic and coupling rules ({}):", rules));
    for (const auto& jd : d.joints)
      if (jd.mimic)
        line(fmt::format("  {} = {} * {} + {}   ({})", jd.name, num(jd.multiplier), jd.follows, num(jd.offset),
                         jd.rule_source == "spec" ? "spec couplings" : "model mimic"));
  }

  // gripper block and joint map
  line("");
  if (!d.gripper) {
    line("gripper: none");
  } else {
    line(fmt::format("gripper: scalar '{}' (0 open ... 1 closed), q = open + s * (closed - open)",
                     d.gripper->source.empty() ? "-" : d.gripper->source));
    for (const auto& gj : d.gripper->joints) {
      const auto it = std::find_if(d.joints.begin(), d.joints.end(), [&](const auto& j) { return j.name == gj.joint; });
      const char* unit = it == d.joints.end() ? "" : joint_unit(it->type);
      line(fmt::format("  {}: open {} {}, closed {} {}", gj.joint, num(gj.open), unit, num(gj.closed), unit));
    }
  }
  if (d.joint_map.empty()) {
    line("joint map: none (log columns named after the joints)");
  } else {
    line(fmt::format("joint map ({} entries): q[joint] = scale * value + offset", d.joint_map.size()));
    for (const auto& m : d.joint_map)
      line(fmt::format("  {} -> {}  scale {}, offset {}", m.source, m.joint, num(m.scale), num(m.offset)));
  }

  for (const auto& sd : d.sides) {
    line("");
    line(fmt::format("side {}:", to_string(sd.side)));
    line(fmt::format("  root link       {}", sd.root_link));
    const Eigen::Matrix3d R = sd.T_root_common.linear();
    line(fmt::format("  T_root_common   xyz {} m, rpy {} rad", vec(sd.T_root_common.translation()),
                     vec(geometry::rpy_from_rotation(R))));
    line(fmt::format("                  common +x = {}, +y = {}, +z = {} in root-link coordinates", vec(R.col(0)),
                     vec(R.col(1)), vec(R.col(2))));
    if (!sd.T_flange_root.isApprox(Eigen::Isometry3d::Identity()))
      line(fmt::format("  T_flange_root   xyz {} m, rpy {} rad", vec(sd.T_flange_root.translation()),
                       vec(geometry::rpy_from_rotation(sd.T_flange_root.linear()))));
    line(fmt::format("  cloud links ({}):", sd.parts.size()));
    size_t w = 4;
    for (const auto& p : sd.parts) w = std::max(w, p.link.size());
    for (const auto& p : sd.parts)
      line(fmt::format("    part {:>3}  {:<{}}  {:>5} points{}", p.part, p.link, w, p.points, p.tip ? "  (tip)" : ""));
    line("  extent at the zero pose (common frame, m):");
    const char* axes[3] = {"x", "y", "z"};
    auto mm = [](double v) { return std::abs(v) < 5e-5 ? 0.0 : v; };  // no "-0.0000"
    for (int a = 0; a < 3; ++a)
      line(fmt::format("    {}  [{:+.4f}, {:+.4f}]  size {:.4f}", axes[a], mm(sd.extent_min[a]), mm(sd.extent_max[a]),
                       sd.extent_max[a] - sd.extent_min[a]));
  }
  return out;
}

std::vector<double> reference_pose(const Embodiment& e, ReferencePose pose) {
  std::vector<double> q = e.neutral();
  if (pose == ReferencePose::kZero) return q;
  const KinematicModel& model = e.model();
  for (int i = 0; i < model.num_positions(); ++i) {
    const JointInfo& j = model.position_joint(i);
    if (j.mimic_of >= 0 || !j.limited) continue;
    if (pose == ReferencePose::kMid)
      q[i] = 0.5 * (j.lower + j.upper);
    else
      q[i] = std::abs(j.lower) > std::abs(j.upper) ? j.lower : j.upper;
  }
  if (e.spec().gripper) (void)e.apply_gripper(pose == ReferencePose::kMid ? 0.5 : 1.0, q);
  return q;
}

std::vector<double> closing_pose(const Embodiment& e) {
  std::vector<double> q = e.neutral();
  const KinematicModel& model = e.model();
  for (int i = 0; i < model.num_positions(); ++i) {
    const JointInfo& j = model.position_joint(i);
    if (j.mimic_of >= 0 || !j.limited) continue;
    const double far = std::abs(j.lower) > std::abs(j.upper) ? j.lower : j.upper;
    const double near = far == j.lower ? j.upper : j.lower;
    // a range on one side of 0 (both limits of one sign) or mostly so: a flexion joint
    if (j.lower * j.upper >= 0 || std::abs(far) >= 2 * std::abs(near)) q[i] = far;
  }
  if (e.spec().gripper) (void)e.apply_gripper(1.0, q);
  return q;
}

Result<PosedCloud> posed_cloud(const Embodiment& e, Side side, const std::vector<double>& q) {
  if (!e.has_side(side))
    return invalid_argument(fmt::format("embodiment '{}' has no {} side", e.name(), to_string(side)),
                            ErrorContext{.path = e.spec().spec_path.string()});
  auto ws = e.make_workspace();
  std::vector<float> xyz(size_t(e.num_points()) * 3);
  PosedCloud out;
  out.parts.resize(size_t(e.num_points()));
  GALA_RETURN_IF_ERROR(e.compute_cloud(q, side, *ws, xyz, out.parts));
  out.points.resize(size_t(e.num_points()));
  for (size_t i = 0; i < out.points.size(); ++i) out.points[i] = Eigen::Vector3f(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  return out;
}

bool AxesReport::ok() const {
  return std::all_of(findings.begin(), findings.end(), [](const AxisFinding& f) { return !f.checked || f.ok; });
}

Result<AxesReport> check_axes(const Embodiment& e, Side side, const AxesCheckOptions& options) {
  if (!e.has_side(side))
    return invalid_argument(fmt::format("embodiment '{}' has no {} side", e.name(), to_string(side)),
                            ErrorContext{.path = e.spec().spec_path.string()});
  const SideSpec& ss = e.spec().side(side);
  const EndEffectorCloud& cloud = e.cloud(side);
  AxesReport report;
  report.side = side;

  // the parts the rules follow: the tip links, else every part but the root link's
  std::vector<int> tips;
  std::string tips_what;
  for (const auto& t : ss.tip_links) {
    const auto& names = cloud.part_names();
    tips.push_back(int(std::find(names.begin(), names.end(), t) - names.begin()));
  }
  if (!tips.empty()) {
    tips_what = fmt::format("the tip centroid ({} tip links)", tips.size());
  } else {
    for (int p = 0; p < cloud.num_parts(); ++p)
      if (cloud.part_link()[p] != cloud.root_link()) tips.push_back(p);
    tips_what = fmt::format("the centroid of the {} non-root links (no tip_links)", tips.size());
  }

  GALA_ASSIGN_OR_RETURN(const PosedCloud zero, posed_cloud(e, side, reference_pose(e, ReferencePose::kZero)));
  const bool gripper = e.spec().kind == Kind::kGripper;

  // hands: the thumb is the one tip link named *thumb*, else (4 tips or more) the tip
  // farthest from the others' centroid when it stands out (1.5× the next); the other tips
  // are the fingers, whose centroid lies near the middle finger
  int thumb = -1;  // index into tips
  std::string thumb_how;
  if (!gripper && !ss.tip_links.empty()) {
    int named = 0;
    for (size_t t = 0; t < ss.tip_links.size(); ++t)
      if (contains_ci(ss.tip_links[t], "thumb")) {
        thumb = int(t);
        ++named;
      }
    if (named == 1) {
      thumb_how = "named";
    } else {
      thumb = -1;
      if (named == 0 && tips.size() >= 4) {
        std::vector<std::pair<double, int>> far;
        for (size_t t = 0; t < tips.size(); ++t) {
          std::vector<int> others;
          for (size_t u = 0; u < tips.size(); ++u)
            if (u != t) others.push_back(tips[u]);
          const auto a = centroid(zero, {tips[t]});
          const auto b = centroid(zero, others);
          if (a && b) far.push_back({(*a - *b).norm(), int(t)});
        }
        std::sort(far.rbegin(), far.rend());
        if (far.size() >= 2 && far[0].first > 1.5 * far[1].first) {
          thumb = far[0].second;
          thumb_how = "farthest from the other tips";
        }
      }
    }
  }
  std::vector<int> fingers;
  for (size_t t = 0; t < tips.size(); ++t)
    if (int(t) != thumb) fingers.push_back(tips[t]);
  if (thumb >= 0)
    tips_what = fmt::format("the centroid of the {} finger tips (thumb {} left out, {})", fingers.size(),
                            ss.tip_links[thumb], thumb_how);

  // +x: origin → tip centroid at the zero pose
  std::optional<Eigen::Vector3d> x_measured, z_measured;  // common frame, for the suggestion
  {
    AxisFinding f;
    f.axis = "+x";
    const auto c = centroid(zero, fingers);
    if (!c || c->norm() < 1e-6) {
      f.checked = false;
      f.message = "+x not checked: " + std::string(tips.empty() ? "no links besides the root link"
                                                                 : "the tips lie at the common origin");
    } else {
      f.direction = c->normalized();
      x_measured = f.direction;
      f.angle_deg = angle_deg(*c, Eigen::Vector3d::UnitX());
      f.ok = f.angle_deg <= options.max_x_angle_deg;
      f.message = fmt::format("+x points from the root link toward {}: angle {:.1f}° {} (limit {:g}°); that "
                              "direction is {} in the common frame",
                              tips_what, f.angle_deg, f.ok ? "ok" : "FAIL", options.max_x_angle_deg,
                              vec(f.direction));
    }
    report.findings.push_back(f);
  }

  std::vector<double> q_open = reference_pose(e, ReferencePose::kZero);
  std::vector<double> q_closed = closing_pose(e);
  std::string closing = "zero -> closing pose";
  if (e.spec().gripper) {
    (void)e.apply_gripper(0.0, q_open);
    closing = "gripper open -> closed";
  }
  GALA_ASSIGN_OR_RETURN(const PosedCloud open, posed_cloud(e, side, q_open));
  GALA_ASSIGN_OR_RETURN(const PosedCloud closed, posed_cloud(e, side, q_closed));

  if (gripper) {
    // +z normal to the plane the pads close in
    AxisFinding f;
    f.axis = "+z";
    double worst = -1;
    Eigen::Vector3d worst_dir = Eigen::Vector3d::Zero();
    int moved = 0;
    for (int p : tips) {
      const auto a = centroid(open, {p});
      const auto b = centroid(closed, {p});
      if (!a || !b || (*b - *a).norm() < 1e-5) continue;
      ++moved;
      const Eigen::Vector3d d = (*b - *a).normalized();
      if (x_measured && !z_measured) {
        const Eigen::Vector3d n = x_measured->cross(d);
        if (n.norm() > 1e-3) z_measured = n.normalized() * (n.z() < 0 ? -1.0 : 1.0);
      }
      const double out_of_plane = std::asin(std::clamp(std::abs(d.z()), 0.0, 1.0)) * kRadToDeg;
      if (out_of_plane > worst) {
        worst = out_of_plane;
        worst_dir = d;
      }
    }
    if (moved == 0) {
      f.checked = false;
      f.message = fmt::format("+z not checked: no tip moves from {}", closing);
    } else {
      f.angle_deg = worst;
      f.direction = worst_dir;
      f.ok = worst <= options.max_plane_angle_deg;
      f.message = fmt::format("+z is normal to the plane the {} tips close in ({}): largest angle out of the x-y "
                              "plane {:.1f}° {} (limit {:g}°)",
                              moved, closing, worst, f.ok ? "ok" : "FAIL", options.max_plane_angle_deg);
    }
    report.findings.push_back(f);
  } else {
    // +z: closing the hand moves the tips out of the palm. Each tip's motion across the
    // fingers' direction votes; the thumb swings sideways, so the direction most tips
    // agree on (within the limit) is the palm normal.
    AxisFinding f;
    f.axis = "+z";
    // each tip's motion across the fingers' measured direction (curling also pulls the
    // tips back along it); the current +x when it could not be measured
    std::vector<Eigen::Vector3d> moves;
    const Eigen::Vector3d x_hat = x_measured.value_or(Eigen::Vector3d::UnitX());
    for (int p : fingers) {
      const auto a = centroid(open, {p});
      const auto b = centroid(closed, {p});
      if (!a || !b) continue;
      const Eigen::Vector3d m = *b - *a;
      const Eigen::Vector3d across = m - m.dot(x_hat) * x_hat;
      if (across.norm() > 1e-3) moves.push_back(across.normalized());
    }
    if (moves.empty()) {
      f.checked = false;
      f.message = fmt::format("+z not checked: no tip moves more than 1 mm across x from {}", closing);
    } else {
      int best_count = 0;
      const Eigen::Vector3d consensus = consensus_direction(moves, options.max_z_angle_deg, &best_count);
      z_measured = consensus;
      f.direction = consensus;
      f.angle_deg = angle_deg(consensus, Eigen::Vector3d::UnitZ());
      f.ok = f.angle_deg <= options.max_z_angle_deg;
      f.message = fmt::format("+z points out of the palm: closing the hand ({}) moves {} of {} tips toward {} "
                              "(across the fingers): angle to +z {:.1f}° {} (limit {:g}°)",
                              closing, best_count, moves.size(), vec(consensus), f.angle_deg, f.ok ? "ok" : "FAIL",
                              options.max_z_angle_deg);
    }
    report.findings.push_back(f);

    // +y: the thumb's side
    AxisFinding y;
    y.axis = "+y";
    if (thumb < 0 || fingers.empty()) {
      y.checked = false;
      y.message = "+y not checked: no thumb among the tip links (none named *thumb*, none standing out)";
    } else {
      const auto th = centroid(zero, {tips[thumb]});
      const auto rest = centroid(zero, fingers);
      const double dy = th && rest ? th->y() - rest->y() : 0;
      const bool want_negative = side == Side::kRight;
      y.direction = Eigen::Vector3d(0, dy < 0 ? -1 : 1, 0);
      y.ok = want_negative ? dy < 0 : dy > 0;
      y.message = fmt::format("+y = z × x: the thumb tip ({}, {}) lies {:+.4f} m along y from the finger tips' "
                              "centroid, on {}; a {} hand's thumb belongs on {}: {}",
                              ss.tip_links[thumb], thumb_how, dy, dy < 0 ? "-y" : "+y", to_string(side),
                              want_negative ? "-y" : "+y", y.ok ? "ok" : "FAIL");
    }
    report.findings.push_back(y);
  }

  if (x_measured && z_measured) {
    const Eigen::Matrix3d R_root_common = ss.T_root_common.linear();
    report.has_suggestion = true;
    report.suggested_x_axis = R_root_common * *x_measured;
    report.suggested_z_axis = R_root_common * *z_measured;
    // model frames are mostly axis-aligned: snap to the nearest root-link axes within 10°
    auto snap = [](const Eigen::Vector3d& v) {
      Eigen::Index k;
      v.cwiseAbs().maxCoeff(&k);
      Eigen::Vector3d a = Eigen::Vector3d::Zero();
      a[k] = v[k] < 0 ? -1 : 1;
      return a;
    };
    const Eigen::Vector3d sx = snap(report.suggested_x_axis), sz = snap(report.suggested_z_axis);
    if (angle_deg(sx, report.suggested_x_axis) < 10 && angle_deg(sz, report.suggested_z_axis) < 10 &&
        std::abs(sx.dot(sz)) < 0.5) {
      report.suggested_x_axis = sx;
      report.suggested_z_axis = sz;
      report.suggestion_snapped = true;
    }
  }
  return report;
}

const AxisFinding* AxesReport::first_failure() const {
  for (const auto& f : findings)
    if (f.checked && !f.ok) return &f;
  return nullptr;
}

std::string format_axes_report(const AxesReport& r) {
  std::string out = fmt::format("axes check, side {}: {}\n", to_string(r.side), r.ok() ? "pass" : "FAIL");
  for (const auto& f : r.findings)
    out += fmt::format("  {} {:<4}  {}\n", f.axis, !f.checked ? "--" : (f.ok ? "ok" : "FAIL"), f.message);
  if (r.has_suggestion) {
    auto exact = [&](const Eigen::Vector3d& v) {
      if (r.suggestion_snapped) return vec(v);
      return fmt::format("[{:.9f}, {:.9f}, {:.9f}]", v.x(), v.y(), v.z());
    };
    out += fmt::format("  measured frame, as the spec's frame writes it (root-link coordinates{}): x_axis: {}, "
                       "z_axis: {}\n",
                       r.suggestion_snapped ? ", snapped to the nearest axes" : "", exact(r.suggested_x_axis),
                       exact(r.suggested_z_axis));
  }
  return out;
}

nlohmann::json to_json(const AxesReport& r) {
  nlohmann::json j;
  j["side"] = to_string(r.side);
  j["ok"] = r.ok();
  j["findings"] = nlohmann::json::array();
  if (r.has_suggestion)
    j["suggested_frame"] = {{"x_axis", vec_json(r.suggested_x_axis)},
                            {"z_axis", vec_json(r.suggested_z_axis)},
                            {"snapped", r.suggestion_snapped}};
  for (const auto& f : r.findings)
    j["findings"].push_back({{"axis", f.axis},
                             {"checked", f.checked},
                             {"ok", f.ok},
                             {"angle_deg", f.angle_deg},
                             {"direction", vec_json(f.direction)},
                             {"message", f.message}});
  return j;
}

}  // namespace gala::embodiment
