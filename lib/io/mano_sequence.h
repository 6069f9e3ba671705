// The gala MANO sequence file: one episode of per-frame MANO parameters for both hands in
// HDF5 (layout in docs/formats/mano-sequence.md), written by the HOI4D and HaMeR/WiLoR
// exporters in scripts/ and read here.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "human/mano_pose.h"
#include "shard/episode.h"

namespace gala::io {

inline constexpr const char* kManoSequenceFormat = "gala-mano-sequence";
inline constexpr int kManoSequenceVersionMin = 1;
inline constexpr int kManoSequenceVersionMax = 1;

/// How the pose of each frame is stored (file attribute `pose_format`).
enum class ManoPoseFormat {
  kAxisAngle,  ///< "axis_angle": (T, 48) — 3 global + 45 articulation, radians
  kPca,        ///< "pca": (T, 3 + k) — 3 global axis-angle + k PCA coefficients (attribute pca_components = k)
  kRotmat,     ///< "rotmat": (T, 16, 3, 3) — global_orient then 15 joint rotations (HaMeR/WiLoR)
};
/// "axis_angle", "pca", "rotmat".
const char* pose_format_name(ManoPoseFormat f);

/// Which fingertip vertices the parameters were produced with (attribute `tip_vertices`).
enum class TipConvention { kSmplx, kManopth };

/// One hand over the episode. Arrays are frame-major; lengths are metres in memory
/// (the file's `units` attribute is applied by the reader).
struct ManoSequenceSide {
  bool present = false;          ///< the file has this hand's group
  std::vector<uint8_t> valid;    ///< T: 1 where the hand has parameters in that frame
  std::vector<double> pose;      ///< T × pose_size() (see ManoPoseFormat)
  std::vector<double> betas;     ///< T × 10 (the file may hold one shared row: it is repeated)
  std::vector<double> trans;     ///< T × 3, metres, camera frame (added to every vertex)
  int num_vertices = 0;          ///< V of `vertices` (0: not stored)
  std::vector<float> vertices;   ///< optional T × V × 3, metres, camera frame
  std::vector<float> keypoints;  ///< optional T × 21 × 3, OpenPose order, metres, camera frame
};

/// A whole MANO sequence file in memory.
struct ManoSequence {
  int num_frames = 0;
  double fps = 0;          ///< Hz
  std::string language;    ///< task instruction, may be empty
  std::string dataset;     ///< e.g. "hoi4d", "hamer"; may be empty
  std::string episode_id;  ///< may be empty (the converter then uses the file stem)
  std::string source;      ///< what the exporter read, free text
  ManoPoseFormat pose_format = ManoPoseFormat::kAxisAngle;
  int pca_components = 0;                              ///< k for kPca (1–45)
  human::HandMean hand_mean = human::HandMean::kFlat;  ///< attribute hand_mean "flat" | "add_mean"
  TipConvention tips = TipConvention::kSmplx;
  std::vector<double> timestamps_s;                   ///< T seconds, or empty (then frame / fps)
  std::optional<shard::CameraIntrinsics> intrinsics;  ///< pixels, for image_width × image_height
  int image_width = 0, image_height = 0;              ///< size the intrinsics refer to (0: unknown)
  std::string video;                                  ///< paired video, relative to the file's folder; may be empty
  std::string left_conversion;                        ///< how left-hand parameters were made (e.g. HaMeR mirroring)
  std::array<ManoSequenceSide, 2> sides;              ///< [0] left, [1] right

  /// Values per frame of `pose` for this format (48, 3 + k or 144).
  int pose_size() const;
};

/// Reads and validates a sequence file. Errors: io_error (missing, not HDF5),
/// invalid_argument for a file that is not a MANO sequence, an unsupported version, a
/// missing or badly shaped dataset, non-finite values in a valid frame, no hand at all;
/// every error names the path, the field and, for values, the frame and side.
Result<ManoSequence> read_mano_sequence(const std::string& path);

/// Writes `seq` (metres, units attribute "m") to `path` through a temporary file.
/// Errors: invalid_argument for inconsistent array sizes, io_error naming the path.
Status write_mano_sequence(const ManoSequence& seq, const std::string& path);

/// The MANO parameters of hand `side` (0 left, 1 right) in `frame`, for `model` (used by
/// the PCA basis and hands_mean). Errors: invalid_argument naming frame, side and field.
Result<human::ManoParams> mano_params_at(const ManoSequence& seq, Side side, int frame, const human::ManoModel& model);

}  // namespace gala::io
