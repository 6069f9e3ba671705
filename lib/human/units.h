// Detection of millimetre inputs (manopth outputs millimetres, gala works in metres) from
// the size of a hand or the distance of a hand from the camera.
#pragma once

#include <span>

#include "core/status.h"
#include "human/mano_model.h"

namespace gala::human {

enum class LengthUnit { kMetres, kMillimetres };

/// Unit of hand keypoints (OpenPose order) from the median wrist → middle-MCP distance
/// over the frames with finite values: 0.02–0.3 → metres, 20–300 → millimetres (a real
/// hand's is ~0.09 m). Errors: invalid_argument when no frame is finite or the size fits
/// neither unit (the message gives the size).
Result<LengthUnit> detect_keypoint_unit(std::span<const Keypoints21> frames);

/// Unit of translations (e.g. MANO `trans`, camera frame) from their median norm: hands
/// are within 10 m of the camera, so a median above 10 means millimetres. A median of 0
/// (no information) reads as metres.
LengthUnit detect_translation_unit(std::span<const Eigen::Vector3d> translations);

/// Metres per unit: 1 or 0.001.
inline double metres_per(LengthUnit u) { return u == LengthUnit::kMetres ? 1.0 : 1e-3; }

}  // namespace gala::human
