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
  std::string name;    // stream name in the shard
  std::string key;     // metadata prefix ("wrist", "ext1"), empty without metadata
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
// DROID's 6-vectors (x, y, z metres, then extrinsic roll, pitch, yaw radians) as a pose.
Eigen::Isometry3d pose_from_xyz_rpy(const double* c) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = geometry::rotation_from_rpy(c[3], c[4], c[5]);
  T.translation() = Eigen::Vector3d(c[0], c[1], c[2]);
  return T;
}
}  // namespace

Result<shard::Episode> read_droid_episode(const fs::path& input, const DroidOptions& o) {
  GALA_ASSIGN_OR_RETURN(DroidEpisodePaths paths, find_droid_episode(input));
  const std::string path = paths.trajectory.string();
  if (!o.embodiment) return invalid_argument("no embodiment given for DROID", {.path = path});
  const emb::Embodiment& e = *o.embodiment;
  if (!e.has_side(Side::kRight))
    return invalid_argument("embodiment '" + e.name() + "' has no right side (DROID is a single right arm)", {.path = path});
  if (!e.spec().gripper)
    return invalid_argument("embodiment '" + e.name() + "' has no gripper mapping (DROID logs gripper_position)",
                            {.path = path});

  // metadata: id, language, cameras
  nlohmann::json meta;
  if (!paths.metadata.empty()) {
    GALA_ASSIGN_OR_RETURN(std::string text, read_file(paths.metadata.string()));
    try {
      meta = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& err) {
      return invalid_argument(std::string("metadata is not valid JSON: ") + err.what(), {.path = paths.metadata.string()});
    }
    if (!meta.is_object()) return invalid_argument("metadata is not a JSON object", {.path = paths.metadata.string()});
  }
  GALA_ASSIGN_OR_RETURN(H5Reader h5, H5Reader::open(paths.trajectory));
  const nlohmann::json h5_attrs = h5.attributes("");
  std::string id = meta.is_object() && meta.contains("uuid") ? json_text(meta["uuid"]) : "";
  if (id.empty()) {
    fs::path folder = fs::absolute(paths.folder).lexically_normal();
    if (folder.filename().empty()) folder = folder.parent_path();  // "raw/ep/"
    id = folder.filename().string();
  }
  if (id.empty() || id == ".") id = paths.trajectory.stem().string();
  const ErrorContext where{.path = path, .episode = id};
  auto fail = [&](Status s) { return s.with(where); };

  // datasets and shapes
  auto read = [&](const char* name) { return h5.read(name); };
  auto cp = read(kCartesian);
  if (!cp.is_ok()) return fail(cp.status());
  if (cp->shape.size() != 2 || cp->shape[1] != 6)
    return fail(invalid_argument(fmt::format("dataset '{}' has shape {}, expected (T, 6)", kCartesian, shape_string(cp->shape)),
                                 {.field = kCartesian}));
  const int64_t T = cp->rows();
  if (T == 0) return fail(invalid_argument("trajectory has no steps", {.field = kCartesian}));
  auto check_rows = [&](const H5Array& a, const std::string& name) -> Status {
    if (a.shape.empty() || a.rows() != T)
      return invalid_argument(fmt::format("dataset '{}' has shape {}, expected {} rows like '{}'", name, shape_string(a.shape), T,
                                          kCartesian),
                              {.field = name});
    return Status::ok();
  };
  auto gp = read(kGripper);
  if (!gp.is_ok()) return fail(gp.status());
  if (Status s = check_rows(*gp, kGripper); !s) return fail(s);
  if (gp->cols() != 1)
    return fail(invalid_argument(fmt::format("dataset '{}' has shape {}, expected (T,)", kGripper, shape_string(gp->shape)),
                                 {.field = kGripper}));
  std::string joints_name = kJoints;
  if (!h5.has_dataset(kJoints) && h5.has_dataset(kJointsSingular)) joints_name = kJointsSingular;
  auto jp = h5.read(joints_name);
  if (!jp.is_ok()) return fail(jp.status());
  if (Status s = check_rows(*jp, joints_name); !s) return fail(s);
  if (jp->shape.size() != 2)
    return fail(invalid_argument(fmt::format("dataset '{}' has shape {}, expected (T, 7)", joints_name, shape_string(jp->shape)),
                                 {.field = joints_name}));
  const int64_t nj = jp->cols();

  // action/*: every numeric dataset, sorted by name, sub-groups flattened with '.'
  struct ActionBlock {
    std::string dataset;
    H5Array a;
  };
  std::vector<ActionBlock> actions;
  std::vector<std::string> names_action;
  if (h5.has_group("action")) {
    std::vector<std::pair<std::string, std::string>> todo;  // (dataset path, column name)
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
    for (const auto& [ds, name] : todo) {
      auto a = h5.read(ds);
      if (!a.is_ok()) {
        if (a.status().code() == StatusCode::kInvalidArgument) {
          log::warn("{}, episode {}: {} (not an action column)", path, id, a.status().message());
          continue;
        }
        return fail(a.status());
      }
      if (Status s = check_rows(*a, ds); !s) return fail(s);
      const auto n = action_names(name, a->cols(), a->shape.size() == 1);
      names_action.insert(names_action.end(), n.begin(), n.end());
      actions.push_back({ds, std::move(a).value()});
    }
  } else {
    log::warn("{}, episode {}: no action group: the episode has no actions", path, id);
  }

  // timestamps (seconds + nanos, relative to the first step)
  std::vector<double> ts(static_cast<size_t>(T));
  nlohmann::json time_origin = nullptr;
  const bool has_s = h5.has_dataset(kSeconds), has_ns = h5.has_dataset(kNanos);
  std::string time_field = has_ns ? kNanos : kSeconds;
  if (has_s || has_ns) {
    H5Array sec, ns;
    if (has_s) {
      GALA_ASSIGN_OR_RETURN(sec, h5.read(kSeconds));
      if (Status s = check_rows(sec, kSeconds); !s) return fail(s);
    }
    if (has_ns) {
      GALA_ASSIGN_OR_RETURN(ns, h5.read(kNanos));
      if (Status s = check_rows(ns, kNanos); !s) return fail(s);
    }
    auto s_at = [&](int64_t f) { return has_s ? sec.values[size_t(f)] : 0.0; };
    auto ns_at = [&](int64_t f) { return has_ns ? ns.values[size_t(f)] : 0.0; };
    for (int64_t f = 0; f < T; ++f)
      if (!std::isfinite(s_at(f)) || !std::isfinite(ns_at(f)))
        return fail(invalid_argument("robot timestamp is not finite", {.frame = f, .field = time_field}));
    // integer arithmetic when both parts are integral (nanosecond exact)
    const bool integral = std::all_of(sec.values.begin(), sec.values.end(), [](double v) { return v == std::floor(v); }) &&
                          std::all_of(ns.values.begin(), ns.values.end(), [](double v) { return v == std::floor(v); });
    for (int64_t f = 0; f < T; ++f) {
      if (integral) {
        const int64_t d_s = int64_t(s_at(f)) - int64_t(s_at(0)), d_ns = int64_t(ns_at(f)) - int64_t(ns_at(0));
        ts[size_t(f)] = double(d_s) + double(d_ns) * 1e-9;
      } else {
        ts[size_t(f)] = (s_at(f) - s_at(0)) + (ns_at(f) - ns_at(0)) * 1e-9;
      }
      if (f > 0 && !(ts[size_t(f)] > ts[size_t(f) - 1]))
        return fail(invalid_argument(
            fmt::format("robot timestamp does not increase ({:.9f} s after {:.9f} s from the first step)", ts[size_t(f)],
                        ts[size_t(f) - 1]),
            {.frame = f, .field = time_field}));
    }
    time_origin = {{"robot_timestamp_seconds", s_at(0)}, {"robot_timestamp_nanos", ns_at(0)}};
  } else {
    log::warn("{}, episode {}: no robot timestamps: times are step / {} Hz", path, id, o.fps);
    for (int64_t f = 0; f < T; ++f) ts[size_t(f)] = double(f) / o.fps;
  }

  // the episode
  shard::Episode ep;
  ep.id = id;
  ep.dataset = o.dataset;
  ep.embodiment = e.name();
  ep.embodiment_kind = emb::to_string(e.spec().kind);
  ep.source_path = paths.folder.string();
  if (meta.is_object() && meta.contains("current_task")) ep.language = json_text(meta["current_task"]);
  if (ep.language.empty() && h5_attrs.contains("current_task") && h5_attrs["current_task"].is_string())
    ep.language = h5_attrs["current_task"].get<std::string>();
  ep.fps = o.fps;
  ep.pose_frame = "world";
  ep.num_points = e.num_points();
  ep.part_names = e.cloud(Side::kRight).part_names();
  for (int64_t j = 0; j < nj; ++j) ep.state_names.push_back("joint_position." + std::to_string(j));
  ep.state_names.push_back("gripper_position");
  ep.action_names = names_action;
  ep.resize(int(T));
  ep.timestamps_s = ts;

  const Eigen::Isometry3d T_flange_common = e.T_flange_common(Side::kRight);
  auto ws = e.make_workspace();
  const std::vector<double> neutral = e.neutral();
  std::vector<double> q(neutral.size());
  LimitTally tally;
  auto gripper_field = [](const std::string&) { return std::string(kGripper); };
  const size_t ds = ep.state_names.size(), da = ep.action_names.size();
  for (int64_t f = 0; f < T; ++f) {
    const double* c = cp->values.data() + size_t(f) * 6;
    for (int k = 0; k < 6; ++k)
      if (!std::isfinite(c[k]))
        return fail(invalid_argument(fmt::format("cartesian_position[{}] is not finite ({})", k, c[k]),
                                     {.frame = f, .field = kCartesian}));
    const double g = gp->values[size_t(f)];
    if (!std::isfinite(g))
      return fail(invalid_argument(fmt::format("gripper_position is not finite ({})", g), {.frame = f, .field = kGripper}));
    const double* jr = jp->values.data() + size_t(f * nj);
    for (int64_t k = 0; k < nj; ++k)
      if (!std::isfinite(jr[k]))
        return fail(invalid_argument(fmt::format("joint_positions[{}] is not finite ({})", k, jr[k]),
                                     {.frame = f, .field = joints_name}));

    // cloud
    std::copy(neutral.begin(), neutral.end(), q.begin());
    if (Status s = e.apply_gripper(g, q); !s) return fail(s);
    if (Status s = enforce_limits(e, q, o.limits, f, Side::kRight, gripper_field, &tally); !s) return fail(s);
    if (Status s = e.compute_cloud(q, Side::kRight, *ws, ep.points_at(int(f), Side::kRight),
                                   ep.part_ids_at(int(f), Side::kRight));
        !s)
      return fail(s.with(ErrorContext{.frame = f, .side = Side::kRight}));
    ep.set_valid(int(f), Side::kRight);

    // wrist pose: T_base_wrist = T_base_flange · T_flange_common
    geometry::store_pose(pose_from_xyz_rpy(c) * T_flange_common, ep.pose_at(int(f), Side::kRight));

    // state and action
    float* st = ep.state.data() + size_t(f) * ds;
    for (int64_t k = 0; k < nj; ++k) st[k] = float(jr[k]);
    st[nj] = float(g);
    float* ac = ep.action.data() + size_t(f) * da;
    for (const auto& b : actions) {
      const int64_t k = b.a.cols();
      const double* v = b.a.values.data() + size_t(f * k);
      for (int64_t i = 0; i < k; ++i) {
        if (!std::isfinite(v[i]))
          return fail(invalid_argument(fmt::format("action value [{}] is not finite ({})", i, v[i]),
                                       {.frame = f, .field = b.dataset}));
        *ac++ = float(v[i]);
      }
    }
  }
  warn_clamped(tally, path, id);

  // cameras
  nlohmann::json cam_attrs = nlohmann::json::object();
  if (o.images) {
    const auto cams = list_cameras(meta, paths.folder);
    for (const auto& want : o.cameras) {
      const bool known = std::any_of(cams.begin(), cams.end(), [&](const Camera& c) {
        return c.name == want || c.key == want || c.serial == want;
      });
      if (!known) return fail(not_found("camera '" + want + "' is not in the episode's metadata or recordings/MP4"));
    }
    for (const auto& cam : cams) {
      if (!o.cameras.empty() && std::none_of(o.cameras.begin(), o.cameras.end(), [&](const std::string& w) {
            return cam.name == w || cam.key == w || cam.serial == w;
          }))
        continue;
      fs::path video;
      std::string tried;
      std::error_code ec;
      for (const auto& p : video_candidates(cam, paths.folder)) {
        tried += (tried.empty() ? "" : ", ") + p.string();
        if (fs::is_regular_file(p, ec)) {
          video = p;
          break;
        }
      }
      if (video.empty()) {
        const std::string msg = "video of camera '" + cam.name + "' (serial " + cam.serial + ") not found (tried " + tried + ")";
        if (!o.cameras.empty()) return fail(not_found(msg));
        log::warn("{}, episode {}: {}; camera skipped", path, id, msg);
        continue;
      }
      VideoJpegOptions vo = o.video;
      vo.max_frames = T;
      auto v = read_video_jpeg(video, vo);
      if (!v.is_ok()) return fail(v.status());
      if (int64_t(v->jpeg.size()) < T) {
        if (!o.allow_short_video)
          return fail(invalid_argument(fmt::format("video has {} frames for {} steps", v->jpeg.size(), T),
                                       {.path = video.string()}));
        log::warn("{}, episode {}: video {} has {} frames for {} steps; the last steps have no image", path, id,
                  video.string(), v->jpeg.size(), T);
        v->jpeg.resize(size_t(T));
      }
      shard::CameraStream s;
      s.name = cam.name;
      s.width = v->width;
      s.height = v->height;
      for (const std::string& k : {cam.serial, cam.name, cam.key, std::string("*")}) {
        const auto it = o.intrinsics.find(k);
        if (!k.empty() && it != o.intrinsics.end()) {
          s.intrinsics = scale_intrinsics(it->second, v->source_width, v->source_height, v->width, v->height);
          break;
        }
      }
      s.jpeg = std::move(v->jpeg);
      // camera pose per step from the left lens's extrinsics (the stored <serial>.mp4,
      // not *-stereo.mp4, is taken to be the left view: UNCONFIRMED); x, y, z (m) +
      // extrinsic-xyz Euler (rad) like cartesian_position, used as T_base_camera of an
      // OpenCV-axis camera without conversion (axis convention UNCONFIRMED)
      const std::string extr = kExtrinsics + cam.serial + "_left";
      std::string pose_note = "unknown (no " + extr + ")";
      if (h5.has_dataset(extr)) {
        GALA_ASSIGN_OR_RETURN(H5Array x, h5.read(extr));
        if (Status st = check_rows(x, extr); !st) return fail(st);
        if (x.shape.size() != 2 || x.shape[1] != 6)
          return fail(invalid_argument(fmt::format("dataset '{}' has shape {}, expected (T, 6)", extr, shape_string(x.shape)),
                                       {.field = extr}));
        s.T_ref_camera.resize(size_t(T) * 16);
        for (int64_t f = 0; f < T; ++f) {
          const double* c = x.values.data() + size_t(f) * 6;
          for (int k = 0; k < 6; ++k)
            if (!std::isfinite(c[k]))
              return fail(invalid_argument(fmt::format("camera extrinsic [{}] is not finite ({})", k, c[k]),
                                           {.frame = f, .field = extr}));
          geometry::store_pose(pose_from_xyz_rpy(c), s.pose_at(int(f)));  // T_base_camera
        }
        pose_note = extr;
      } else {
        log::warn("{}, episode {}: no {}: camera '{}' has no poses", path, id, extr, cam.name);
      }
      cam_attrs[cam.name] = {{"serial", cam.serial},
                             {"video", video.lexically_relative(paths.folder).string()},
                             {"source_width", v->source_width},
                             {"source_height", v->source_height},
                             {"intrinsics", s.intrinsics.fx > 0 ? "given" : "unknown (zeros)"},
                             {"pose", pose_note}};
      ep.cameras.push_back(std::move(s));
    }
  }

  ep.attributes = {{"source_format", "droid_raw"}, {"robot_time_origin", time_origin}};
  if (meta.is_object()) ep.attributes["metadata"] = meta;
  if (!h5_attrs.empty()) ep.attributes["h5_attributes"] = h5_attrs;
  if (!cam_attrs.empty()) ep.attributes["cameras"] = cam_attrs;
  if (joints_name != kJoints) ep.attributes["joints_dataset"] = joints_name;
  if (Status s = ep.check_shapes(); !s) return fail(s);
  return ep;
}

}  // namespace gala::io
