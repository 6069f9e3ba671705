// Raw-file writers of gala-synth, one per layout the converters read: a DROID episode
// folder, a dexterous-hand HDF5 joint log (+ its descriptor), a gala MANO sequence and a
// native EgoDex file. Each turns an EpisodeScript into that embodiment's own motion.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"
#include "embodiment/embodiment.h"
#include "io/human_convert.h"
#include "synth/script.h"
#include "synth/synth.h"

namespace gala::synth {

/// DROID control rate, Hz; the joint logs' and the human files' rates.
inline constexpr double kDroidFps = 15, kJointLogFps = 20, kHumanFps = 30;

/// A DROID folder `folder` (trajectory.h5, metadata_<uuid>.json): the Robotiq gripper
/// above a table, the flange pointing down, gripper_position = the script's closure,
/// wrist roll = yaw; 0.5 mm / 2 mrad pose noise, 0.004 gripper noise. joint_positions are
/// a fixed linear function of the flange pose (not inverse kinematics).
Status write_droid_episode(const std::filesystem::path& folder, const EpisodeRecord& episode, uint64_t seed);

/// How a dexterous hand's log stores its columns.
enum class JointLogLayout {
  kNamedColumns,  ///< (T, k) dataset `obs/joints` with the spec's source names (XHand)
  kGr00tVector,   ///< GR1's 44-value `observation.state` / `action` sliced by modality.json (Fourier)
};

/// The descriptor (and modality.json for kGr00tVector) every log of `folder` shares.
Status write_joint_log_descriptor(const std::filesystem::path& folder, const embodiment::Embodiment& hand,
                                  JointLogLayout layout);
/// A joint log `file` of `hand` (one side): flexion joints follow the closure, thumb
/// opposition joints the opposition, abduction joints stay near rest; every value inside
/// the joint limits (0.004 rad noise, clamped). Action = the next frame's command.
Status write_joint_log(const std::filesystem::path& file, const embodiment::Embodiment& hand, JointLogLayout layout,
                       const EpisodeRecord& episode, uint64_t seed);

/// Per-frame MANO parameters of both hands for a script (right-hand convention mirrored
/// for left hands); the other hand rests beside the task. `noise` adds 0.01 rad pose and
/// 1 mm translation noise.
io::HandTrack hand_track(const EpisodeRecord& episode, const io::HumanModels& models, uint64_t seed, bool noise);

/// A gala MANO sequence (axis_angle, flat, smplx tips, 30 Hz): parameters of
/// hand_track, valid = 0 on "missing" dropouts; `other_hand` false leaves the idle hand's
/// group out (a hand that never appears).
Status write_mano_file(const std::filesystem::path& file, const EpisodeRecord& episode, const io::HumanModels& models,
                       bool other_hand, uint64_t seed);

/// A native EgoDex file: the 21 MANO keypoints of hand_track (no parameter noise) posed in
/// an ARKit world with a slowly moving head camera, 1.5 mm keypoint noise, confidences
/// 0.9–0.97, NaN joints on "missing" dropouts and confidence 0.15 on "low_confidence" ones.
Status write_egodex_file(const std::filesystem::path& file, const EpisodeRecord& episode, const io::HumanModels& models,
                         uint64_t seed);

}  // namespace gala::synth
