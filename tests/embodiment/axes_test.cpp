// Axes of every shipped embodiment on known poses (decision 1 of docs/architecture.md): +x from the wrist
// toward the middle finger (gripper: approach), +z out of the palm, +y = z × x, so the
// right thumb sits at -y and the left thumb at +y.
#include "embodiment/embodiment.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace gala::embodiment {
namespace {

using testing::part_centroid;
using testing::Posed;
using testing::set_joints;
using testing::shipped;

struct HandCase {
  const char* name;
  Side side;
  const char* palm;
  const char* middle_tip;
  const char* thumb_tip;
  std::vector<std::string> flex;  // joints that curl the four fingers
  double flex_value;              // curled value (sign per the model's convention)
};

class HandAxesTest : public ::testing::TestWithParam<HandCase> {};

TEST_P(HandAxesTest, PalmNormalAndFingerAxis) {
  const HandCase& c = GetParam();
  auto loaded = Embodiment::load(shipped(c.name));
  ASSERT_TRUE(loaded.is_ok()) << loaded.status().to_string();
  const Embodiment& e = **loaded;
  ASSERT_TRUE(e.has_side(c.side));
  EXPECT_FALSE(e.has_side(c.side == Side::kLeft ? Side::kRight : Side::kLeft));

  // open hand: fingers along +x, flat in z
  const Posed open = testing::pose(e, c.side, e.neutral());
  const Eigen::Vector3d palm = part_centroid(e, c.side, open, c.palm);
  const Eigen::Vector3d mid = part_centroid(e, c.side, open, c.middle_tip);
  const Eigen::Vector3d thumb = part_centroid(e, c.side, open, c.thumb_tip);
  EXPECT_NEAR(palm.y(), 0, 5e-3);  // sampling noise of a centroid
  EXPECT_NEAR(palm.z(), 0, 2e-3);
  EXPECT_GT(palm.x(), 0.03);
  EXPECT_GT(mid.x(), 0.17);
  EXPECT_LT(std::abs(mid.y()), 0.015);
  EXPECT_LT(std::abs(mid.z()), 2e-3);
  if (c.side == Side::kRight) {
    EXPECT_LT(thumb.y(), -0.05) << "right thumb on -y";
  } else {
    EXPECT_GT(thumb.y(), 0.05) << "left thumb on +y";
  }
  // every point of an open hand stays within the palm's thickness plus a finger
  for (int i = 0; i < open.xyz.rows(); ++i) EXPECT_LT(std::abs(open.xyz(i, 2)), 0.017);

  // curled fingers move toward +z (out of the palm, toward the grasped object)
  std::vector<std::pair<std::string, double>> curl;
  for (const auto& j : c.flex) curl.push_back({j, c.flex_value});
  const Posed closed = testing::pose(e, c.side, set_joints(e, e.neutral(), curl));
  const Eigen::Vector3d mid_c = part_centroid(e, c.side, closed, c.middle_tip);
  EXPECT_GT(mid_c.z(), 0.04);
  EXPECT_LT(mid_c.x(), mid.x() - 0.04);
  // the cloud's frame is right-handed: the thumb-to-pinky direction agrees with z × x
  EXPECT_TRUE(e.cloud(c.side).T_root_common().linear().determinant() > 0.999);
}

INSTANTIATE_TEST_SUITE_P(Shipped, HandAxesTest,
                         ::testing::Values(HandCase{"xhand_right",
                                                    Side::kRight,
                                                    "right_hand_link",
                                                    "right_hand_mid_tip",
                                                    "right_hand_thumb_rota_tip",
                                                    {"right_hand_mid_joint1", "right_hand_mid_joint2"},
                                                    1.2},
                                           HandCase{"xhand_left",
                                                    Side::kLeft,
                                                    "left_hand_link",
                                                    "left_hand_mid_tip",
                                                    "left_hand_thumb_rota_tip",
                                                    {"left_hand_mid_joint1", "left_hand_mid_joint2"},
                                                    1.2},
                                           HandCase{"xhand_right_mjcf",
                                                    Side::kRight,
                                                    "right_hand_link",
                                                    "right_hand_mid_tip",
                                                    "right_hand_thumb_rota_tip",
                                                    {"right_hand_mid_joint1", "right_hand_mid_joint2"},
                                                    1.2},
                                           HandCase{"fourier_hand_right",
                                                    Side::kRight,
                                                    "R_hand_base_link",
                                                    "R_middle_intermediate",
                                                    "R_thumb_distal",
                                                    {"R_middle_proximal_joint"},
                                                    -1.2},
                                           HandCase{"fourier_hand_left",
                                                    Side::kLeft,
                                                    "L_hand_base_link",
                                                    "L_middle_intermediate",
                                                    "L_thumb_distal",
                                                    {"L_middle_proximal_joint"},
                                                    -1.2}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(GripperAxesTest, ApproachIsXAndFingersCloseAlongY) {
  auto loaded = Embodiment::load(shipped("robotiq_2f85"));
  ASSERT_TRUE(loaded.is_ok()) << loaded.status().to_string();
  const Embodiment& e = **loaded;
  EXPECT_FALSE(e.has_side(Side::kLeft));
  const Posed p = testing::pose(e, Side::kRight, e.neutral());
  const Eigen::Vector3d base = part_centroid(e, Side::kRight, p, "robotiq_arg2f_base_link");
  const Eigen::Vector3d l = part_centroid(e, Side::kRight, p, "left_inner_finger_pad");
  const Eigen::Vector3d r = part_centroid(e, Side::kRight, p, "right_inner_finger_pad");
  // pads ahead of the base along the approach axis (+x), ~13 cm from the base's bottom
  EXPECT_GT(l.x(), base.x() + 0.08);
  EXPECT_NEAR(l.x(), 0.1272, 2e-3);
  // the model's left finger (base +y) is at common -y; both pads in the z = 0 plane
  EXPECT_LT(l.y(), -0.04);
  EXPECT_GT(r.y(), 0.04);
  EXPECT_NEAR(l.z(), 0, 5e-3);
  EXPECT_NEAR(r.z(), 0, 5e-3);
  auto ws = e.make_workspace();
  e.forward(e.neutral(), *ws);
  EXPECT_NEAR(e.T_common_link(Side::kRight, *ws, e.model().find_link("left_inner_finger_pad")).translation().z(), 0,
              1e-12);
}

}  // namespace
}  // namespace gala::embodiment
