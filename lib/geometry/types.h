// Array types shared by the geometry code: point clouds are N×3 row-major float32, the
// layout of the shard format, so a frame's points map onto Eigen without copying.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace gala::geometry {

/// N×3 points, one (x, y, z) per row, metres unless a name says otherwise.
using Points3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Points3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using PointsMap = Eigen::Map<const Points3f>;
/// Triangle vertex indices, one triangle per row.
using Faces = Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

}  // namespace gala::geometry
