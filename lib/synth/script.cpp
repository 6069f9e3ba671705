// The shared timeline of a synthetic episode: segment boundaries, then per-frame wrist
// position, closure, thumb opposition and wrist roll from smooth steps between them.
#include "synth/script.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "core/rng.h"

namespace gala::synth {

namespace {

constexpr std::array<const char*, 6> kObjects = {"cup", "block", "marker", "apple", "bottle", "sponge"};
// gripper closure at which each object is held (wide objects stop the jaw early)
constexpr std::array<double, 6> kObjectClosure = {0.55, 0.70, 0.90, 0.60, 0.50, 0.80};

// segment order of both tasks; kPickPlace gives the rotate segment no frames
enum Segment { kReach, kGrasp, kLift, kRotate, kPlace, kRelease, kRetreat, kNumSegments };
constexpr std::array<double, kNumSegments> kShare = {0.18, 0.14, 0.13, 0.14, 0.15, 0.12, 0.14};

// boundaries b[0] = 0 … b[kNumSegments] = T − 1 of segments with jittered shares
std::array<int, kNumSegments + 1> boundaries(Rng& rng, Task task, int T) {
  std::array<double, kNumSegments> w{};
  for (int s = 0; s < kNumSegments; ++s) w[size_t(s)] = kShare[size_t(s)] * rng.uniform(0.75, 1.25);
  if (task == Task::kPickPlace) w[kRotate] = 0;
  const double total = std::accumulate(w.begin(), w.end(), 0.0);
  const int segments = task == Task::kPickPlace ? kNumSegments - 1 : kNumSegments;
  const int spare = (T - 1) - 3 * segments;  // every segment gets at least 3 frames
  std::array<int, kNumSegments + 1> b{};
  double acc = 0;
  int fixed = 0;
  for (int s = 0; s < kNumSegments; ++s) {
    acc += w[size_t(s)];
    if (w[size_t(s)] > 0) fixed += 3;
    b[size_t(s) + 1] = fixed + int(std::lround(spare * acc / total));
  }
  b[kNumSegments] = T - 1;
  return b;
}

// fills the per-frame signals from the boundaries and the drawn amplitudes
void fill_signals(const std::array<int, kNumSegments + 1>& b, double lift_m, EpisodeScript* s) {
  const Eigen::Vector3d start(-0.16, 0.0, 0.18), grasp(0, 0, 0.02);
  const Eigen::Vector3d target(0.0, s->location == "left" ? 0.16 : -0.16, 0.02);
  const int T = s->num_frames;
  const double grasp_mid = b[kGrasp] + 0.6 * (b[kLift] - b[kGrasp]);
  for (int f = 0; f < T; ++f) {
    const double x = f;
    const double reach = smooth_step(b[kReach], b[kGrasp], x);
    // up while lifting, down again over the second half of the place
    const double up =
        smooth_step(b[kLift], b[kRotate], x) - smooth_step(b[kPlace] + 0.5 * (b[kRelease] - b[kPlace]), b[kRelease], x);
    const double carry = smooth_step(b[kPlace], b[kPlace] + 0.7 * (b[kRelease] - b[kPlace]), x);
    const double away = smooth_step(b[kRetreat], b[kNumSegments], x);
    Eigen::Vector3d p = start + reach * (grasp - start) + carry * (target - grasp);
    p.z() += lift_m * up + 0.12 * away;
    p.x() -= 0.08 * away;
    s->position_m[size_t(f)] = p;
    const double close = smooth_step(b[kGrasp], b[kLift], x) - smooth_step(b[kRelease], b[kRetreat], x);
    s->closure[size_t(f)] = s->closure_amplitude * close;
    s->opposition[size_t(f)] = smooth_step(b[kGrasp], grasp_mid, x) - smooth_step(b[kRelease], b[kRetreat], x);
    s->roll_rad[size_t(f)] = s->roll_amplitude_rad * (smooth_step(b[kRotate], b[kPlace], x));
  }
}

}  // namespace

double smooth_step(double a, double b, double x) {
  if (b <= a) return x >= b ? 1.0 : 0.0;
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

std::string instruction(const EpisodeScript& s, bool mirrored) {
  std::string side = s.location;
  if (mirrored) side = side == "left" ? "right" : "left";
  if (s.task == Task::kPickRotate) return "pick up the " + s.object + ", turn it and place it on the " + side;
  return "pick up the " + s.object + " and place it on the " + side;
}

EpisodeScript make_script(uint64_t seed, const std::string& episode_id, int num_frames) {
  Rng rng(seed, episode_id, -1, -1, Purpose::kSynthetic);
  EpisodeScript s;
  s.num_frames = std::max(num_frames, 24);
  s.task = rng.below(2) == 0 ? Task::kPickPlace : Task::kPickRotate;
  const size_t object = size_t(rng.below(kObjects.size()));
  s.object = kObjects[object];
  s.location = rng.below(2) == 0 ? "left" : "right";
  s.closure_amplitude = std::clamp(kObjectClosure[object] + rng.uniform(-0.05, 0.05), 0.45, 0.95);
  s.lift_m = rng.uniform(0.06, 0.14);
  const double roll = rng.uniform(0.5, 1.2);
  s.roll_amplitude_rad = s.task == Task::kPickRotate ? (rng.below(2) == 0 ? roll : -roll) : 0.0;
  const auto b = boundaries(rng, s.task, s.num_frames);
  const size_t T = size_t(s.num_frames);
  s.position_m.assign(T, Eigen::Vector3d::Zero());
  s.closure.assign(T, 0.0);
  s.opposition.assign(T, 0.0);
  s.roll_rad.assign(T, 0.0);
  fill_signals(b, s.lift_m, &s);
  const int grasp_mid = b[kGrasp] + int(std::lround(0.6 * (b[kLift] - b[kGrasp])));
  s.spans = {{"reach", b[kReach], b[kGrasp]},
             {"grasp", b[kGrasp], b[kLift]},
             {"thumb_opposition", b[kGrasp], grasp_mid},
             {"lift", b[kLift], b[kRotate]},
             {"place", b[kPlace], b[kRelease]},
             {"hold", b[kLift], b[kRelease]},
             {"release", b[kRelease], b[kRetreat]}};
  if (s.task == Task::kPickRotate) s.spans.insert(s.spans.begin() + 4, {"wrist_roll", b[kRotate], b[kPlace]});
  return s;
}

}  // namespace gala::synth
