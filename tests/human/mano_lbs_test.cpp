// MANO skinning against independent calculations: template at rest, one-joint rigid
// motion, mirrored left/right models, pose forms, and the allocation-free hot path.
#include "human/mano_lbs.h"

#include <gtest/gtest.h>

#include <cstring>

#include "test_util.h"

namespace gala::human {
namespace {

using testing::left_model;
using testing::reference_lbs;
using testing::right_model;

TEST(ManoLbs, ZeroPoseZeroShapeGivesTemplate) {
  const ManoModel& m = right_model();
  ManoWorkspace ws(m);
  mano_forward(m, ManoParams{}, {}, &ws);
  EXPECT_LT((ws.vertices - m.arrays().v_template).cwiseAbs().maxCoeff(), 1e-6);
  // joints equal the regressor applied to the template
  const Joints16 J = m.arrays().j_regressor * m.arrays().v_template;
  EXPECT_LT((ws.joints - J).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(ManoLbs, MatchesReferenceForRandomPoseAndShape) {
  for (const ManoModel* m : {&right_model(), &left_model()}) {
    const ManoParams p = testing::example_params(*m, 0.7, 0.9);
    ManoWorkspace ws(*m);
    mano_forward(*m, p, {}, &ws);
    Joints16 Jref;
    const geometry::Points3d ref = reference_lbs(m->arrays(), p, true, &Jref);
    EXPECT_LT((ws.vertices - ref).cwiseAbs().maxCoeff(), 2e-6);  // float fast path
    EXPECT_LT((ws.joints - Jref).cwiseAbs().maxCoeff(), 1e-12);
    // keypoints: joints + tip vertices, OpenPose order
    EXPECT_LT((ws.keypoints.row(0) - Jref.row(0)).norm(), 1e-12);
    EXPECT_LT((ws.keypoints.row(4) - ref.row(kSmplxTipVertices[0])).norm(), 2e-6);   // thumb tip
    EXPECT_LT((ws.keypoints.row(8) - ref.row(kSmplxTipVertices[1])).norm(), 2e-6);   // index tip
    EXPECT_LT((ws.keypoints.row(20) - ref.row(kSmplxTipVertices[4])).norm(), 2e-6);  // pinky tip
    EXPECT_LT((ws.keypoints.row(13) - Jref.row(10)).norm(), 1e-12);                  // ring MCP
  }
}

TEST(ManoLbs, OneJointMovesOnlyItsVerticesRigidly) {
  const ManoModel& m = right_model();
  const ManoArrays& a = m.arrays();
  const int joint = 1;  // index MCP: moves joints 1, 2, 3 and what they skin
  const Eigen::Matrix3d R = geometry::rotation_from_axis_angle(Eigen::Vector3d(0.1, 0.2, -0.9));
  ManoParams p;
  p.pose.rotations[joint] = R;
  for (bool blend : {false, true}) {
    ManoWorkspace ws(m);
    LbsOptions o;
    o.pose_blend_shapes = blend;
    mano_forward(m, p, o, &ws);
    const Eigen::Vector3d J1 = (a.j_regressor.row(joint) * a.v_template).transpose();
    int moved_rigid = 0, fixed = 0;
    for (int v = 0; v < m.num_vertices(); ++v) {
      const double w_sub = a.weights(v, 1) + a.weights(v, 2) + a.weights(v, 3);
      Eigen::Vector3d rest = a.v_template.row(v).transpose();
      if (blend)  // pose blend shapes of joint 1's features, (R − I) flattened row-major
        for (int c = 0; c < 3; ++c)
          for (int e = 0; e < 9; ++e)
            rest[c] += a.posedirs(3 * v + c, e) * (R(e / 3, e % 3) - (e / 3 == e % 3 ? 1.0 : 0.0));
      const Eigen::Vector3d got = ws.vertices.row(v).transpose();
      if (w_sub == 0.0) {
        EXPECT_LT((got - a.v_template.row(v).transpose()).norm(), 1e-7) << "vertex " << v;
        ++fixed;
      } else if (std::abs(w_sub - 1.0) < 1e-12) {
        EXPECT_LT((got - (R * (rest - J1) + J1)).norm(), 1e-6) << "vertex " << v;
        ++moved_rigid;
      }
    }
    EXPECT_GT(moved_rigid, 50);
    EXPECT_GT(fixed, 500);
  }
}

TEST(ManoLbs, MirroredParametersGiveMirroredMeshes) {
  const ManoParams pr = testing::example_params(right_model(), 1.3, 0.8);
  const ManoParams pl = pr.mirrored();
  ManoWorkspace wr(right_model()), wl(left_model());
  mano_forward(right_model(), pr, {}, &wr);
  mano_forward(left_model(), pl, {}, &wl);
  geometry::Points3d mirrored = wr.vertices;
  mirrored.col(0) *= -1;
  EXPECT_LT((wl.vertices - mirrored).cwiseAbs().maxCoeff(), 2e-6);
  Keypoints21 km = wr.keypoints;
  km.col(0) *= -1;
  EXPECT_LT((wl.keypoints - km).cwiseAbs().maxCoeff(), 2e-6);
}

TEST(ManoPose, FormsAgree) {
  const ManoModel& m = right_model();
  const ManoParams p = testing::example_params(m, 0.4);
  const std::array<double, 48> aa = p.pose.to_axis_angle();
  // axis-angle round trip
  const ManoPose back = value_or_throw(ManoPose::from_axis_angle(aa, m, HandMean::kFlat));
  for (int j = 0; j < kNumJoints; ++j) EXPECT_LT((back.rotations[j] - p.pose.rotations[j]).norm(), 1e-10);
  // rotation matrices (HaMeR/WiLoR layout)
  std::vector<double> rm(144);
  for (int j = 0; j < kNumJoints; ++j)
    for (int r = 0; r < 9; ++r) rm[9 * j + r] = p.pose.rotations[j](r / 3, r % 3);
  const ManoPose fromR = value_or_throw(ManoPose::from_rotation_matrices(rm));
  for (int j = 0; j < kNumJoints; ++j) EXPECT_LT((fromR.rotations[j] - p.pose.rotations[j]).norm(), 1e-10);
  // PCA with all 45 components reproduces the articulation: coeffs = C · art (C orthonormal)
  Eigen::Matrix<double, 45, 1> art;
  for (int i = 0; i < 45; ++i) art[i] = aa[3 + i];
  const Eigen::VectorXd coeffs = m.arrays().hands_components * art;
  const ManoPose fromPca = value_or_throw(ManoPose::from_pca(
      Eigen::Vector3d(aa[0], aa[1], aa[2]), std::span<const double>(coeffs.data(), 45), m, HandMean::kFlat));
  for (int j = 0; j < kNumJoints; ++j) EXPECT_LT((fromPca.rotations[j] - p.pose.rotations[j]).norm(), 1e-9);
  // kAddMean adds hands_mean: zero values give the mean pose
  std::array<double, 48> zeros{};
  const ManoPose mean = value_or_throw(ManoPose::from_axis_angle(zeros, m, HandMean::kAddMean));
  const Eigen::Vector3d mu = m.arrays().hands_mean.segment<3>(3 * 4);  // joint 5
  EXPECT_LT((mean.rotations[5] - geometry::rotation_from_axis_angle(mu)).norm(), 1e-12);
  EXPECT_GT(mu.norm(), 0.05);
  const ManoPose pca_mean = value_or_throw(ManoPose::from_pca(Eigen::Vector3d::Zero(), {}, m, HandMean::kAddMean));
  EXPECT_LT((pca_mean.rotations[5] - mean.rotations[5]).norm(), 1e-12);
}

TEST(ManoPose, BadInputsNameTheProblem) {
  const ManoModel& m = right_model();
  std::vector<double> v(47, 0.0);
  auto r = ManoPose::from_axis_angle(v, m, HandMean::kFlat);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().message(), "pose has 47 values, expected 48 (3 global + 45 articulation)");
  v.assign(48, 0.0);
  v[12] = std::nan("");
  r = ManoPose::from_axis_angle(v, m, HandMean::kFlat);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().message(), "pose value 12 is not finite");
  std::vector<double> rm(144, 0.0);
  for (int j = 0; j < 16; ++j) rm[9 * j] = rm[9 * j + 4] = rm[9 * j + 8] = 1.0;
  rm[9 * 3] = 2.0;
  auto q = ManoPose::from_rotation_matrices(rm);
  ASSERT_FALSE(q.is_ok());
  EXPECT_EQ(q.status().message(), "matrix of joint 3 is not a rotation (|RᵀR − I| > 0.01 or det < 0)");
  EXPECT_EQ(q.status().where().field, "hand_pose");
  std::vector<double> c(46, 0.0);
  EXPECT_EQ(ManoPose::from_pca(Eigen::Vector3d::Zero(), c, m, HandMean::kFlat).status().message(),
            "46 PCA coefficients given, at most 45 exist");
}

TEST(ManoPose, AxisAngleAndJacobianHelpers) {
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(1e-8, 0, 0), Eigen::Vector3d(0.3, -0.2, 0.9),
                                   Eigen::Vector3d(0, 3.1, 0), Eigen::Vector3d(3.14159, 0, 0)}) {
    const Eigen::Matrix3d R = geometry::rotation_from_axis_angle(w);
    EXPECT_LT((geometry::rotation_from_axis_angle(axis_angle_from_rotation(R)) - R).norm(), 1e-6);
  }
  // d log(R exp(δ)) / dδ by central differences
  const Eigen::Vector3d w(0.4, -0.7, 0.2);
  const Eigen::Matrix3d R = geometry::rotation_from_axis_angle(w);
  const Eigen::Matrix3d Jinv = so3_right_jacobian_inverse(w);
  for (int k = 0; k < 3; ++k) {
    const double h = 1e-6;
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(k) * h;
    const Eigen::Vector3d d = (axis_angle_from_rotation(R * geometry::rotation_from_axis_angle(e)) -
                               axis_angle_from_rotation(R * geometry::rotation_from_axis_angle(-e))) /
                              (2 * h);
    EXPECT_LT((d - Jinv.col(k)).norm(), 1e-6);
  }
}

TEST(ManoLbs, HotPathDoesNotAllocate) {
  const ManoModel& m = right_model();
  ManoWorkspace ws(m);
  ManoParams p = testing::example_params(m, 0.2);
  mano_forward(m, p, {}, &ws);  // warm
  p.betas[0] += 0.1;            // force a shape update too
  g_allocs = 0;
  g_count = true;
  for (int i = 0; i < 5; ++i) {
    p.trans.x() += 0.001;
    mano_forward(m, p, {}, &ws);
  }
  g_count = false;
  EXPECT_EQ(g_allocs.load(), 0);
}

}  // namespace
}  // namespace gala::human

namespace gala::human {
namespace {

// mano_skin_batch against mano_skin frame by frame: the same bits for batches that fill the
// four-frame blend and eight-frame skinning tiles, and for ragged tails
TEST(ManoLbs, BatchedSkinningGivesTheBitsOfOneFrameAtATime) {
  const ManoModel& m = right_model();
  for (const bool pose_blend : {true, false}) {
    const LbsOptions o{.pose_blend_shapes = pose_blend};
    for (const int B : {1, 3, 4, 8, 13}) {
      std::vector<ManoWorkspace> ws;
      std::vector<ManoWorkspace*> ptr;
      std::vector<Eigen::Isometry3d> T;
      for (int b = 0; b < B; ++b) ws.emplace_back(m);
      for (int b = 0; b < B; ++b) {
        ptr.push_back(&ws[size_t(b)]);
        mano_pose_joints(m, testing::example_params(m, 0.3 * b, 0.2 + 0.05 * b), o, &ws[size_t(b)]);
        T.push_back(Eigen::Translation3d(0.01 * b, 0, 0) * Eigen::AngleAxisd(0.1 * b, Eigen::Vector3d::UnitZ()));
      }
      mano_skin_batch(m, o, T, ptr);
      for (int b = 0; b < B; ++b) {
        ManoWorkspace one(m);
        mano_pose_joints(m, testing::example_params(m, 0.3 * b, 0.2 + 0.05 * b), o, &one);
        mano_skin(m, o, T[size_t(b)], &one);
        const ManoWorkspace& w = ws[size_t(b)];
        EXPECT_EQ(0, std::memcmp(one.vertices.data(), w.vertices.data(), sizeof(double) * one.vertices.size()))
            << "batch " << B << " frame " << b << " pose_blend " << pose_blend;
        EXPECT_EQ(one.v_posed, w.v_posed);
        EXPECT_EQ(one.keypoints, w.keypoints);
      }
      // a posed frame moves away from the template (the batch did skin)
      EXPECT_GT((ws.back().vertices - m.arrays().v_template).cwiseAbs().maxCoeff(), 1e-3);
    }
  }
}

}  // namespace
}  // namespace gala::human
