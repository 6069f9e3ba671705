// Fitting MANO to hand keypoints (EgoDex skeletons, or any 21-keypoint hand): per-frame
// Levenberg–Marquardt over pose (global rotation, translation, 15 joint rotations) with
// a small pose prior, shape fitted once per episode, frames warm-started from the last.
#pragma once

#include <array>
#include <memory>
#include <span>
#include <vector>

#include "core/status.h"
#include "human/mano_pose.h"

namespace gala::human {

/// One hand observed in one frame.
struct HandObservation {
  Keypoints21 keypoints = Keypoints21::Zero();  ///< OpenPose order, camera frame, metres (mm detected per sequence)
  Eigen::Matrix<double, kNumKeypoints, 1> confidence = Eigen::Matrix<double, kNumKeypoints, 1>::Ones();  ///< [0, 1]
  bool present = true;  ///< false: the hand is not in this frame
};

/// Why a frame is (in)valid.
enum class FitStatus : uint8_t {
  kOk = 0,
  kMissing,        ///< the hand is not present
  kNonFinite,      ///< the keypoints needed for a fit are not finite
  kLowConfidence,  ///< mean keypoint confidence below FitOptions::min_mean_confidence
  kHighResidual,   ///< fit residual above FitOptions::max_residual_mm
};
/// "ok", "missing", "non-finite", "low-confidence", "high-residual".
std::string_view fit_status_name(FitStatus s);

struct FitOptions {
  int max_iterations = 30;                ///< LM iterations per frame
  double pose_prior_weight = 5e-4;        ///< metres of residual per radian of articulation
  bool prior_toward_hands_mean = false;   ///< pose prior centre: false the flat hand, true the model's hands_mean
  double shape_prior_weight = 2e-4;       ///< metres of residual per unit beta
  bool fit_shape = true;                  ///< fit betas per episode (else betas = 0)
  int shape_frames = 12;                  ///< frames (evenly spread) used to fit the shape
  int shape_rounds = 4;                   ///< alternations of pose refits and shape steps
  double max_residual_mm = 10.0;          ///< mean keypoint error above this marks a frame invalid
  double min_mean_confidence = 0.5;       ///< mean confidence below this marks a frame invalid
  double min_keypoint_confidence = 0.05;  ///< keypoints below this (or non-finite) are ignored
  double retry_residual_mm = 4.0;         ///< a warm-started frame worse than this is retried from a rigid start
  /// Weight of each keypoint (OpenPose order), multiplied by its confidence.
  std::array<double, kNumKeypoints> keypoint_weights = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
};

/// The fit of one frame.
struct FrameFit {
  ManoParams params;  ///< fitted parameters (camera frame, metres, radians)
  bool valid = false;
  FitStatus status = FitStatus::kMissing;
  double residual_mm = 0;   ///< mean Euclidean keypoint error over the used keypoints, mm
  double max_error_mm = 0;  ///< largest keypoint error, mm
  int iterations = 0;
};

/// The fit of an episode.
struct SequenceFit {
  Eigen::Matrix<double, kNumBetas, 1> betas = Eigen::Matrix<double, kNumBetas, 1>::Zero();  ///< episode shape
  std::vector<FrameFit> frames;             ///< one per input frame, in order
  bool converted_from_millimetres = false;  ///< input keypoints were millimetres
  int num_valid = 0;
};

namespace detail {
struct FitModel;  // the model's tip data and the Jacobian's block pattern (mano_fit.cpp)
}

/// Fits one model to keypoint sequences. Holds options, a reference to the model (which
/// must outlive it) and immutable data derived from it once; every call is const and
/// thread-safe (episodes can be fitted in parallel; frames within an episode are
/// sequential because of the warm start).
class ManoFitter {
 public:
  /// `model` must outlive the fitter.
  explicit ManoFitter(const ManoModel& model, FitOptions options = {});

  /// Unit detection (millimetres converted), shape fit on up to shape_frames usable frames,
  /// then every frame in order, warm-started from the previous usable one. Errors:
  /// invalid_argument when no frame is usable for the shape or the unit is unclear.
  Result<SequenceFit> fit_sequence(std::span<const HandObservation> frames) const;

  /// Shape from a few frames (metres), alternating pose fits and Gauss–Newton shape steps.
  Eigen::Matrix<double, kNumBetas, 1> fit_shape(std::span<const HandObservation> frames) const;

  /// One frame with fixed betas; `warm_start` (may be null) seeds pose and translation,
  /// else a rigid alignment of the palm keypoints does.
  FrameFit fit_frame(const HandObservation& obs, const Eigen::Matrix<double, kNumBetas, 1>& betas,
                     const ManoParams* warm_start) const;

  const FitOptions& options() const { return options_; }

 private:
  const ManoModel* model_;
  FitOptions options_;
  std::shared_ptr<const detail::FitModel> fit_model_;
};

/// MANO keypoints (OpenPose order, camera frame) of `params` without skinning the mesh:
/// joints plus the five tip vertices. Used by the fitter and for checks.
Keypoints21 mano_keypoints(const ManoModel& model, const ManoParams& params);

/// Jacobian of mano_keypoints (rows: 21 keypoints × xyz in OpenPose order, metres) with
/// respect to 51 local increments: columns 0–2 the global rotation (R₀ ← R₀·exp(δ)), 3–5
/// the translation, 6 + 3(j − 1) + k joint j's rotation (R_j ← R_j·exp(δ)), j = 1..15.
/// Includes the pose blend shapes of the tip vertices. Betas are held fixed.
Eigen::Matrix<double, 3 * kNumKeypoints, 51> mano_keypoints_jacobian(const ManoModel& model, const ManoParams& params);

}  // namespace gala::human
