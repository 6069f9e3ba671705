// Shared core of the human-hand converters (MANO sequences, EgoDex): per-frame MANO
// parameters of both hands → an Episode of wrist-frame clouds, poses, native actions and,
// optionally, camera frames from the paired video.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.h"
#include "human/hand_cloud.h"
#include "human/mano_model.h"
#include "io/mano_sequence.h"
#include "shard/episode.h"

namespace gala::io {

/// The MANO models of both hands, built for both fingertip conventions (smplx and
/// manopth tip vertices), so every sequence is evaluated with the tips it was made with.
class HumanModels {
 public:
  /// Reads `dir`/mano_right.h5 and `dir`/mano_left.h5 (scripts/mano_pkl_to_h5.py output);
  /// the left shapedirs defect is checked against the right model and fixed. Errors name
  /// the file: missing, not HDF5, not a gala MANO model, wrong side or array shape.
  static Result<HumanModels> load(const std::string& right_path, const std::string& left_path);
  /// The synthetic hand of human/mano_synthetic.h (tests, demos): not a real hand.
  static Result<HumanModels> synthetic();

  /// Model of `side` with the tip vertices of `tips`.
  const human::ManoModel& get(Side side, TipConvention tips = TipConvention::kSmplx) const;
  bool is_synthetic() const { return synthetic_; }

 private:
  std::array<std::optional<human::ManoModel>, 2> smplx_, manopth_;
  bool synthetic_ = false;
};

/// Options of the episode builder.
struct HumanConvertOptions {
  uint64_t seed = 0;  ///< global seed: surface samples use Rng(seed, episode id, −1, side, kSurfaceSample)
  human::HandCloudOptions cloud;  ///< points, part labels, mirror_left_to_right, action rotation format
  bool images = false;            ///< decode the paired video into JPEG camera frames
  int image_width = 320;          ///< stored image width, pixels (height keeps the aspect ratio)
  int jpeg_quality = 90;
  std::string camera_name = "ego";
};

/// Per-frame MANO parameters of both hands. Index [0] left, [1] right; each vector has
/// one entry per frame (or is empty: the hand is never present).
struct HandTrack {
  std::array<std::vector<human::ManoParams>, 2> params;
  std::array<std::vector<uint8_t>, 2> present;  ///< 1: the hand has parameters in that frame
};

/// Episode metadata the builder copies through.
struct HumanEpisodeMeta {
  std::string id, dataset, source_path, language;
  double fps = 0;                                     ///< Hz
  std::vector<double> timestamps_s;                   ///< T seconds, or empty (frame / fps)
  std::optional<shard::CameraIntrinsics> intrinsics;  ///< of the source video, pixels
  int image_width = 0, image_height = 0;              ///< size the intrinsics refer to (0: the video's size)
  std::string video;                                  ///< paired video path (may be empty)
  nlohmann::json attributes = nlohmann::json::object();
};

/// Builds the episode: for each side a HandCloudSampler fixed by (seed, id), one skinning
/// and interpolation per present frame (valid = present and HandFrame::valid), points in
/// the wrist frame, part ids, T_ref_wrist = T_camera_wrist (pose_frame "camera"; zeros
/// where invalid), native action and state (left then right, native_action_names; the
/// state is the same vector: the current hand pose). With options.images the video's
/// frames are resized to image_width and stored as JPEG with scaled intrinsics. Errors:
/// invalid_argument for inconsistent frame counts, no frames, no intrinsics for images;
/// io_error for a video that cannot be read; each names the episode.
Result<shard::Episode> hands_to_episode(const HandTrack& track, const std::array<const human::ManoModel*, 2>& models,
                                        const HumanEpisodeMeta& meta, const HumanConvertOptions& options);

/// Reads a MANO sequence file and builds its episode (id: the file's episode_id, else the
/// file stem; video: the file's `video` attribute, relative to its folder).
Result<shard::Episode> convert_mano_sequence(const std::string& path, const HumanModels& models,
                                             const HumanConvertOptions& options);

}  // namespace gala::io
