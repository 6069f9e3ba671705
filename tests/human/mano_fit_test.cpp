// MANO keypoint fitting: parameters → keypoints → fit round trip on a smooth synthetic
// sequence, millimetre input, EgoDex joint mapping, missing and low-confidence frames.
#include "human/mano_fit.h"

#include <gtest/gtest.h>

#include "core/parallel.h"
#include "human/egodex.h"
#include "human/hand_cloud.h"
#include "human/mano_lbs.h"
#include "human/units.h"
#include "test_util.h"

namespace gala::human {
namespace {

using testing::left_model;
using testing::right_model;

std::vector<HandObservation> sequence(const ManoModel& m, int n, std::vector<ManoParams>* truth = nullptr) {
  std::vector<HandObservation> obs;
  for (int i = 0; i < n; ++i) {
    const ManoParams p = testing::example_params(m, 0.08 * i, 0.7);
    if (truth) truth->push_back(p);
    HandObservation o;
    o.keypoints = mano_keypoints(m, p);
    obs.push_back(o);
  }
  return obs;
}

TEST(ManoKeypoints, MatchSkinnedKeypoints) {
  const ManoModel& m = right_model();
  const ManoParams p = testing::example_params(m, 1.1);
  ManoWorkspace ws(m);
  mano_forward(m, p, {}, &ws);
  EXPECT_LT((mano_keypoints(m, p) - ws.keypoints).cwiseAbs().maxCoeff(), 2e-6);
}

// a model whose tip vertices blend three joints and carry dense pose blend shapes, as the
// real MANO's do, so that every term of the analytic Jacobian is exercised
ManoModel dense_tip_model() {
  ManoArrays a = make_synthetic_mano_arrays(Side::kRight);
  Rng rng(2, "dense", -1, 1, Purpose::kSynthetic);
  for (int v : kSmplxTipVertices) {
    a.weights.row(v).setZero();
    const int j = [&] {
      for (int k = 0; k < kNumJoints; ++k)
        if (make_synthetic_mano_arrays(Side::kRight).weights(v, k) == 1.0) return k;
      return 0;
    }();
    a.weights(v, j) = 0.6;
    a.weights(v, kManoParents[j]) = 0.3;
    a.weights(v, 0) += 0.1;
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < kNumPoseFeatures; ++k) a.posedirs(3 * v + c, k) = 0.003 * rng.uniform(-1, 1);
  }
  return value_or_throw(ManoModel::create(a, Side::kRight));
}

TEST(ManoKeypoints, AnalyticJacobianMatchesFiniteDifferences) {
  const ManoModel m = dense_tip_model();
  const ManoParams p = testing::example_params(m, 0.9);
  const auto J = mano_keypoints_jacobian(m, p);
  const double h = 1e-6;
  for (int col = 0; col < 51; ++col) {
    ManoParams a = p, b = p;
    if (col >= 3 && col < 6) {
      a.trans[col - 3] += h;
      b.trans[col - 3] -= h;
    } else {
      const int joint = col < 3 ? 0 : 1 + (col - 6) / 3;
      const int k = col < 3 ? col : (col - 6) % 3;
      a.pose.rotations[joint] =
          p.pose.rotations[joint] * geometry::rotation_from_axis_angle(Eigen::Vector3d::Unit(k) * h);
      b.pose.rotations[joint] =
          p.pose.rotations[joint] * geometry::rotation_from_axis_angle(-Eigen::Vector3d::Unit(k) * h);
    }
    const Keypoints21 d = (mano_keypoints(m, a) - mano_keypoints(m, b)) / (2 * h);
    for (int r = 0; r < kNumKeypoints; ++r)
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(J(3 * r + c, col), d(r, c), 1e-7) << "row " << 3 * r + c << " col " << col;
  }
  // and the fit converges on that model too
  std::vector<HandObservation> obs;
  for (int i = 0; i < 6; ++i) {
    HandObservation o;
    o.keypoints = mano_keypoints(m, testing::example_params(m, 0.1 * i));
    obs.push_back(o);
  }
  const SequenceFit fit = value_or_throw(ManoFitter(m).fit_sequence(obs));
  for (const FrameFit& f : fit.frames) EXPECT_LT(f.max_error_mm, 2.0);
}

// the fitter's shape step solves one linear least-squares problem per round because, at
// fixed pose, the keypoints are affine in the betas: check that property on the model with
// dense tip blend shapes
TEST(ManoKeypoints, AffineInBetasAtFixedPose) {
  const ManoModel m = dense_tip_model();
  ManoParams p = testing::example_params(m, 0.7, 1.0);
  Eigen::Matrix<double, kNumBetas, 1> a, b;
  for (int i = 0; i < kNumBetas; ++i) {
    a[i] = 0.8 * std::sin(1.0 + i);
    b[i] = -0.6 * std::cos(2.0 * i);
  }
  auto at = [&](const Eigen::Matrix<double, kNumBetas, 1>& betas) {
    p.betas = betas;
    return mano_keypoints(m, p);
  };
  const Keypoints21 second_difference = at(a + b) - at(a) - at(b) + at(Eigen::Matrix<double, kNumBetas, 1>::Zero());
  EXPECT_LT(second_difference.cwiseAbs().maxCoeff(), 1e-12);  // metres: rounding only
  // and the betas move the keypoints by millimetres, so the check is not vacuous
  EXPECT_GT((at(a) - at(Eigen::Matrix<double, kNumBetas, 1>::Zero())).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(ManoFit, RoundTripRecoversKeypointsWithin2mm) {
  for (const ManoModel* m : {&right_model(), &left_model()}) {
    std::vector<ManoParams> truth;
    const std::vector<HandObservation> obs = sequence(*m, 40, &truth);
    const ManoFitter fitter(*m);
    const SequenceFit fit = value_or_throw(fitter.fit_sequence(obs));
    ASSERT_EQ(fit.frames.size(), 40u);
    int within = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      const Keypoints21 k = mano_keypoints(*m, fit.frames[i].params);
      double worst = 0;
      for (int r = 0; r < kNumKeypoints; ++r) worst = std::max(worst, (k.row(r) - obs[i].keypoints.row(r)).norm());
      within += worst < 0.002;
      EXPECT_NEAR(fit.frames[i].max_error_mm, worst * 1e3, 1e-6);
      EXPECT_TRUE(fit.frames[i].valid) << "frame " << i << " residual " << fit.frames[i].residual_mm;
    }
    EXPECT_GE(within, 38) << to_string(m->side());
    EXPECT_EQ(fit.num_valid, 40);
    EXPECT_FALSE(fit.converted_from_millimetres);
    // the shape is recovered well enough to predict the rest joints within 2.5 mm (the
    // synthetic betas are nearly collinear — scale vs palm and finger length — so betas
    // themselves are not identifiable from keypoints)
    const double joint_err = (m->rest_joints(fit.betas) - m->rest_joints(truth[0].betas)).rowwise().norm().maxCoeff();
    EXPECT_LT(joint_err, 2.5e-3);
  }
}

// one fitter, several threads: every episode's fit has the same bits as a fit on one thread
TEST(ManoFit, DeterministicAcrossThreads) {
  const ManoModel& m = right_model();
  std::vector<std::vector<HandObservation>> episodes;
  for (int e = 0; e < 4; ++e) {
    std::vector<HandObservation> obs;
    for (int i = 0; i < 10; ++i) {
      HandObservation o;
      o.keypoints = mano_keypoints(m, testing::example_params(m, 0.3 * e + 0.08 * i, 0.8));
      obs.push_back(o);
    }
    episodes.push_back(obs);
  }
  const ManoFitter fitter(m);
  std::vector<SequenceFit> serial, threaded(episodes.size());
  for (const auto& obs : episodes) serial.push_back(value_or_throw(fitter.fit_sequence(obs)));
  parallel_for(
      int64_t(episodes.size()),
      [&](int64_t begin, int64_t end) {
        for (int64_t e = begin; e < end; ++e)
          threaded[size_t(e)] = value_or_throw(fitter.fit_sequence(episodes[size_t(e)]));
      },
      4, 1);
  for (size_t e = 0; e < episodes.size(); ++e) {
    EXPECT_EQ(serial[e].betas, threaded[e].betas);
    for (size_t i = 0; i < serial[e].frames.size(); ++i) {
      const FrameFit &a = serial[e].frames[i], &b = threaded[e].frames[i];
      EXPECT_EQ(a.params.trans, b.params.trans);
      for (int j = 0; j < kNumJoints; ++j) EXPECT_EQ(a.params.pose.rotations[j], b.params.pose.rotations[j]);
      EXPECT_EQ(a.residual_mm, b.residual_mm);
      EXPECT_EQ(a.iterations, b.iterations);
    }
  }
}

TEST(ManoFit, NoisyKeypointsFitToTheNoiseLevelInFewIterations) {
  const ManoModel& m = right_model();
  std::vector<HandObservation> obs = sequence(m, 20);
  Rng rng(5, "noise", -1, 1, Purpose::kSynthetic);
  for (auto& o : obs)
    for (int k = 0; k < kNumKeypoints; ++k)
      for (int c = 0; c < 3; ++c) o.keypoints(k, c) += 0.001 * rng.normal();  // 1 mm per axis
  const SequenceFit fit = value_or_throw(ManoFitter(m).fit_sequence(obs));
  double mean = 0;
  int warm_iterations = 0;
  for (size_t i = 0; i < fit.frames.size(); ++i) {
    EXPECT_TRUE(fit.frames[i].valid);
    mean += fit.frames[i].residual_mm / double(fit.frames.size());
    if (i > 0) warm_iterations = std::max(warm_iterations, fit.frames[i].iterations);
  }
  // 51 unknowns against 63 noisy coordinates: the residual sits below the noise (~1.6 mm)
  EXPECT_GT(mean, 0.3);
  EXPECT_LT(mean, 1.6);
  EXPECT_LE(warm_iterations, 30);
}

TEST(ManoFit, ColdStartRecoversStrongPoses) {
  for (const ManoModel* m : {&right_model(), &left_model()}) {
    for (double flex : {1.0, 1.4}) {
      for (double phase : {0.0, 1.5, 3.0}) {
        const ManoParams p = testing::example_params(*m, phase, flex);
        HandObservation o;
        o.keypoints = mano_keypoints(*m, p);
        const FrameFit f = ManoFitter(*m).fit_frame(o, p.betas, nullptr);
        EXPECT_LT(f.max_error_mm, 2.0) << to_string(m->side()) << " flex " << flex << " phase " << phase;
        FitOptions opt;
        opt.prior_toward_hands_mean = true;
        EXPECT_LT(ManoFitter(*m, opt).fit_frame(o, p.betas, nullptr).max_error_mm, 2.0);
      }
    }
  }
}

TEST(ManoFit, MillimetreInputIsDetectedAndConverted) {
  const ManoModel& m = right_model();
  std::vector<HandObservation> obs = sequence(m, 6);
  for (auto& o : obs) o.keypoints *= 1000.0;
  ManoFitter fitter(m);
  const SequenceFit fit = value_or_throw(fitter.fit_sequence(obs));
  EXPECT_TRUE(fit.converted_from_millimetres);
  for (const FrameFit& f : fit.frames) EXPECT_LT(f.residual_mm, 1.0);
  // a hand 5 km wide is neither unit
  for (auto& o : obs) o.keypoints *= 50.0;
  auto bad = fitter.fit_sequence(obs);
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().message().rfind("wrist to middle-MCP distance is ", 0), 0u) << bad.status().message();
  const std::vector<Eigen::Vector3d> t_mm = {{100, 20, 450}, {110, 25, 460}};
  EXPECT_EQ(detect_translation_unit(t_mm), LengthUnit::kMillimetres);
  const std::vector<Eigen::Vector3d> t_m = {{0.1, 0.02, 0.45}};
  EXPECT_EQ(detect_translation_unit(t_m), LengthUnit::kMetres);
}

TEST(ManoFit, MissingLowConfidenceNaNAndNoisyFrames) {
  const ManoModel& m = right_model();
  std::vector<HandObservation> obs = sequence(m, 12);
  obs[3].present = false;
  obs[5].confidence.setConstant(0.2);
  obs[7].keypoints.row(0).setConstant(std::nan(""));              // wrist lost: cannot fit
  obs[9].keypoints.row(8) += Eigen::RowVector3d(0.0, 0.0, 0.25);  // one keypoint 25 cm off
  ManoFitter fitter(m);
  const SequenceFit fit = value_or_throw(fitter.fit_sequence(obs));
  EXPECT_EQ(fit.frames[3].status, FitStatus::kMissing);
  EXPECT_EQ(fit.frames[5].status, FitStatus::kLowConfidence);
  EXPECT_EQ(fit.frames[7].status, FitStatus::kNonFinite);
  EXPECT_EQ(fit.frames[9].status, FitStatus::kHighResidual);
  for (int i : {3, 5, 7, 9}) EXPECT_FALSE(fit.frames[size_t(i)].valid);
  for (int i : {0, 1, 2, 4, 6, 8, 10, 11}) EXPECT_TRUE(fit.frames[size_t(i)].valid) << i;
  EXPECT_EQ(fit.num_valid, 8);
  EXPECT_EQ(fit_status_name(FitStatus::kHighResidual), "high-residual");
}

// the EgoDex converter's path: keypoints → fit → clouds, compared with the true clouds
TEST(ManoFit, FittedCloudsMatchTrueClouds) {
  const ManoModel& m = right_model();
  std::vector<ManoParams> truth;
  const std::vector<HandObservation> obs = sequence(m, 16, &truth);
  const SequenceFit fit = value_or_throw(ManoFitter(m).fit_sequence(obs));
  std::vector<ManoParams> fitted;
  std::vector<uint8_t> valid;
  for (const FrameFit& f : fit.frames) {
    fitted.push_back(f.params);
    valid.push_back(f.valid);
  }
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(m, 9, "egodex-ep"));
  const HandSequence a = value_or_throw(compute_hand_sequence(s, fitted, valid));
  const HandSequence b = value_or_throw(compute_hand_sequence(s, truth));
  double worst_mean = 0;
  for (int t = 0; t < 16; ++t) {
    ASSERT_TRUE(a.valid[size_t(t)]);
    double mean = 0;
    for (int i = 0; i < 1024; ++i) {
      const size_t o = (size_t(t) * 1024 + size_t(i)) * 3;
      mean += std::sqrt(std::pow(a.points[o] - b.points[o], 2) + std::pow(a.points[o + 1] - b.points[o + 1], 2) +
                        std::pow(a.points[o + 2] - b.points[o + 2], 2)) /
              1024;
    }
    worst_mean = std::max(worst_mean, mean);
    // the wrist pose agrees to a few millimetres
    EXPECT_NEAR(a.T_camera_wrist[size_t(t) * 16 + 3], b.T_camera_wrist[size_t(t) * 16 + 3], 3e-3);
  }
  // surface points follow the keypoints; twist about the bones and the shape are only
  // partly determined by keypoints, so the mean point distance is ~1 mm, not zero
  EXPECT_LT(worst_mean, 2.5e-3);
}

TEST(EgoDex, JointNamesAndObservation) {
  const auto n = egodex_keypoint_joints(Side::kRight);
  EXPECT_EQ(n[0], "rightHand");
  EXPECT_EQ(n[1], "rightThumbKnuckle");
  EXPECT_EQ(n[4], "rightThumbTip");
  EXPECT_EQ(n[5], "rightIndexFingerKnuckle");
  EXPECT_EQ(n[7], "rightIndexFingerIntermediateTip");
  EXPECT_EQ(n[20], "rightLittleFingerTip");
  EXPECT_EQ(egodex_unused_joints(Side::kLeft)[3], "leftLittleFingerMetacarpal");
  // joints in an ARKit-like world; camera somewhere else: keypoints come out in the camera
  const ManoModel& m = left_model();
  const ManoParams p = testing::example_params(m, 0.5);
  const Keypoints21 k_cam = mano_keypoints(m, p);
  Eigen::Matrix4d T_wc = Eigen::Matrix4d::Identity();
  T_wc.topLeftCorner<3, 3>() = geometry::rotation_from_axis_angle(Eigen::Vector3d(0.2, 1.0, -0.3));
  T_wc.topRightCorner<3, 1>() = Eigen::Vector3d(1.0, 1.5, -0.4);
  std::vector<Eigen::Matrix4d> T_wj(21, Eigen::Matrix4d::Identity());
  for (int i = 0; i < 21; ++i)
    T_wj[size_t(i)].topRightCorner<3, 1>() = (T_wc * k_cam.row(i).transpose().homogeneous()).head<3>();
  std::vector<float> conf(21, 0.9f);
  const HandObservation o = egodex_observation(T_wc, T_wj, conf);
  EXPECT_LT((o.keypoints - k_cam).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_FLOAT_EQ(float(o.confidence[3]), 0.9f);
  const HandObservation no_conf = egodex_observation(T_wc, T_wj, {});
  EXPECT_EQ(no_conf.confidence[3], 1.0);
  EXPECT_FALSE(egodex_observation(T_wc, std::span<const Eigen::Matrix4d>(T_wj.data(), 20), {}).present);
  // the fit of an EgoDex-mapped frame recovers it
  ManoFitter fitter(m);
  const FrameFit f = fitter.fit_frame(o, p.betas, nullptr);
  EXPECT_TRUE(f.valid);
  EXPECT_LT(f.residual_mm, 1.0);
}

}  // namespace
}  // namespace gala::human
