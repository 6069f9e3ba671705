// Baseline for the FPS benchmark: pcl::FarthestPointSampling behind a PCL-free interface.
#pragma once

#include <cstdint>
#include <vector>

namespace gala::bench {

/// Loads `n` packed xyz points into a PCL cloud, kept between calls (opaque).
void* pcl_make_cloud(const float* xyz, int64_t n);
void pcl_free_cloud(void* cloud);
/// Runs pcl::FarthestPointSampling for `k` points; returns the kept indices.
std::vector<int> pcl_farthest_point_sampling(void* cloud, int k, unsigned seed);

}  // namespace gala::bench
