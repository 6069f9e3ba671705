// Export of a frame's clouds to PLY and PCD through PCL, so they open in CloudCompare,
// MeshLab or Open3D. Points keep metres and the common frame; each point carries its
// part id as the label and a colour per part.
#pragma once

#include <optional>
#include <string>

#include "core/status.h"
#include "shard/reader.h"

namespace gala::io {

enum class CloudFormat { kPly, kPcd };

/// The format implied by a file name (".ply" or ".pcd"); invalid_argument otherwise.
Result<CloudFormat> cloud_format_for(const std::string& path);

struct ExportOptions {
  std::optional<Side> side;  ///< one side, or (unset) both valid sides
  bool binary = true;        ///< binary PLY/PCD (ASCII otherwise)
  /// Left-hand points are written with this offset along +y (m) when both sides are
  /// exported, so the two hands do not overlap in a viewer. 0 keeps them in place.
  double left_offset_y_m = 0.0;
};

/// Writes the valid clouds of `frame`: x, y, z (m), rgb by part, label = part id +
/// 256 × side. Errors: frame out of range, no valid cloud on the requested side(s),
/// the file cannot be written.
Status export_frame_clouds(const shard::EpisodeView& episode, int frame, const std::string& path,
                           const ExportOptions& options = {});

/// Number of points a PLY or PCD file holds, read back through PCL (for tests and tools).
Result<int64_t> count_cloud_points(const std::string& path);

}  // namespace gala::io
