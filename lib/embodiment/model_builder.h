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

/// Appends `part` (already in the link frame) to a link's surface, checked and repaired
/// when it came from a file; warnings name the link and the file.
Status add_link_surface(LinkInfo& link, geometry::TriangleMesh part, const std::string& source, bool from_file,
                        bool repair);

}  // namespace gala::embodiment
