// Raw-file writers of gala-synth, one per layout the converters read: a DROID episode
// folder, a dexterous-hand HDF5 joint log (+ its descriptor), a gala MANO sequence and a
// native EgoDex file. Each turns an EpisodeScript into that embodiment's own motion.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "core/status.h"
#include "embodiment/embodiment.h"
#include "io/camera_render.h"
#include "io/human_convert.h"
#include "shard/episode.h"
#include "synth/script.h"
#include "synth/synth.h"

namespace gala::synth {

/// DROID control rate, Hz; the joint logs' and the human files' rates.
inline constexpr double kDroidFps = 15, kJointLogFps = 20, kHumanFps = 30;

// ---- camera videos (SynthOptions::images)

/// Video frame sizes, pixels: small, so that a benchmark with images stays quick. DROID's
/// exterior camera is 4:3; the human head camera keeps the 16:9 of its 1920 × 1080
/// recording (the intrinsics the human files state refer to that size).
inline constexpr int kDroidVideoWidth = 128, kDroidVideoHeight = 96;
inline constexpr int kHumanVideoWidth = 128, kHumanVideoHeight = 72;
inline constexpr int kHumanRecordingWidth = 1920, kHumanRecordingHeight = 1080;
/// DROID's one camera: metadata key "ext1" (stream "exterior_1"), this serial, video
/// recordings/MP4/<serial>.mp4, extrinsics observation/camera_extrinsics/<serial>_left.
inline constexpr const char* kDroidCameraSerial = "20521388";

/// The rendering of every synthetic video: width × height, 1-pixel splat radius, JPEG
/// quality 95, io::RenderOptions' fields of view (virtual camera 45°).
io::RenderOptions video_render_options(int width, int height);
/// Intrinsics of the DROID video: io::pinhole_intrinsics(128, 96, 45°), pixels.
shard::CameraIntrinsics droid_video_intrinsics();
/// The human head camera at its 1920 × 1080 recording: fx = fy = 736.6339, (cx, cy) =
/// (960, 540), pixels (what the MANO sequences state, with image size 1920 × 1080).
shard::CameraIntrinsics human_recording_intrinsics();
/// human_recording_intrinsics scaled to the 128 × 72 video as io::scale_intrinsics does
/// (u' + 0.5 = s · (u + 0.5)): what the EgoDex files state in camera/intrinsic when they
/// come with a video, and what a converter stores for either human format.
shard::CameraIntrinsics human_video_intrinsics();
/// Renders every frame of `episode` with `camera` (io::render_frame_jpeg with
/// video_render_options of the camera's size), decodes it and writes the frames as an
/// MP4 at `fps` (render::VideoWriter; parent folders created). Same episode and camera
/// → same bytes. Errors: io_error naming the file, those of the renderer.
Status write_camera_video(const std::filesystem::path& mp4, const shard::Episode& episode,
                          const io::RenderCamera& camera, double fps);

// ---- raw layouts

/// A DROID folder `folder` (trajectory.h5, metadata_<uuid>.json): the Robotiq gripper
/// above a table, the flange pointing down, gripper_position = the script's closure,
/// wrist roll = yaw; 0.5 mm / 2 mrad pose noise, 0.004 gripper noise. joint_positions are
/// a fixed linear function of the flange pose (not inverse kinematics).
/// With `video_gripper` (the gripper's spec) also the exterior camera: the folder is read
/// back with io::read_droid_episode (that gripper, no images), io::choose_render_camera
/// picks the virtual camera looking at the robot, write_camera_video writes
/// recordings/MP4/<kDroidCameraSerial>.mp4 at 15 Hz, the metadata names the camera
/// (ext1_cam_serial, ext1_mp4_path) and trajectory.h5 gets its fixed pose T_base_camera
/// as observation/camera_extrinsics/<serial>_left (T × 6: x, y, z m; roll, pitch, yaw
/// extrinsic xyz rad). Its intrinsics (droid_video_intrinsics) are not in DROID's files:
/// the benchmark writes them to raw/droid/intrinsics.json for `gala-convert --intrinsics`.
Status write_droid_episode(const std::filesystem::path& folder, const EpisodeRecord& episode, uint64_t seed,
                           const std::shared_ptr<const embodiment::Embodiment>& video_gripper = nullptr);

/// How a dexterous hand's log stores its columns.
enum class JointLogLayout {
  kNamedColumns,  ///< (T, k) dataset `obs/joints` with the spec's source names (XHand)
  kGr00tVector,   ///< GR1's 44-value `observation.state` / `action` sliced by modality.json (Fourier)
};

/// The descriptor (and modality.json for kGr00tVector) every log of `folder` shares. A
/// hand whose side has a `wrist_pose: {from: columns}` rule (an arm-mounted hand) also
/// gets its pose columns: (T, 7) datasets `obs/wrist_pose` (the rule's position then
/// rotation columns) and `act/wrist_pose` (the same names with the prefix `action.`).
Status write_joint_log_descriptor(const std::filesystem::path& folder, const embodiment::Embodiment& hand,
                                  JointLogLayout layout);
/// A joint log `file` of `hand` (one side): flexion joints follow the closure, thumb
/// opposition joints the opposition, abduction joints stay near rest; every value inside
/// the joint limits (0.004 rad noise, clamped). Action = the next frame's command.
/// An arm-mounted hand (kNamedColumns, the side's `wrist_pose` from columns, position +
/// quaternion) also logs the pose its rule reads: the frame `of` names (flange, root link
/// or common frame) placed so that the common frame is at arm_hand_wrist_pose, in the
/// rule's length unit and quaternion order (the sign kept continuous), with bounded sensor
/// noise (kArmPositionNoise_m per axis, kArmRotationNoise_rad per rotation-vector
/// component, uniform); its action is the next frame's noise-free pose. Errors:
/// invalid_argument naming the spec key for another pose form.
Status write_joint_log(const std::filesystem::path& file, const embodiment::Embodiment& hand, JointLogLayout layout,
                       const EpisodeRecord& episode, uint64_t seed);

/// The scripted wrist pose of an arm-mounted hand, T_base_common (metres): the hand's
/// common frame in the arm's base frame. Task frame → base as for DROID (the object 0.55 m
/// in front of the base, table at z = 0). The fingers (common +x) point forward and down,
/// (0.8, 0, −0.6), the palm (common +z) faces down, tilted toward the base, (−0.6, 0, −0.8);
/// the script's grasp point (script.position_m, task → base) is the hand's point
/// kArmGraspPointCommon_m, 9 cm along the fingers and 3 cm out of the palm. The script's
/// wrist roll turns the hand about the fingers' direction through that point (a rotation
/// by roll_rad about (0.8, 0, −0.6) in the base frame, applied to the unrolled hand), so
/// the object stays put while the wrist turns.
Eigen::Isometry3d arm_hand_wrist_pose(const EpisodeScript& script, int frame);
/// The grasp point of the arm-mounted hand in its common frame, metres.
inline const Eigen::Vector3d kArmGraspPointCommon_m{0.09, 0.0, 0.03};
/// Bounds of the uniform sensor noise on the logged arm pose: per position axis (metres)
/// and per rotation-vector component (radians), so a logged position is within
/// √3 · kArmPositionNoise_m and its rotation within √3 · kArmRotationNoise_rad of the script
/// (the wrist the pose places moves by that rotation noise times its distance from the
/// logged frame as well).
inline constexpr double kArmPositionNoise_m = 0.0005, kArmRotationNoise_rad = 0.002;

/// Per-frame MANO parameters of both hands for a script (right-hand convention mirrored
/// for left hands); the other hand rests beside the task. `noise` adds 0.01 rad pose and
/// 1 mm translation noise.
io::HandTrack hand_track(const EpisodeRecord& episode, const io::HumanModels& models, uint64_t seed, bool noise);

/// The head camera's video of a human episode: the hands of `track` (those present in a
/// frame) built as the converters build them (io::hands_to_episode, seed `seed`, default
/// cloud options) and rendered by the recorded camera (identity pose: the hands are in
/// its frame) with human_video_intrinsics at 128 × 72, 30 Hz.
Status write_head_camera_video(const std::filesystem::path& mp4, const EpisodeRecord& episode,
                               const io::HandTrack& track, const io::HumanModels& models, uint64_t seed);

/// A gala MANO sequence (axis_angle, flat, smplx tips, 30 Hz): parameters of
/// hand_track, valid = 0 on "missing" dropouts; `other_hand` false leaves the idle hand's
/// group out (a hand that never appears). Intrinsics human_recording_intrinsics for a
/// 1920 × 1080 image. With `images` the `video` attribute names `<stem>.mp4` beside the
/// file, written by write_head_camera_video (the valid hands of the file).
Status write_mano_file(const std::filesystem::path& file, const EpisodeRecord& episode, const io::HumanModels& models,
                       bool other_hand, uint64_t seed, bool images = false);

/// A native EgoDex file: the 21 MANO keypoints of hand_track (no parameter noise) posed in
/// an ARKit world with a slowly moving head camera, 1.5 mm keypoint noise, confidences
/// 0.9–0.97, NaN joints on "missing" dropouts and confidence 0.15 on "low_confidence" ones.
/// camera/intrinsic: human_recording_intrinsics; with `images` human_video_intrinsics
/// instead (EgoDex states the intrinsics of its video) and `<stem>.mp4` beside the file,
/// written by write_head_camera_video (hands out of view on "missing" dropouts, seen on
/// "low_confidence" ones).
Status write_egodex_file(const std::filesystem::path& file, const EpisodeRecord& episode, const io::HumanModels& models,
                         uint64_t seed, bool images = false);

}  // namespace gala::synth
