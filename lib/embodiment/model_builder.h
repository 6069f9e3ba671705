// Internal to lib/embodiment: write access to a KinematicModel for the loaders.
#pragma once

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
/// the file. Without `repair` the mesh is kept as is and counted as not closed.
CheckedMesh check_mesh(geometry::TriangleMesh mesh, const std::string& link, const std::string& source, bool repair);

/// Appends `part` (already in the link frame) to a link's surface.
void add_link_surface(LinkInfo& link, const geometry::TriangleMesh& part, const std::string& source, bool closed);

}  // namespace gala::embodiment
