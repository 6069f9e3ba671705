// An embodiment = spec + kinematic model + one cloud per side: the object converters
// use to turn a row of logged joint values into end-effector clouds in the common frame.
#pragma once

#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/status.h"
#include "embodiment/cloud.h"
#include "embodiment/kinematics.h"
#include "embodiment/spec.h"

namespace gala::embodiment {

struct LoadOptions {
  CloudOptions cloud;         ///< sampling mode, culling
  int points = 0;             ///< > 0 overrides the spec's `points`
  bool repair_meshes = true;  ///< CGAL check/repair of mesh files at load
  /// Read and write the start-up cache (docs/embodiments.md, "Start-up cache"): a spec
  /// loaded before with the same files and options comes from its cache entry, with the
  /// same clouds bit for bit. GALA_CACHE_DIR=off turns it off for every load.
  bool cache = true;
  /// Load the surfaces of every model link (e.g. to show a whole model). Off by default:
  /// only the links of the sides' `links` get surfaces; the other links are loaded only as
  /// far as kinematics needs (no mesh read or repaired, a missing mesh is harmless).
  bool all_link_geometry = false;
  /// Folder against which the spec's relative `model` and `mesh_search_path` resolve
  /// (load() only; empty: the spec's own folder). See load_spec.
  std::filesystem::path model_dir;
};

/// A joint position outside its limits.
struct LimitViolation {
  std::string joint;
  double value = 0, lower = 0, upper = 0;  ///< radians or metres
};

/// Log sources (column names) bound to joint positions; made by Embodiment::bind.
class JointBinding {
 public:
  /// Positions (KinematicModel::num_positions values) from one row of source values,
  /// given in the order of the names passed to bind(): q = neutral, then
  /// q[joint] = scale · value + offset per joint_map entry (mimic/couplings follow in
  /// forward()). `q` must have num_positions entries.
  void apply(std::span<const double> values, std::span<double> q) const;
  /// Sources that were bound, as column indices into the names given to bind().
  const std::vector<int>& columns() const { return column_; }

 private:
  friend class Embodiment;
  std::vector<double> neutral_;
  std::vector<int> column_;    // per entry
  std::vector<int> position_;  // per entry
  std::vector<double> scale_, offset_;
};

/// Log columns bound to one side's wrist pose (spec `wrist_pose` with `from: columns`);
/// made by Embodiment::bind_wrist_pose.
class WristPoseBinding {
 public:
  /// T_ref_wrist, the pose of the side's common frame in the reference frame (metres), from
  /// one row of values in the order of the names given to bind_wrist_pose(): the logged
  /// pose T_ref_X (position scaled to metres, rotation decoded as declared) composed with
  /// T_X_common (X = flange: T_flange_root · T_root_common; root_link: T_root_common;
  /// common: identity). Errors: invalid_argument with field = the column for a value that
  /// is not finite, a quaternion whose norm differs from 1 by more than the tolerance, a
  /// 3×3 (or 3×4/4×4) matrix that is not a rotation within it (max |RᵀR − I|, det > 0; a
  /// 4×4's last row must be 0 0 0 1), a 6D rotation whose two vectors are zero or parallel.
  Result<Eigen::Isometry3d> T_ref_wrist(std::span<const double> values) const;
  /// Every bound column, as indices into the names given to bind_wrist_pose().
  const std::vector<int>& columns() const { return columns_; }
  /// The bound columns that hold lengths (position or translation), in the log's unit.
  const std::vector<int>& length_columns() const { return length_columns_; }
  /// Metres per logged length unit.
  double length_scale() const { return spec_.position_scale; }
  const WristPoseSpec& spec() const { return spec_; }

 private:
  friend class Embodiment;
  WristPoseSpec spec_;
  std::vector<std::string> names_;  // per bound column, for messages
  std::vector<int> columns_;        // position (3) + rotation (3–9), or matrix (12/16)
  std::vector<int> length_columns_;
  Eigen::Isometry3d T_x_common_ = Eigen::Isometry3d::Identity();
};

class Embodiment {
 public:
  /// Per-thread state: kinematic workspace and cloud scratch.
  struct FrameWorkspace {
    std::unique_ptr<Workspace> kinematics;
    EndEffectorCloud::Scratch scratch;
  };

  /// Loads `path` (embodiment.yaml or its folder): spec, model, couplings, clouds.
  /// Every name in the spec is checked against the model; errors name the spec file and
  /// the key (e.g. field "/joint_map/2/joint": unknown joint 'x'), or the model file; a
  /// ball or free joint (MJCF, held at the model's pose) that moves a cloud link relative
  /// to its root link, or the root link relative to a kinematic wrist pose's base, is an
  /// error naming the joint, with field the link's key (or /sides/<side>/wrist_pose).
  static Result<std::shared_ptr<const Embodiment>> load(const std::filesystem::path& path,
                                                        const LoadOptions& options = {});
  /// As load() from an already parsed spec.
  static Result<std::shared_ptr<const Embodiment>> from_spec(EmbodimentSpec spec, const LoadOptions& options = {});

  const std::string& name() const { return spec_.name; }
  const EmbodimentSpec& spec() const { return spec_; }
  const KinematicModel& model() const { return *model_; }
  bool has_side(Side s) const { return bool(clouds_[size_t(index_of(s))]); }
  /// The cloud of a side; has_side(s) must hold.
  const EndEffectorCloud& cloud(Side s) const { return *clouds_[size_t(index_of(s))]; }
  int num_points() const { return num_points_; }

  /// Binds log column names to joints through joint_sources(). Errors: not_found listing
  /// the sources the log lacks. Columns not in the map are ignored.
  Result<JointBinding> bind(const std::vector<std::string>& source_names) const;
  /// The log columns and the joints they set, in binding order: the spec's joint_map when
  /// it has one; else the `gripper` block's joints from its scalar (q = open + s·(closed −
  /// open): scale closed − open, offset open, the bits apply_gripper gives) and every
  /// other independent movable joint from a column with its own name.
  std::vector<JointSource> joint_sources() const;
  /// Whether `entry` (of joint_sources()) reads the gripper scalar rather than a joint.
  bool reads_gripper_scalar(const JointSource& entry) const;
  /// The distinct sources of joint_sources(), in order: the columns bind() needs.
  std::vector<std::string> required_sources() const;
  /// Sets the gripper joints from s (0 open … 1 closed; not clamped): q = open + s·(closed − open).
  /// Errors: invalid_argument when the spec has no `gripper`.
  Status apply_gripper(double s, std::span<double> q) const;
  /// Joint positions at rest (0 clamped into limits, mimic applied).
  std::vector<double> neutral() const { return model_->neutral(); }

  /// Independent joints of `q` outside [lower − tolerance, upper + tolerance], and any
  /// independent joint whose value is NaN or infinite.
  std::vector<LimitViolation> limit_violations(std::span<const double> q, double tolerance = 1e-9) const;
  /// ok, or invalid_argument naming the first violations ("joint 'x' = 2.1 outside [0, 1.92]").
  Status check_limits(std::span<const double> q, double tolerance = 1e-9) const;
  /// Clamps independent joints into their limits (NaN → 0 clamped into the limits,
  /// ±inf on an unlimited joint → 0); returns how many were changed.
  int clamp_to_limits(std::span<double> q) const;

  std::unique_ptr<FrameWorkspace> make_workspace() const;
  /// Forward kinematics for `q` in `ws` (shared by both sides of one frame).
  void forward(std::span<const double> q, FrameWorkspace& ws) const;
  /// The cloud of `side` for the pose last computed by forward(): num_points() × 3
  /// floats (metres, that side's common frame) into `xyz`, part ids into `parts` (may
  /// be empty). Errors: invalid_argument when the embodiment has no such side or a span
  /// does not hold num_points() points.
  Status cloud_points(Side side, FrameWorkspace& ws, std::span<float> xyz, std::span<uint8_t> parts) const;
  /// forward() then cloud_points().
  Status compute_cloud(std::span<const double> q, Side side, FrameWorkspace& ws, std::span<float> xyz,
                       std::span<uint8_t> parts) const;

  /// Pose of `link` in the common frame of `side` for the pose last computed.
  Eigen::Isometry3d T_common_link(Side side, const FrameWorkspace& ws, int link) const;
  /// T_flange_common = T_flange_root · T_root_common: with a flange pose T_base_flange
  /// (DROID cartesian_position) the wrist pose is T_base_flange · T_flange_common.
  Eigen::Isometry3d T_flange_common(Side side) const;

  /// The wrist-pose rule of `side` (spec `sides/<side>/wrist_pose`); nullptr when it has
  /// none (joint logs then store the identity).
  const WristPoseSpec* wrist_pose(Side side) const;
  /// The wrist pose by forward kinematics, T_base_wrist: the common frame of `side` in the
  /// frame of its wrist pose's `base_link` (the model's root link without one), for the
  /// pose last computed by forward(); metres. T_base_common = T_model_base⁻¹ ·
  /// T_model_root · T_root_common.
  Eigen::Isometry3d T_base_common(Side side, const FrameWorkspace& ws) const;
  /// Model link index of the wrist pose's base frame of `side` (0 without a rule).
  int wrist_base_link(Side side) const { return base_link_[size_t(index_of(side))]; }
  /// Binds the log columns of a side's column wrist pose. Errors: invalid_argument when
  /// the side has no `wrist_pose` with `from: columns`; not_found naming the first column
  /// the log lacks and its spec key (field = the column).
  Result<WristPoseBinding> bind_wrist_pose(Side side, const std::vector<std::string>& names) const;
  /// Whether joint position `p` moves a cloud link relative to its side's root link, or
  /// the root link relative to a `from: kinematics` wrist pose's base (or is the source
  /// of a mimic rule or coupling of such a joint). Without a `joint_map`, joint_sources()
  /// lists only these joints, so a whole-robot model does not need its legs in the log.
  /// MJCF: every hinge or slide joint of a body on the way moves it; a welded body (no
  /// joint) moves with its parent; a floating base (free joint) is on neither way.
  bool position_needed(int p) const { return needed_position_[size_t(p)]; }

 private:
  EmbodimentSpec spec_;
  std::shared_ptr<const KinematicModel> model_;
  std::shared_ptr<const EndEffectorCloud> clouds_[2];
  int num_points_ = 1024;
  std::vector<int> gripper_position_;
  std::vector<char> needed_position_;  // per position
  int base_link_[2] = {0, 0};           // per side: the wrist pose's base link
};

}  // namespace gala::embodiment
