// The robot writers: a DROID episode folder for the gripper and HDF5 joint logs for the
// dexterous hands, both driven by the shared script.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include <nlohmann/json.hpp>

#include "core/file.h"
#include "core/rng.h"
#include "geometry/transform.h"
#include "io/droid.h"
#include "synth/h5_writer.h"
#include "synth/panda.h"
#include "synth/writers.h"

namespace gala::synth {

namespace fs = std::filesystem;
namespace emb = gala::embodiment;

namespace {

// task frame → robot base: the object 0.55 m in front of the base, table at z = 0; the
// flange sits 0.17 m above the grasp point (the gripper's length), pointing down, its yaw
// the script's wrist roll; the controller's orientation wanders by ~1° as a real one does
std::array<double, 6> flange_pose(const EpisodeScript& s, int f) {
  const Eigen::Vector3d p = s.position_m[size_t(f)];
  const double w = 0.02;
  return {0.55 + p.x(),
          p.y(),
          0.17 + p.z(),
          std::numbers::pi + w * std::sin(0.21 * f + 0.3),
          w * std::sin(0.17 * f + 1.1),
          s.roll_rad[size_t(f)] + w * std::sin(0.13 * f + 2.0)};
}

// the (T, k) action/observation arrays of a DROID trajectory
struct DroidArrays {
  std::vector<double> cartesian, gripper, joints, a_cartesian, a_cart_vel, a_gripper, a_grip_vel, a_joints, a_joint_vel;
  std::vector<int64_t> seconds, nanos;
};

// the Panda's joints for flange pose `x` (a DROID 6-vector) of frame f, from `seed`; a pose
// out of reach is gala-synth's own fault, named by episode and frame
Result<PandaJoints> arm_joints(const EpisodeRecord& e, size_t f, const std::array<double, 6>& x,
                               const PandaJoints& seed) {
  auto solved = panda_inverse(io::droid_pose(x), seed);
  if (!solved.is_ok())
    return internal_error(fmt::format("synthetic DROID episode {} frame {}: {}", e.id, f, solved.status().message()));
  return solved;
}

// the Panda's joints for every flange pose of `pose`, each solve seeded by the one before
// (the first by the ready posture) so that the arm stays on one branch
Result<std::vector<PandaJoints>> arm_trajectory(const EpisodeRecord& e,
                                                const std::vector<std::array<double, 6>>& pose) {
  std::vector<PandaJoints> q;
  PandaJoints seed = kPandaReadyRad;
  for (size_t f = 0; f < pose.size(); ++f) {
    GALA_ASSIGN_OR_RETURN(seed, arm_joints(e, f, pose[f], seed));
    q.push_back(seed);
  }
  return q;
}

Result<DroidArrays> droid_arrays(const EpisodeRecord& e, uint64_t seed) {
  const EpisodeScript& s = e.script;
  const int T = s.num_frames;
  DroidArrays a;
  std::vector<std::array<double, 6>> pose(size_t(T + 1));
  std::vector<double> grip(size_t(T + 1));
  for (int f = 0; f <= T; ++f) {
    pose[size_t(f)] = flange_pose(s, std::min(f, T - 1));
    grip[size_t(f)] = s.closure[size_t(std::min(f, T - 1))];
  }
  // joint_positions are what the Panda needs for the logged (noisy) flange pose, as a real
  // controller's encoders and forward kinematics agree; the action's are those of the next
  // scripted pose
  GALA_ASSIGN_OR_RETURN(const std::vector<PandaJoints> q_script, arm_trajectory(e, pose));
  const double dt = 1.0 / kDroidFps;
  for (int f = 0; f < T; ++f) {
    Rng rng(seed, e.id, f, Side::kRight, Purpose::kSynthetic);
    std::array<double, 6> x = pose[size_t(f)];
    for (int k = 0; k < 6; ++k) x[size_t(k)] += (k < 3 ? 0.0005 : 0.002) * rng.normal();
    const double g = std::clamp(grip[size_t(f)] + 0.004 * rng.normal(), 0.0, 1.0);
    GALA_ASSIGN_OR_RETURN(const PandaJoints q, arm_joints(e, size_t(f), x, q_script[size_t(f)]));
    const PandaJoints& q_next = q_script[size_t(f) + 1];
    for (int k = 0; k < 6; ++k) {
      a.cartesian.push_back(x[size_t(k)]);
      a.a_cartesian.push_back(pose[size_t(f) + 1][size_t(k)]);
      a.a_cart_vel.push_back((pose[size_t(f) + 1][size_t(k)] - pose[size_t(f)][size_t(k)]) / dt);
    }
    for (int j = 0; j < 7; ++j) {
      a.joints.push_back(q[size_t(j)]);
      a.a_joints.push_back(q_next[size_t(j)]);
      a.a_joint_vel.push_back((q_next[size_t(j)] - q[size_t(j)]) / dt);
    }
    a.gripper.push_back(g);
    a.a_gripper.push_back(grip[size_t(f) + 1]);
    a.a_grip_vel.push_back((grip[size_t(f) + 1] - grip[size_t(f)]) / dt);
    // 15 Hz robot clock with a little jitter (≤ 2 ms)
    const int64_t t_ns = 1700000000LL * 1000000000LL + int64_t(f) * 66666667 + int64_t(rng.below(2000000));
    a.seconds.push_back(t_ns / 1000000000);
    a.nanos.push_back(t_ns % 1000000000);
  }
  return a;
}

}  // namespace

namespace {

// trajectory.h5 of a DROID episode; `camera` (x, y, z m; roll, pitch, yaw rad) adds the
// exterior camera's extrinsics, the same in every step
Status write_trajectory(const fs::path& file, const EpisodeRecord& e, const DroidArrays& a,
                        const std::array<double, 6>* camera) {
  const uint64_t T = uint64_t(e.script.num_frames);
  GALA_ASSIGN_OR_RETURN(H5Writer h5, H5Writer::create(file.string()));
  GALA_RETURN_IF_ERROR(h5.f64("observation/robot_state/cartesian_position", {T, 6}, a.cartesian));
  GALA_RETURN_IF_ERROR(h5.f64("observation/robot_state/gripper_position", {T}, a.gripper));
  GALA_RETURN_IF_ERROR(h5.f64("observation/robot_state/joint_positions", {T, 7}, a.joints));
  GALA_RETURN_IF_ERROR(h5.i64("observation/timestamp/robot_state/robot_timestamp_seconds", {T}, a.seconds));
  GALA_RETURN_IF_ERROR(h5.i64("observation/timestamp/robot_state/robot_timestamp_nanos", {T}, a.nanos));
  if (camera) {
    std::vector<double> rows;
    for (uint64_t f = 0; f < T; ++f) rows.insert(rows.end(), camera->begin(), camera->end());
    GALA_RETURN_IF_ERROR(
        h5.f64(fmt::format("observation/camera_extrinsics/{}_left", kDroidCameraSerial), {T, 6}, rows));
  }
  GALA_RETURN_IF_ERROR(h5.f64("action/cartesian_position", {T, 6}, a.a_cartesian));
  GALA_RETURN_IF_ERROR(h5.f64("action/cartesian_velocity", {T, 6}, a.a_cart_vel));
  GALA_RETURN_IF_ERROR(h5.f64("action/gripper_position", {T}, a.a_gripper));
  GALA_RETURN_IF_ERROR(h5.f64("action/gripper_velocity", {T}, a.a_grip_vel));
  GALA_RETURN_IF_ERROR(h5.f64("action/joint_position", {T, 7}, a.a_joints));
  GALA_RETURN_IF_ERROR(h5.f64("action/joint_velocity", {T, 7}, a.a_joint_vel));
  GALA_RETURN_IF_ERROR(h5.attribute("current_task", e.language));
  return h5.close();
}

// the exterior camera: the episode as the converter reads it, the renderer's virtual
// camera looking at the robot, its video; returns the camera's pose as x, y, z, roll,
// pitch, yaw (T_base_camera)
Result<std::array<double, 6>> write_droid_video(const fs::path& folder, const EpisodeRecord& e,
                                                const std::shared_ptr<const emb::Embodiment>& gripper) {
  io::DroidOptions o;
  o.embodiment = gripper;
  GALA_ASSIGN_OR_RETURN(const shard::Episode ep, io::read_droid_episode(folder, o));
  GALA_ASSIGN_OR_RETURN(const io::RenderCamera camera,
                        io::choose_render_camera(ep, video_render_options(kDroidVideoWidth, kDroidVideoHeight)));
  const fs::path mp4 = folder / "recordings" / "MP4" / (std::string(kDroidCameraSerial) + ".mp4");
  GALA_RETURN_IF_ERROR(write_camera_video(mp4, ep, camera, kDroidFps));
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = camera.T_ref_camera[size_t(4 * r + c)];
  const Eigen::Vector3d rpy = geometry::rpy_from_rotation(R);
  return std::array<double, 6>{
      camera.T_ref_camera[3], camera.T_ref_camera[7], camera.T_ref_camera[11], rpy[0], rpy[1], rpy[2]};
}

}  // namespace

Status write_droid_episode(const fs::path& folder, const EpisodeRecord& e, uint64_t seed,
                           const std::shared_ptr<const emb::Embodiment>& video_gripper) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) return io_error("cannot create the episode folder: " + ec.message(), {.path = folder.string()});
  GALA_ASSIGN_OR_RETURN(const DroidArrays a, droid_arrays(e, seed));
  const fs::path trajectory = folder / "trajectory.h5";
  GALA_RETURN_IF_ERROR(write_trajectory(trajectory, e, a, nullptr));
  nlohmann::json meta = {{"uuid", e.id},
                         {"current_task", e.language},
                         {"trajectory_length", e.script.num_frames},
                         {"success", true},
                         {"synthetic", "gala-synth"}};
  if (video_gripper) {
    meta["ext1_cam_serial"] = kDroidCameraSerial;
    meta["ext1_mp4_path"] = fmt::format("recordings/MP4/{}.mp4", kDroidCameraSerial);
  }
  GALA_RETURN_IF_ERROR(write_file_atomic((folder / ("metadata_" + e.id + ".json")).string(), meta.dump(2) + "\n"));
  if (!video_gripper) return Status::ok();
  GALA_ASSIGN_OR_RETURN(const auto camera, write_droid_video(folder, e, video_gripper));
  return write_trajectory(trajectory, e, a, &camera);
}

namespace {

// GR1's 44-value state vector (Isaac-GR00T's GR1 layout): slices by name
struct Slice {
  const char* key;
  int start, end;
};
constexpr std::array<Slice, 8> kGr1Slices = {{{"left_arm", 0, 7},
                                              {"left_hand", 7, 13},
                                              {"left_leg", 13, 19},
                                              {"neck", 19, 22},
                                              {"right_arm", 22, 29},
                                              {"right_hand", 29, 35},
                                              {"right_leg", 35, 41},
                                              {"waist", 41, 44}}};
constexpr int kGr1Values = 44;

// what a joint does in a grasp, from its name and range
enum class Role { kFlex, kOpposition, kSpread };

struct JointPlan {
  std::string source;
  double scale = 1, offset = 0;  // q = scale · source + offset
  double lower = 0, upper = 0, rest = 0, closed = 0;
  Role role = Role::kFlex;
};

std::vector<JointPlan> joint_plans(const emb::Embodiment& hand) {
  std::vector<JointPlan> out;
  const auto& model = hand.model();
  for (const emb::JointSource& src : hand.joint_sources()) {
    const int p = model.find_position(src.joint);
    if (p < 0) continue;
    const emb::JointInfo& j = model.position_joint(p);
    JointPlan jp{src.source, src.scale, src.offset, j.lower, j.upper, std::clamp(0.0, j.lower, j.upper), 0};
    // the end of the range farther from rest closes the hand
    jp.closed = std::abs(j.upper - jp.rest) >= std::abs(j.lower - jp.rest) ? j.upper : j.lower;
    const bool symmetric =
        std::abs(std::abs(j.upper - jp.rest) - std::abs(jp.rest - j.lower)) < 0.1 * std::max(1e-9, j.upper - j.lower);
    if (src.joint.find("thumb_bend") != std::string::npos || src.joint.find("thumb_proximal_yaw") != std::string::npos)
      jp.role = Role::kOpposition;
    else if (symmetric)
      jp.role = Role::kSpread;
    out.push_back(jp);
  }
  return out;
}

// the source value of joint plan `j` for hand closure c (0 open … 1 fist) and opposition o
// (noise in radians)
double source_value(const JointPlan& j, double c, double o, double noise) {
  double q = j.rest;
  if (j.role == Role::kFlex) q = j.rest + 0.9 * c * (j.closed - j.rest);
  if (j.role == Role::kOpposition) q = j.rest + 0.85 * o * (j.closed - j.rest);
  if (j.role == Role::kSpread) q = j.rest - 0.3 * c * (j.upper - j.rest);  // fingers close together
  q = std::clamp(q + noise, j.lower, j.upper);
  return (q - j.offset) / j.scale;
}

// the sensor noise of a logged arm pose, a stream of its own
constexpr Purpose kArmPoseNoise = Purpose(uint32_t(Purpose::kUser) + 4);

// the state index of a GR1 source "<key>.<i>" (-1 when it is not one)
int gr1_index(const std::string& source) {
  for (const Slice& s : kGr1Slices) {
    const std::string prefix = std::string(s.key) + ".";
    if (source.rfind(prefix, 0) == 0) return s.start + std::stoi(source.substr(prefix.size()));
  }
  return -1;
}

// The column wrist-pose rule of the hand's side, when it has one gala-synth can log
// (position + quaternion); nullptr for a hand alone. Errors: invalid_argument naming the
// spec key of another form.
Result<const emb::WristPoseSpec*> loggable_wrist_pose(const emb::Embodiment& hand, Side side) {
  const emb::WristPoseSpec* w = hand.wrist_pose(side);
  if (!w || w->from != emb::WristPoseSpec::From::kColumns) return nullptr;
  if (!w->matrix.empty() || w->rotation != emb::RotationType::kQuaternion || w->position.size() != 3)
    return invalid_argument("gala-synth logs a wrist pose as position + quaternion columns only",
                            {.path = hand.spec().spec_path.string(),
                             .field = fmt::format("/sides/{}/wrist_pose", to_string(side))});
  return w;
}

// the names of the pose columns, in the (T, 7) datasets' order: position, then rotation
std::vector<std::string> pose_column_names(const emb::WristPoseSpec& w) {
  std::vector<std::string> names = w.position;
  names.insert(names.end(), w.rotation_columns.begin(), w.rotation_columns.end());
  return names;
}

// the side a one-sided hand has
Side hand_side(const emb::Embodiment& hand) { return hand.has_side(Side::kRight) ? Side::kRight : Side::kLeft; }

// T_X_common of the frame X the rule's logged pose places
Eigen::Isometry3d T_logged_common(const emb::Embodiment& hand, Side side, const emb::WristPoseSpec& w) {
  if (w.of == emb::WristPoseSpec::Of::kFlange) return hand.T_flange_common(side);
  if (w.of == emb::WristPoseSpec::Of::kRootLink) return hand.spec().side(side).T_root_common;
  return Eigen::Isometry3d::Identity();
}

// one logged pose row: position in the rule's unit, quaternion in its order; `previous`
// (x, y, z, w) keeps the quaternion's sign continuous and is updated
std::array<double, 7> pose_row(const Eigen::Isometry3d& T, const emb::WristPoseSpec& w, Eigen::Vector4d* previous) {
  Eigen::Quaterniond q(T.rotation());
  Eigen::Vector4d xyzw(q.x(), q.y(), q.z(), q.w());
  if (xyzw.dot(*previous) < 0) xyzw = -xyzw;
  *previous = xyzw;
  const Eigen::Vector3d p = T.translation() / w.position_scale;
  if (w.quaternion_wxyz) return {p.x(), p.y(), p.z(), xyzw[3], xyzw[0], xyzw[1], xyzw[2]};
  return {p.x(), p.y(), p.z(), xyzw[0], xyzw[1], xyzw[2], xyzw[3]};
}

}  // namespace

Eigen::Isometry3d arm_hand_wrist_pose(const EpisodeScript& s, int f) {
  const Eigen::Vector3d fingers = Eigen::Vector3d(0.8, 0, -0.6), palm(-0.6, 0, -0.8);
  Eigen::Matrix3d R;
  R << fingers, palm.cross(fingers), palm;  // common x, y = z × x, z
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(s.roll_rad[size_t(f)], fingers).toRotationMatrix() * R;
  // the hand turns about the object it holds: the grasp point stays where the script puts it
  const Eigen::Vector3d grasp_base = Eigen::Vector3d(0.55, 0, 0) + s.position_m[size_t(f)];
  T.translation() = grasp_base - T.linear() * kArmGraspPointCommon_m;
  return T;
}

Status write_joint_log_descriptor(const fs::path& folder, const emb::Embodiment& hand, JointLogLayout layout) {
  nlohmann::json d = {{"time", {{"dataset", "timestamp"}, {"unit", "s"}}}, {"language_attribute", "task"}};
  if (layout == JointLogLayout::kNamedColumns) {
    nlohmann::json names = nlohmann::json::array();
    for (const JointPlan& j : joint_plans(hand)) names.push_back(j.source);
    d["columns"] = {{{"dataset", "obs/joints"}, {"names", names}},
                    {{"dataset", "act/joints"}, {"prefix", "action."}, {"names", names}}};
    GALA_ASSIGN_OR_RETURN(const emb::WristPoseSpec* w, loggable_wrist_pose(hand, hand_side(hand)));
    if (w) {
      d["columns"].push_back({{"dataset", "obs/wrist_pose"}, {"names", pose_column_names(*w)}});
      d["columns"].push_back({{"dataset", "act/wrist_pose"}, {"prefix", "action."}, {"names", pose_column_names(*w)}});
    }
  } else {
    nlohmann::json slices = nlohmann::json::object();
    for (const Slice& s : kGr1Slices) slices[s.key] = {{"start", s.start}, {"end", s.end}};
    GALA_RETURN_IF_ERROR(write_file_atomic((folder / "modality.json").string(),
                                           nlohmann::json({{"state", slices}, {"action", slices}}).dump(2) + "\n"));
    d["columns"] = nlohmann::json::array();
    d["state_vector"] = "observation.state";
    d["action_vector"] = "action";
    d["modality"] = "modality.json";
  }
  return write_file_atomic((folder / "descriptor.json").string(), d.dump(2) + "\n");
}

Status write_joint_log(const fs::path& file, const emb::Embodiment& hand, JointLogLayout layout, const EpisodeRecord& e,
                       uint64_t seed) {
  const EpisodeScript& s = e.script;
  const std::vector<JointPlan> plans = joint_plans(hand);
  const int T = s.num_frames;
  const size_t k = layout == JointLogLayout::kNamedColumns ? plans.size() : size_t(kGr1Values);
  std::vector<double> time_s(static_cast<size_t>(T)), state(static_cast<size_t>(T) * k, 0.0), action(state);
  for (int f = 0; f < T; ++f) {
    Rng rng(seed, e.id, f, e.side, Purpose::kSynthetic);
    time_s[size_t(f)] = 12.5 + f / kJointLogFps + 0.001 * rng.uniform();
    const int next = std::min(f + 1, T - 1);
    // fingers wrap around the object: the hand closes further than the gripper's jaw
    const auto hand_closure = [&](int g) {
      return s.closure[size_t(g)] / s.closure_amplitude * (0.6 + 0.4 * s.closure_amplitude);
    };
    if (layout == JointLogLayout::kGr00tVector)
      for (size_t c = 0; c < k; ++c) {  // arms, legs, neck, waist: a slow drift and sensor noise
        state[size_t(f) * k + c] = 0.05 * std::sin(0.05 * f + 0.7 * double(c)) + 0.002 * rng.normal();
        action[size_t(f) * k + c] = 0.05 * std::sin(0.05 * next + 0.7 * double(c));
      }
    for (size_t i = 0; i < plans.size(); ++i) {
      const double v = source_value(plans[i], hand_closure(f), s.opposition[size_t(f)], 0.004 * rng.normal());
      const double a = source_value(plans[i], hand_closure(next), s.opposition[size_t(next)], 0.0);
      const int col = layout == JointLogLayout::kNamedColumns ? int(i) : gr1_index(plans[i].source);
      if (col < 0) return invalid_argument("joint source is not in GR1's state vector", {.field = plans[i].source});
      state[size_t(f) * k + size_t(col)] = v;
      action[size_t(f) * k + size_t(col)] = a;
    }
  }
  // the arm: the logged frame placed so that the common frame follows the script
  const emb::WristPoseSpec* w = nullptr;
  if (layout == JointLogLayout::kNamedColumns) {
    GALA_ASSIGN_OR_RETURN(w, loggable_wrist_pose(hand, e.side));
  }
  std::vector<double> pose, pose_action;
  if (w) {
    const Eigen::Isometry3d T_common_logged = T_logged_common(hand, e.side, *w).inverse();
    Eigen::Vector4d sign_state(0, 0, 0, 1), sign_action(0, 0, 0, 1);
    for (int f = 0; f < T; ++f) {
      Rng rng(seed, e.id, f, e.side, kArmPoseNoise);
      Eigen::Vector3d dp, dr;
      for (int c = 0; c < 3; ++c) dp[c] = kArmPositionNoise_m * rng.uniform(-1.0, 1.0);
      for (int c = 0; c < 3; ++c) dr[c] = kArmRotationNoise_rad * rng.uniform(-1.0, 1.0);
      Eigen::Isometry3d logged = arm_hand_wrist_pose(s, f) * T_common_logged;
      logged.linear() = geometry::rotation_from_axis_angle(dr) * logged.linear();
      logged.translation() += dp;
      const auto row = pose_row(logged, *w, &sign_state);
      pose.insert(pose.end(), row.begin(), row.end());
      const auto next = pose_row(arm_hand_wrist_pose(s, std::min(f + 1, T - 1)) * T_common_logged, *w, &sign_action);
      pose_action.insert(pose_action.end(), next.begin(), next.end());
    }
  }
  GALA_ASSIGN_OR_RETURN(H5Writer h5, H5Writer::create(file.string()));
  GALA_RETURN_IF_ERROR(h5.f64("timestamp", {uint64_t(T)}, time_s));
  if (w) {
    GALA_RETURN_IF_ERROR(h5.f64("obs/wrist_pose", {uint64_t(T), 7}, pose));
    GALA_RETURN_IF_ERROR(h5.f64("act/wrist_pose", {uint64_t(T), 7}, pose_action));
  }
  const std::string sname = layout == JointLogLayout::kNamedColumns ? "obs/joints" : "observation.state";
  const std::string aname = layout == JointLogLayout::kNamedColumns ? "act/joints" : "action";
  GALA_RETURN_IF_ERROR(h5.f64(sname, {uint64_t(T), uint64_t(k)}, state));
  GALA_RETURN_IF_ERROR(h5.f64(aname, {uint64_t(T), uint64_t(k)}, action));
  GALA_RETURN_IF_ERROR(h5.attribute("task", e.language));
  return h5.close();
}

}  // namespace gala::synth
