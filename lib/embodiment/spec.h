// The embodiment spec (embodiment.yaml): which model, which links form the end effector,
// where the common frame sits on each side, and how log values map to model joints.
// Loaded from YAML, validated against schemas/embodiment.schema.json.
#pragma once

#include <Eigen/Geometry>

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"

namespace gala::embodiment {

/// What an embodiment is; decides e.g. whether a gripper scalar is expected.
enum class Kind { kHumanHand, kDexterousHand, kGripper };
/// Which URDF elements (or MJCF geoms) form a link's surface.
enum class GeometrySource { kVisual, kCollision };
enum class ModelFormat { kUrdf, kMjcf };

const char* to_string(Kind kind);

/// How a logged rotation is written (spec `wrist_pose/rotation/type`).
enum class RotationType {
  kQuaternion,  ///< 4 values, unit quaternion, order declared (wxyz or xyzw)
  kRotvec,      ///< 3 values, axis · angle (radians)
  kRot6d,       ///< 6 values, two columns (or rows) of R, Gram–Schmidt orthonormalised
  kMatrix,      ///< 9 values, a 3×3 rotation matrix (row- or column-major)
};

/// Where a side's wrist pose (T_ref_wrist: the common frame in the reference frame)
/// comes from in a joint log (spec `sides/<side>/wrist_pose`).
struct WristPoseSpec {
  enum class From {
    kKinematics,  ///< forward kinematics of the model (the arm joints in the log): T_base_common
    kColumns,     ///< pose columns of the log
  };
  /// Which frame of the end effector a logged pose places.
  enum class Of {
    kFlange,    ///< the arm's flange: T_ref_wrist = T_ref_flange · T_flange_root · T_root_common (as DROID)
    kRootLink,  ///< the side's root link: T_ref_wrist = T_ref_root · T_root_common
    kCommon,    ///< the common frame itself: T_ref_wrist = the logged pose
  };
  From from = From::kKinematics;
  /// kKinematics: model link whose frame the pose is expressed in (T_base_common); empty =
  /// the model's root link.
  std::string base_link;
  /// kColumns (`pose_frame`): the reference frame of the logged pose, the episode's pose_frame
  /// ("world": the robot base; "camera": an OpenCV camera).
  std::string frame = "world";
  Of of = Of::kFlange;
  /// kColumns, position + rotation form: three columns x, y, z in `position_scale` units.
  std::vector<std::string> position;
  double position_scale = 1.0;  ///< metres per logged unit (m 1, cm 0.01, mm 0.001)
  RotationType rotation = RotationType::kQuaternion;
  std::vector<std::string> rotation_columns;
  bool quaternion_wxyz = true;  ///< kQuaternion: order w, x, y, z (false: x, y, z, w)
  bool rot6d_rows = false;      ///< kRot6d: the two values triples are rows of R (false: columns, Zhou et al.)
  bool column_major = false;    ///< kMatrix and `matrix`: values in column-major order (false: row-major)
  /// kColumns, matrix form (instead of position + rotation): 12 (3×4) or 16 (4×4) columns
  /// of T_ref_X, translation in `position_scale` units.
  std::vector<std::string> matrix;
  /// Largest accepted deviation from a unit quaternion (| |q| − 1 |) or from an
  /// orthonormal matrix (max |RᵀR − I|, det ≈ 1); within it the value is normalised.
  double tolerance = 1e-3;
};

/// One side (hand or arm) of an embodiment.
struct SideSpec {
  std::string root_link;           ///< model link (MJCF: body) the common frame is attached to
  std::vector<std::string> links;  ///< links whose surfaces form the cloud; part id = index here
  /// Pose of the common frame in the root link frame (maps common to root link):
  /// p_root = T_root_common * p_common. Metres.
  Eigen::Isometry3d T_root_common = Eigen::Isometry3d::Identity();
  /// Pose of the root link in the arm's flange frame (e.g. DROID panda_link8):
  /// T_base_root = T_base_flange * T_flange_root. Metres.
  Eigen::Isometry3d T_flange_root = Eigen::Isometry3d::Identity();
  std::vector<std::string> tip_links;  ///< fingertip / pad links (subset of links), optional
  /// Where joint logs take the wrist pose from; unset: the identity (a hand on its own).
  std::optional<WristPoseSpec> wrist_pose;
};

/// q[joint] = scale * value[source] + offset (radians or metres after scaling).
struct JointSource {
  std::string source;  ///< log column / native name
  std::string joint;   ///< model joint name
  double scale = 1.0;
  double offset = 0.0;
};

/// q[joint] = multiplier * q[follows] + offset, for models that lack mimic tags.
struct Coupling {
  std::string joint;
  std::string follows;
  double multiplier = 1.0;
  double offset = 0.0;
};

/// Gripper scalar s in [0, 1] (0 open, 1 closed) to joint: q = open + s * (closed - open).
struct GripperJoint {
  std::string joint;
  double open = 0.0;
  double closed = 0.0;
};

struct GripperSpec {
  std::string source;  ///< log name of the scalar (e.g. "gripper_position"); may be empty
  std::vector<GripperJoint> joints;
};

/// A parsed, schema-valid spec. Names are not yet checked against the model: that
/// happens in Embodiment::load.
struct EmbodimentSpec {
  std::string name;
  Kind kind = Kind::kDexterousHand;
  std::string description;
  std::filesystem::path spec_path;   ///< the embodiment.yaml this came from
  std::filesystem::path model_path;  ///< absolute (resolved against the spec's folder)
  ModelFormat model_format = ModelFormat::kUrdf;
  std::vector<std::filesystem::path> mesh_search_path;  ///< absolute, in order
  GeometrySource geometry = GeometrySource::kVisual;
  int points = 1024;                             ///< points per cloud
  uint64_t seed = 0;                             ///< surface sampling seed
  std::array<std::optional<SideSpec>, 2> sides;  ///< indexed by Side
  std::vector<JointSource> joint_map;
  std::vector<Coupling> couplings;
  std::optional<GripperSpec> gripper;
  std::vector<std::string> finger_joints;  ///< joints the probe reads as "finger" state
  std::vector<std::string> state_names;    ///< native state vector names, in order
  std::vector<std::string> action_names;   ///< native action vector names, in order

  bool has_side(Side s) const { return sides[size_t(index_of(s))].has_value(); }
  const SideSpec& side(Side s) const { return *sides[size_t(index_of(s))]; }
};

/// Reads `path` (an embodiment.yaml, or a folder holding one), validates it against
/// embodiment.schema.json and fills an EmbodimentSpec. Errors: not_found (no file),
/// invalid_argument for YAML syntax errors (with line and column) and for schema
/// violations ("embodiment spec: /sides/right/links: <what was expected>"), each with
/// ErrorContext path = the spec file and field = the offending key.
///
/// Relative paths in the spec (`model`, `mesh_search_path`) resolve against the spec's
/// folder, or against `model_dir` when it is given: one spec, kept apart from a
/// third-party model collection, serves wherever that collection lies (`--model-dir`).
Result<EmbodimentSpec> load_spec(const std::filesystem::path& path, const std::filesystem::path& model_dir = {});

/// As load_spec, from YAML text; relative paths resolve against `base_dir`, and
/// `display_path` names the source in messages.
Result<EmbodimentSpec> parse_spec(const std::string& yaml_text, const std::filesystem::path& base_dir,
                                  const std::string& display_path);

}  // namespace gala::embodiment
