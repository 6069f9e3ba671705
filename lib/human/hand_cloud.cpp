// Hand clouds: episode-fixed barycentric samples on MANO, evaluated per frame in the wrist frame.
#include "human/hand_cloud.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>

#include "core/parallel.h"
#include "geometry/transform.h"

namespace gala::human {

Result<HandCloudSampler> HandCloudSampler::create(const ManoModel& model, uint64_t seed, std::string_view episode,
                                                  const HandCloudOptions& options) {
  if (options.num_points < 1)
    return invalid_argument(fmt::format("num_points is {}, expected ≥ 1", options.num_points),
                            {.episode = std::string(episode), .field = "num_points"});
  if (options.fps_oversample < 0 || options.fps_oversample == 1)
    return invalid_argument(fmt::format("fps_oversample is {}, expected 0 (off) or ≥ 2", options.fps_oversample),
                            {.episode = std::string(episode), .field = "fps_oversample"});
  HandCloudSampler s;
  s.model_ = &model;
  s.options_ = options;
  s.seed_ = seed;
  s.episode_ = std::string(episode);
  const int total = options.fps_oversample >= 2 ? options.fps_oversample * options.num_points : options.num_points;
  Rng rng(seed, episode, -1, model.side(), Purpose::kSurfaceSample);
  Result<geometry::SurfaceSamples> samples = geometry::sample_surface(model.template_mesh(), total, rng);
  if (!samples.is_ok()) {
    Status st = samples.status();
    return st.with(ErrorContext{.episode = std::string(episode), .side = model.side()});
  }
  s.samples_ = std::move(samples).value();
  s.stencil_ = geometry::make_sample_stencil(model.arrays().faces, s.samples_);
  // part id: argmax over joints of the skinning weights interpolated at the sample
  const Eigen::MatrixXd& W = model.arrays().weights;
  const geometry::Faces& F = model.arrays().faces;
  s.part_ids_.resize(size_t(s.samples_.size()));
  for (int i = 0; i < s.samples_.size(); ++i) {
    const int f = s.samples_.face[size_t(i)];
    Eigen::Matrix<double, 1, kNumJoints> w = Eigen::Matrix<double, 1, kNumJoints>::Zero();
    for (int k = 0; k < 3; ++k) w += double(s.samples_.barycentric(i, k)) * W.row(F(f, k));
    int best = 0;
    for (int j = 1; j < kNumJoints; ++j)
      if (w[j] > w[best]) best = j;
    s.part_ids_[size_t(i)] = options.part_labels == PartLabels::kJoints ? uint8_t(best) : kJointSegment[best];
  }
  return s;
}

HandFrame HandCloudSampler::make_frame() const {
  HandFrame f;
  f.points.resize(options_.num_points, 3);
  f.action.resize(size_t(native_action_size(options_.action_rotation)));
  f.keypoints_camera.setZero();
  f.keypoints_wrist.setZero();
  f.part_ids.assign(size_t(options_.num_points), 0);
  if (options_.fps_oversample >= 2) {
    f.dense.resize(samples_.size(), 3);
  } else {
    f.part_ids = part_ids_;
  }
  return f;
}

bool HandCloudSampler::pose_frame(const ManoParams& params, ManoWorkspace* ws, HandFrame* out,
                                  Eigen::Isometry3d* T_out_camera) const {
  const ManoModel& m = *model_;
  if (out->points.rows() != options_.num_points) out->points.resize(options_.num_points, 3);
  out->action.resize(size_t(native_action_size(options_.action_rotation)));
  if (options_.fps_oversample < 2 && out->part_ids != part_ids_) out->part_ids = part_ids_;
  out->mirrored = false;
  bool finite = params.betas.allFinite() && params.trans.allFinite();
  for (const auto& R : params.pose.rotations) finite = finite && R.allFinite();
  if (!finite) {
    out->valid = false;
    out->points.setZero();
    return false;
  }
  mano_pose_joints(m, params, options_.lbs, ws);
  // the hand frame needs only joints: wrist, index, middle and pinky MCP
  Keypoints21 k;
  k.setZero();
  k.row(0) = ws->joints.row(0);
  k.row(5) = ws->joints.row(1);
  k.row(9) = ws->joints.row(4);
  k.row(17) = ws->joints.row(7);
  bool ok = false;
  out->T_camera_wrist = hand_frame_from_keypoints(k, m.side(), &ok);
  out->valid = ok;
  *T_out_camera = out->T_camera_wrist.inverse();
  out->mirrored = options_.mirror_left_to_right && m.side() == Side::kLeft;
  if (out->mirrored) T_out_camera->prerotate(chirality_mirror());  // M · T_wrist_camera
  return true;
}

void HandCloudSampler::finish_frame(const ManoWorkspace& ws, HandFrame* out, int64_t frame, float* points) const {
  const ManoModel& m = *model_;
  float* target = points != nullptr && out->valid ? points : out->points.data();
  if (options_.fps_oversample >= 2) {
    geometry::interpolate_samples(ws.vertices, stencil_, &out->dense);
    Rng rng(seed_, episode_, frame, m.side(), Purpose::kFarthestPoint);
    const int start = int(rng.below(uint64_t(samples_.size())));
    const std::vector<int32_t> keep = geometry::farthest_point_sampling(out->dense, options_.num_points, start);
    out->part_ids.resize(keep.size());
    for (size_t i = 0; i < keep.size(); ++i) {
      std::copy_n(out->dense.row(keep[i]).data(), 3, target + 3 * i);
      out->part_ids[i] = part_ids_[size_t(keep[i])];
    }
  } else {
    geometry::interpolate_samples(ws.vertices, stencil_, target);
  }
  out->keypoints_camera = ws.keypoints;
  const Eigen::Isometry3d T_wrist_camera = out->T_camera_wrist.inverse();
  for (int i = 0; i < kNumKeypoints; ++i)
    out->keypoints_wrist.row(i) = (T_wrist_camera * ws.keypoints.row(i).transpose()).transpose();
  native_action(out->T_camera_wrist, ws.keypoints, options_.action_rotation, out->action.data());
}

void HandCloudSampler::compute(const ManoParams& params, ManoWorkspace* ws, HandFrame* out, int64_t frame) const {
  const ManoParams* p = &params;
  compute_batch(std::span(&p, 1), std::span(&frame, 1), std::span(ws, 1), std::span(out, 1));
}

void HandCloudSampler::compute_batch(std::span<const ManoParams* const> params, std::span<const int64_t> frames,
                                     std::span<ManoWorkspace> ws, std::span<HandFrame> out,
                                     std::span<float* const> points_out) const {
  constexpr size_t kChunk = 16;  // frames skinned together (stack arrays, no allocation)
  for (size_t b0 = 0; b0 < params.size(); b0 += kChunk) {
    const size_t b1 = std::min(params.size(), b0 + kChunk);
    std::array<Eigen::Isometry3d, kChunk> T_out_camera;
    std::array<ManoWorkspace*, kChunk> live;
    std::array<size_t, kChunk> slot;
    size_t n = 0;
    for (size_t i = b0; i < b1; ++i) {
      if (!pose_frame(*params[i], &ws[i], &out[i], &T_out_camera[n])) continue;
      live[n] = &ws[i];
      slot[n++] = i;
    }
    mano_skin_batch(*model_, options_.lbs, std::span(T_out_camera.data(), n), std::span(live.data(), n));
    for (size_t q = 0; q < n; ++q)
      finish_frame(*live[q], &out[slot[q]], frames[slot[q]], points_out.empty() ? nullptr : points_out[slot[q]]);
  }
}

namespace {

// frame t of `out` from a computed (valid) HandFrame whose points compute_batch wrote into
// out->points already
void store_frame(const HandFrame& f, int64_t t, HandSequence* out) {
  const size_t N = size_t(out->num_points), A = size_t(out->action_size);
  std::copy_n(f.part_ids.data(), N, &out->part_ids[size_t(t) * N]);
  out->valid[size_t(t)] = 1;
  geometry::store_pose(f.T_camera_wrist, std::span<double, 16>(&out->T_camera_wrist[size_t(t) * 16], 16));
  for (int k = 0; k < kNumKeypoints; ++k)
    for (int c = 0; c < 3; ++c)
      out->keypoints_camera[(size_t(t) * kNumKeypoints + size_t(k)) * 3 + size_t(c)] = float(f.keypoints_camera(k, c));
  std::copy_n(f.action.data(), A, &out->action[size_t(t) * A]);
}

}  // namespace

Result<HandSequence> compute_hand_sequence(const HandCloudSampler& sampler, std::span<const ManoParams> params,
                                           std::span<const uint8_t> present, int threads) {
  const int64_t T = int64_t(params.size());
  if (!present.empty() && int64_t(present.size()) != T)
    return invalid_argument(fmt::format("present has {} entries for {} frames", present.size(), T),
                            {.field = "present"});
  HandSequence out;
  const int N = sampler.options().num_points;
  const int A = native_action_size(sampler.options().action_rotation);
  out.num_frames = int(T);
  out.num_points = N;
  out.action_size = A;
  out.mirrored = sampler.options().mirror_left_to_right && sampler.model().side() == Side::kLeft;
  out.valid.assign(size_t(T), 0);
  out.points.assign(size_t(T) * size_t(N) * 3, 0.0f);
  out.part_ids.assign(size_t(T) * size_t(N), 0);
  out.T_camera_wrist.assign(size_t(T) * 16, 0.0);
  out.keypoints_camera.assign(size_t(T) * kNumKeypoints * 3, 0.0f);
  out.action.assign(size_t(T) * size_t(A), 0.0f);
  parallel_for(
      T,
      [&](int64_t begin, int64_t end) {
        constexpr size_t B = kHandSequenceBatch;
        // one shape evaluation per range, not one per workspace: the workspaces start as
        // copies of one whose shape cache holds the first present frame's betas (the cache
        // is keyed by the betas, so outputs do not change)
        ManoWorkspace proto(sampler.model());
        for (int64_t t = begin; t < end; ++t) {
          if (!present.empty() && !present[size_t(t)]) continue;
          ManoParams rest;
          rest.betas = params[size_t(t)].betas;
          if (rest.betas.allFinite()) mano_pose_joints(sampler.model(), rest, sampler.options().lbs, &proto);
          break;
        }
        std::vector<ManoWorkspace> ws(B, proto);
        std::vector<HandFrame> f;
        for (size_t i = 0; i < B; ++i) f.push_back(sampler.make_frame());
        std::array<const ManoParams*, B> batch_params;
        std::array<int64_t, B> frames;
        std::array<float*, B> points;
        for (int64_t t = begin; t < end;) {
          size_t n = 0;
          for (; t < end && n < B; ++t) {
            geometry::store_pose(Eigen::Isometry3d::Identity(),
                                 std::span<double, 16>(&out.T_camera_wrist[size_t(t) * 16], 16));
            if (!present.empty() && !present[size_t(t)]) continue;
            batch_params[n] = &params[size_t(t)];
            points[n] = &out.points[size_t(t) * size_t(N) * 3];
            frames[n++] = t;
          }
          sampler.compute_batch(std::span(batch_params.data(), n), std::span(frames.data(), n), std::span(ws.data(), n),
                                std::span(f.data(), n), std::span(points.data(), n));
          for (size_t i = 0; i < n; ++i)
            if (f[i].valid) store_frame(f[i], frames[i], &out);
        }
      },
      threads, 16);
  return out;
}

}  // namespace gala::human
