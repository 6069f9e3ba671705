// DROID raw episode reader: trajectory.h5 rows → gripper clouds, flange-composed wrist
// poses, native state/action, robot timestamps, optional camera JPEGs from the MP4s.
#include "io/droid.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/file.h"
#include "core/log.h"
#include "geometry/transform.h"
#include "io/hdf5_util.h"

namespace gala::io {

Eigen::Isometry3d droid_pose(std::span<const double, 6> c) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = geometry::rotation_from_rpy(c[3], c[4], c[5]);
  T.translation() = Eigen::Vector3d(c[0], c[1], c[2]);
  return T;
}

namespace emb = gala::embodiment;
namespace fs = std::filesystem;

namespace {

constexpr const char* kCartesian = "observation/robot_state/cartesian_position";
constexpr const char* kGripper = "observation/robot_state/gripper_position";
constexpr const char* kJoints = "observation/robot_state/joint_positions";
constexpr const char* kJointsSingular = "observation/robot_state/joint_position";
constexpr const char* kSeconds = "observation/timestamp/robot_state/robot_timestamp_seconds";
constexpr const char* kNanos = "observation/timestamp/robot_state/robot_timestamp_nanos";
constexpr const char* kExtrinsics = "observation/camera_extrinsics/";  // + <serial>_left

/// One camera named by the metadata (or found in recordings/MP4).
struct Camera {
  std::string name;  // stream name in the shard
  std::string key;   // metadata prefix ("wrist", "ext1"), empty without metadata
  std::string serial;
  std::string mp4_hint;  // metadata <key>_mp4_path, may be empty
};

std::string json_text(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer()) return std::to_string(v.get<int64_t>());
  if (v.is_number()) return fmt::format("{}", v.get<double>());
  return {};
}

std::string stream_name(const std::string& key) {
  if (key == "wrist") return "wrist";
  if (key == "ext1") return "exterior_1";
  if (key == "ext2") return "exterior_2";
  return key;
}

/// Cameras from metadata keys "<key>_cam_serial" (+ "<key>_mp4_path"), else every
/// recordings/MP4/*.mp4 by serial (file stem).
std::vector<Camera> list_cameras(const nlohmann::json& meta, const fs::path& folder) {
  std::vector<Camera> out;
  if (meta.is_object()) {
    const std::string suffix = "_cam_serial";
    for (const auto& [k, v] : meta.items()) {
      if (k.size() <= suffix.size() || k.compare(k.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
      Camera c;
      c.key = k.substr(0, k.size() - suffix.size());
      c.name = stream_name(c.key);
      c.serial = json_text(v);
      if (c.serial.empty()) continue;
      if (meta.contains(c.key + "_mp4_path")) c.mp4_hint = json_text(meta[c.key + "_mp4_path"]);
      out.push_back(std::move(c));
    }
  }
  if (out.empty()) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(folder / "recordings" / "MP4", ec)) {
      if (entry.path().extension() != ".mp4") continue;
      const std::string stem = entry.path().stem().string();
      if (stem.find("stereo") != std::string::npos) continue;
      out.push_back({stem, "", stem, ""});
    }
  }
  std::sort(out.begin(), out.end(), [](const Camera& a, const Camera& b) { return a.name < b.name; });
  return out;
}

/// The MP4 of a camera: recordings/MP4/<basename of the metadata path>, then
/// recordings/MP4/<serial>.mp4, then the metadata path relative to the folder.
std::vector<fs::path> video_candidates(const Camera& c, const fs::path& folder) {
  std::vector<fs::path> out;
  const fs::path dir = folder / "recordings" / "MP4";
  if (!c.mp4_hint.empty()) out.push_back(dir / fs::path(c.mp4_hint).filename());
  out.push_back(dir / (c.serial + ".mp4"));
  if (!c.mp4_hint.empty() && fs::path(c.mp4_hint).is_relative()) out.push_back(folder / c.mp4_hint);
  return out;
}

/// Action column names of one dataset: 6-vectors of cartesian quantities get x … yaw.
std::vector<std::string> action_names(const std::string& name, int64_t cols, bool one_d) {
  if (one_d || cols == 1) return {name};
  std::vector<std::string> out;
  static const char* kPose[6] = {"x", "y", "z", "roll", "pitch", "yaw"};
  const bool pose = cols == 6 && name.find("cartesian") != std::string::npos;
  for (int64_t i = 0; i < cols; ++i) out.push_back(name + "." + (pose ? std::string(kPose[i]) : std::to_string(i)));
  return out;
}

}  // namespace

Result<DroidEpisodePaths> find_droid_episode(const fs::path& input) {
  std::error_code ec;
  DroidEpisodePaths p;
  if (fs::is_directory(input, ec)) {
    p.folder = input;
    p.trajectory = input / "trajectory.h5";
    if (!fs::is_regular_file(p.trajectory, ec))
      return not_found("no trajectory.h5 in the DROID episode folder", {.path = input.string()});
  } else if (fs::is_regular_file(input, ec)) {
    p.trajectory = input;
    p.folder = input.parent_path().empty() ? fs::path(".") : input.parent_path();
  } else {
    return not_found("DROID episode not found", {.path = input.string()});
  }
  std::vector<fs::path> metas;
  for (const auto& entry : fs::directory_iterator(p.folder, ec)) {
    const std::string n = entry.path().filename().string();
    if (n.rfind("metadata", 0) == 0 && entry.path().extension() == ".json") metas.push_back(entry.path());
  }
  std::sort(metas.begin(), metas.end());
  if (!metas.empty()) p.metadata = metas.front();
  return p;
}

namespace {

/// What every step reads: the episode's files, its id and the context of its errors.
struct Source {
  DroidEpisodePaths paths;
  std::string path;  // trajectory.h5
  std::string id;
  nlohmann::json meta;  // null without metadata
  H5Reader h5;
  ErrorContext where;

  Status fail(Status s) const { return s.with(where); }
};

/// The robot_state datasets of every step.
struct RobotState {
  H5Array cp, gp, jp;  // cartesian_position (T, 6), gripper_position (T,), joint positions (T, nj)
  std::string joints_name;
  int64_t T = 0, nj = 0;
};

/// Every numeric dataset under action/, in column order.
struct Actions {
  struct Block {
    std::string dataset;
    H5Array a;
  };
  std::vector<Block> blocks;
  std::vector<std::string> names;
};

/// Step times in seconds relative to the first step, and the raw time of the first step.
struct Times {
  std::vector<double> ts;
  nlohmann::json origin = nullptr;
};

Status check_embodiment(const DroidOptions& o, const std::string& path) {
  if (!o.embodiment) return invalid_argument("no embodiment given for DROID", {.path = path});
  const emb::Embodiment& e = *o.embodiment;
  if (!e.has_side(Side::kRight))
    return invalid_argument("embodiment '" + e.name() + "' has no right side (DROID is a single right arm)",
                            {.path = path});
  if (!e.spec().gripper)
    return invalid_argument("embodiment '" + e.name() + "' has no gripper mapping (DROID logs gripper_position)",
                            {.path = path});
  return Status::ok();
}

/// metadata_*.json as a JSON object; null when the episode has none.
Result<nlohmann::json> read_metadata(const fs::path& file) {
  nlohmann::json meta;
  if (file.empty()) return meta;
  GALA_ASSIGN_OR_RETURN(std::string text, read_file(file.string()));
  try {
    meta = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& err) {
    return invalid_argument(std::string("metadata is not valid JSON: ") + err.what(), {.path = file.string()});
  }
  if (!meta.is_object()) return invalid_argument("metadata is not a JSON object", {.path = file.string()});
  return meta;
}

/// Metadata uuid, else the folder name, else the trajectory file's stem.
std::string episode_id(const nlohmann::json& meta, const DroidEpisodePaths& paths) {
  std::string id = meta.is_object() && meta.contains("uuid") ? json_text(meta["uuid"]) : "";
  if (id.empty()) {
    fs::path folder = fs::absolute(paths.folder).lexically_normal();
    if (folder.filename().empty()) folder = folder.parent_path();  // "raw/ep/"
    id = folder.filename().string();
  }
  if (id.empty() || id == ".") id = paths.trajectory.stem().string();
  return id;
}

Status check_rows(const H5Array& a, const std::string& name, int64_t T) {
  if (a.shape.empty() || a.rows() != T)
    return invalid_argument(fmt::format("dataset '{}' has shape {}, expected {} rows like '{}'", name,
                                        shape_string(a.shape), T, kCartesian),
                            {.field = name});
  return Status::ok();
}

/// A dataset with one row per step; every error carries the episode's context.
Result<H5Array> read_step_rows(const Source& s, const std::string& name, int64_t T) {
  auto a = s.h5.read(name);
  if (!a.is_ok()) return s.fail(a.status());
  if (Status st = check_rows(*a, name, T); !st) return s.fail(st);
  return std::move(a).value();
}

Result<RobotState> read_robot_state(const Source& s) {
  RobotState r;
  auto cp = s.h5.read(kCartesian);
  if (!cp.is_ok()) return s.fail(cp.status());
  r.cp = std::move(cp).value();
  if (r.cp.shape.size() != 2 || r.cp.shape[1] != 6)
    return s.fail(invalid_argument(
        fmt::format("dataset '{}' has shape {}, expected (T, 6)", kCartesian, shape_string(r.cp.shape)),
        {.field = kCartesian}));
  r.T = r.cp.rows();
  if (r.T == 0) return s.fail(invalid_argument("trajectory has no steps", {.field = kCartesian}));
  GALA_ASSIGN_OR_RETURN(r.gp, read_step_rows(s, kGripper, r.T));
  if (r.gp.cols() != 1)
    return s.fail(
        invalid_argument(fmt::format("dataset '{}' has shape {}, expected (T,)", kGripper, shape_string(r.gp.shape)),
                         {.field = kGripper}));
  r.joints_name = kJoints;
  if (!s.h5.has_dataset(kJoints) && s.h5.has_dataset(kJointsSingular)) r.joints_name = kJointsSingular;
  GALA_ASSIGN_OR_RETURN(r.jp, read_step_rows(s, r.joints_name, r.T));
  if (r.jp.shape.size() != 2)
    return s.fail(invalid_argument(
        fmt::format("dataset '{}' has shape {}, expected (T, 7)", r.joints_name, shape_string(r.jp.shape)),
        {.field = r.joints_name}));
  r.nj = r.jp.cols();
  return r;
}

/// (dataset path, column name) of every dataset under action/, sorted by column name;
/// sub-groups flattened with '.'.
Result<std::vector<std::pair<std::string, std::string>>> list_action_datasets(const H5Reader& h5) {
  std::vector<std::pair<std::string, std::string>> todo;
  std::vector<std::pair<std::string, std::string>> groups = {{"action", ""}};
  while (!groups.empty()) {
    const auto [g, prefix] = groups.back();
    groups.pop_back();
    GALA_ASSIGN_OR_RETURN(auto kids, h5.children(g));
    for (const auto& k : kids) {
      const std::string full = g + "/" + k;
      if (h5.has_group(full)) {
        groups.push_back({full, prefix + k + "."});
      } else if (h5.has_dataset(full)) {
        todo.push_back({full, prefix + k});
      }
    }
  }
  std::sort(todo.begin(), todo.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  return todo;
}

/// action/*: every numeric dataset (non-numeric ones are skipped with a warning).
Result<Actions> read_actions(const Source& s, int64_t T) {
  Actions out;
  if (!s.h5.has_group("action")) {
    log::warn("{}, episode {}: no action group: the episode has no actions", s.path, s.id);
    return out;
  }
  GALA_ASSIGN_OR_RETURN(const auto todo, list_action_datasets(s.h5));
  for (const auto& [ds, name] : todo) {
    auto a = s.h5.read(ds);
    if (!a.is_ok()) {
      if (a.status().code() == StatusCode::kInvalidArgument) {
        log::warn("{}, episode {}: {} (not an action column)", s.path, s.id, a.status().message());
        continue;
      }
      return s.fail(a.status());
    }
    if (Status st = check_rows(*a, ds, T); !st) return s.fail(st);
    const auto n = action_names(name, a->cols(), a->shape.size() == 1);
    out.names.insert(out.names.end(), n.begin(), n.end());
    out.blocks.push_back({ds, std::move(a).value()});
  }
  return out;
}

/// Robot timestamps (seconds + nanos, either may be absent) relative to the first step.
Result<Times> robot_times(const Source& s, int64_t T, bool has_s, bool has_ns) {
  const std::string time_field = has_ns ? kNanos : kSeconds;
  H5Array sec, ns;
  if (has_s) {
    GALA_ASSIGN_OR_RETURN(sec, s.h5.read(kSeconds));
    if (Status st = check_rows(sec, kSeconds, T); !st) return s.fail(st);
  }
  if (has_ns) {
    GALA_ASSIGN_OR_RETURN(ns, s.h5.read(kNanos));
    if (Status st = check_rows(ns, kNanos, T); !st) return s.fail(st);
  }
  auto s_at = [&](int64_t f) { return has_s ? sec.values[size_t(f)] : 0.0; };
  auto ns_at = [&](int64_t f) { return has_ns ? ns.values[size_t(f)] : 0.0; };
  for (int64_t f = 0; f < T; ++f)
    if (!std::isfinite(s_at(f)) || !std::isfinite(ns_at(f)))
      return s.fail(invalid_argument("robot timestamp is not finite", {.frame = f, .field = time_field}));
  // integer arithmetic when both parts are integral (nanosecond exact)
  const bool integral =
      std::all_of(sec.values.begin(), sec.values.end(), [](double v) { return v == std::floor(v); }) &&
      std::all_of(ns.values.begin(), ns.values.end(), [](double v) { return v == std::floor(v); });
  Times t;
  t.ts.resize(size_t(T));
  for (int64_t f = 0; f < T; ++f) {
    if (integral) {
      const int64_t d_s = int64_t(s_at(f)) - int64_t(s_at(0)), d_ns = int64_t(ns_at(f)) - int64_t(ns_at(0));
      t.ts[size_t(f)] = double(d_s) + double(d_ns) * 1e-9;
    } else {
      t.ts[size_t(f)] = (s_at(f) - s_at(0)) + (ns_at(f) - ns_at(0)) * 1e-9;
    }
  }
  if (const int64_t f = shard::first_non_increasing(t.ts); f >= 0)
    return s.fail(
        invalid_argument(fmt::format("robot timestamp does not increase ({:.9f} s after {:.9f} s from the first step)",
                                     t.ts[size_t(f)], t.ts[size_t(f) - 1]),
                         {.frame = f, .field = time_field}));
  t.origin = {{"robot_timestamp_seconds", s_at(0)}, {"robot_timestamp_nanos", ns_at(0)}};
  return t;
}

/// Robot timestamps when the file has them, else step / fps.
Result<Times> read_times(const Source& s, int64_t T, double fps) {
  const bool has_s = s.h5.has_dataset(kSeconds), has_ns = s.h5.has_dataset(kNanos);
  if (has_s || has_ns) return robot_times(s, T, has_s, has_ns);
  log::warn("{}, episode {}: no robot timestamps: times are step / {} Hz", s.path, s.id, fps);
  Times t;
  t.ts.resize(size_t(T));
  for (int64_t f = 0; f < T; ++f) t.ts[size_t(f)] = double(f) / fps;
  return t;
}

/// The episode's metadata and names, sized for T steps (no frame filled yet).
shard::Episode episode_header(const Source& s, const DroidOptions& o, const nlohmann::json& h5_attrs,
                              const RobotState& r, const Actions& actions, const Times& times) {
  const emb::Embodiment& e = *o.embodiment;
  shard::Episode ep;
  ep.id = s.id;
  ep.dataset = o.dataset;
  ep.embodiment = e.name();
  ep.embodiment_kind = emb::to_string(e.spec().kind);
  ep.source_path = s.paths.folder.string();
  if (s.meta.is_object() && s.meta.contains("current_task")) ep.language = json_text(s.meta["current_task"]);
  if (ep.language.empty() && h5_attrs.contains("current_task") && h5_attrs["current_task"].is_string())
    ep.language = h5_attrs["current_task"].get<std::string>();
  ep.fps = o.fps;
  ep.pose_frame = "world";
  ep.num_points = e.num_points();
  ep.part_names = e.cloud(Side::kRight).part_names();
  for (int64_t j = 0; j < r.nj; ++j) ep.state_names.push_back("joint_position." + std::to_string(j));
  ep.state_names.push_back("gripper_position");
  ep.action_names = actions.names;
  ep.resize(int(r.T));
  ep.timestamps_s = times.ts;
  return ep;
}

/// Step f's cartesian position, gripper position and joint positions are finite.
Status check_step_finite(const Source& s, const RobotState& r, int64_t f) {
  const double* c = r.cp.values.data() + size_t(f) * 6;
  for (int k = 0; k < 6; ++k)
    if (!std::isfinite(c[k]))
      return s.fail(invalid_argument(fmt::format("cartesian_position[{}] is not finite ({})", k, c[k]),
                                     {.frame = f, .field = kCartesian}));
  const double g = r.gp.values[size_t(f)];
  if (!std::isfinite(g))
    return s.fail(
        invalid_argument(fmt::format("gripper_position is not finite ({})", g), {.frame = f, .field = kGripper}));
  const double* jr = r.jp.values.data() + size_t(f * r.nj);
  for (int64_t k = 0; k < r.nj; ++k)
    if (!std::isfinite(jr[k]))
      return s.fail(invalid_argument(fmt::format("joint_positions[{}] is not finite ({})", k, jr[k]),
                                     {.frame = f, .field = r.joints_name}));
  return Status::ok();
}

/// State (joint positions, gripper) and action (every block in order) of step f.
Status store_state_action(const Source& s, const RobotState& r, const Actions& actions, int64_t f, shard::Episode& ep) {
  const size_t ds = ep.state_names.size(), da = ep.action_names.size();
  const double* jr = r.jp.values.data() + size_t(f * r.nj);
  float* st = ep.state.data() + size_t(f) * ds;
  for (int64_t k = 0; k < r.nj; ++k) st[k] = float(jr[k]);
  st[r.nj] = float(r.gp.values[size_t(f)]);
  float* ac = ep.action.data() + size_t(f) * da;
  for (const auto& b : actions.blocks) {
    const int64_t k = b.a.cols();
    const double* v = b.a.values.data() + size_t(f * k);
    for (int64_t i = 0; i < k; ++i) {
      if (!std::isfinite(v[i]))
        return s.fail(invalid_argument(fmt::format("action value [{}] is not finite ({})", i, v[i]),
                                       {.frame = f, .field = b.dataset}));
      *ac++ = float(v[i]);
    }
  }
  return Status::ok();
}

/// Every step: right gripper cloud, wrist pose T_base_wrist, state and action.
Status fill_steps(const Source& s, const DroidOptions& o, const RobotState& r, const Actions& actions,
                  shard::Episode& ep) {
  const emb::Embodiment& e = *o.embodiment;
  const Eigen::Isometry3d T_flange_common = e.T_flange_common(Side::kRight);
  auto ws = e.make_workspace();
  const std::vector<double> neutral = e.neutral();
  std::vector<double> q(neutral.size());
  LimitTally tally;
  auto gripper_field = [](const std::string&) { return std::string(kGripper); };
  for (int64_t f = 0; f < r.T; ++f) {
    GALA_RETURN_IF_ERROR(check_step_finite(s, r, f));
    const double* c = r.cp.values.data() + size_t(f) * 6;
    const double g = r.gp.values[size_t(f)];

    // cloud
    std::copy(neutral.begin(), neutral.end(), q.begin());
    if (Status st = e.apply_gripper(g, q); !st) return s.fail(st);
    if (Status st = enforce_limits(e, q, o.limits, f, Side::kRight, gripper_field, &tally); !st) return s.fail(st);
    if (Status st = e.compute_cloud(q, Side::kRight, *ws, ep.points_at(int(f), Side::kRight),
                                    ep.part_ids_at(int(f), Side::kRight));
        !st)
      return s.fail(st.with(ErrorContext{.frame = f, .side = Side::kRight}));
    ep.set_valid(int(f), Side::kRight);

    // wrist pose: T_base_wrist = T_base_flange · T_flange_common
    geometry::store_pose(droid_pose(std::span<const double, 6>(c, 6)) * T_flange_common,
                         ep.pose_at(int(f), Side::kRight));
    GALA_RETURN_IF_ERROR(store_state_action(s, r, actions, f, ep));
  }
  warn_clamped(tally, s.path, s.id);
  return Status::ok();
}

/// `want` names the camera by stream name, metadata key or serial.
bool names_camera(const Camera& c, const std::string& want) {
  return c.name == want || c.key == want || c.serial == want;
}

/// The first existing video candidate; empty (with a warning) when none exists and the
/// camera was not asked for by name.
Result<fs::path> find_video(const Source& s, const DroidOptions& o, const Camera& cam) {
  std::string tried;
  std::error_code ec;
  for (const auto& p : video_candidates(cam, s.paths.folder)) {
    tried += (tried.empty() ? "" : ", ") + p.string();
    if (fs::is_regular_file(p, ec)) return p;
  }
  const std::string msg =
      "video of camera '" + cam.name + "' (serial " + cam.serial + ") not found (tried " + tried + ")";
  if (!o.cameras.empty()) return s.fail(not_found(msg));
  log::warn("{}, episode {}: {}; camera skipped", s.path, s.id, msg);
  return fs::path();
}

/// The camera's first T frames as JPEG (a short video is padded with empty images when allowed).
Result<VideoJpeg> read_camera_video(const Source& s, const DroidOptions& o, const fs::path& video, int64_t T) {
  VideoJpegOptions vo = o.video;
  vo.max_frames = T;
  auto v = read_video_jpeg(video, vo);
  if (!v.is_ok()) return s.fail(v.status());
  if (int64_t(v->jpeg.size()) < T) {
    if (!o.allow_short_video)
      return s.fail(invalid_argument(fmt::format("video has {} frames for {} steps", v->jpeg.size(), T),
                                     {.path = video.string()}));
    log::warn("{}, episode {}: video {} has {} frames for {} steps; the last steps have no image", s.path, s.id,
              video.string(), v->jpeg.size(), T);
    v->jpeg.resize(size_t(T));
  }
  return std::move(v).value();
}

/// Intrinsics by serial, name, key or "*", scaled to the stored size; zeros when none is given.
shard::CameraIntrinsics camera_intrinsics(const DroidOptions& o, const Camera& cam, const VideoJpeg& v) {
  for (const std::string& k : {cam.serial, cam.name, cam.key, std::string("*")}) {
    const auto it = o.intrinsics.find(k);
    if (!k.empty() && it != o.intrinsics.end())
      return scale_intrinsics(it->second, v.source_width, v.source_height, v.width, v.height);
  }
  return {};
}

/// Camera pose per step from the left lens's extrinsics (the stored <serial>.mp4, not
/// *-stereo.mp4, is taken to be the left view: UNCONFIRMED); x, y, z (m) + extrinsic-xyz
/// Euler (rad) like cartesian_position, used as T_base_camera of an OpenCV-axis camera
/// without conversion (axis convention UNCONFIRMED). Returns the note for the attributes.
Result<std::string> read_camera_poses(const Source& s, const Camera& cam, int64_t T, shard::CameraStream& stream) {
  const std::string extr = kExtrinsics + cam.serial + "_left";
  if (!s.h5.has_dataset(extr)) {
    log::warn("{}, episode {}: no {}: camera '{}' has no poses", s.path, s.id, extr, cam.name);
    return "unknown (no " + extr + ")";
  }
  GALA_ASSIGN_OR_RETURN(H5Array x, s.h5.read(extr));
  if (Status st = check_rows(x, extr, T); !st) return s.fail(st);
  if (x.shape.size() != 2 || x.shape[1] != 6)
    return s.fail(invalid_argument(
        fmt::format("dataset '{}' has shape {}, expected (T, 6)", extr, shape_string(x.shape)), {.field = extr}));
  stream.T_ref_camera.resize(size_t(T) * 16);
  for (int64_t f = 0; f < T; ++f) {
    const double* c = x.values.data() + size_t(f) * 6;
    for (int k = 0; k < 6; ++k)
      if (!std::isfinite(c[k]))
        return s.fail(invalid_argument(fmt::format("camera extrinsic [{}] is not finite ({})", k, c[k]),
                                       {.frame = f, .field = extr}));
    geometry::store_pose(droid_pose(std::span<const double, 6>(c, 6)), stream.pose_at(int(f)));  // T_base_camera
  }
  return extr;
}

/// One camera's stream appended to the episode, with its attributes entry; nothing when
/// its video is missing and it was not asked for.
Status add_camera(const Source& s, const DroidOptions& o, const Camera& cam, int64_t T, shard::Episode& ep,
                  nlohmann::json& cam_attrs) {
  GALA_ASSIGN_OR_RETURN(const fs::path video, find_video(s, o, cam));
  if (video.empty()) return Status::ok();
  GALA_ASSIGN_OR_RETURN(VideoJpeg v, read_camera_video(s, o, video, T));
  shard::CameraStream stream;
  stream.name = cam.name;
  stream.width = v.width;
  stream.height = v.height;
  stream.intrinsics = camera_intrinsics(o, cam, v);
  stream.jpeg = std::move(v.jpeg);
  GALA_ASSIGN_OR_RETURN(const std::string pose_note, read_camera_poses(s, cam, T, stream));
  cam_attrs[cam.name] = {{"serial", cam.serial},
                         {"video", video.lexically_relative(s.paths.folder).string()},
                         {"source_width", v.source_width},
                         {"source_height", v.source_height},
                         {"intrinsics", stream.intrinsics.fx > 0 ? "given" : "unknown (zeros)"},
                         {"pose", pose_note}};
  ep.cameras.push_back(std::move(stream));
  return Status::ok();
}

/// With options.images, the camera streams (all, or those asked for); returns their
/// attributes by stream name.
Result<nlohmann::json> add_cameras(const Source& s, const DroidOptions& o, int64_t T, shard::Episode& ep) {
  nlohmann::json cam_attrs = nlohmann::json::object();
  if (!o.images) return cam_attrs;
  const auto cams = list_cameras(s.meta, s.paths.folder);
  for (const auto& want : o.cameras) {
    const bool known = std::any_of(cams.begin(), cams.end(), [&](const Camera& c) { return names_camera(c, want); });
    if (!known) return s.fail(not_found("camera '" + want + "' is not in the episode's metadata or recordings/MP4"));
  }
  for (const auto& cam : cams) {
    if (!o.cameras.empty() &&
        std::none_of(o.cameras.begin(), o.cameras.end(), [&](const std::string& w) { return names_camera(cam, w); }))
      continue;
    GALA_RETURN_IF_ERROR(add_camera(s, o, cam, T, ep, cam_attrs));
  }
  return cam_attrs;
}

}  // namespace

Result<shard::Episode> read_droid_episode(const fs::path& input, const DroidOptions& o) {
  GALA_ASSIGN_OR_RETURN(DroidEpisodePaths paths, find_droid_episode(input));
  const std::string path = paths.trajectory.string();
  GALA_RETURN_IF_ERROR(check_embodiment(o, path));
  GALA_ASSIGN_OR_RETURN(nlohmann::json meta, read_metadata(paths.metadata));
  GALA_ASSIGN_OR_RETURN(H5Reader h5, H5Reader::open(paths.trajectory));
  const nlohmann::json h5_attrs = h5.attributes("");
  const std::string id = episode_id(meta, paths);
  const Source s{paths, path, id, std::move(meta), std::move(h5), ErrorContext{.path = path, .episode = id}};

  GALA_ASSIGN_OR_RETURN(const RobotState r, read_robot_state(s));
  GALA_ASSIGN_OR_RETURN(const Actions actions, read_actions(s, r.T));
  GALA_ASSIGN_OR_RETURN(const Times times, read_times(s, r.T, o.fps));
  shard::Episode ep = episode_header(s, o, h5_attrs, r, actions, times);
  GALA_RETURN_IF_ERROR(fill_steps(s, o, r, actions, ep));
  GALA_ASSIGN_OR_RETURN(const nlohmann::json cam_attrs, add_cameras(s, o, r.T, ep));

  ep.attributes = {{"source_format", "droid_raw"}, {"robot_time_origin", times.origin}};
  if (s.meta.is_object()) ep.attributes["metadata"] = s.meta;
  if (!h5_attrs.empty()) ep.attributes["h5_attributes"] = h5_attrs;
  if (!cam_attrs.empty()) ep.attributes["cameras"] = cam_attrs;
  if (r.joints_name != kJoints) ep.attributes["joints_dataset"] = r.joints_name;
  if (Status st = ep.check_shapes(); !st) return s.fail(st);
  return ep;
}

}  // namespace gala::io
