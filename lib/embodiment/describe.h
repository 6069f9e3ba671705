// What an embodiment is, read back from its loaded spec and model (gala-embodiment): the
// link tree, joints with limits, mimic and coupling rules, the gripper block, each side's
// common frame and cloud, reference poses, and the axes rule of docs/frames.md checked on
// the clouds themselves.
#pragma once

#include <Eigen/Geometry>

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.h"
#include "embodiment/embodiment.h"

namespace gala::embodiment {

/// "fixed", "revolute", "continuous", "prismatic".
const char* to_string(JointType type);
/// Unit of a joint's position: "rad" (revolute, continuous), "m" (prismatic), "" (fixed).
const char* joint_unit(JointType type);

/// One joint as the model has it, with its mimic rule if any.
struct JointDescription {
  std::string name;
  JointType type = JointType::kFixed;
  std::string parent, child;                         ///< link names
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< unit axis in the joint frame (movable joints)
  bool limited = false;
  double lower = 0, upper = 0;  ///< radians or metres (joint_unit); meaningful when limited
  bool mimic = false;           ///< position follows another joint
  std::string follows;          ///< mimic: the joint it follows
  double multiplier = 1, offset = 0;  ///< mimic: q = multiplier · q[follows] + offset
  /// mimic: where the rule comes from: "spec" (the spec's `couplings`) or "model" (URDF
  /// <mimic>, MJCF joint equality).
  std::string rule_source;
};

/// One part of a side's cloud: part id = index in the side's `links`.
struct PartDescription {
  int part = 0;
  std::string link;
  int points = 0;    ///< points of the sample-once cloud on this link
  bool tip = false;  ///< listed in the side's tip_links
};

struct SideDescription {
  Side side = Side::kRight;
  std::string root_link;
  Eigen::Isometry3d T_root_common = Eigen::Isometry3d::Identity();  ///< common → root link, metres
  Eigen::Isometry3d T_flange_root = Eigen::Isometry3d::Identity();  ///< root link → arm flange, metres
  std::vector<PartDescription> parts;
  /// Axis-aligned extent of the cloud at the zero pose, common frame, metres.
  Eigen::Vector3d extent_min = Eigen::Vector3d::Zero(), extent_max = Eigen::Vector3d::Zero();
};

struct EmbodimentDescription {
  std::string name, kind, description;
  std::string spec_path, model_path, model_format, geometry;
  int points = 0;
  uint64_t seed = 0;
  std::vector<std::string> links;  ///< model links, parents before children
  /// Parent link of every link (-1: a root; MJCF: every body on the world), by index into
  /// `links`, and the joint that attaches it (-1: none, an MJCF body welded to its parent
  /// or held by a ball or free joint; MJCF: the body's first one when it has several).
  std::vector<int> link_parent, link_joint;
  std::vector<JointDescription> joints;
  std::optional<GripperSpec> gripper;
  std::vector<JointSource> joint_map;  ///< the spec's joint_map (empty: columns named after joints)
  std::vector<SideDescription> sides;  ///< left first
};

/// Reads everything gala-embodiment prints from a loaded embodiment; the extents come
/// from the clouds at the zero pose (Embodiment::neutral()).
EmbodimentDescription describe(const Embodiment& embodiment);
/// The description as JSON (docs/tools/gala-embodiment.md lists the keys; poses as
/// row-major 4×4 arrays, metres).
nlohmann::json to_json(const EmbodimentDescription& description);
/// The description as the tool's plain-text printout.
std::string format_description(const EmbodimentDescription& description);

/// The poses gala-embodiment renders and checks.
enum class ReferencePose {
  kZero,   ///< Embodiment::neutral(): 0 clamped into each joint's limits
  kMid,    ///< every limited independent joint at the middle of its limits (unlimited: 0)
  kLimit,  ///< every limited independent joint at the limit farther from 0 (the upper one on a tie)
};
const char* to_string(ReferencePose pose);
/// Joint positions (num_positions) of a reference pose; with a `gripper` block its joints
/// are set from the scalar instead: mid s = 0.5, limit s = 1 (closed); zero stays neutral.
std::vector<double> reference_pose(const Embodiment& embodiment, ReferencePose pose);

/// The pose the axes check closes a hand with: every limited independent joint whose range
/// lies on one side of 0, or whose far limit is at least twice as far from 0 as the near
/// one (a flexion joint), at its far limit; the others (abduction, e.g. ±0.47 rad) at
/// neutral; with a `gripper` block its joints at s = 1 (closed).
std::vector<double> closing_pose(const Embodiment& embodiment);

/// The cloud of `side` at positions q: N×3 (metres, common frame) and part ids.
struct PosedCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<uint8_t> parts;
};
/// Errors: invalid_argument when the embodiment has no such side.
Result<PosedCloud> posed_cloud(const Embodiment& embodiment, Side side, const std::vector<double>& q);

/// Thresholds of the axes check, degrees.
struct AxesCheckOptions {
  double max_x_angle_deg = 30;  ///< +x vs the direction root → tip centroid
  double max_z_angle_deg = 45;  ///< hands: +z vs the tips' closing motion (across x)
  double max_plane_angle_deg = 15;  ///< grippers: the pads' closing motion vs the x–y plane
};

/// One rule of the axes check.
struct AxisFinding {
  std::string axis;       ///< "+x", "+y" or "+z"
  bool checked = true;    ///< false: the rule could not be applied (message says why); not a failure
  bool ok = true;
  double angle_deg = 0;   ///< the measured angle the rule compares with its threshold
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();  ///< the measured direction, common frame (unit)
  std::string message;    ///< e.g. "+x points from the root link toward the tip centroid: angle 3.2° ok"
};

struct AxesReport {
  Side side = Side::kRight;
  std::vector<AxisFinding> findings;
  /// The frame the measurements point to, written as the spec's `frame` keys want it
  /// (root-link coordinates, unit, orthogonal): x_axis toward the tips, z_axis from the
  /// closing motion (grippers: normal to the pads' closing plane, on the side of the
  /// current +z). Set when both were measured; snapped to the nearest root-link axes when
  /// both lie within 10° of distinct ones (suggestion_snapped).
  bool has_suggestion = false;
  bool suggestion_snapped = false;
  Eigen::Vector3d suggested_x_axis = Eigen::Vector3d::UnitX(), suggested_z_axis = Eigen::Vector3d::UnitZ();
  bool ok() const;
  /// The first failed finding, or null.
  const AxisFinding* first_failure() const;
};

/// The axes rule of docs/frames.md measured on the clouds of `side`:
/// - the thumb (hands): the one tip link whose name contains "thumb", else, with 4 tip
///   links or more, the tip farthest from the others' centroid when it is at least 1.5×
///   as far as the next; the other tips are the finger tips;
/// - +x: the direction from the common origin to the centroid of the finger tips' points
///   (grippers: every tip link; without tip_links: every part but the root link's) at the
///   zero pose must lie within max_x_angle_deg of +x;
/// - +z, hands: closing the hand (zero → closing_pose) moves the finger tips; each tip's
///   motion across the measured +x direction (root → finger tips) votes, and the direction most agree on (within
///   max_z_angle_deg of each other) must lie within max_z_angle_deg of +z (curled fingers
///   move out of the palm);
/// - +z, grippers (kind gripper): every tip link's motion from open to closed (gripper
///   s = 0 → 1; without a gripper block zero → closing_pose) must lie within
///   max_plane_angle_deg of the x–y plane (the fingers close along ±y, +z is normal to
///   the finger plane);
/// - +y, hands with a thumb: a right thumb tip lies on −y of the finger tips' centroid,
///   a left one on +y.
/// Errors: invalid_argument when the side is missing; a side whose poses do not move
/// its tips gets a finding that is not checked.
Result<AxesReport> check_axes(const Embodiment& embodiment, Side side, const AxesCheckOptions& options = {});
nlohmann::json to_json(const AxesReport& report);
/// The report as the tool prints it: one line per finding and the suggested frame.
std::string format_axes_report(const AxesReport& report);

}  // namespace gala::embodiment
