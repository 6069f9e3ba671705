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

class Embodiment {
 public:
  /// Per-thread state: kinematic workspace and cloud scratch.
  struct FrameWorkspace {
    std::unique_ptr<Workspace> kinematics;
    EndEffectorCloud::Scratch scratch;
  };

  /// Loads `path` (embodiment.yaml or its folder): spec, model, couplings, clouds.
  /// Every name in the spec is checked against the model; errors name the spec file and
  /// the key (e.g. field "/joint_map/2/joint": unknown joint 'x'), or the model file.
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

 private:
  EmbodimentSpec spec_;
  std::shared_ptr<const KinematicModel> model_;
  std::shared_ptr<const EndEffectorCloud> clouds_[2];
  int num_points_ = 1024;
  std::vector<int> gripper_position_;
};

}  // namespace gala::embodiment
