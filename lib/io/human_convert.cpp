// Human-hand episode builder: MANO parameters → clouds, poses and native actions through
// lib/human, camera frames from the paired video through io/video.h.
#include "io/human_convert.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

#include "human/mano_io.h"
#include "human/mano_synthetic.h"
#include "io/video.h"

namespace gala::io {

Result<HumanModels> HumanModels::load(const std::string& right_path, const std::string& left_path) {
  HumanModels m;
  for (int tips = 0; tips < 2; ++tips) {
    human::ManoModelOptions o;
    o.tip_vertices = tips == 0 ? human::kSmplxTipVertices : human::kManopthTipVerticesRight;
    GALA_ASSIGN_OR_RETURN(human::ManoPair pair, human::load_mano_pair(right_path, left_path, o));
    auto& dst = tips == 0 ? m.smplx_ : m.manopth_;
    dst[0].emplace(std::move(pair.left));
    dst[1].emplace(std::move(pair.right));
  }
  return m;
}

Result<HumanModels> HumanModels::synthetic() {
  HumanModels m;
  m.synthetic_ = true;
  for (const Side s : kSides) {
    const size_t side = size_t(index_of(s));
    for (int tips = 0; tips < 2; ++tips) {
      human::ManoModelOptions o;
      // the synthetic hand has its tip apexes at the smplx ids only
      o.tip_vertices = human::kSmplxTipVertices;
      GALA_ASSIGN_OR_RETURN(human::ManoModel model,
                            human::ManoModel::create(human::make_synthetic_mano_arrays(s), s, o));
      (tips == 0 ? m.smplx_ : m.manopth_)[size_t(side)].emplace(std::move(model));
    }
  }
  return m;
}

const human::ManoModel& HumanModels::get(Side side, TipConvention tips) const {
  return *(tips == TipConvention::kSmplx ? smplx_ : manopth_)[size_t(index_of(side))];
}

namespace {

// the common frame count of the hands that have parameters
Result<int> track_frame_count(const HandTrack& track, const HumanEpisodeMeta& meta) {
  const ErrorContext where{.path = meta.source_path, .episode = meta.id};
  int T = -1;
  for (const Side hand : kSides) {
    const size_t side = size_t(index_of(hand));
    const size_t n = track.params[side].size();
    if (n == 0) continue;
    if (track.present[side].size() != n)
      return invalid_argument("presence and parameters differ in length",
                              ErrorContext{.path = meta.source_path, .episode = meta.id, .side = hand});
    if (T >= 0 && int(n) != T) return invalid_argument(fmt::format("hands have {} and {} frames", T, n), where);
    T = int(n);
  }
  if (T <= 0) return invalid_argument("no hand has any frame", where);
  return T;
}

// an episode of T frames with the metadata, names and timestamps; clouds still empty
Result<shard::Episode> empty_hand_episode(const HumanEpisodeMeta& meta, const HumanConvertOptions& o, int T) {
  shard::Episode e;
  e.id = meta.id;
  e.dataset = meta.dataset;
  e.embodiment = "mano";
  e.embodiment_kind = "human_hand";
  e.source_path = meta.source_path;
  e.language = meta.language;
  e.fps = meta.fps;
  e.pose_frame = "camera";
  e.num_points = o.cloud.num_points;
  e.part_names =
      o.cloud.part_labels == human::PartLabels::kFingerSegments
          ? std::vector<std::string>{"palm", "thumb", "index", "middle", "ring", "pinky"}
          : std::vector<std::string>{"wrist",  "index1", "index2", "index3", "middle1", "middle2", "middle3", "pinky1",
                                     "pinky2", "pinky3", "ring1",  "ring2",  "ring3",   "thumb1",  "thumb2",  "thumb3"};
  for (const Side hand : kSides)
    for (auto& n : human::native_action_names(hand, o.cloud.action_rotation)) e.action_names.push_back(std::move(n));
  e.state_names = e.action_names;
  e.resize(T);
  if (!meta.timestamps_s.empty()) {
    if (int(meta.timestamps_s.size()) != T)
      return invalid_argument(fmt::format("{} timestamps for {} frames", meta.timestamps_s.size(), T),
                              ErrorContext{.path = meta.source_path, .episode = meta.id, .field = "timestamps_s"});
    e.timestamps_s = meta.timestamps_s;
  } else {
    for (int f = 0; f < T; ++f) e.timestamps_s[size_t(f)] = f / meta.fps;
  }
  return e;
}

// samples and skins one hand over every frame into `e`; returns whether it was mirrored
Result<bool> fill_hand(shard::Episode& e, Side hand, const HandTrack& track, const human::ManoModel& model,
                       const HumanEpisodeMeta& meta, const HumanConvertOptions& o) {
  const size_t side = size_t(index_of(hand));
  const int T = e.num_frames(), N = o.cloud.num_points;
  const int A = human::native_action_size(o.cloud.action_rotation);
  GALA_ASSIGN_OR_RETURN(human::HandCloudSampler sampler,
                        human::HandCloudSampler::create(model, o.seed, meta.id, o.cloud));
  Result<human::HandSequence> hs_r = human::compute_hand_sequence(sampler, track.params[side], track.present[side], 1);
  if (!hs_r.is_ok()) {
    Status s = hs_r.status();
    return s.with({.path = meta.source_path, .episode = meta.id});
  }
  const human::HandSequence& hs = *hs_r;
  for (int f = 0; f < T; ++f) {
    if (!hs.valid[size_t(f)]) continue;
    e.set_valid(f, hand);
    std::copy_n(hs.points.data() + size_t(f) * N * 3, size_t(N) * 3, e.points_at(f, hand).begin());
    std::copy_n(hs.part_ids.data() + size_t(f) * N, size_t(N), e.part_ids_at(f, hand).begin());
    std::copy_n(hs.T_camera_wrist.data() + size_t(f) * 16, 16, e.pose_at(f, hand).begin());
    float* act = e.action.data() + size_t(f) * e.action_names.size() + side * size_t(A);
    std::copy_n(hs.action.data() + size_t(f) * A, size_t(A), act);
    std::copy_n(act, size_t(A), e.state.data() + size_t(f) * e.state_names.size() + side * size_t(A));
  }
  return hs.mirrored;
}

// the paired video's first T frames as JPEG, intrinsics scaled to the stored size
Result<shard::CameraStream> camera_from_video(const HumanEpisodeMeta& meta, const HumanConvertOptions& o, int T) {
  const ErrorContext where{.path = meta.source_path, .episode = meta.id};
  if (meta.video.empty()) return invalid_argument("images requested but the episode has no paired video", where);
  if (!meta.intrinsics)
    return invalid_argument("images requested but the episode has no camera intrinsics",
                            ErrorContext{.path = meta.source_path, .episode = meta.id, .field = "intrinsics"});
  VideoJpegOptions vo;
  vo.width = o.image_width;
  vo.jpeg_quality = o.jpeg_quality;
  vo.max_frames = T;
  Result<VideoJpeg> v = read_video_jpeg(meta.video, vo);
  if (!v.is_ok()) {
    Status s = v.status();
    return s.with(where);
  }
  shard::CameraStream cam;
  cam.name = o.camera_name;
  cam.width = v->width;
  cam.height = v->height;
  cam.jpeg = std::move(v->jpeg);
  cam.jpeg.resize(size_t(T));  // frames the video lacks have no image
  const int ref_w = meta.image_width > 0 ? meta.image_width : v->source_width;
  const int ref_h = meta.image_height > 0 ? meta.image_height : v->source_height;
  cam.intrinsics = scale_intrinsics(*meta.intrinsics, ref_w, ref_h, cam.width, cam.height);
  return cam;
}

}  // namespace

Result<shard::Episode> hands_to_episode(const HandTrack& track, const std::array<const human::ManoModel*, 2>& models,
                                        const HumanEpisodeMeta& meta, const HumanConvertOptions& o) {
  GALA_ASSIGN_OR_RETURN(const int T, track_frame_count(track, meta));
  GALA_ASSIGN_OR_RETURN(shard::Episode e, empty_hand_episode(meta, o, T));
  nlohmann::json attrs = meta.attributes;
  for (const Side hand : kSides) {
    const size_t side = size_t(index_of(hand));
    if (track.params[side].empty()) continue;
    GALA_ASSIGN_OR_RETURN(const bool mirrored, fill_hand(e, hand, track, *models[side], meta, o));
    attrs["mirrored_" + std::string(to_string(hand))] = mirrored;
  }
  attrs["surface_samples"] = {
      {"seed", o.seed}, {"num_points", o.cloud.num_points}, {"fps_oversample", o.cloud.fps_oversample}};
  e.attributes = std::move(attrs);
  if (o.images) {
    GALA_ASSIGN_OR_RETURN(shard::CameraStream cam, camera_from_video(meta, o, T));
    e.cameras.push_back(std::move(cam));
  }
  GALA_RETURN_IF_ERROR(e.check_shapes());
  return e;
}

Result<shard::Episode> convert_mano_sequence(const std::string& path, const HumanModels& models,
                                             const HumanConvertOptions& options) {
  GALA_ASSIGN_OR_RETURN(ManoSequence s, read_mano_sequence(path));
  HumanEpisodeMeta meta;
  const std::filesystem::path p(path);
  meta.id = s.episode_id.empty() ? p.stem().string() : s.episode_id;
  meta.dataset = s.dataset.empty() ? std::string("mano") : s.dataset;
  meta.source_path = path;
  meta.language = s.language;
  meta.fps = s.fps;
  meta.timestamps_s = s.timestamps_s;
  meta.intrinsics = s.intrinsics;
  meta.image_width = s.image_width;
  meta.image_height = s.image_height;
  if (!s.video.empty()) meta.video = (p.parent_path() / s.video).string();
  meta.attributes = {{"source", s.source},
                     {"pose_format", pose_format_name(s.pose_format)},
                     {"hand_mean", s.hand_mean == human::HandMean::kFlat ? "flat" : "add_mean"},
                     {"tip_vertices", s.tips == TipConvention::kSmplx ? "smplx" : "manopth"}};
  if (!s.left_conversion.empty()) meta.attributes["left_conversion"] = s.left_conversion;
  if (models.is_synthetic()) meta.attributes["mano_model"] = "synthetic";

  HandTrack track;
  std::array<const human::ManoModel*, 2> m{};
  for (const Side hand : kSides) {
    const size_t side = size_t(index_of(hand));
    m[size_t(side)] = &models.get(hand, s.tips);
    const ManoSequenceSide& h = s.sides[size_t(side)];
    if (!h.present) continue;
    auto& params = track.params[size_t(side)];
    auto& present = track.present[size_t(side)];
    params.resize(size_t(s.num_frames));
    present.assign(size_t(s.num_frames), 0);
    for (int f = 0; f < s.num_frames; ++f) {
      if (!h.valid[size_t(f)]) continue;
      Result<human::ManoParams> pr = mano_params_at(s, hand, f, *m[size_t(side)]);
      if (!pr.is_ok()) {
        Status st = pr.status();
        return st.with({.path = path, .episode = meta.id});
      }
      params[size_t(f)] = *pr;
      present[size_t(f)] = 1;
    }
  }
  return hands_to_episode(track, m, meta, options);
}

}  // namespace gala::io
