// Internal to lib/embodiment: write access to a KinematicModel for the loaders.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/log.h"
#include "embodiment/kinematics.h"

namespace gala::embodiment {

struct ModelBuilder {
  KinematicModel& m;
  ModelFormat& format() { return m.format_; }
  std::filesystem::path& source_path() { return m.source_path_; }
  std::vector<LinkInfo>& links() { return m.links_; }
  std::vector<JointInfo>& joints() { return m.joints_; }
  std::vector<int>& position_joint() { return m.position_joint_; }
  Status finalize() { return m.finalize(); }
};

/// A mesh from a file after the load-time check (and repair, when asked).
struct CheckedMesh {
  geometry::TriangleMesh mesh;
  bool closed = false;
};

/// Checks and repairs a mesh once (CGAL); warnings name the link that first uses it and
/// the file (collected by the MeshWarnings of the load when one is open, else logged one
/// by one). Without `repair` the mesh is kept as is and counted as not closed.
CheckedMesh check_mesh(geometry::TriangleMesh mesh, const std::string& link, const std::string& source, bool repair);

/// Appends `part` (already in the link frame) to a link's surface.
void add_link_surface(LinkInfo& link, const geometry::TriangleMesh& part, const std::string& source, bool closed);

/// A message of a model load (mesh repairs, MJCF notes): logged now and, while a
/// LoadMessages of this thread is alive, kept so that the start-up cache can repeat it
/// when the model comes from the cache.
struct LoadMessage {
  log::Level level = log::Level::kWarning;
  std::string text;
};
void load_message(log::Level level, std::string text);
class LoadMessages {
 public:
  LoadMessages();
  ~LoadMessages();
  LoadMessages(const LoadMessages&) = delete;
  LoadMessages& operator=(const LoadMessages&) = delete;
  const std::vector<LoadMessage>& messages() const { return messages_; }

 private:
  std::vector<LoadMessage> messages_;
  std::vector<LoadMessage>* previous_;
};

/// The mesh warnings of one model load, summarised: while the outermost MeshWarnings of
/// a thread is open, check_mesh() hands its warnings to it (each is a debug message); when
/// it closes it logs one warning (a load message) for the model:
/// "<model>: N mesh warnings in M links, first: <the first warning>". Nested ones (a
/// load_model around a parse_urdf) leave the summary to the outermost.
class MeshWarnings {
 public:
  explicit MeshWarnings(std::string model);
  ~MeshWarnings();
  MeshWarnings(const MeshWarnings&) = delete;
  MeshWarnings& operator=(const MeshWarnings&) = delete;
  /// Adds a warning about `link` (used by check_mesh); returns false when no MeshWarnings is open.
  static bool add(const std::string& link, std::string text);

 private:
  std::string model_;
  bool outermost_ = false;
  std::vector<std::string> links_;  // distinct links with warnings, in order
  std::string first_;
  int count_ = 0;
};

/// Files a load read (beyond the model file) and paths it tried that did not exist, for
/// the start-up cache's check that an entry is still current.
struct LoadInputs {
  std::vector<std::filesystem::path> read;
  std::vector<std::filesystem::path> absent;
  bool complete = true;  ///< false: the loader could not tell every file (the load is not cached)
};

/// The files an MJCF model may read: every `file` attribute of the model and of the
/// files it includes, resolved against the model's folder, its meshdir/assetdir and the
/// including file's folder (all candidates: the existing ones in `read`, the others in
/// `absent`). Errors: a `file` attribute for which no candidate exists.
Status mjcf_inputs(const std::filesystem::path& model_path, LoadInputs* inputs);

/// An MJCF model's compiled MuJoCo model as MJB bytes; empty for other models.
std::string mjcf_binary(const KinematicModel& model);
/// An MJCF ball or free joint: no position, held at the model's pose (qpos0).
struct HeldJoint {
  std::string name;
  std::string type;  ///< "ball" or "free"
  int link = -1;     ///< the body it moves (relative to its parent body)
};
/// The held joints of an MJCF model, in MuJoCo's order; none for other models.
std::vector<HeldJoint> mjcf_held_joints(const KinematicModel& model);

/// A model of MJCF kind running on the MJB `bytes` (links and joints still empty: the
/// caller fills them through ModelBuilder and finalizes). Errors: MuJoCo rejects the bytes.
Result<std::shared_ptr<KinematicModel>> mjcf_from_binary(std::string_view bytes);

}  // namespace gala::embodiment
