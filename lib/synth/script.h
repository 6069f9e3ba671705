// Scripted manipulation episodes from shared motion primitives (reach, grasp, lift, rotate,
// place, release, retreat): the embodiment-independent timeline every synthetic episode
// of gala-synth follows, with per-episode timing and amplitude drawn from the seed.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace gala::synth {

/// What the episode does.
enum class Task {
  kPickPlace,   ///< reach, grasp, lift, place, release, retreat
  kPickRotate,  ///< as kPickPlace with a wrist roll between lift and place
};

/// One labelled span of the timeline: frames [start, goal], both inclusive, 0-based.
struct Span {
  std::string label;  ///< "reach", "grasp", "thumb_opposition", "lift", "wrist_roll", "place", "hold", "release"
  int start = 0, goal = 0;
};

/// The timeline of one episode, sampled per frame. Positions are in the task frame:
/// origin at the object on the table, +x away from the actor, +y to the actor's left,
/// +z up; metres.
struct EpisodeScript {
  Task task = Task::kPickPlace;
  std::string object;    ///< "cup", "block", ...
  std::string location;  ///< "left" or "right": where the object is put down
  int num_frames = 0;
  double closure_amplitude = 1;             ///< peak closure, (0, 1]: smaller for wide objects
  double roll_amplitude_rad = 0;            ///< signed peak wrist roll (kPickRotate), radians
  double lift_m = 0;                        ///< how far the lift raises the wrist, metres (0.06–0.14)
  std::vector<Eigen::Vector3d> position_m;  ///< per frame: the wrist (grasp point) in the task frame, metres
  std::vector<double> closure;              ///< per frame: 0 open … closure_amplitude
  std::vector<double> opposition;           ///< per frame: thumb opposition, 0 … 1 (hands)
  std::vector<double> roll_rad;             ///< per frame: wrist roll about the approach axis, radians
  /// Labelled spans; "thumb_opposition" and "wrist_roll" are listed too and each
  /// embodiment keeps those it can show.
  std::vector<Span> spans;
};

/// The language instruction of a script ("pick up the cup and place it on the left").
/// `mirrored` swaps left and right (a left hand performing the mirrored motion).
std::string instruction(const EpisodeScript& script, bool mirrored = false);

/// Draws the script of one episode from Rng(seed, episode_id, −1, −1, kSynthetic):
/// task, object, location, segment lengths (each the preset share of the episode ±25 %,
/// at least 3 frames), closure amplitude (0.45–0.95), lift height (0.06–0.14 m) and
/// roll amplitude (±0.5–1.2 rad). `num_frames` ≥ 24.
EpisodeScript make_script(uint64_t seed, const std::string& episode_id, int num_frames);

/// 0 at a, 1 at b, smooth (3t² − 2t³) in between, clamped outside.
double smooth_step(double a, double b, double x);

}  // namespace gala::synth
