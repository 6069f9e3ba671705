// Pair normalisation (unit ball, shared transform, masks, centres, errors) and the
// pair augmentation's effect on the start–goal Chamfer distance.
#include "geometry/normalize.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "geometry/chamfer.h"

namespace gala::geometry {
namespace {

Rng test_rng(uint64_t seed) { return Rng(seed, "normalize-test", -1, -1, Purpose::kSynthetic); }

Points3f random_cloud(Rng& rng, int n, const Eigen::Vector3f& centre, float extent) {
  Points3f p(n, 3);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) p(i, k) = centre[k] + float(rng.uniform(-extent, extent));
  }
  return p;
}

Points3f mapped(const Sim3& s, Points3f p) {
  s.apply(&p);
  return p;
}

double max_radius(const Points3f& p, const std::vector<uint8_t>& mask) {
  double r = 0;
  for (int i = 0; i < p.rows(); ++i) {
    if (mask.empty() || mask[size_t(i)]) r = std::max(r, double(p.row(i).cast<double>().norm()));
  }
  return r;
}

TEST(PairNormalizationTest, ValidPointsLandInTheUnitBall) {
  Rng rng = test_rng(1);
  for (PairCentre centre : {PairCentre::kCentroid, PairCentre::kBoundingBox}) {
    const Points3f start = random_cloud(rng, 1024, {0.4f, -0.1f, 0.9f}, 0.08f);
    const Points3f goal = random_cloud(rng, 1024, {0.5f, 0.0f, 0.8f}, 0.08f);
    const Sim3 n = value_or_throw(pair_normalization(start, {}, goal, {}, {.centre = centre}));
    const double r_start = max_radius(mapped(n, start), {}), r_goal = max_radius(mapped(n, goal), {});
    EXPECT_LE(std::max(r_start, r_goal), 1.0 + 1e-6);
    EXPECT_NEAR(std::max(r_start, r_goal), 1.0, 1e-6);
    EXPECT_EQ(n.rotation, Eigen::Matrix3d::Identity());
  }
}

TEST(PairNormalizationTest, CentresAreCentroidOrBoxCentre) {
  Points3f start(2, 3), goal(2, 3);
  start << 0, 0, 0, 1, 0, 0;
  goal << 0, 3, 0, 0, 0, 4;
  // centroid (0.25, 0.75, 1); farthest valid point (0, 0, 4) at sqrt(0.0625 + 0.5625 + 9)
  Sim3 n = value_or_throw(pair_normalization(start, {}, goal, {}));
  Eigen::Vector3d c(0.25, 0.75, 1.0);
  double r = std::sqrt(0.0625 + 0.5625 + 9.0);
  EXPECT_NEAR(n.scale, 1.0 / r, 1e-15);
  EXPECT_LT((n.inverse().apply(Eigen::Vector3d::Zero()) - c).norm(), 1e-12);
  EXPECT_LT(n.apply(c).norm(), 1e-15);
  // box [0, 1] × [0, 3] × [0, 4]: centre (0.5, 1.5, 2), farthest corner points at sqrt(0.25 + 2.25 + 4)
  n = value_or_throw(pair_normalization(start, {}, goal, {}, {.centre = PairCentre::kBoundingBox}));
  c = Eigen::Vector3d(0.5, 1.5, 2.0);
  r = std::sqrt(0.25 + 2.25 + 4.0);  // (0,0,0) and (0,3,0), (0,0,4) are equally far
  EXPECT_NEAR(n.scale, 1.0 / r, 1e-15);
  EXPECT_LT((n.inverse().apply(Eigen::Vector3d::Zero()) - c).norm(), 1e-12);
}

TEST(PairNormalizationTest, MaskedOutPointsAreIgnored) {
  Rng rng = test_rng(2);
  Points3f start = random_cloud(rng, 100, {0, 0, 0}, 0.1f);
  Points3f goal = random_cloud(rng, 100, {0.05f, 0, 0}, 0.1f);
  const Sim3 clean = value_or_throw(pair_normalization(start, {}, goal, {}));
  // a far outlier and a NaN, both under zero mask bytes
  Points3f start_x(101, 3), goal_x(101, 3);
  start_x << start, Eigen::RowVector3f(1000, 1000, 1000);
  goal_x << goal, Eigen::RowVector3f(std::nanf(""), 0, 0);
  std::vector<uint8_t> mask(101, 1);
  mask[100] = 0;
  const Sim3 masked = value_or_throw(pair_normalization(start_x, mask, goal_x, mask));
  EXPECT_EQ(masked.scale, clean.scale);
  EXPECT_EQ(masked.translation, clean.translation);
  // non-zero bytes other than 1 also mean valid
  std::vector<uint8_t> mask255(101, 255);
  mask255[100] = 0;
  EXPECT_EQ(value_or_throw(pair_normalization(start_x, mask255, goal_x, mask255)).scale, clean.scale);
  // the outlier, once valid, dominates the radius
  std::vector<uint8_t> all(101, 1);
  goal_x.row(100).setZero();
  EXPECT_LT(value_or_throw(pair_normalization(start_x, all, goal_x, all)).scale, 1e-3);
}

TEST(PairNormalizationTest, BothEndsShareTheTransform) {
  Rng rng = test_rng(3);
  const Points3f start = random_cloud(rng, 512, {0.2f, 0.2f, 0.2f}, 0.05f);
  Points3f goal = start;
  for (int i = 0; i < goal.rows(); ++i) goal.row(i) += Eigen::RowVector3f(0.03f, -0.02f, 0.01f);
  const Sim3 n = value_or_throw(pair_normalization(start, {}, goal, {}));
  const Points3f ns = mapped(n, start), ng = mapped(n, goal);
  // the motion is preserved up to the one scale
  for (int i = 0; i < start.rows(); ++i) {
    const Eigen::RowVector3d motion = (ng.row(i) - ns.row(i)).cast<double>();
    ASSERT_LT((motion - n.scale * Eigen::RowVector3d(0.03, -0.02, 0.01)).norm(), 1e-5);
  }
  // and it inverts
  const Points3f back = mapped(n.inverse(), ng);
  EXPECT_LT((back - goal).cwiseAbs().maxCoeff(), 1e-6f);
}

TEST(PairNormalizationTest, TinyPairIsNotBlownUp) {
  const Points3f p = Points3f::Constant(10, 3, 0.5f);
  const Sim3 n = value_or_throw(pair_normalization(p, {}, p, {}));
  EXPECT_EQ(n.scale, 1.0);
  EXPECT_LT((n.translation + Eigen::Vector3d::Constant(0.5)).norm(), 1e-15);
}

TEST(PairNormalizationTest, Errors) {
  const Points3f p = Points3f::Zero(4, 3);
  const std::vector<uint8_t> none(4, 0), short_mask(3, 1);
  auto r = pair_normalization(p, none, p, none);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "no valid point in start or goal");
  EXPECT_EQ(pair_normalization(Points3f(0, 3), {}, Points3f(0, 3), {}).status().message(),
            "no valid point in start or goal");
  // one side may be all invalid
  EXPECT_TRUE(pair_normalization(p, none, p, {}).is_ok());
  EXPECT_EQ(pair_normalization(p, short_mask, p, {}).status().message(), "start_mask has 3 bytes for 4 points");
  EXPECT_EQ(pair_normalization(p, {}, p, short_mask).status().message(), "goal_mask has 3 bytes for 4 points");
  Points3f bad = p;
  bad(2, 1) = std::numeric_limits<float>::infinity();
  EXPECT_EQ(pair_normalization(p, {}, bad, {}).status().message(), "goal point 2 is not finite");
}

TEST(AugmentationTest, WithinRangesAndDeterministic) {
  Rng rng = test_rng(4), same = test_rng(4);
  AugmentRanges ranges;
  ranges.max_rotation_rad = 0.5;
  ranges.translation_max = Eigen::Vector3d(0.1, 0.2, 0.0);
  for (int i = 0; i < 500; ++i) {
    const Sim3 a = sample_augmentation(ranges, rng);
    const Sim3 b = sample_augmentation(ranges, same);
    ASSERT_EQ(a.matrix(), b.matrix());
    ASSERT_GE(a.scale, 0.8);
    ASSERT_LE(a.scale, 1.2);
    ASSERT_LE(rotation_angle_between(Eigen::Matrix3d::Identity(), a.rotation), 0.5 + 1e-12);
    ASSERT_LE(std::abs(a.translation.x()), 0.1);
    ASSERT_LE(std::abs(a.translation.y()), 0.2);
    ASSERT_EQ(a.translation.z(), 0.0);
  }
  // the default bounds R by 30°, and uses the whole bound; π draws R from all of SO(3)
  Rng wide = test_rng(5);
  AugmentRanges uniform;
  uniform.max_rotation_rad = std::numbers::pi;
  double max_default = 0, max_uniform = 0;
  for (int i = 0; i < 500; ++i) {
    max_default = std::max(max_default, rotation_angle_between(Eigen::Matrix3d::Identity(),
                                                               sample_augmentation({}, wide).rotation));
    max_uniform = std::max(max_uniform, rotation_angle_between(Eigen::Matrix3d::Identity(),
                                                               sample_augmentation(uniform, wide).rotation));
  }
  EXPECT_LE(max_default, 30 * std::numbers::pi / 180 + 1e-12);
  EXPECT_GT(max_default, 25 * std::numbers::pi / 180);
  EXPECT_GT(max_uniform, 2.5);
}

TEST(AugmentationTest, ScalesChamferBySquareOfScaleOnly) {
  Rng rng = test_rng(6);
  const Points3f start = random_cloud(rng, 600, {0, 0, 0}, 0.5f);
  const Points3f goal = random_cloud(rng, 500, {0.2f, 0, 0}, 0.5f);
  const ChamferResult before = value_or_throw(chamfer_distance(start, {}, goal, {}));
  const ChamferResult before_m = value_or_throw(chamfer_distance(start, {}, goal, {}, {.squared = false}));
  Rng aug_rng(9, "episode", 3, 1, Purpose::kAugment);
  for (int trial = 0; trial < 5; ++trial) {
    const Sim3 a = sample_augmentation({}, aug_rng);
    const Points3f as = mapped(a, start), ag = mapped(a, goal);
    const ChamferResult after = value_or_throw(chamfer_distance(as, {}, ag, {}));
    EXPECT_NEAR(after.a_to_b / before.a_to_b, a.scale * a.scale, 1e-5);
    EXPECT_NEAR(after.b_to_a / before.b_to_a, a.scale * a.scale, 1e-5);
    const ChamferResult after_m = value_or_throw(chamfer_distance(as, {}, ag, {}, {.squared = false}));
    EXPECT_NEAR(after_m.total() / before_m.total(), a.scale, 1e-5);
  }
}

}  // namespace
}  // namespace gala::geometry
