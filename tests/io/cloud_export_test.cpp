// PLY/PCD export through PCL: the file holds exactly the valid clouds' points, where
// the shard has them.
#include "temp_dir.h"
#include "io/cloud_export.h"

#include <gtest/gtest.h>

#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <filesystem>

#include "shard/synthetic.h"
#include "shard/writer.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;

TEST(CloudExportTest, PlyHoldsTheFramePointsAndLabels) {
  const fs::path dir = gala::test_support::scratch_dir("export");
  const shard::Episode e = shard::synthetic_hand_episode("h", {.num_frames = 6, .num_points = 128});
  {
    auto w = shard::ShardWriter::create((dir / "s.gshard").string());
    ASSERT_TRUE(w->add(e).is_ok());
    ASSERT_TRUE(w->finish().is_ok());
  }
  auto r = shard::ShardReader::open((dir / "s.gshard").string());
  ASSERT_TRUE(r.is_ok());
  auto v = r->episode(0);
  ASSERT_TRUE(v.is_ok());
  const std::string ply = (dir / "f.ply").string();
  ASSERT_TRUE(export_frame_clouds(*v, 0, ply, {.side = Side::kRight}).is_ok());
  pcl::PointCloud<pcl::PointXYZRGBL> cloud;
  ASSERT_EQ(pcl::io::loadPLYFile(ply, cloud), 0);
  ASSERT_EQ(cloud.size(), 128u);
  const float* p = e.points_at(0, Side::kRight).data();
  for (size_t i = 0; i < cloud.size(); ++i) {
    ASSERT_EQ(cloud[i].x, p[3 * i]);
    ASSERT_EQ(cloud[i].y, p[3 * i + 1]);
    ASSERT_EQ(cloud[i].z, p[3 * i + 2]);
    ASSERT_EQ(cloud[i].label, 256u + e.part_ids[(0 * 2 + 1) * 128 + i]);
  }
  // the left hand is missing in the middle third: exporting it there is an error
  const Status s = export_frame_clouds(*v, 3, ply, {.side = Side::kLeft});
  EXPECT_FALSE(s.is_ok());
  EXPECT_EQ(s.where().frame, 3);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace gala::io
