// The synthetic example episodes follow the frame convention of docs/frames.md and close
// the gripper as the log says.
#include "shard/synthetic.h"

#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Core>

namespace gala::shard {
namespace {

// mean of the points of one part of one cloud
Eigen::Vector3d part_mean(const Episode& e, int frame, Side side, int part) {
  const float* p = e.points_at(frame, side).data();
  const uint8_t* ids = e.part_ids_at(frame, side).data();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int i = 0; i < e.num_points; ++i) {
    if (ids[i] != part) continue;
    sum += Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    ++n;
  }
  EXPECT_GT(n, 0) << "part " << part;
  return sum / std::max(n, 1);
}

TEST(SyntheticTest, HandAxesFollowTheFrameConvention) {
  const Episode e = synthetic_hand_episode("h", {.num_frames = 9});
  const int frame = 0;  // both hands valid
  ASSERT_TRUE(e.is_valid(frame, Side::kLeft));
  ASSERT_TRUE(e.is_valid(frame, Side::kRight));
  for (const Side side : kSides) {
    const Eigen::Vector3d palm = part_mean(e, frame, side, 0), thumb = part_mean(e, frame, side, 1);
    const Eigen::Vector3d middle = part_mean(e, frame, side, 3), pinky = part_mean(e, frame, side, 5);
    EXPECT_GT(middle.x(), palm.x()) << "+x points from the wrist toward the fingers";
    EXPECT_GT(palm.x(), 0.0);
    // right: +y toward the little finger, thumb at −y; left: the mirror image
    const double s = side == Side::kRight ? 1.0 : -1.0;
    EXPECT_LT(s * thumb.y(), 0.0) << "side " << side;
    EXPECT_GT(s * pinky.y(), 0.0) << "side " << side;
  }
  // flexed fingers move toward +z (out of the palm, into the grasp)
  const Episode flexed = synthetic_hand_episode("h", {.num_frames = 9});
  double max_flex_z = -1;
  for (int f = 0; f < flexed.num_frames(); ++f)
    max_flex_z = std::max(max_flex_z, part_mean(flexed, f, Side::kRight, 3).z());
  EXPECT_GT(max_flex_z, 0.01);
}

TEST(SyntheticTest, LeftHandIsTheMirrorOfTheRight) {
  const Episode e = synthetic_hand_episode("h", {.num_frames = 3});
  const float* l = e.points_at(0, Side::kLeft).data();
  const float* r = e.points_at(0, Side::kRight).data();
  for (int i = 0; i < e.num_points; ++i) {
    ASSERT_EQ(l[3 * i], r[3 * i]);
    ASSERT_EQ(l[3 * i + 1], -r[3 * i + 1]);
    ASSERT_EQ(l[3 * i + 2], r[3 * i + 2]);
  }
}

TEST(SyntheticTest, GripperPadsCloseMonotonicallyWithTheLog) {
  const Episode e = synthetic_gripper_episode("g", {.num_frames = 30});
  double prev_gap = 1e9, prev_g = -1;
  for (int f = 0; f < e.num_frames(); ++f) {
    const double g = e.state[size_t(f) * 8 + 7];
    const double gap = (part_mean(e, f, Side::kRight, 1) - part_mean(e, f, Side::kRight, 2)).norm();
    if (g > prev_g)
      EXPECT_LT(gap, prev_gap) << "frame " << f;
    else
      EXPECT_NEAR(gap, prev_gap, 1e-6) << "frame " << f;
    // pad centres are 8 mm apart more than the pad surfaces
    EXPECT_NEAR(gap, synthetic_gripper_gap_m(g) + 0.008, 1e-3) << "frame " << f;
    prev_gap = gap;
    prev_g = g;
  }
  EXPECT_EQ(e.state[size_t(e.num_frames() - 1) * 8 + 7], 1.0f);
  for (int f = 0; f < e.num_frames(); ++f) EXPECT_FALSE(e.is_valid(f, Side::kLeft));
}

TEST(EpisodeTest, TimestampsRuleFindsEachFrameThatDoesNotIncrease) {
  const std::vector<double> ok = {0.0, 0.1, 0.2};
  EXPECT_EQ(first_non_increasing(ok), -1);
  const std::vector<double> t = {0.0, 0.1, 0.1, 0.3, 0.2, NAN, 0.6};
  EXPECT_EQ(first_non_increasing(t), 2);     // equal is not an increase
  EXPECT_EQ(first_non_increasing(t, 3), 4);  // a step back
  EXPECT_EQ(first_non_increasing(t, 5), 5);  // NaN never increases
  EXPECT_EQ(first_non_increasing(t, 6), 6);  // nor does anything after a NaN
  EXPECT_EQ(first_non_increasing(t, 0), 2);  // frame 0 has no predecessor
  EXPECT_EQ(first_non_increasing(std::vector<double>{}), -1);
}

TEST(EpisodeTest, SlotsAddressEachFrameAndSide) {
  Episode e = synthetic_gripper_episode("g", {.num_frames = 3, .num_points = 16});
  // valid is frame-major (T×2); clouds, part ids and poses side-major (2×T×…)
  EXPECT_EQ(Episode::slot(2, Side::kRight), 5u);
  EXPECT_EQ(e.cloud_slot(1, Side::kLeft), 1u);
  EXPECT_EQ(e.cloud_slot(0, Side::kRight), 3u);
  EXPECT_EQ(e.points_at(1, Side::kLeft).size(), 48u);
  EXPECT_EQ(e.points_at(1, Side::kLeft).data(), e.points.data() + 1 * 48);
  EXPECT_EQ(e.points_at(1, Side::kRight).data(), e.points.data() + 4 * 48);
  EXPECT_EQ(e.part_ids_at(2, Side::kRight).data(), e.part_ids.data() + 5 * 16);
  EXPECT_EQ(e.pose_at(0, Side::kRight).data(), e.T_ref_wrist.data() + 3 * 16);
  EXPECT_EQ(e.side_points(Side::kRight).data(), e.points.data() + 3 * 48);
  EXPECT_EQ(e.side_points(Side::kRight).size(), 3u * 48);
  EXPECT_TRUE(e.has_side(Side::kRight));
  EXPECT_FALSE(e.has_side(Side::kLeft));
  EXPECT_FALSE(e.is_valid(1, Side::kLeft));  // the gripper is a right arm
  e.set_valid(1, Side::kLeft);
  EXPECT_EQ(e.valid[2], 1);
}

}  // namespace
}  // namespace gala::shard
