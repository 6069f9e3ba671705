// Hand frames and clouds: the axes of decision 1 of docs/architecture.md for flat right and left hands,
// mirroring, part ids, determinism, the native action layout, no per-frame allocation.
#include "human/hand_cloud.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <set>

#include "test_util.h"

namespace gala::human {
namespace {

using testing::left_model;
using testing::right_model;

struct Frame {
  HandFrame f;
  std::vector<uint8_t> parts;
};

Frame cloud(const ManoModel& m, const ManoParams& p, HandCloudOptions o = {}) {
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(m, 7, "ep0", o));
  ManoWorkspace ws(m);
  HandFrame f = s.make_frame();
  s.compute(p, &ws, &f);
  return {f, s.part_ids()};
}

// flat hand, rest orientation: fingers along model ±x, palm facing model −y
TEST(HandFrame, FlatHandsFollowTheCommonFrame) {
  for (const ManoModel* m : {&right_model(), &left_model()}) {
    const bool right = m->side() == Side::kRight;
    const Frame c = cloud(*m, ManoParams{});
    ASSERT_TRUE(c.f.valid);
    const Eigen::Matrix3d R = c.f.T_camera_wrist.linear();
    // +x toward the fingers (model +x for the right hand, −x for its mirror)
    EXPECT_GT(R.col(0).x() * (right ? 1 : -1), 0.99);
    // +z is the palm normal, out of the palm: the palm faces model −y for both
    EXPECT_GT(-R.col(2).y(), 0.99);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    EXPECT_LT(c.f.T_camera_wrist.translation().norm(), 1e-12);  // wrist at the origin
    // points: fingers toward +x, thumb tip on −y for a right hand and +y for a left hand
    EXPECT_GT(c.f.points.col(0).mean(), 0.03);
    EXPECT_LT(c.f.keypoints_wrist(4, 1) * (right ? 1 : -1), -0.02);
    // the palm surface (model y < 0) is on +z, the back of the hand on −z
    const ManoArrays& a = m->arrays();
    double palm_side = 0, back_side = 0;
    int np = 0, nb = 0;
    ManoWorkspace ws(*m);
    mano_forward(*m, ManoParams{}, {}, &ws);
    for (int v = 0; v < m->num_vertices(); ++v) {
      if (m->dominant_joint()[v] != 0) continue;
      const Eigen::Vector3d pw = c.f.T_camera_wrist.inverse() * ws.vertices.row(v).transpose();
      if (a.v_template(v, 1) < -0.008) palm_side += pw.z(), ++np;
      if (a.v_template(v, 1) > 0.008) back_side += pw.z(), ++nb;
    }
    EXPECT_GT(palm_side / np, 0.008);
    EXPECT_LT(back_side / nb, -0.008);
  }
}

TEST(HandFrame, FistClosesTowardPlusZAndFrameFollowsGlobalRotation) {
  for (const ManoModel* m : {&right_model(), &left_model()}) {
    ManoParams p;
    for (int j = 1; j < kNumJoints; ++j) {
      if (j >= 13) continue;  // fingers only
      const Eigen::Vector3d axis = m->arrays().hands_mean.segment<3>(3 * (j - 1)).normalized();
      p.pose.rotations[j] = geometry::rotation_from_axis_angle(1.0 * axis);
    }
    const Eigen::Matrix3d G = geometry::rotation_from_axis_angle(Eigen::Vector3d(0.3, -1.1, 0.6));
    p.pose.rotations[0] = G;
    p.trans = Eigen::Vector3d(0.1, -0.2, 0.5);
    const Frame c = cloud(*m, p);
    ASSERT_TRUE(c.f.valid);
    for (int tip : {8, 12, 16, 20}) EXPECT_GT(c.f.keypoints_wrist(tip, 2), 0.02) << "tip " << tip;
    // the frame rotates with the hand: R = G · R_rest; origin = rotated wrist + trans
    const Frame rest = cloud(*m, ManoParams{});
    EXPECT_LT((c.f.T_camera_wrist.linear() - G * rest.f.T_camera_wrist.linear()).norm(), 1e-9);
    EXPECT_LT((c.f.T_camera_wrist.translation() - p.trans).norm(), 1e-12);
  }
}

TEST(HandCloud, LeftIsMirrorOfRightAndMirroringIsExplicit) {
  const ManoParams pr = testing::example_params(right_model(), 0.9);
  const Frame r = cloud(right_model(), pr);
  const Frame l = cloud(left_model(), pr.mirrored());
  // keypoints in the wrist frame: left = right with y negated
  Keypoints21 expect = r.f.keypoints_wrist;
  expect.col(1) *= -1;
  EXPECT_LT((l.f.keypoints_wrist - expect).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_FALSE(l.f.mirrored);
  HandCloudOptions o;
  o.mirror_left_to_right = true;
  const Frame lm = cloud(left_model(), pr.mirrored(), o);
  EXPECT_TRUE(lm.f.mirrored);
  geometry::Points3f unmirrored = lm.f.points;
  unmirrored.col(1) *= -1;
  EXPECT_LT((unmirrored - l.f.points).cwiseAbs().maxCoeff(), 1e-6);
  // the right hand is never mirrored
  EXPECT_FALSE(cloud(right_model(), pr, o).f.mirrored);
  // undoing: p_camera = T_camera_wrist · M · p
  const Eigen::Vector3d p0 = lm.f.T_camera_wrist * (chirality_mirror() * lm.f.points.row(0).transpose().cast<double>());
  const Eigen::Vector3d q0 = l.f.T_camera_wrist * l.f.points.row(0).transpose().cast<double>();
  EXPECT_LT((p0 - q0).norm(), 1e-6);
}

TEST(HandCloud, PointsLieOnTheSkinnedMeshAndAreDeterministic) {
  const ManoModel& m = right_model();
  const ManoParams p = testing::example_params(m, 2.0);
  const Frame a = cloud(m, p), b = cloud(m, p);
  EXPECT_EQ(a.f.points, b.f.points);
  ASSERT_EQ(a.f.points.rows(), 1024);
  // independent: interpolate the reference mesh at the samples, then map to the wrist frame
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(m, 7, "ep0"));
  const geometry::Points3d ref = testing::reference_lbs(m.arrays(), p);
  const Eigen::Isometry3d T_wc = a.f.T_camera_wrist.inverse();
  for (int i = 0; i < 1024; i += 37) {
    const int f = s.samples().face[size_t(i)];
    Eigen::Vector3d q = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k)
      q += double(s.samples().barycentric(i, k)) * ref.row(m.arrays().faces(f, k)).transpose();
    EXPECT_LT((T_wc * q - a.f.points.row(i).transpose().cast<double>()).norm(), 1e-5);
  }
  // another episode draws other samples
  const HandCloudSampler s2 = value_or_throw(HandCloudSampler::create(m, 7, "ep1"));
  EXPECT_NE(s2.samples().face, s.samples().face);
}

TEST(HandCloud, PartIdsAreFingerSegmentsOrJoints) {
  const ManoModel& m = right_model();
  const Frame c = cloud(m, ManoParams{});
  std::array<int, 6> count{};
  for (uint8_t id : c.parts) {
    ASSERT_LT(id, 6);
    ++count[id];
  }
  for (int k = 0; k < 6; ++k) EXPECT_GT(count[k], 20) << "segment " << k;
  // thumb points are on the thumb side (−y in the right wrist frame), pinky on +y
  double thumb_y = 0, pinky_y = 0;
  for (int i = 0; i < 1024; ++i) {
    if (c.parts[size_t(i)] == kPartThumb) thumb_y += c.f.points(i, 1) / count[kPartThumb];
    if (c.parts[size_t(i)] == kPartPinky) pinky_y += c.f.points(i, 1) / count[kPartPinky];
  }
  EXPECT_LT(thumb_y, -0.02);
  EXPECT_GT(pinky_y, 0.02);
  HandCloudOptions o;
  o.part_labels = PartLabels::kJoints;
  const Frame j = cloud(m, ManoParams{}, o);
  for (size_t i = 0; i < j.parts.size(); ++i) {
    ASSERT_LT(j.parts[i], 16);
    EXPECT_EQ(kJointSegment[j.parts[i]], c.parts[i]);
  }
}

TEST(NativeAction, LayoutAndNames) {
  const ManoModel& m = right_model();
  const ManoParams p = testing::example_params(m, 0.3);
  const Frame c = cloud(m, p);
  ASSERT_EQ(c.f.action.size(), 66u);
  const auto names = native_action_names(Side::kRight, RotationFormat::kAxisAngle);
  ASSERT_EQ(names.size(), 66u);
  EXPECT_EQ(names[0], "right_wrist_x");
  EXPECT_EQ(names[5], "right_wrist_rz");
  EXPECT_EQ(names[6], "right_thumb_cmc_x");
  EXPECT_EQ(names[65], "right_pinky_tip_z");
  for (int c3 = 0; c3 < 3; ++c3) EXPECT_FLOAT_EQ(c.f.action[size_t(c3)], float(c.f.T_camera_wrist.translation()[c3]));
  const Eigen::Vector3d w(c.f.action[3], c.f.action[4], c.f.action[5]);
  EXPECT_LT((geometry::rotation_from_axis_angle(w) - c.f.T_camera_wrist.linear()).norm(), 1e-5);
  // index tip (OpenPose 8) in the wrist frame at 6 + 3·(8 − 1)
  for (int c3 = 0; c3 < 3; ++c3) EXPECT_NEAR(c.f.action[size_t(6 + 21 + c3)], c.f.keypoints_wrist(8, c3), 1e-6);
  const auto n6 = native_action_names(Side::kLeft, RotationFormat::kRot6d);
  EXPECT_EQ(n6.size(), 69u);
  EXPECT_EQ(n6[3], "left_wrist_r00");
  std::vector<float> a6(69);
  native_action(c.f.T_camera_wrist, c.f.keypoints_camera, RotationFormat::kRot6d, a6.data());
  EXPECT_NEAR(a6[4], c.f.T_camera_wrist.linear()(1, 0), 1e-6);
  EXPECT_NEAR(a6[6], c.f.T_camera_wrist.linear()(0, 1), 1e-6);
}

TEST(HandCloud, NonFiniteParametersGiveInvalidFrameAndNoAllocation) {
  const ManoModel& m = right_model();
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(m, 1, "e"));
  ManoWorkspace ws(m);
  HandFrame f = s.make_frame();
  ManoParams p = testing::example_params(m, 0.1);
  s.compute(p, &ws, &f);
  ASSERT_TRUE(f.valid);
  g_allocs = 0;
  g_count = true;
  for (int i = 0; i < 4; ++i) {
    p.trans.z() += 0.01;
    s.compute(p, &ws, &f);
  }
  g_count = false;
  EXPECT_EQ(g_allocs.load(), 0);
  p.trans.x() = std::nan("");
  s.compute(p, &ws, &f);
  EXPECT_FALSE(f.valid);
  EXPECT_EQ(HandCloudSampler::create(m, 1, "e", {.num_points = 0}).status().message(), "num_points is 0, expected ≥ 1");
}

}  // namespace
}  // namespace gala::human

namespace gala::human {
namespace {

TEST(HandSequence, SameBytesForAnyThreadCountAndMasksMissingFrames) {
  const ManoModel& m = testing::left_model();
  std::vector<ManoParams> ps;
  for (int i = 0; i < 50; ++i) ps.push_back(testing::example_params(m, 0.05 * i));
  std::vector<uint8_t> present(50, 1);
  present[7] = 0;
  ps[9].trans.y() = std::nan("");
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(m, 3, "seq"));
  const HandSequence a = value_or_throw(compute_hand_sequence(s, ps, present, 1));
  const HandSequence b = value_or_throw(compute_hand_sequence(s, ps, present, 2));
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.action, b.action);
  EXPECT_EQ(a.T_camera_wrist, b.T_camera_wrist);
  EXPECT_EQ(a.valid, b.valid);
  EXPECT_EQ(a.valid[7], 0);
  EXPECT_EQ(a.valid[9], 0);
  EXPECT_EQ(a.valid[8], 1);
  EXPECT_EQ(a.points.size(), size_t(50 * 1024 * 3));
  EXPECT_EQ(a.action_size, 66);
  // frame 8 equals a single-frame computation
  ManoWorkspace ws(m);
  HandFrame f = s.make_frame();
  s.compute(ps[8], &ws, &f);
  EXPECT_EQ(0, std::memcmp(f.points.data(), &a.points[8 * 1024 * 3], 1024 * 3 * sizeof(float)));
  EXPECT_EQ(a.T_camera_wrist[8 * 16 + 3], f.T_camera_wrist.translation().x());
  EXPECT_EQ(compute_hand_sequence(s, ps, std::vector<uint8_t>(3, 1)).status().message(),
            "present has 3 entries for 50 frames");
}

}  // namespace
}  // namespace gala::human

namespace gala::human {
namespace {

TEST(HandCloud, OptionalFarthestPointResamplingPerFrame) {
  const ManoModel& m = testing::right_model();
  HandCloudOptions o;
  o.num_points = 256;
  o.fps_oversample = 4;
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(m, 11, "fps", o));
  ASSERT_EQ(s.samples().size(), 1024);
  ManoWorkspace ws(m);
  HandFrame a = s.make_frame(), b = s.make_frame(), c = s.make_frame();
  const ManoParams p = testing::example_params(m, 0.6);
  s.compute(p, &ws, &a, 5);
  s.compute(p, &ws, &b, 5);
  s.compute(p, &ws, &c, 6);
  ASSERT_TRUE(a.valid);
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.part_ids, b.part_ids);
  EXPECT_NE(a.points, c.points);  // another frame starts elsewhere
  ASSERT_EQ(a.points.rows(), 256);
  // every kept point is one of the dense samples, with that sample's part id; all distinct
  std::set<int> used;
  for (int i = 0; i < 256; ++i) {
    int hit = -1;
    for (int j = 0; j < 1024; ++j)
      if (a.dense.row(j) == a.points.row(i)) hit = j;
    ASSERT_GE(hit, 0);
    EXPECT_EQ(a.part_ids[size_t(i)], s.part_ids()[size_t(hit)]);
    used.insert(hit);
  }
  EXPECT_EQ(used.size(), 256u);
  // threads do not change the sequence
  std::vector<ManoParams> ps(20, p);
  const HandSequence q1 = value_or_throw(compute_hand_sequence(s, ps, {}, 1));
  const HandSequence q2 = value_or_throw(compute_hand_sequence(s, ps, {}, 2));
  EXPECT_EQ(q1.points, q2.points);
  EXPECT_EQ(q1.part_ids, q2.part_ids);
  EXPECT_EQ(0, std::memcmp(a.points.data(), &q1.points[5 * 256 * 3], 256 * 3 * sizeof(float)));
  o.fps_oversample = 1;
  EXPECT_EQ(HandCloudSampler::create(m, 11, "fps", o).status().message(),
            "fps_oversample is 1, expected 0 (off) or ≥ 2");
}

}  // namespace
}  // namespace gala::human

namespace gala::human {
namespace {

void expect_same_frame(const HandFrame& a, const HandFrame& b) {
  ASSERT_EQ(a.valid, b.valid);
  ASSERT_EQ(a.points.size(), b.points.size());
  EXPECT_EQ(0, std::memcmp(a.points.data(), b.points.data(), sizeof(float) * size_t(a.points.size())));
  EXPECT_EQ(a.mirrored, b.mirrored);
  if (!a.valid) return;  // part ids of an invalid frame are whatever the HandFrame held
  EXPECT_EQ(a.part_ids, b.part_ids);
  EXPECT_EQ(0, std::memcmp(a.T_camera_wrist.data(), b.T_camera_wrist.data(), sizeof(double) * 16));
  EXPECT_EQ(a.keypoints_camera, b.keypoints_camera);
  EXPECT_EQ(a.keypoints_wrist, b.keypoints_wrist);
  EXPECT_EQ(a.action, b.action);
}

// compute_batch against compute frame by frame, for batch sizes that fill the skinning
// tiles and leave ragged tails, with an invalid frame inside the batch; on both hands, with
// mirroring and joint labels, and with farthest-point resampling
TEST(HandCloud, BatchGivesTheBitsOfOneFrameAtATime) {
  HandCloudOptions mirrored{.part_labels = PartLabels::kJoints, .mirror_left_to_right = true};
  HandCloudOptions fps{.num_points = 128, .fps_oversample = 3};
  for (const ManoModel* m : {&right_model(), &left_model()})
    for (const HandCloudOptions& o : {HandCloudOptions{}, mirrored, fps}) {
      const HandCloudSampler s = value_or_throw(HandCloudSampler::create(*m, 5, "batch", o));
      std::vector<ManoParams> ps;
      for (int i = 0; i < 21; ++i) ps.push_back(testing::example_params(*m, 0.17 * i, 0.3 + 0.02 * i));
      ps[6].pose.rotations[3](0, 0) = std::nan("");
      for (const size_t B : {1, 3, 4, 8, 9, 21}) {
        std::vector<ManoWorkspace> ws;
        std::vector<HandFrame> f;
        std::vector<const ManoParams*> batch;
        std::vector<int64_t> frames;
        for (size_t i = 0; i < B; ++i) {
          ws.emplace_back(*m), f.push_back(s.make_frame());
          batch.push_back(&ps[i]), frames.push_back(int64_t(i) + 100);
        }
        s.compute_batch(batch, frames, ws, f);
        ManoWorkspace one_ws(*m);
        HandFrame one = s.make_frame();
        for (size_t i = 0; i < B; ++i) {
          SCOPED_TRACE(::testing::Message() << "batch " << B << " frame " << i);
          s.compute(ps[i], &one_ws, &one, int64_t(i) + 100);
          EXPECT_EQ(one.valid, i != 6);
          expect_same_frame(one, f[i]);
        }
      }
    }
}

// a whole sequence (batches of kHandSequenceBatch over present frames) equals frame-by-frame
// computation for every frame, whatever the thread count
TEST(HandSequence, BatchedSequenceEqualsFrameByFrame) {
  const ManoModel& m = right_model();
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(m, 9, "seqb"));
  std::vector<ManoParams> ps;
  for (int i = 0; i < 37; ++i) ps.push_back(testing::example_params(m, 0.09 * i));
  std::vector<uint8_t> present(37, 1);
  present[3] = present[4] = present[30] = 0;
  ps[10].trans.x() = std::numeric_limits<double>::quiet_NaN();  // present, but not a valid hand
  for (const int threads : {1, 2}) {
    const HandSequence q = value_or_throw(compute_hand_sequence(s, ps, present, threads));
    ManoWorkspace ws(m);
    HandFrame f = s.make_frame();
    for (int t = 0; t < 37; ++t) {
      SCOPED_TRACE(::testing::Message() << "threads " << threads << " frame " << t);
      ASSERT_EQ(q.valid[size_t(t)], present[size_t(t)] && t != 10);
      if (!q.valid[size_t(t)]) {  // absent or invalid: the frame's points stay zero
        const auto first = q.points.begin() + ptrdiff_t(t) * 1024 * 3;
        EXPECT_TRUE(std::all_of(first, first + 1024 * 3, [](float v) { return v == 0.0f; }));
        continue;
      }
      s.compute(ps[size_t(t)], &ws, &f, t);
      EXPECT_EQ(0, std::memcmp(f.points.data(), &q.points[size_t(t) * 1024 * 3], 1024 * 3 * sizeof(float)));
      EXPECT_EQ(0, std::memcmp(f.part_ids.data(), &q.part_ids[size_t(t) * 1024], 1024));
      EXPECT_EQ(0, std::memcmp(f.action.data(), &q.action[size_t(t) * 66], 66 * sizeof(float)));
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
          EXPECT_EQ(q.T_camera_wrist[size_t(t) * 16 + size_t(4 * r + c)], f.T_camera_wrist.matrix()(r, c));
      EXPECT_EQ(q.keypoints_camera[size_t(t) * 63 + 5], float(f.keypoints_camera(1, 2)));
    }
  }
}

}  // namespace
}  // namespace gala::human
