// The point-cloud array layout: row-major xyz float32, mappable over shard bytes.
#include "geometry/types.h"

#include <gtest/gtest.h>

#include <vector>

namespace gala::geometry {
namespace {

TEST(TypesTest, PointsMapViewsPackedXyzWithoutCopy) {
  const std::vector<float> packed = {1, 2, 3, 4, 5, 6};
  const PointsMap map(packed.data(), 2, 3);
  EXPECT_EQ(map.data(), packed.data());
  EXPECT_EQ(map(0, 2), 3.0f);
  EXPECT_EQ(map(1, 0), 4.0f);
  EXPECT_EQ(map.row(1).z(), 6.0f);
}

TEST(TypesTest, Points3fIsRowMajor) {
  Points3f p(2, 3);
  p << 1, 2, 3, 4, 5, 6;
  EXPECT_TRUE(Points3f::IsRowMajor);
  EXPECT_EQ(p.data()[3], 4.0f);  // second point starts at element 3
  EXPECT_EQ(sizeof(Points3f::Scalar), 4u);
}

}  // namespace
}  // namespace gala::geometry
