// Synthetic episodes: parts are sampled once in their own frames (sample-once path) and
// transformed per frame, like the real converters.
#include "shard/synthetic.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "core/rng.h"
#include "geometry/mesh.h"
#include "geometry/sampling.h"
#include "geometry/transform.h"

namespace gala::shard {

namespace {

using geometry::TriangleMesh;

struct Part {
  std::string name;
  TriangleMesh mesh;  // in the part frame
  geometry::Points3f samples;
};

/// Samples `total` points over parts by area; returns them per part.
void sample_parts(std::vector<Part>* parts, int total, uint64_t seed, const std::string& key) {
  std::vector<double> areas;
  for (const auto& p : *parts) areas.push_back(p.mesh.area());
  const auto counts = value_or_throw(geometry::allocate_by_weight(areas, total));
  for (size_t i = 0; i < parts->size(); ++i) {
    Rng rng(seed, key + "/" + (*parts)[i].name, -1, -1, Purpose::kSurfaceSample);
    (*parts)[i].samples = value_or_throw(geometry::sample_surface((*parts)[i].mesh, counts[i], rng)).points;
  }
}

/// Writes the posed parts into one cloud; `T_common_part[i]` places part i.
void pose_parts(const std::vector<Part>& parts, const std::vector<Eigen::Isometry3f>& T_common_part,
                std::span<float> points, std::span<uint8_t> part_ids) {
  int64_t at = 0;
  for (size_t i = 0; i < parts.size(); ++i) {
    const auto& s = parts[i].samples;
    geometry::transform_points(T_common_part[i], s.data(), points.data() + 3 * at, s.rows());
    for (int64_t k = 0; k < s.rows(); ++k) part_ids[at + k] = uint8_t(i);
    at += s.rows();
  }
}

// the action of frame f is the state of frame f + 1 (the last frame repeats itself)
void actions_from_next_state(Episode* e) {
  const size_t d = e->state_names.size();
  const int t = e->num_frames();
  for (int f = 0; f < t; ++f) {
    const int next = std::min(f + 1, t - 1);
    std::copy_n(e->state.data() + size_t(next) * d, d, e->action.data() + size_t(f) * d);
  }
}

void add_fake_images(Episode* e, uint64_t seed) {
  CameraStream cam;
  cam.name = "synthetic_cam";
  cam.width = 64;
  cam.height = 48;
  cam.intrinsics = {60.0, 60.0, 32.0, 24.0};
  Rng rng(seed, e->id, -1, -1, Purpose::kSynthetic);
  for (int f = 0; f < e->num_frames(); ++f) {
    // a JPEG start/end marker around random bytes: shaped like a JPEG for the format's
    // purposes (gala stores camera frames as opaque JPEG bytes)
    std::string jpg = "\xff\xd8";
    const int n = 32 + int(rng.below(64));
    for (int k = 0; k < n; ++k) jpg.push_back(char(rng.below(256)));
    jpg += "\xff\xd9";
    cam.jpeg.push_back(std::move(jpg));
  }
  e->cameras.push_back(std::move(cam));
}

}  // namespace

Result<Manifest> write_example_dataset(const std::string& dir, const ExampleDatasetOptions& o) {
  GALA_ASSIGN_OR_RETURN(DatasetWriter w, DatasetWriter::create(dir, o.writer));
  for (int kind = 0; kind < 2; ++kind) {
    const int n = kind == 0 ? o.gripper_episodes : o.hand_episodes;
    for (int i = 0; i < n; ++i) {
      SyntheticOptions so = o.episode;
      so.seed = o.episode.seed * 1000003u + uint64_t(i);
      char id[32];
      std::snprintf(id, sizeof id, "%s-%03d", kind == 0 ? "gripper" : "hand", i);
      Episode e = kind == 0 ? synthetic_gripper_episode(id, so) : synthetic_hand_episode(id, so);
      if (o.prepare) {
        Status s = o.prepare(e);
        if (!s.is_ok()) return s.with_episode(e.id);
      }
      GALA_RETURN_IF_ERROR(w.add(e));
    }
  }
  return w.finish();
}

double synthetic_gripper_gap_m(double g) { return 0.085 - 0.080 * std::clamp(g, 0.0, 1.0); }

Episode synthetic_gripper_episode(const std::string& id, const SyntheticOptions& o) {
  Episode e;
  e.id = id;
  e.dataset = "synthetic_droid";
  e.embodiment = "synthetic_gripper";
  e.embodiment_kind = "gripper";
  e.source_path = "synthetic://" + id;
  e.language = "pick up the block";
  e.fps = o.fps;
  e.pose_frame = "world";
  e.num_points = o.num_points;
  e.part_names = {"palm", "left_pad", "right_pad"};
  for (int j = 1; j <= 7; ++j) e.state_names.push_back("joint_" + std::to_string(j));
  e.state_names.push_back("gripper_position");
  e.action_names = e.state_names;
  e.resize(o.num_frames);

  // common frame: +x approach axis (toward the pads), +z palm normal, fingers open along ±y
  std::vector<Part> parts = {{"palm", TriangleMesh::box({0.04, 0.10, 0.03}), {}},
                             {"left_pad", TriangleMesh::box({0.045, 0.008, 0.022}), {}},
                             {"right_pad", TriangleMesh::box({0.045, 0.008, 0.022}), {}}};
  sample_parts(&parts, o.num_points, o.seed, "synthetic_gripper");

  Rng noise(o.seed, id, -1, -1, Purpose::kSynthetic);
  const double phase = noise.uniform(0, 2 * std::numbers::pi);
  const int t_close = std::max(1, 2 * o.num_frames / 3);
  for (int f = 0; f < o.num_frames; ++f) {
    const double g = std::min(1.0, double(f) / t_close);
    const double half_gap = 0.5 * synthetic_gripper_gap_m(g) + 0.004;  // pad centre to centre
    std::vector<Eigen::Isometry3f> T(3, Eigen::Isometry3f::Identity());
    T[0].translation() = Eigen::Vector3f(0.02f, 0, 0);
    T[1].translation() = Eigen::Vector3f(0.0625f, float(half_gap), 0);
    T[2].translation() = Eigen::Vector3f(0.0625f, float(-half_gap), 0);
    e.timestamps_s[size_t(f)] = f / o.fps;
    e.set_valid(f, Side::kRight);
    pose_parts(parts, T, e.points_at(f, Side::kRight), e.part_ids_at(f, Side::kRight));
    const double s = double(f) / o.num_frames;
    Eigen::Isometry3d T_world_wrist = Eigen::Isometry3d::Identity();
    T_world_wrist.linear() = geometry::rotation_from_rpy(std::numbers::pi, 0.1 * std::sin(phase + 3 * s), 0.2 * s);
    T_world_wrist.translation() = Eigen::Vector3d(0.5 + 0.1 * s, 0.05 * std::sin(phase + 2 * s), 0.3 - 0.15 * s);
    geometry::store_pose(T_world_wrist, e.pose_at(f, Side::kRight));
    float* state = e.state.data() + size_t(f) * e.state_names.size();
    for (int j = 0; j < 7; ++j) state[j] = float(0.3 * std::sin(phase + 0.7 * j + 2.0 * s));
    state[7] = float(g);
  }
  actions_from_next_state(&e);
  e.attributes = {{"generator", "gala synthetic_gripper_episode"}, {"seed", o.seed}};
  if (o.with_images) add_fake_images(&e, o.seed);
  return e;
}

namespace {

// the synthetic hand's fingers, index … pinky: offsets along y and lengths, metres
constexpr double kFingerY[4] = {-0.03, -0.01, 0.01, 0.03};
constexpr double kFingerLength[4] = {0.07, 0.08, 0.075, 0.06};

// an episode of the synthetic hand with its metadata and names, `num_frames` empty frames
Episode empty_synthetic_hand_episode(const std::string& id, const SyntheticOptions& o) {
  Episode e;
  e.id = id;
  e.dataset = "synthetic_egodex";
  e.embodiment = "synthetic_hand";
  e.embodiment_kind = "human_hand";
  e.source_path = "synthetic://" + id;
  e.language = "wave both hands";
  e.fps = o.fps;
  e.pose_frame = "camera";
  e.num_points = o.num_points;
  e.part_names = {"palm", "thumb", "index", "middle", "ring", "pinky"};
  for (const char* side : {"left", "right"}) {
    for (const char* n : {"wrist_x", "wrist_y", "wrist_z", "wrist_rx", "wrist_ry", "wrist_rz", "flexion"})
      e.state_names.push_back(std::string(side) + "_" + n);
  }
  e.action_names = e.state_names;
  e.resize(o.num_frames);
  return e;
}

// right hand in its common frame (docs/frames.md): palm from the wrist along +x, fingers
// continue along +x, +y toward the little finger so the thumb is on the −y side, fingers
// flex toward +z (out of the palm, into the grasp); parts named as `part_names`
std::vector<Part> synthetic_hand_parts(const std::vector<std::string>& part_names, const SyntheticOptions& o) {
  std::vector<Part> parts = {{"palm", TriangleMesh::box({0.09, 0.08, 0.025}), {}},
                             {"thumb", TriangleMesh::box({0.06, 0.018, 0.018}), {}}};
  for (int k = 0; k < 4; ++k)
    parts.push_back({part_names[size_t(2 + k)], TriangleMesh::box({kFingerLength[k], 0.016, 0.016}), {}});
  sample_parts(&parts, o.num_points, o.seed, "synthetic_hand");
  return parts;
}

// T_common_part of the palm, thumb and four fingers at flexion `flex` (radians)
std::vector<Eigen::Isometry3f> synthetic_hand_part_poses(size_t num_parts, double flex) {
  std::vector<Eigen::Isometry3f> T(num_parts, Eigen::Isometry3f::Identity());
  T[0].translation() = Eigen::Vector3f(0.045f, 0, 0);
  {  // thumb: from the palm's −y side, angled out, flexes toward +z
    Eigen::Isometry3f base = Eigen::Isometry3f::Identity();
    base.translation() = Eigen::Vector3f(0.03f, -0.045f, 0);
    base.linear() =
        (Eigen::AngleAxisf(-0.6f, Eigen::Vector3f::UnitZ()) * Eigen::AngleAxisf(-float(flex), Eigen::Vector3f::UnitY()))
            .toRotationMatrix();
    Eigen::Isometry3f along = Eigen::Isometry3f::Identity();
    along.translation() = Eigen::Vector3f(0.03f, 0, 0);
    T[1] = base * along;
  }
  for (int k = 0; k < 4; ++k) {  // finger k hinges at the palm's far edge about -y (flexes to +z)
    Eigen::Isometry3f hinge = Eigen::Isometry3f::Identity();
    hinge.translation() = Eigen::Vector3f(0.09f, float(kFingerY[k]), 0);
    hinge.linear() = Eigen::AngleAxisf(-float(flex), Eigen::Vector3f::UnitY()).toRotationMatrix();
    Eigen::Isometry3f along = Eigen::Isometry3f::Identity();
    along.translation() = Eigen::Vector3f(float(kFingerLength[k] / 2), 0, 0);
    T[size_t(2 + k)] = hinge * along;
  }
  return T;
}

// one valid hand in frame f: the posed cloud (mirrored for the left hand), T_camera_wrist
// and its state (wrist translation in metres, axis-angle in radians, flexion in radians)
void write_synthetic_hand(Episode& e, int f, Side side, const std::vector<Part>& parts,
                          const std::vector<Eigen::Isometry3f>& T, double phase, double s, double flex) {
  e.set_valid(f, side);
  const std::span<float> pts = e.points_at(f, side);
  pose_parts(parts, T, pts, e.part_ids_at(f, side));
  if (side == Side::kLeft)  // the same rule on a left hand gives the mirror image: y → −y
    for (int i = 0; i < e.num_points; ++i) pts[3 * i + 1] = -pts[3 * i + 1];
  const double sign = side == Side::kLeft ? -1.0 : 1.0;
  Eigen::Isometry3d T_camera_wrist = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d rot(0.3 * std::sin(phase + 2 * s), sign * (0.2 + 0.1 * s), 0.1 * s);
  T_camera_wrist.linear() = geometry::rotation_from_axis_angle(rot);
  T_camera_wrist.translation() =
      Eigen::Vector3d(sign * 0.15 + 0.02 * std::sin(3 * s), 0.1 + 0.03 * std::cos(phase + 2 * s), 0.45 - 0.05 * s);
  geometry::store_pose(T_camera_wrist, e.pose_at(f, side));
  float* st = e.state.data() + size_t(f) * e.state_names.size() + (side == Side::kLeft ? 0 : 7);
  for (int k = 0; k < 3; ++k) st[k] = float(T_camera_wrist.translation()[k]);
  for (int k = 0; k < 3; ++k) st[3 + k] = float(rot[k]);
  st[6] = float(flex);
}

}  // namespace

Episode synthetic_hand_episode(const std::string& id, const SyntheticOptions& o) {
  Episode e = empty_synthetic_hand_episode(id, o);
  const std::vector<Part> parts = synthetic_hand_parts(e.part_names, o);
  Rng noise(o.seed, id, -1, -1, Purpose::kSynthetic);
  const double phase = noise.uniform(0, 2 * std::numbers::pi);
  for (int f = 0; f < o.num_frames; ++f) {
    e.timestamps_s[size_t(f)] = f / o.fps;
    const double s = double(f) / std::max(1, o.num_frames - 1);
    const double flex = 0.9 * (0.5 - 0.5 * std::cos(phase + 2 * std::numbers::pi * s));  // rad
    const std::vector<Eigen::Isometry3f> T = synthetic_hand_part_poses(parts.size(), flex);
    for (const Side side : kSides) {
      const bool missing = side == Side::kLeft && f >= o.num_frames / 3 && f < 2 * o.num_frames / 3;
      if (missing) continue;  // zero-filled, invalid
      write_synthetic_hand(e, f, side, parts, T, phase, s, flex);
    }
  }
  actions_from_next_state(&e);
  e.attributes = {{"generator", "gala synthetic_hand_episode"}, {"seed", o.seed}};
  if (o.with_images) add_fake_images(&e, o.seed);
  return e;
}

}  // namespace gala::shard
