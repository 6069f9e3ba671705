// EgoDex HDF5 reader (through io/hdf5_util.h) and the EgoDex → Episode conversion with a
// per-frame MANO fit from lib/human.
#include "io/egodex_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "geometry/transform.h"
#include "human/egodex.h"
#include "io/hdf5_util.h"

namespace gala::io {
namespace {

std::string json_text(const nlohmann::json& j) {
  if (j.is_string()) return j.get<std::string>();
  if (j.is_number_integer()) return std::to_string(j.get<int64_t>());
  if (j.is_number()) return fmt::format("{}", j.get<double>());
  if (j.is_array() && j.size() == 1) return json_text(j[0]);
  return {};
}

std::string attr_text(const nlohmann::json& a, const char* name) {
  auto it = a.find(name);
  return it == a.end() ? std::string() : json_text(*it);
}

// reads a (N, 4, 4) pose dataset into matrices
Result<std::vector<Eigen::Matrix4d>> read_poses(const H5Reader& h5, const std::string& name, int expected_frames) {
  GALA_ASSIGN_OR_RETURN(H5Array a, h5.read(name));
  if (a.shape.size() != 3 || a.shape[1] != 4 || a.shape[2] != 4)
    return invalid_argument(fmt::format("dataset '{}' has shape {}, expected (N, 4, 4)", name, shape_string(a.shape)),
                            {.path = h5.path(), .field = name});
  if (expected_frames >= 0 && a.shape[0] != expected_frames)
    return invalid_argument(
        fmt::format("dataset '{}' has {} frames, transforms/camera has {}", name, a.shape[0], expected_frames),
        {.path = h5.path(), .field = name});
  std::vector<Eigen::Matrix4d> out(size_t(a.shape[0]));
  for (size_t f = 0; f < out.size(); ++f)
    out[f] = geometry::load_pose_matrix(std::span<const double, 16>(a.values.data() + f * 16, 16));
  return out;
}

// transforms/camera: at least one frame, every pose finite
Status read_camera_poses(const H5Reader& h5, EgoDexFile& f) {
  const std::string& path = h5.path();
  if (!h5.has_dataset("transforms/camera"))
    return invalid_argument("not an EgoDex file: no dataset 'transforms/camera'",
                            {.path = path, .field = "transforms/camera"});
  GALA_ASSIGN_OR_RETURN(f.T_world_camera, read_poses(h5, "transforms/camera", -1));
  f.num_frames = int(f.T_world_camera.size());
  if (f.num_frames == 0)
    return invalid_argument("the file has no frames", {.path = path, .field = "transforms/camera"});
  for (int t = 0; t < f.num_frames; ++t)
    if (!f.T_world_camera[size_t(t)].allFinite())
      return invalid_argument("camera pose is not finite", {.path = path, .frame = t, .field = "transforms/camera"});
  return Status::ok();
}

// optional camera/intrinsic: a 3×3 pinhole matrix, pixels
Status read_intrinsics(const H5Reader& h5, EgoDexFile& f) {
  const std::string& path = h5.path();
  if (!h5.has_dataset("camera/intrinsic")) return Status::ok();
  GALA_ASSIGN_OR_RETURN(H5Array k, h5.read("camera/intrinsic"));
  if (k.shape != std::vector<int64_t>{3, 3})
    return invalid_argument(
        fmt::format("dataset 'camera/intrinsic' has shape {}, expected (3, 3)", shape_string(k.shape)),
        {.path = path, .field = "camera/intrinsic"});
  if (!(k.values[0] > 0) || !(k.values[4] > 0) || !std::isfinite(k.values[2]) || !std::isfinite(k.values[5]))
    return invalid_argument("camera intrinsics are not a valid pinhole matrix",
                            {.path = path, .field = "camera/intrinsic"});
  f.intrinsics = shard::CameraIntrinsics{k.values[0], k.values[4], k.values[2], k.values[5]};
  return Status::ok();
}

// per joint of one hand: its poses and, where the file has them, its confidences
struct HandJoints {
  std::array<std::vector<Eigen::Matrix4d>, human::kNumKeypoints> poses;
  std::array<std::vector<double>, human::kNumKeypoints> conf;
  int with_conf = 0;  // joints that have confidences
};

Result<HandJoints> read_hand_joints(const H5Reader& h5, Side hs, int num_frames) {
  const std::string& path = h5.path();
  const auto joints = human::egodex_keypoint_joints(hs);
  const std::string wrist = "transforms/" + joints[0];
  if (!h5.has_dataset(wrist))
    return invalid_argument(fmt::format("hand '{}' is missing: no dataset '{}'", to_string(hs), wrist),
                            {.path = path, .side = hs, .field = wrist});
  HandJoints j;
  for (int k = 0; k < human::kNumKeypoints; ++k) {
    const std::string name = "transforms/" + joints[size_t(k)];
    if (!h5.has_dataset(name))
      return invalid_argument(fmt::format("joint '{}' of the {} hand is missing", joints[size_t(k)], to_string(hs)),
                              {.path = path, .side = hs, .field = name});
    GALA_ASSIGN_OR_RETURN(j.poses[size_t(k)], read_poses(h5, name, num_frames));
    const std::string cname = "confidences/" + joints[size_t(k)];
    if (h5.has_dataset(cname)) {
      GALA_ASSIGN_OR_RETURN(H5Array c, h5.read(cname));
      if (c.shape != std::vector<int64_t>{num_frames})
        return invalid_argument(
            fmt::format("dataset '{}' has shape {}, expected ({},)", cname, shape_string(c.shape), num_frames),
            {.path = path, .side = hs, .field = cname});
      j.conf[size_t(k)] = std::move(c.values);
      ++j.with_conf;
    }
  }
  return j;
}

// one hand's per-frame observations (keypoints in the camera frame) from its joints
Status read_hand(const H5Reader& h5, Side hs, EgoDexFile& f) {
  const size_t side = size_t(index_of(hs));
  GALA_ASSIGN_OR_RETURN(const HandJoints j, read_hand_joints(h5, hs, f.num_frames));
  f.has_confidences[side] = j.with_conf > 0;
  auto& obs = f.hands[side];
  obs.resize(size_t(f.num_frames));
  std::array<Eigen::Matrix4d, human::kNumKeypoints> Tj;
  std::array<float, human::kNumKeypoints> c{};
  for (int t = 0; t < f.num_frames; ++t) {
    for (int k = 0; k < human::kNumKeypoints; ++k) {
      Tj[size_t(k)] = j.poses[size_t(k)][size_t(t)];
      // a joint without confidences (partially missing in older files) counts as confident
      c[size_t(k)] = j.conf[size_t(k)].empty() ? 1.f : float(j.conf[size_t(k)][size_t(t)]);
    }
    obs[size_t(t)] = human::egodex_observation(f.T_world_camera[size_t(t)], Tj,
                                               j.with_conf ? std::span<const float>(c) : std::span<const float>());
  }
  return Status::ok();
}

// camera axes: OpenCV is inferred from hands lying at z > 0; ARKit's camera looks down −z
void convert_camera_axes(EgoDexFile& f, EgoDexCameraAxes axes) {
  bool arkit = axes == EgoDexCameraAxes::kArkit;
  if (axes == EgoDexCameraAxes::kAuto) {
    std::vector<double> z;
    for (const auto& hand : f.hands)
      for (const auto& o : hand)
        if (std::isfinite(o.keypoints(0, 2))) z.push_back(o.keypoints(0, 2));
    if (!z.empty()) {
      std::nth_element(z.begin(), z.begin() + long(z.size() / 2), z.end());
      arkit = z[z.size() / 2] < 0;
    }
  }
  if (arkit) {
    for (auto& hand : f.hands)
      for (auto& o : hand) o.keypoints.rightCols<2>() *= -1.0;
    f.converted_from_arkit_axes = true;
  }
}

// "<split>_<task>_<k>" for <split>/<task>/<k>.hdf5: task names repeat across splits
// (part1…part5, test, extra), so the id carries all three parts
std::string egodex_episode_id(const std::filesystem::path& p) {
  const std::filesystem::path task_dir = std::filesystem::absolute(p).parent_path();
  const std::string task = task_dir.filename().string(), split = task_dir.parent_path().filename().string();
  std::string id = p.stem().string();
  if (!task.empty()) id = task + "_" + id;
  if (!task.empty() && !split.empty()) id = split + "_" + id;
  return id;
}

// fits MANO to one hand into `track` (invalid throughout when nothing fits); records
// the fit in fit_attr[side] and the masked frames' reasons in masked[side]
void fit_hand(const EgoDexFile& f, Side hand, const human::ManoModel& model, const human::FitOptions& options,
              HandTrack& track, nlohmann::json& fit_attr, nlohmann::json& masked) {
  const size_t side = size_t(index_of(hand));
  const std::string sname = to_string(hand);
  const human::ManoFitter fitter(model, options);
  Result<human::SequenceFit> fit = fitter.fit_sequence(f.hands[side]);
  auto& params = track.params[side];
  auto& present = track.present[side];
  params.resize(size_t(f.num_frames));
  present.assign(size_t(f.num_frames), 0);
  nlohmann::json sa = {{"has_confidences", f.has_confidences[side]}};
  nlohmann::json reasons = nlohmann::json::object();
  if (!fit.is_ok()) {
    // no usable frame (e.g. every frame non-finite): the hand is invalid throughout;
    // each frame's reason is what its observation shows
    sa["error"] = fit.status().message();
    sa["num_valid"] = 0;
    fit_attr[sname] = sa;
    for (const auto& o : f.hands[side]) {
      const char* why = !o.present ? "missing" : !o.keypoints.allFinite() ? "non-finite" : "unfittable";
      reasons[why] = reasons.value(why, 0) + 1;
    }
    masked[sname] = reasons;
    return;
  }
  for (const human::FrameFit& ff : fit->frames)
    if (!ff.valid) {
      const std::string why(human::fit_status_name(ff.status));
      reasons[why] = reasons.value(why, 0) + 1;
    }
  if (!reasons.empty()) masked[sname] = reasons;
  std::vector<double> residual(size_t(f.num_frames), 0.0);
  std::vector<int> status(size_t(f.num_frames), 0);
  for (int t = 0; t < f.num_frames; ++t) {
    const human::FrameFit& ff = fit->frames[size_t(t)];
    status[size_t(t)] = int(ff.status);
    residual[size_t(t)] = std::round(ff.residual_mm * 1000.0) / 1000.0;  // µm resolution keeps the JSON short
    if (!ff.valid) continue;
    params[size_t(t)] = ff.params;
    present[size_t(t)] = 1;
  }
  sa["betas"] = std::vector<double>(fit->betas.data(), fit->betas.data() + human::kNumBetas);
  sa["residual_mm"] = residual;
  sa["status"] = status;
  sa["num_valid"] = fit->num_valid;
  sa["converted_from_millimetres"] = fit->converted_from_millimetres;
  fit_attr[sname] = sa;
}

// fit settings and status names, the part of attributes["fit"] every hand shares
nlohmann::json fit_settings(const human::FitOptions& fit) {
  nlohmann::json fit_attr = nlohmann::json::object();
  nlohmann::json names = nlohmann::json::array();
  for (int s = 0; s <= int(human::FitStatus::kHighResidual); ++s)
    names.push_back(std::string(human::fit_status_name(human::FitStatus(s))));
  fit_attr["status_names"] = names;
  fit_attr["max_residual_mm"] = fit.max_residual_mm;
  fit_attr["min_mean_confidence"] = fit.min_mean_confidence;
  return fit_attr;
}

// the file's description attributes, new and old names, as they are stored
nlohmann::json description_attributes(const nlohmann::json& attributes) {
  nlohmann::json desc = nlohmann::json::object();
  for (const char* k : {"llm_description", "llm_description2", "which_llm_description", "llm_type", "description",
                        "description2", "type", "which_description"})
    if (attributes.contains(k)) desc[k] = attributes[k];
  return desc;
}

}  // namespace

EgoDexDescription select_egodex_description(const nlohmann::json& a) {
  EgoDexDescription d;
  for (const bool fresh : {true, false}) {
    const char* first = fresh ? "llm_description" : "description";
    const char* second = fresh ? "llm_description2" : "description2";
    const char* which_name = fresh ? "which_llm_description" : "which_description";
    const char* type_name = fresh ? "llm_type" : "type";
    const std::string one = attr_text(a, first), two = attr_text(a, second);
    if (one.empty() && two.empty()) continue;
    d.type = attr_text(a, type_name);
    const std::string which = attr_text(a, which_name);
    const bool use_second = (d.type == "reversible" || (!fresh && !which.empty())) && which == "2" && !two.empty();
    d.text = use_second ? two : (one.empty() ? two : one);
    d.attribute = use_second || one.empty() ? second : first;
    return d;
  }
  d.type = attr_text(a, "llm_type");
  if (d.type.empty()) d.type = attr_text(a, "type");
  return d;
}

Result<EgoDexFile> read_egodex_file(const std::string& path, EgoDexCameraAxes axes) {
  GALA_ASSIGN_OR_RETURN(H5Reader h5, H5Reader::open(path));
  EgoDexFile f;
  GALA_RETURN_IF_ERROR(read_camera_poses(h5, f));
  GALA_RETURN_IF_ERROR(read_intrinsics(h5, f));
  for (const Side hs : kSides) GALA_RETURN_IF_ERROR(read_hand(h5, hs, f));
  convert_camera_axes(f, axes);
  f.attributes = h5.attributes("");
  f.description = select_egodex_description(f.attributes);
  return f;
}

Result<shard::Episode> convert_egodex(const std::string& path, const HumanModels& models,
                                      const EgoDexConvertOptions& egodex, const HumanConvertOptions& options) {
  GALA_ASSIGN_OR_RETURN(EgoDexFile f, read_egodex_file(path, egodex.camera_axes));
  const std::filesystem::path p(path);
  HumanEpisodeMeta meta;
  meta.id = egodex_episode_id(p);
  meta.dataset = egodex.dataset;
  meta.source_path = path;
  meta.language = f.description.text;
  meta.fps = 30.0;
  meta.intrinsics = f.intrinsics;
  meta.video = (p.parent_path() / (p.stem().string() + ".mp4")).string();

  nlohmann::json fit_attr = fit_settings(egodex.fit);
  HandTrack track;
  std::array<const human::ManoModel*, 2> m{};
  nlohmann::json masked = nlohmann::json::object();  // side -> {reason: frames}, for the run summary
  for (const Side hand : kSides) {
    const size_t side = size_t(index_of(hand));
    m[side] = &models.get(hand, TipConvention::kSmplx);
    fit_hand(f, hand, *m[side], egodex.fit, track, fit_attr, masked);
  }
  meta.attributes = {{"description_attribute", f.description.attribute},
                     {"description_type", f.description.type},
                     {"camera_axes_converted_from_arkit", f.converted_from_arkit_axes},
                     {"fit", fit_attr},
                     {"masked", masked}};
  meta.attributes["descriptions"] = description_attributes(f.attributes);
  if (models.is_synthetic()) meta.attributes["mano_model"] = "synthetic";
  return hands_to_episode(track, m, meta, options);
}

}  // namespace gala::io
