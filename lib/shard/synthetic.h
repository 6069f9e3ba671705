// Synthetic episodes with real geometry (a closing parallel-jaw gripper, a pair of
// articulated box hands) for the built-in example, tests and benchmarks. They follow the
// common-frame convention of docs/frames.md and exercise every array of the format.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "shard/episode.h"
#include "shard/manifest.h"
#include "shard/writer.h"

namespace gala::shard {

struct SyntheticOptions {
  uint64_t seed = 1;
  int num_frames = 30;
  int num_points = kDefaultNumPoints;
  double fps = 15.0;
  /// add a tiny per-frame JPEG-shaped blob stream ("synthetic_cam"; not decodable: it
  /// exercises the image arrays). Real rendered frames: io::add_rendered_camera.
  bool with_images = false;
};

/// A single-arm parallel-jaw gripper episode: right side valid, left invalid. The finger
/// gap closes from 85 mm to 5 mm as the logged gripper position goes 0 → 1 over the
/// first two thirds of the episode, then stays closed. State: 7 arm joints (rad) and the
/// gripper position; action: the next frame's state.
Episode synthetic_gripper_episode(const std::string& id, const SyntheticOptions& options = {});

/// A two-hand human episode of box hands (palm + five fingers that flex together):
/// the right hand valid throughout, the left hand missing for the middle third (invalid,
/// zero-filled). State per side: wrist position (m) and axis-angle rotation (rad) in the
/// camera frame, and the flexion angle (rad); action: the next frame's state.
Episode synthetic_hand_episode(const std::string& id, const SyntheticOptions& options = {});

struct ExampleDatasetOptions {
  int gripper_episodes = 4;
  int hand_episodes = 4;
  SyntheticOptions episode;    ///< seed, frames, points, images of every episode
  DatasetWriteOptions writer;  ///< codec, dtype, shard size cap, names
  /// Called on each episode after it is generated and before it is written (e.g. to add
  /// rendered camera images, io::add_rendered_camera); empty = nothing. An error stops
  /// the writing and is returned with the episode id.
  std::function<Status(Episode&)> prepare;
};

/// Writes the built-in example dataset (gripper and hand episodes, ids "gripper-000",
/// "hand-000", ...; each episode seeded from the base seed and its index) with a
/// manifest into `dir`. Returns the manifest.
Result<Manifest> write_example_dataset(const std::string& dir, const ExampleDatasetOptions& options = {});

/// Finger-pad gap (m) of the synthetic gripper at gripper position g in [0, 1].
double synthetic_gripper_gap_m(double g);

}  // namespace gala::shard
