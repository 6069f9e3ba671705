// Kinematic models of end effectors: an immutable tree of links and joints with each
// link's surface mesh in its own frame, and a per-thread Workspace holding joint
// positions and link poses (Pinocchio Model/Data style). URDF and MJCF load into it.
#pragma once

#include <Eigen/Geometry>

#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/status.h"
#include "embodiment/spec.h"
#include "geometry/mesh.h"

namespace gala::embodiment {

enum class JointType { kFixed, kRevolute, kContinuous, kPrismatic };

/// One joint of the tree. Units: radians (revolute, continuous) or metres (prismatic).
struct JointInfo {
  std::string name;
  JointType type = JointType::kFixed;
  int parent_link = -1;
  int child_link = -1;
  /// Joint frame in the parent link frame at q = 0 (URDF <origin>); the child link frame
  /// is the joint frame moved by the joint: T_parent_child = T_parent_joint * motion(q).
  Eigen::Isometry3d T_parent_joint = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< unit axis in the joint frame
  bool limited = false;
  double lower = 0.0, upper = 0.0;
  int position = -1;  ///< index into the position vector q; -1 for fixed joints
  /// Mimic: q[position] = multiplier * q[mimic_of] + offset, where mimic_of is a
  /// position index (-1: independent). URDF <mimic>, MJCF joint equalities and spec
  /// couplings all land here.
  int mimic_of = -1;
  double multiplier = 1.0;
  double offset = 0.0;
};

/// One link (MJCF: body). `surface` is every visual (or collision) element merged, in
/// the link frame, metres; empty when the link has no geometry.
struct LinkInfo {
  std::string name;
  /// Joint whose child this is (-1 for the root); MJCF: the body's first hinge or slide
  /// joint, -1 for a body without one (parent_link() gives its parent either way).
  int parent_joint = -1;
  geometry::TriangleMesh surface;
  std::vector<std::string> sources;  ///< mesh files or primitive names, for messages
  bool closed = true;                ///< every part is a closed surface (primitives, or files that CGAL found closed)
};

/// Mutable per-thread state: joint positions as last used and the pose of every link.
class Workspace {
 public:
  virtual ~Workspace() = default;
  std::vector<double> q;                        ///< positions after mimic rules
  std::vector<Eigen::Isometry3d> T_model_link;  ///< maps link frame to model base frame
};

struct LoadInputs;  // model_builder.h

struct ModelOptions {
  GeometrySource geometry = GeometrySource::kVisual;
  std::vector<std::filesystem::path> mesh_search_path;  ///< for package:// and relative URIs
  bool repair_meshes = true;                            ///< CGAL check/repair at load
  /// When set, receives the mesh files read and the paths tried before them (start-up cache).
  LoadInputs* inputs = nullptr;
  /// When set, only these links get surfaces: the geometry of every other link is not
  /// resolved, read or repaired (a missing mesh there is harmless) and its surface stays
  /// empty; its joints and frames are loaded as usual. MJCF: the other bodies' geoms
  /// are made placeholder spheres and unused mesh assets dropped before MuJoCo compiles.
  std::optional<std::vector<std::string>> surface_links;
};

/// Kinematic model, immutable once loaded (loaders return it non-const so that an
/// Embodiment can add its spec couplings first). Thread-safe for concurrent forward()
/// calls on distinct workspaces made by make_workspace() of the same model.
class KinematicModel {
 public:
  virtual ~KinematicModel() = default;

  ModelFormat format() const { return format_; }
  const std::filesystem::path& source_path() const { return source_path_; }
  int num_links() const { return int(links_.size()); }
  const LinkInfo& link(int i) const { return links_[i]; }
  const std::vector<LinkInfo>& links() const { return links_; }
  const std::vector<JointInfo>& joints() const { return joints_; }
  /// Number of joint positions (every non-fixed joint, mimic joints included).
  int num_positions() const { return int(position_joint_.size()); }
  /// The joint behind position i.
  const JointInfo& position_joint(int i) const { return joints_[position_joint_[i]]; }
  /// Link index by name, or -1.
  int find_link(std::string_view name) const;
  /// Position index of a non-fixed joint by name, or -1 (also -1 for fixed joints).
  int find_position(std::string_view joint_name) const;
  /// Joint index by name (any type), or -1.
  int find_joint(std::string_view joint_name) const;
  /// The link `link` hangs from: its parent joint's parent link (URDF); MJCF: the parent
  /// body, also for a body welded to it (no joint) or carrying several joints. -1 for the
  /// root link and, in MJCF, for every body on the world.
  virtual int parent_link(int link) const;
  /// Positions at rest: 0 clamped into each joint's limits.
  std::vector<double> neutral() const;

  /// Adds a coupling q[joint] = multiplier * q[follows] + offset (spec `couplings`).
  /// Errors: unknown or fixed joints, or a coupling cycle.
  Status add_coupling(const std::string& joint, const std::string& follows, double multiplier, double offset);

  virtual std::unique_ptr<Workspace> make_workspace() const;
  /// Forward kinematics for positions `q` (num_positions values; mimic entries are
  /// ignored and recomputed): fills ws.q and ws.T_model_link. No allocation once ws
  /// has been used.
  virtual void forward(std::span<const double> q, Workspace& ws) const;

 protected:
  friend struct ModelBuilder;

  ModelFormat format_ = ModelFormat::kUrdf;
  std::filesystem::path source_path_;
  std::vector<LinkInfo> links_;    // topological order: parents before children, root first
  std::vector<JointInfo> joints_;  // URDF: joints_[k] has child link links_[k + 1] (MJCF overrides forward)
  std::vector<int> position_joint_;
  std::vector<int> mimic_order_;  // positions with a mimic rule, sources first

  /// One joint of forward() with what does not depend on q multiplied out (finalize()):
  /// T_model_child = T_model_parent * (T_parent_joint * motion(q)). With R0, t0 the joint
  /// frame's rotation and origin and K = [axis]x, a revolute joint's rotation is
  /// R0 * Rodrigues(axis, v) = R0 + sin v * R0 K + (1 - cos v) * R0 K² (`R0K`, `R0K2`); a
  /// prismatic joint's origin moves by v * R0 axis (`R0a`).
  struct FkStep {
    Eigen::Matrix3d R0, R0K, R0K2;
    Eigen::Vector3d t0, R0a;
    int parent_link = 0, child_link = 0, position = -1;
    JointType type = JointType::kFixed;
  };
  std::vector<FkStep> fk_steps_;  // joints_ in forward()'s order (URDF forward only)

  /// Orders mimic rules (sources first); errors on a cycle. Loaders call it last.
  Status finalize();
  void apply_mimic(std::vector<double>& q) const;
};

/// Loads a URDF: revolute, continuous, prismatic and fixed joints, mimic tags, every
/// visual or collision element with its origin, meshes (STL/OBJ/DAE/PLY via assimp,
/// scaled) and box/cylinder/sphere primitives. Errors: not_found (file or a mesh: the
/// message lists the URI and the paths tried), invalid_argument for a malformed URDF
/// (with urdfdom's message) or unsupported joint types (floating, planar).
Result<std::shared_ptr<KinematicModel>> load_urdf(const std::filesystem::path& path, const ModelOptions& options = {});
/// As load_urdf from text; `base_dir` resolves relative mesh URIs.
Result<std::shared_ptr<KinematicModel>> parse_urdf(const std::string& xml, const std::filesystem::path& base_dir,
                                                   const std::string& display_path, const ModelOptions& options = {});

/// Loads an MJCF through MuJoCo: links are bodies, hinge and slide joints are positions
/// (a body may carry several, each a JointInfo with that body as child link, or none),
/// ball and free joints are held at the model's pose (qpos0: no JointInfo, no position;
/// an Embodiment refuses a spec whose cloud or kinematic wrist pose they move), geoms give
/// the surfaces (mesh geoms from the compiled model's mesh arrays; box, sphere, cylinder,
/// capsule and ellipsoid tessellated), linear joint equalities become mimic rules.
/// forward() sets qpos by joint and runs mj_kinematics in a per-workspace mjData. Errors:
/// not_found, invalid_argument with MuJoCo's message.
Result<std::shared_ptr<KinematicModel>> load_mjcf(const std::filesystem::path& path, const ModelOptions& options = {});

/// load_urdf or load_mjcf by `format`.
Result<std::shared_ptr<KinematicModel>> load_model(const std::filesystem::path& path, ModelFormat format,
                                                   const ModelOptions& options = {});

}  // namespace gala::embodiment
