// pcl::FarthestPointSampling wrapper; no gala or SIMD-tuned code in this file.
#include "pcl_fps.h"

#include <pcl/filters/farthest_point_sampling.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace gala::bench {

void* pcl_make_cloud(const float* xyz, int64_t n) {
  auto* cloud = new pcl::PointCloud<pcl::PointXYZ>::Ptr(new pcl::PointCloud<pcl::PointXYZ>);
  (*cloud)->resize(size_t(n));
  for (int64_t i = 0; i < n; ++i) (**cloud)[size_t(i)] = pcl::PointXYZ(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  return cloud;
}

void pcl_free_cloud(void* cloud) { delete static_cast<pcl::PointCloud<pcl::PointXYZ>::Ptr*>(cloud); }

std::vector<int> pcl_farthest_point_sampling(void* cloud, int k, unsigned seed) {
  pcl::FarthestPointSampling<pcl::PointXYZ> fps;
  fps.setInputCloud(*static_cast<pcl::PointCloud<pcl::PointXYZ>::Ptr*>(cloud));
  fps.setSample(size_t(k));
  fps.setSeed(seed);
  pcl::Indices indices;
  fps.filter(indices);
  return {indices.begin(), indices.end()};
}

}  // namespace gala::bench
