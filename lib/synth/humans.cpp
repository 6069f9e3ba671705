// The human writers: MANO parameters of both hands from the shared script (the task seen
// by a head camera looking down at a table), stored as a gala MANO sequence or as an
// EgoDex skeleton file of the same hand's keypoints.
#include <fmt/format.h>

#include <Eigen/Geometry>

#include <cmath>
#include <limits>

#include "core/rng.h"
#include "human/egodex.h"
#include "human/mano_fit.h"
#include "io/mano_sequence.h"
#include "synth/h5_writer.h"
#include "synth/writers.h"

namespace gala::synth {

namespace fs = std::filesystem;
using human::ManoParams;

namespace {

// the head camera in the task frame: 0.35 m behind and above the object, looking 40°
// down; columns are the camera's OpenCV axes (+x right, +y down, +z forward)
Eigen::Matrix3d R_task_camera() {
  const double t = 40.0 * M_PI / 180.0;
  const Eigen::Vector3d z(std::cos(t), 0, -std::sin(t)), x(0, -1, 0);
  Eigen::Matrix3d R;
  R << x, z.cross(x), z;
  return R;
}
const Eigen::Vector3d kCameraInTask(-0.35, 0.0, 0.33);

Eigen::Vector3d task_to_camera(const Eigen::Vector3d& p_task) {
  return R_task_camera().transpose() * (p_task - kCameraInTask);
}

// the right hand's articulation for closure k (0 open … 1 fist) and opposition o, about
// each joint's flexion axis (the direction of hands_mean), radians
std::array<double, 48> articulation(const human::ManoModel& right, double k, double o, Rng* noise) {
  std::array<double, 48> aa{};
  // per finger joint level (MCP, PIP, DIP): fingers 1–12, thumb 13–15
  const double finger[3] = {1.15, 1.25, 0.85}, thumb[3] = {0.0, 0.55, 0.65};
  for (int j = 1; j < human::kNumJoints; ++j) {
    Eigen::Vector3d axis = right.arrays().hands_mean.segment<3>(3 * (j - 1));
    axis = axis.norm() > 0 ? Eigen::Vector3d(axis.normalized()) : Eigen::Vector3d::UnitZ();
    const int level = (j - 1) % 3;
    double angle = 0.1 + (j < 13 ? finger[level] * k : thumb[level] * k);
    if (j == 13) angle = 0.1 + 0.9 * o;  // thumb CMC: opposition across the palm
    Eigen::Vector3d w = angle * axis;
    if (noise)
      for (int c = 0; c < 3; ++c) w[c] += 0.01 * noise->normal();
    for (int c = 0; c < 3; ++c) aa[size_t(3 + 3 * (j - 1) + c)] = w[c];
  }
  return aa;
}

// the right-hand-convention parameters of the performing hand in frame f
ManoParams active_params(const EpisodeScript& s, int f, const human::ManoModel& right,
                         const Eigen::Matrix<double, human::kNumBetas, 1>& betas, Rng* noise) {
  // fingers forward and down, back of the hand up, rolled about the fingers' direction
  const Eigen::Vector3d fwd = Eigen::Vector3d(0.8, 0, -0.6).normalized(), back(0.6, 0, 0.8);
  Eigen::Matrix3d R_task_hand;
  R_task_hand << fwd, back.normalized(), fwd.cross(back.normalized());
  R_task_hand = Eigen::AngleAxisd(s.roll_rad[size_t(f)], fwd).toRotationMatrix() * R_task_hand;
  // the hand holds the object between fingers and thumb, ~9 cm beyond the wrist; the
  // right hand works 5 cm to the right of the camera's centre line
  const Eigen::Vector3d wrist_task = s.position_m[size_t(f)] + Eigen::Vector3d(0, -0.05, 0) - 0.09 * fwd;
  const double k = s.closure[size_t(f)] / s.closure_amplitude * (0.6 + 0.4 * s.closure_amplitude);
  const auto aa = articulation(right, k, s.opposition[size_t(f)], noise);
  ManoParams p;
  p.pose = value_or_throw(human::ManoPose::from_axis_angle(aa, right, human::HandMean::kFlat));
  p.pose.rotations[0] = R_task_camera().transpose() * R_task_hand;
  p.betas = betas;
  const Eigen::Vector3d J0 = right.rest_joints(betas).row(0).transpose();
  p.trans = task_to_camera(wrist_task) - J0;
  if (noise) p.trans += 0.001 * Eigen::Vector3d(noise->normal(), noise->normal(), noise->normal());
  return p;
}

// the resting hand (right-hand convention) 22 cm to the right of the task, barely moving
ManoParams idle_params(int f, const human::ManoModel& right, const Eigen::Matrix<double, human::kNumBetas, 1>& betas,
                       Rng* noise) {
  ManoParams p;
  p.pose = value_or_throw(
      human::ManoPose::from_axis_angle(articulation(right, 0.25, 0.2, noise), right, human::HandMean::kFlat));
  Eigen::Matrix3d R_task_hand;
  const Eigen::Vector3d fwd(1, 0, 0), back(0, 0, 1);
  R_task_hand << fwd, back, fwd.cross(back);
  p.pose.rotations[0] = R_task_camera().transpose() * R_task_hand;
  p.betas = betas;
  const Eigen::Vector3d wrist_task(-0.12 + 0.005 * std::sin(0.1 * f), -0.22, 0.02);
  p.trans = task_to_camera(wrist_task) - Eigen::Vector3d(right.rest_joints(betas).row(0).transpose());
  return p;
}

bool in_dropout(const EpisodeRecord& e, Side side, int f, const char* kind) {
  for (const Dropout& d : e.dropouts)
    if (d.side == side && f >= d.start && f <= d.end && d.kind == kind) return true;
  return false;
}

}  // namespace

io::HandTrack hand_track(const EpisodeRecord& e, const io::HumanModels& models, uint64_t seed, bool noise) {
  const human::ManoModel& right = models.get(Side::kRight);
  Rng shape(seed, e.id, -1, -1, Purpose(uint32_t(Purpose::kUser) + 1));  // the hand's shape, per episode
  Eigen::Matrix<double, human::kNumBetas, 1> betas;
  for (int b = 0; b < human::kNumBetas; ++b) betas[b] = 0.6 * shape.uniform(-1.0, 1.0);
  io::HandTrack t;
  const int T = e.script.num_frames;
  const Side idle = e.side == Side::kRight ? Side::kLeft : Side::kRight;
  for (const Side side : {Side::kLeft, Side::kRight}) {
    t.params[size_t(index_of(side))].resize(size_t(T));
    t.present[size_t(index_of(side))].assign(size_t(T), 1);
  }
  for (int f = 0; f < T; ++f) {
    Rng rng(seed, e.id, f, -1, Purpose::kSynthetic);
    ManoParams a = active_params(e.script, f, right, betas, noise ? &rng : nullptr);
    ManoParams b = idle_params(f, right, betas, noise ? &rng : nullptr);
    // a left hand performs the mirrored motion (x → −x in the camera frame)
    t.params[size_t(index_of(e.side))][size_t(f)] = e.side == Side::kLeft ? a.mirrored() : a;
    t.params[size_t(index_of(idle))][size_t(f)] = idle == Side::kLeft ? b.mirrored() : b;
  }
  return t;
}

Status write_head_camera_video(const fs::path& mp4, const EpisodeRecord& e, const io::HandTrack& track,
                               const io::HumanModels& models, uint64_t seed) {
  io::HumanEpisodeMeta meta;
  meta.id = e.id;
  meta.dataset = "synth_video";
  meta.source_path = mp4.string();
  meta.language = e.language;
  meta.fps = kHumanFps;
  io::HumanConvertOptions o;
  o.seed = seed;
  const std::array<const human::ManoModel*, 2> m = {&models.get(Side::kLeft), &models.get(Side::kRight)};
  GALA_ASSIGN_OR_RETURN(const shard::Episode ep, io::hands_to_episode(track, m, meta, o));
  io::RenderCamera camera;  // the recorded head camera: the episode's reference frame
  camera.virtual_view = false;
  camera.T_ref_camera = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  camera.intrinsics = human_video_intrinsics();
  camera.width = kHumanVideoWidth;
  camera.height = kHumanVideoHeight;
  return write_camera_video(mp4, ep, camera, kHumanFps);
}

Status write_mano_file(const fs::path& file, const EpisodeRecord& e, const io::HumanModels& models, bool other_hand,
                       uint64_t seed, bool images) {
  io::HandTrack track = hand_track(e, models, seed, true);
  io::ManoSequence seq;
  const int T = e.script.num_frames;
  seq.num_frames = T;
  seq.fps = kHumanFps;
  seq.language = e.language;
  seq.dataset = "synth_mano";
  seq.episode_id = e.id;
  seq.source = "gala-synth";
  seq.pose_format = io::ManoPoseFormat::kAxisAngle;
  seq.hand_mean = human::HandMean::kFlat;
  seq.tips = io::TipConvention::kSmplx;
  seq.intrinsics = human_recording_intrinsics();
  seq.image_width = kHumanRecordingWidth;
  seq.image_height = kHumanRecordingHeight;
  if (images) seq.video = file.stem().string() + ".mp4";
  for (const Side side : {Side::kLeft, Side::kRight}) {
    if (side != e.side && !other_hand) continue;
    io::ManoSequenceSide& h = seq.sides[size_t(index_of(side))];
    h.present = true;
    for (int f = 0; f < T; ++f) {
      const ManoParams& p = track.params[size_t(index_of(side))][size_t(f)];
      const bool valid = !in_dropout(e, side, f, "missing");
      h.valid.push_back(valid ? 1 : 0);
      const auto aa = p.pose.to_axis_angle();
      for (double v : aa) h.pose.push_back(valid ? v : 0.0);
      for (int b = 0; b < human::kNumBetas; ++b) h.betas.push_back(p.betas[b]);
      for (int c = 0; c < 3; ++c) h.trans.push_back(valid ? p.trans[c] : 0.0);
      track.present[size_t(index_of(side))][size_t(f)] = valid ? 1 : 0;
    }
  }
  GALA_RETURN_IF_ERROR(io::write_mano_sequence(seq, file.string()));
  if (!images) return Status::ok();
  // the video shows the hands the file holds
  const Side idle = e.side == Side::kRight ? Side::kLeft : Side::kRight;
  if (!other_hand) {
    track.params[size_t(index_of(idle))].clear();
    track.present[size_t(index_of(idle))].clear();
  }
  return write_head_camera_video(file.parent_path() / seq.video, e, track, models, seed);
}

namespace {

// T_world_camera of frame f: an ARKit-like world (+y up) with the head swaying slowly;
// the camera keeps OpenCV axes (EgoDex's stored camera frame, inferred)
Eigen::Matrix4d world_camera(int f) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = (Eigen::AngleAxisd(0.4 + 0.01 * std::sin(0.15 * f), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(0.2 + 0.002 * f, 1.45, -0.3);
  return T;
}

}  // namespace

Status write_egodex_file(const fs::path& file, const EpisodeRecord& e, const io::HumanModels& models, uint64_t seed,
                         bool images) {
  io::HandTrack track = hand_track(e, models, seed, false);
  const int T = e.script.num_frames;
  const uint64_t N = uint64_t(T);
  GALA_ASSIGN_OR_RETURN(H5Writer h5, H5Writer::create(file.string()));
  std::vector<float> cam(size_t(T) * 16);
  for (int f = 0; f < T; ++f) {
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> Twc = world_camera(f);
    for (int i = 0; i < 16; ++i) cam[size_t(f) * 16 + size_t(i)] = float(Twc.data()[i]);
  }
  const shard::CameraIntrinsics K = images ? human_video_intrinsics() : human_recording_intrinsics();
  GALA_RETURN_IF_ERROR(
      h5.f32("camera/intrinsic", {3, 3}, {float(K.fx), 0, float(K.cx), 0, float(K.fy), float(K.cy), 0, 0, 1}));
  GALA_RETURN_IF_ERROR(h5.f32("transforms/camera", {N, 4, 4}, cam));
  for (const Side side : {Side::kLeft, Side::kRight}) {
    const auto names = human::egodex_keypoint_joints(side);
    const human::ManoModel& model = models.get(side);
    std::vector<std::vector<float>> poses(human::kNumKeypoints, std::vector<float>(size_t(T) * 16));
    std::vector<std::vector<float>> conf(human::kNumKeypoints, std::vector<float>(size_t(T)));
    for (int f = 0; f < T; ++f) {
      Rng rng(seed, e.id, f, side, Purpose::kSynthetic);
      const human::Keypoints21 kp = human::mano_keypoints(model, track.params[size_t(index_of(side))][size_t(f)]);
      const bool missing = in_dropout(e, side, f, "missing");
      const bool low = in_dropout(e, side, f, "low_confidence");
      for (int k = 0; k < human::kNumKeypoints; ++k) {
        Eigen::Matrix4d T_camera_joint = Eigen::Matrix4d::Identity();
        T_camera_joint.topRightCorner<3, 1>() =
            kp.row(k).transpose() + 0.0015 * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
        const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> Twj = world_camera(f) * T_camera_joint;
        for (int i = 0; i < 16; ++i)
          poses[size_t(k)][size_t(f) * 16 + size_t(i)] =
              missing ? std::numeric_limits<float>::quiet_NaN() : float(Twj.data()[i]);
        conf[size_t(k)][size_t(f)] = low ? 0.15f : float(0.9 + 0.07 * rng.uniform());
      }
      track.present[size_t(index_of(side))][size_t(f)] = missing ? 0 : 1;  // out of view
    }
    for (int k = 0; k < human::kNumKeypoints; ++k) {
      GALA_RETURN_IF_ERROR(h5.f32("transforms/" + names[size_t(k)], {N, 4, 4}, poses[size_t(k)]));
      GALA_RETURN_IF_ERROR(h5.f32("confidences/" + names[size_t(k)], {N}, conf[size_t(k)]));
    }
    // the metacarpals EgoDex also has (not fitted): at the wrist
    for (const auto& n : human::egodex_unused_joints(side))
      GALA_RETURN_IF_ERROR(h5.f32("transforms/" + n, {N, 4, 4}, poses[0]));
  }
  GALA_RETURN_IF_ERROR(h5.attribute("llm_description", e.language));
  GALA_RETURN_IF_ERROR(h5.attribute("llm_type", "basic"));
  GALA_RETURN_IF_ERROR(h5.attribute("source", "gala-synth"));
  GALA_RETURN_IF_ERROR(h5.close());
  if (!images) return Status::ok();
  return write_head_camera_video(file.parent_path() / (file.stem().string() + ".mp4"), e, track, models, seed);
}

}  // namespace gala::synth
