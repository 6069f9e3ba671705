// Per-episode hand clouds: surface samples fixed per episode (faces + barycentrics on the
// template), then per frame one MANO skinning and one interpolation give the 1024 points
// in the wrist frame, with part ids, T_camera_wrist, keypoints and the native action.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/sampling.h"
#include "human/hand_frame.h"
#include "human/mano_lbs.h"

namespace gala::human {

/// What a point's part id means.
enum class PartLabels {
  kFingerSegments,  ///< 0 palm, 1 thumb, 2 index, 3 middle, 4 ring, 5 pinky
  kJoints,          ///< the MANO joint (0–15) with the largest skinning weight at the point
};
inline constexpr int kPartPalm = 0, kPartThumb = 1, kPartIndex = 2, kPartMiddle = 3, kPartRing = 4, kPartPinky = 5;
/// Finger segment of each MANO joint (0 palm, 1 thumb, … 5 pinky).
inline constexpr std::array<uint8_t, kNumJoints> kJointSegment = {0, 2, 2, 2, 3, 3, 3, 5, 5, 5, 4, 4, 4, 1, 1, 1};

struct HandCloudOptions {
  int num_points = 1024;
  PartLabels part_labels = PartLabels::kFingerSegments;
  /// Left hands only: store the cloud mirrored (y → −y in the wrist frame) so that it has
  /// a right hand's chirality. Off by default; HandFrame::mirrored records it.
  bool mirror_left_to_right = false;
  LbsOptions lbs;
  RotationFormat action_rotation = RotationFormat::kAxisAngle;
  /// 0 (default): the num_points fixed samples are the cloud (decision 4 of docs/architecture.md: points
  /// correspond across frames, part ids are fixed). k ≥ 2: k · num_points fixed samples are
  /// skinned and each frame keeps num_points of them by farthest-point sampling, starting
  /// at an index drawn from Rng(seed, episode, frame, side, Purpose::kFarthestPoint); points
  /// then no longer correspond across frames and HandFrame::part_ids changes per frame.
  int fps_oversample = 0;
};

/// One hand in one frame.
struct HandFrame {
  bool valid = false;         ///< false: non-finite parameters or a degenerate hand frame
  geometry::Points3f points;  ///< num_points × 3, metres, wrist frame (mirrored if `mirrored`)
  Eigen::Isometry3d T_camera_wrist = Eigen::Isometry3d::Identity();  ///< wrist frame → camera frame
  Keypoints21 keypoints_camera;                                      ///< OpenPose order, metres, camera frame
  Keypoints21 keypoints_wrist;    ///< OpenPose order, metres, wrist frame (never mirrored)
  std::vector<float> action;      ///< native action (native_action_names), never mirrored
  std::vector<uint8_t> part_ids;  ///< part id per point (PartLabels); fixed per episode unless fps_oversample
  geometry::Points3f dense;       ///< scratch: all fixed samples when fps_oversample ≥ 2
  bool mirrored = false;  ///< points are mirrored: p_camera = T_camera_wrist · M · p with M = chirality_mirror()
};

/// Fixed surface samples of one hand for one episode, and their part ids. Keeps a
/// reference to the model, which must outlive it. compute() is const and thread-safe
/// given one ManoWorkspace per thread.
class HandCloudSampler {
 public:
  /// Draws options.num_points (× fps_oversample when ≥ 2) area-weighted samples on the
  /// model's template mesh from Rng(seed, episode, −1, side, Purpose::kSurfaceSample), so
  /// every frame of the episode reuses the same faces and barycentrics. Errors:
  /// invalid_argument for num_points < 1, fps_oversample of 1 or < 0, or a degenerate template.
  static Result<HandCloudSampler> create(const ManoModel& model, uint64_t seed, std::string_view episode,
                                         const HandCloudOptions& options = {});

  const ManoModel& model() const { return *model_; }
  const HandCloudOptions& options() const { return options_; }
  const geometry::SurfaceSamples& samples() const { return samples_; }
  /// Part id per fixed sample (see PartLabels); the cloud's ids when fps_oversample is 0.
  const std::vector<uint8_t>& part_ids() const { return part_ids_; }

  /// A HandFrame with its buffers sized for this sampler (reuse it across frames).
  HandFrame make_frame() const;
  /// Computes one frame: FK, hand frame from the keypoints, skinning straight into the
  /// wrist frame, interpolation of the samples, native action. Allocation-free when `out`
  /// came from make_frame() and fps_oversample is 0. Invalid parameters give
  /// out->valid = false, not an error. `frame` (the frame index) keys the farthest-point
  /// start when fps_oversample ≥ 2.
  void compute(const ManoParams& params, ManoWorkspace* ws, HandFrame* out, int64_t frame = -1) const;
  /// compute() for several frames at once: out[i] is bit for bit what compute(*params[i],
  /// &ws[i], &out[i], frames[i]) gives, with the skinning done by mano_skin_batch (MANO's
  /// pose blend data read once per four frames instead of once per frame). All four spans
  /// have one entry per frame; allocation-free like compute(). `points_out` (empty, or one
  /// buffer of num_points × 3 floats per frame): a valid frame's points are written there
  /// instead of out[i].points (the same bits, no copy; out[i].points is then left as it was).
  void compute_batch(std::span<const ManoParams* const> params, std::span<const int64_t> frames,
                     std::span<ManoWorkspace> ws, std::span<HandFrame> out,
                     std::span<float* const> points_out = {}) const;

 private:
  HandCloudSampler() = default;
  // compute() before the skinning: FK and the hand frame, out->T_camera_wrist, valid and
  // mirrored; false (out->valid false, points zero) for non-finite parameters
  bool pose_frame(const ManoParams& params, ManoWorkspace* ws, HandFrame* out, Eigen::Isometry3d* T_out_camera) const;
  // compute() after the skinning: samples (into `points`, num_points × 3, when not null and
  // the frame is valid, else out->points), keypoints and the native action
  void finish_frame(const ManoWorkspace& ws, HandFrame* out, int64_t frame, float* points) const;
  const ManoModel* model_ = nullptr;
  HandCloudOptions options_;
  uint64_t seed_ = 0;
  std::string episode_;
  geometry::SurfaceSamples samples_;
  geometry::SampleStencil stencil_;  // samples_ on the model's faces, for interpolate_samples
  std::vector<uint8_t> part_ids_;
};

/// Frames per compute_batch call in compute_hand_sequence.
inline constexpr int kHandSequenceBatch = 8;

/// The clouds of one hand over an episode, frame-major, ready for a shard writer.
struct HandSequence {
  int num_frames = 0;
  int num_points = 0;
  int action_size = 0;
  bool mirrored = false;       ///< points of this (left) hand are mirrored (see HandFrame)
  std::vector<uint8_t> valid;  ///< per frame: present and HandFrame::valid
  std::vector<float> points;   ///< num_frames × num_points × 3, metres, wrist frame (zeros when invalid)
  std::vector<uint8_t>
      part_ids;  ///< num_frames × num_points (fixed per episode unless fps_oversample; zeros when invalid)
  std::vector<double> T_camera_wrist;   ///< num_frames × 4 × 4, row-major (identity when invalid)
  std::vector<float> keypoints_camera;  ///< num_frames × 21 × 3, OpenPose order, metres
  std::vector<float> action;            ///< num_frames × action_size (native_action_names; zeros when invalid)
};

/// Runs sampler.compute over every frame on up to `threads` threads (<= 0: default), in
/// batches of kHandSequenceBatch present frames through compute_batch (same bits). `present` (one byte per frame, or
/// empty = all present) marks frames where the hand exists. The result does not depend on `threads`. Errors:
/// invalid_argument when `present` has the wrong length.
Result<HandSequence> compute_hand_sequence(const HandCloudSampler& sampler, std::span<const ManoParams> params,
                                           std::span<const uint8_t> present = {}, int threads = 0);

}  // namespace gala::human
