// embodiment.yaml → JSON (core/yaml.h, with YAML line numbers per key) → schema check
// → EmbodimentSpec.
#include "embodiment/spec.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/json_schema.h"
#include "core/yaml.h"
#include "geometry/transform.h"

namespace gala::embodiment {

const char* to_string(Kind kind) {
  switch (kind) {
    case Kind::kHumanHand:
      return "human_hand";
    case Kind::kDexterousHand:
      return "dexterous_hand";
    case Kind::kGripper:
      return "gripper";
  }
  return "?";
}

namespace {

using nlohmann::json;
// the subschema that governs `pointer` in the embodiment schema (following properties,
// items and local $refs), or null when it cannot be followed
const json* subschema_at(const json& schema, const std::string& pointer) {
  auto deref = [&](const json* s) {
    for (int guard = 0; s && s->is_object() && s->contains("$ref") && guard < 8; ++guard) {
      const std::string ref = (*s)["$ref"].get<std::string>();
      if (ref.rfind("#/definitions/", 0) != 0) return static_cast<const json*>(nullptr);
      const std::string name = ref.substr(14);
      if (!schema.contains("definitions") || !schema["definitions"].contains(name))
        return static_cast<const json*>(nullptr);
      s = &schema["definitions"][name];
    }
    return s;
  };
  const json* s = deref(&schema);
  size_t at = 1;
  while (s && at < pointer.size()) {
    const size_t next = pointer.find('/', at);
    const std::string key = pointer.substr(at, next == std::string::npos ? std::string::npos : next - at);
    at = next == std::string::npos ? pointer.size() : next + 1;
    if (s->contains("properties") && (*s)["properties"].contains(key)) {
      s = deref(&(*s)["properties"][key]);
    } else if (s->contains("items") && !key.empty() && std::isdigit(static_cast<unsigned char>(key[0]))) {
      s = deref(&(*s)["items"]);
    } else {
      return nullptr;
    }
  }
  return s;
}

const char* json_type_name(const json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "boolean";
  if (j.is_number_integer() || j.is_number_unsigned()) return "integer";
  if (j.is_number()) return "number";
  if (j.is_string()) return "string";
  if (j.is_array()) return "sequence";
  return "mapping";
}

// "expected an integer, found string 'many'" from the schema, for type and enum errors
std::string expectation(const json& doc, const std::string& pointer, const std::string& message) {
  static const json schema = json::parse(embedded_schema("embodiment.schema.json"));
  const json* sub = subschema_at(schema, pointer);
  if (!sub) return "";
  json::json_pointer ptr(pointer == "/" ? "" : pointer);
  const json* value = doc.contains(ptr) ? &doc.at(ptr) : nullptr;
  std::string found;
  if (value) {
    found = std::string(", found ") + json_type_name(*value);
    if (value->is_primitive()) found += " " + value->dump();
  }
  if (message.find("'type'") != std::string::npos && sub->contains("type"))
    return "expected " + (*sub)["type"].get<std::string>() + found;
  if (message.find("enum") != std::string::npos && sub->contains("enum")) {
    std::string opts;
    for (const auto& o : (*sub)["enum"]) opts += (opts.empty() ? "" : ", ") + o.get<std::string>();
    return "expected one of " + opts + found;
  }
  if (message.find("pattern") != std::string::npos && sub->contains("pattern"))
    return "expected a string matching " + (*sub)["pattern"].get<std::string>() + found;
  return "";
}

Eigen::Vector3d vec3(const json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }

// a pose given as xyz plus either rpy (URDF convention) or x_axis + z_axis
Result<Eigen::Isometry3d> parse_pose(const json& j, const std::string& pointer, const ErrorContext& where) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (j.contains("xyz")) T.translation() = vec3(j["xyz"]);
  const bool has_rpy = j.contains("rpy");
  const bool has_x = j.contains("x_axis"), has_z = j.contains("z_axis");
  if (has_rpy && (has_x || has_z)) {
    ErrorContext w = where;
    w.field = pointer;
    return invalid_argument("invalid embodiment spec: " + pointer + ": give either rpy or x_axis and z_axis, not both",
                            w);
  }
  if (has_x != has_z) {
    ErrorContext w = where;
    w.field = pointer;
    return invalid_argument("invalid embodiment spec: " + pointer + ": x_axis and z_axis go together", w);
  }
  if (has_rpy) {
    const Eigen::Vector3d rpy = vec3(j["rpy"]);
    T.linear() = geometry::rotation_from_rpy(rpy.x(), rpy.y(), rpy.z());
  } else if (has_x) {
    const Eigen::Vector3d x = vec3(j["x_axis"]), z = vec3(j["z_axis"]);
    if (x.norm() < 1e-9 || z.norm() < 1e-9 || std::abs(x.normalized().dot(z.normalized())) > 1e-6) {
      ErrorContext w = where;
      w.field = pointer;
      return invalid_argument(
          "invalid embodiment spec: " + pointer + ": x_axis and z_axis must be non-zero and orthogonal", w);
    }
    Eigen::Matrix3d R;
    R.col(0) = x.normalized();
    R.col(2) = z.normalized();
    R.col(1) = R.col(2).cross(R.col(0));
    T.linear() = R;
  }
  return T;
}

std::vector<std::string> strings(const json& j, const char* key) {
  std::vector<std::string> out;
  if (j.contains(key))
    for (const auto& s : j[key]) out.push_back(s.get<std::string>());
  return out;
}

// schema violations of the document, the first three with their YAML lines
Status check_schema(const YamlJson& yaml, const ErrorContext& where) {
  const json& doc = yaml.doc;
  GALA_ASSIGN_OR_RETURN(auto violations, validate_json(doc, "embodiment.schema.json"));
  if (!violations.empty()) {
    violations = specific_violations(std::move(violations));
    std::string msg = "invalid embodiment spec: ";
    const size_t shown = std::min<size_t>(violations.size(), 3);
    for (size_t i = 0; i < shown; ++i) {
      if (i) msg += "; ";
      const auto& v = violations[i];
      msg += v.json_path + " (line " + std::to_string(yaml.line_of(v.json_path)) + "): " + schema_message(v.message);
      const std::string expected = expectation(doc, v.json_path, v.message);
      if (!expected.empty()) msg += " (" + expected + ")";
    }
    ErrorContext w = where;
    w.field = violations[0].json_path;
    return invalid_argument(msg, w);
  }
  return Status::ok();
}

// the model file (relative to the spec's folder), its format and the mesh search path
Status parse_model(const json& doc, const std::filesystem::path& base_dir, const ErrorContext& where,
                   EmbodimentSpec& spec) {
  const std::filesystem::path model = doc["model"].get<std::string>();
  spec.model_path = (model.is_absolute() ? model : base_dir / model).lexically_normal();
  if (doc.contains("model_format")) {
    spec.model_format = doc["model_format"] == "mjcf" ? ModelFormat::kMjcf : ModelFormat::kUrdf;
  } else {
    const std::string ext = spec.model_path.extension().string();
    if (ext == ".xml" || ext == ".mjcf") {
      spec.model_format = ModelFormat::kMjcf;
    } else if (ext == ".urdf") {
      spec.model_format = ModelFormat::kUrdf;
    } else {
      ErrorContext w = where;
      w.field = "/model";
      return invalid_argument("invalid embodiment spec: /model: cannot tell URDF from MJCF by the extension '" + ext +
                                  "' of " + model.string() + "; set model_format: urdf or mjcf",
                              w);
    }
  }
  for (const auto& p : strings(doc, "mesh_search_path")) {
    const std::filesystem::path sp = p;
    spec.mesh_search_path.push_back((sp.is_absolute() ? sp : base_dir / sp).lexically_normal());
  }
  return Status::ok();
}

Status spec_field_error(const ErrorContext& where, const std::string& field, const std::string& what) {
  ErrorContext w = where;
  w.field = field;
  return invalid_argument("invalid embodiment spec: " + field + ": " + what, w);
}

double metres_per(const std::string& unit) { return unit == "mm" ? 1e-3 : unit == "cm" ? 1e-2 : 1.0; }

// `columns` of a pose part holds exactly one of `counts` names (at `ptr`)
Result<std::vector<std::string>> pose_columns(const json& j, const std::string& ptr, std::initializer_list<int> counts,
                                              const std::string& what, const ErrorContext& where) {
  std::vector<std::string> out = strings(j, "columns");
  if (std::find(counts.begin(), counts.end(), int(out.size())) == counts.end()) {
    std::string expected;
    for (int c : counts) expected += (expected.empty() ? "" : " or ") + std::to_string(c);
    return spec_field_error(where, ptr + "/columns",
                            fmt::format("{} takes {} columns, found {}", what, expected, out.size()));
  }
  return out;
}

// the `rotation` block of a column pose: type, its columns and the order they are in
Status parse_rotation(const json& r, const std::string& ptr, const ErrorContext& where, WristPoseSpec& w) {
  const std::string type = r["type"].get<std::string>();
  const std::string order = r.value("order", "");
  auto bad_order = [&](const std::string& allowed) {
    const std::string found = order.empty() ? "" : ", found " + order;
    return spec_field_error(where, ptr + "/order", "a " + type + " rotation takes order " + allowed + found);
  };
  if (type == "quaternion") {
    w.rotation = RotationType::kQuaternion;
    if (order != "wxyz" && order != "xyzw") return bad_order("wxyz or xyzw (required: say which)");
    w.quaternion_wxyz = order == "wxyz";
    GALA_ASSIGN_OR_RETURN(w.rotation_columns, pose_columns(r, ptr, {4}, "a quaternion", where));
  } else if (type == "rotvec") {
    w.rotation = RotationType::kRotvec;
    if (!order.empty()) return spec_field_error(where, ptr + "/order", "a rotvec rotation takes no order");
    GALA_ASSIGN_OR_RETURN(w.rotation_columns, pose_columns(r, ptr, {3}, "a rotation vector", where));
  } else if (type == "rot6d") {
    w.rotation = RotationType::kRot6d;
    if (!order.empty() && order != "columns" && order != "rows") return bad_order("columns (default) or rows");
    w.rot6d_rows = order == "rows";
    GALA_ASSIGN_OR_RETURN(w.rotation_columns, pose_columns(r, ptr, {6}, "a 6D rotation", where));
  } else {
    w.rotation = RotationType::kMatrix;
    if (!order.empty() && order != "row_major" && order != "column_major")
      return bad_order("row_major (default) or column_major");
    w.column_major = order == "column_major";
    GALA_ASSIGN_OR_RETURN(w.rotation_columns, pose_columns(r, ptr, {9}, "a rotation matrix", where));
  }
  return Status::ok();
}

// `sides/<side>/wrist_pose` (already schema-checked); `ptr` is its JSON pointer
Result<WristPoseSpec> parse_wrist_pose(const json& j, const std::string& ptr, const ErrorContext& where) {
  WristPoseSpec w;
  w.from = j["from"] == "columns" ? WristPoseSpec::From::kColumns : WristPoseSpec::From::kKinematics;
  if (w.from == WristPoseSpec::From::kKinematics) {
    for (const char* key : {"pose_frame", "of", "position", "rotation", "matrix", "tolerance"})
      if (j.contains(key))
        return spec_field_error(where, ptr + "/" + key, "only a wrist pose from: columns takes this key");
    w.base_link = j.value("base_link", "");
    return w;
  }
  if (j.contains("base_link"))
    return spec_field_error(where, ptr + "/base_link", "only a wrist pose from: kinematics takes this key");
  w.frame = j.value("pose_frame", "world");
  const std::string of = j.value("of", "flange");
  w.of = of == "common" ? WristPoseSpec::Of::kCommon
         : of == "root_link" ? WristPoseSpec::Of::kRootLink
                             : WristPoseSpec::Of::kFlange;
  w.tolerance = j.value("tolerance", 1e-3);
  const bool split = j.contains("position") || j.contains("rotation");
  if (split && j.contains("matrix"))
    return spec_field_error(where, ptr + "/matrix", "give either position and rotation or matrix, not both");
  if (j.contains("matrix")) {
    const json& m = j["matrix"];
    GALA_ASSIGN_OR_RETURN(w.matrix, pose_columns(m, ptr + "/matrix", {12, 16}, "a pose matrix (3×4 or 4×4)", where));
    w.column_major = m.value("order", "row_major") == "column_major";
    w.position_scale = metres_per(m.value("unit", "m"));
  } else {
    if (!j.contains("position") || !j.contains("rotation"))
      return spec_field_error(where, ptr + "/" + (j.contains("position") ? "rotation" : "position"),
                              "a wrist pose from: columns needs position and rotation (or matrix)");
    GALA_ASSIGN_OR_RETURN(w.position, pose_columns(j["position"], ptr + "/position", {3}, "a position", where));
    w.position_scale = metres_per(j["position"].value("unit", "m"));
    GALA_RETURN_IF_ERROR(parse_rotation(j["rotation"], ptr + "/rotation", where, w));
  }
  std::vector<std::string> all = w.position;
  all.insert(all.end(), w.rotation_columns.begin(), w.rotation_columns.end());
  all.insert(all.end(), w.matrix.begin(), w.matrix.end());
  for (size_t i = 0; i < all.size(); ++i)
    for (size_t k = 0; k < i; ++k)
      if (all[i] == all[k]) return spec_field_error(where, ptr, "column '" + all[i] + "' is named twice");
  return w;
}

// one side's links and frames; `ptr` is the side's JSON pointer
Result<SideSpec> parse_side_spec(const json& js, const std::string& ptr, const ErrorContext& where) {
  SideSpec side;
  side.root_link = js["root_link"].get<std::string>();
  side.links = strings(js, "links");
  side.tip_links = strings(js, "tip_links");
  GALA_ASSIGN_OR_RETURN(side.T_root_common, parse_pose(js["frame"], ptr + "/frame", where));
  if (js.contains("flange_to_root")) {
    GALA_ASSIGN_OR_RETURN(side.T_flange_root, parse_pose(js["flange_to_root"], ptr + "/flange_to_root", where));
  }
  if (js.contains("wrist_pose")) {
    GALA_ASSIGN_OR_RETURN(side.wrist_pose, parse_wrist_pose(js["wrist_pose"], ptr + "/wrist_pose", where));
  }
  for (size_t i = 0; i < side.links.size(); ++i)
    for (size_t k = 0; k < i; ++k)
      if (side.links[i] == side.links[k]) {
        ErrorContext w = where;
        w.field = ptr + "/links/" + std::to_string(i);
        return invalid_argument(
            "invalid embodiment spec: " + w.field + ": link '" + side.links[i] + "' is listed twice", w);
      }
  return side;
}

// joint map, couplings and gripper mapping (already checked by the schema)
void parse_joint_rules(const json& doc, EmbodimentSpec& spec) {
  if (doc.contains("joint_map"))
    for (const auto& j : doc["joint_map"])
      spec.joint_map.push_back({j["source"].get<std::string>(), j["joint"].get<std::string>(), j.value("scale", 1.0),
                                j.value("offset", 0.0)});
  if (doc.contains("couplings"))
    for (const auto& j : doc["couplings"])
      spec.couplings.push_back({j["joint"].get<std::string>(), j["follows"].get<std::string>(),
                                j.value("multiplier", 1.0), j.value("offset", 0.0)});
  if (doc.contains("gripper")) {
    GripperSpec g;
    g.source = doc["gripper"].value("source", "");
    for (const auto& j : doc["gripper"]["joints"])
      g.joints.push_back({j["joint"].get<std::string>(), j["open"].get<double>(), j["closed"].get<double>()});
    spec.gripper = std::move(g);
  }
}

}  // namespace

Result<EmbodimentSpec> parse_spec(const std::string& yaml_text, const std::filesystem::path& base_dir,
                                  const std::string& display_path) {
  ErrorContext where;
  where.path = display_path;
  GALA_ASSIGN_OR_RETURN(const YamlJson yaml, parse_yaml(yaml_text, "embodiment spec", where));
  const json& doc = yaml.doc;

  GALA_RETURN_IF_ERROR(check_schema(yaml, where));

  EmbodimentSpec spec;
  spec.spec_path = display_path;
  spec.name = doc["name"].get<std::string>();
  const std::string kind = doc["kind"].get<std::string>();
  spec.kind = kind == "human_hand" ? Kind::kHumanHand : kind == "gripper" ? Kind::kGripper : Kind::kDexterousHand;
  spec.description = doc.value("description", "");
  GALA_RETURN_IF_ERROR(parse_model(doc, base_dir, where, spec));
  spec.geometry = doc.value("geometry", "visual") == "collision" ? GeometrySource::kCollision : GeometrySource::kVisual;
  spec.points = doc.value("points", 1024);
  spec.seed = doc.value("seed", uint64_t{0});

  for (const Side s : kSides) {
    const char* key = to_string(s);
    if (!doc["sides"].contains(key)) continue;
    const json& js = doc["sides"][key];
    const std::string ptr = std::string("/sides/") + key;
    GALA_ASSIGN_OR_RETURN(SideSpec side, parse_side_spec(js, ptr, where));
    spec.sides[size_t(index_of(s))] = std::move(side);
  }
  parse_joint_rules(doc, spec);
  spec.finger_joints = strings(doc, "finger_joints");
  spec.state_names = strings(doc, "state_names");
  spec.action_names = strings(doc, "action_names");
  return spec;
}

Result<EmbodimentSpec> load_spec(const std::filesystem::path& path, const std::filesystem::path& model_dir) {
  std::filesystem::path file = path;
  std::error_code ec;
  const std::string ext = file.extension().string();
  if (std::filesystem::is_directory(file, ec) || (ext != ".yaml" && ext != ".yml")) file /= "embodiment.yaml";
  ErrorContext where;
  where.path = file.string();
  if (!std::filesystem::exists(file, ec)) return not_found("embodiment spec not found", where);
  std::ifstream in(file, std::ios::binary);
  if (!in) return io_error("cannot open embodiment spec", where);
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (!model_dir.empty() && !std::filesystem::is_directory(model_dir, ec))
    return not_found("model folder not found: " + model_dir.string() + " (--model-dir)", where);
  const auto base = model_dir.empty() ? std::filesystem::absolute(file, ec).parent_path()
                                      : std::filesystem::absolute(model_dir, ec);
  return parse_spec(buffer.str(), base, file.string());
}

}  // namespace gala::embodiment
