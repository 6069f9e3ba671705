// Native EgoDex HDF5 files (Apple Vision Pro / ARKit skeletons, docs/formats/egodex.md):
// joint poses moved into the camera frame, the task description chosen from the file's
// attributes, and the conversion to an Episode through a per-frame MANO fit.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.h"
#include "human/mano_fit.h"
#include "io/human_convert.h"
#include "shard/episode.h"

namespace gala::io {

/// Axes of the stored camera frame (`transforms/camera`). The EgoDex docs do not say; the
/// hands appear in front of the camera with OpenCV axes (+z forward, +y down), which is
/// inferred, not confirmed.
enum class EgoDexCameraAxes {
  kAuto,    ///< per file: OpenCV unless the median wrist depth is negative, then ARKit
  kOpenCv,  ///< +x right, +y down, +z forward: used as is
  kArkit,   ///< +x right, +y up, −z forward: converted to OpenCV (y, z negated)
};

/// The task description picked from the file attributes.
struct EgoDexDescription {
  std::string text;       ///< the chosen description ("" when the file has none)
  std::string attribute;  ///< attribute it came from, e.g. "llm_description2" ("" when none)
  std::string type;       ///< llm_type (or the older `type`), e.g. "reversible"
};

/// Picks the description from a file's root attributes (strings or numbers). New names:
/// llm_type "reversible" selects llm_description or llm_description2 by
/// which_llm_description ("1" | "2", string or number); any other type takes
/// llm_description. Older files: `description`, `description2`, `type`, with
/// `which_description` honoured when present. New names win over old ones.
EgoDexDescription select_egodex_description(const nlohmann::json& attributes);

/// One EgoDex file in memory, hands in the camera frame (OpenCV axes, metres).
struct EgoDexFile {
  int num_frames = 0;
  std::optional<shard::CameraIntrinsics> intrinsics;  ///< `camera/intrinsic`, pixels (1920×1080 video)
  std::vector<Eigen::Matrix4d> T_world_camera;        ///< per frame, `transforms/camera`
  /// Per side ([0] left, [1] right) and frame: the 21 MANO keypoints (OpenPose order)
  /// p_camera = T_world_camera⁻¹ · T_world_joint · 0, and their confidences.
  std::array<std::vector<human::HandObservation>, 2> hands;
  std::array<bool, 2> has_confidences{};   ///< false: no `confidences/*` for that hand (all 1)
  bool converted_from_arkit_axes = false;  ///< camera axes were ARKit's and were converted
  EgoDexDescription description;
  nlohmann::json attributes = nlohmann::json::object();  ///< every readable root attribute
};

/// Reads a native EgoDex file. Errors (each with path and field): not_found / io_error for
/// the file; invalid_argument for a missing `transforms/camera` or hand joint dataset
/// ("hand 'left' is missing: no dataset 'transforms/leftHand'"), shapes other than
/// (N, 4, 4) / (N,) / (3, 3), frame counts that disagree, non-finite camera poses.
/// Non-finite joint poses are kept (the fit marks those frames non-finite).
Result<EgoDexFile> read_egodex_file(const std::string& path, EgoDexCameraAxes axes = EgoDexCameraAxes::kAuto);

/// Options of the EgoDex conversion.
struct EgoDexConvertOptions {
  human::FitOptions fit;  ///< max_residual_mm and min_mean_confidence mark frames invalid
  EgoDexCameraAxes camera_axes = EgoDexCameraAxes::kAuto;
  std::string dataset = "egodex";
};

/// Reads `path`, fits MANO to each hand (shape per episode, warm-started frames), and builds
/// the episode: valid = fit ok (not missing, non-finite, low-confidence or high-residual)
/// and a valid hand frame. Episode id "<split>_<task>_<k>" (two folders and stem); language from
/// select_egodex_description; video `<k>.mp4` beside the file. The fit is recorded in
/// attributes["fit"][side]: betas, residual_mm (per frame, mm, 0 where not fitted),
/// status (per frame, FitStatus codes; names in attributes["fit"]["status_names"]).
Result<shard::Episode> convert_egodex(const std::string& path, const HumanModels& models,
                                      const EgoDexConvertOptions& egodex, const HumanConvertOptions& options);

}  // namespace gala::io
