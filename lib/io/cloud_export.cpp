// PCL-backed PLY/PCD writers for frame clouds. This file includes PCL: never build it
// with -march flags (see the build notes on Eigen alignment across the PCL boundary).
#include "io/cloud_export.h"

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <filesystem>

namespace gala::io {

Result<CloudFormat> cloud_format_for(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".ply") return CloudFormat::kPly;
  if (ext == ".pcd") return CloudFormat::kPcd;
  return invalid_argument("cannot tell the cloud format from '" + ext + "' (use .ply or .pcd)", {.path = path});
}

namespace {
// a qualitative palette, one colour per part id (cycled)
constexpr uint8_t kPalette[][3] = {{31, 119, 180}, {255, 127, 14},  {44, 160, 44},   {214, 39, 40},  {148, 103, 189},
                                   {140, 86, 75},  {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}};
}  // namespace

Status export_frame_clouds(const shard::EpisodeView& e, int frame, const std::string& path, const ExportOptions& o) {
  GALA_ASSIGN_OR_RETURN(CloudFormat format, cloud_format_for(path));
  const ErrorContext where{.path = path, .episode = e.id(), .frame = frame};
  if (frame < 0 || frame >= e.num_frames())
    return invalid_argument("frame out of range (episode has " + std::to_string(e.num_frames()) + " frames)", where);
  pcl::PointCloud<pcl::PointXYZRGBL> cloud;
  for (const Side side : kSides) {
    if (o.side && side != *o.side) continue;
    if (!e.valid(frame, side)) continue;
    const auto pts = e.points(frame, side);
    const auto ids = e.part_ids(frame, side);
    const float dy = (side == Side::kLeft && !o.side) ? float(o.left_offset_y_m) : 0.f;
    for (int i = 0; i < e.num_points(); ++i) {
      pcl::PointXYZRGBL p;
      p.x = pts[3 * size_t(i)];
      p.y = pts[3 * size_t(i) + 1] + dy;
      p.z = pts[3 * size_t(i) + 2];
      const auto& c = kPalette[ids[size_t(i)] % (sizeof kPalette / sizeof kPalette[0])];
      p.r = c[0];
      p.g = c[1];
      p.b = c[2];
      p.label = uint32_t(ids[size_t(i)]) + 256u * uint32_t(side);
      cloud.push_back(p);
    }
  }
  if (cloud.empty()) return invalid_argument("no valid cloud to export on the requested side", where);
  int rc;
  if (format == CloudFormat::kPly) {
    pcl::PLYWriter w;
    rc = w.write(path, cloud, o.binary);
  } else {
    pcl::PCDWriter w;
    rc = o.binary ? w.writeBinary(path, cloud) : w.writeASCII(path, cloud);
  }
  if (rc != 0) return io_error("PCL could not write the cloud", where);
  return Status::ok();
}

Result<int64_t> count_cloud_points(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(CloudFormat format, cloud_format_for(path));
  pcl::PointCloud<pcl::PointXYZ> cloud;
  const int rc = format == CloudFormat::kPly ? pcl::io::loadPLYFile(path, cloud) : pcl::io::loadPCDFile(path, cloud);
  if (rc != 0) return io_error("PCL could not read the cloud", {.path = path});
  return int64_t(cloud.size());
}

}  // namespace gala::io
