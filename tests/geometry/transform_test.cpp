// Sim(3) identities, Euler and axis-angle conversions against hand-built matrices,
// geodesic angles, random rotations, frames from axes and the float point kernel.
#include "geometry/transform.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

namespace gala::geometry {
namespace {

constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d rx(double a) {
  Eigen::Matrix3d m;
  m << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return m;
}
Eigen::Matrix3d ry(double a) {
  Eigen::Matrix3d m;
  m << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return m;
}
Eigen::Matrix3d rz(double a) {
  Eigen::Matrix3d m;
  m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return m;
}

Rng test_rng(uint64_t seed = 1) { return Rng(seed, "transform-test", -1, -1, Purpose::kSynthetic); }

Sim3 random_sim3(Rng& rng) {
  Sim3 s;
  s.scale = rng.uniform(0.2, 3.0);
  s.rotation = random_rotation(rng);
  s.translation = Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
  return s;
}

void expect_rotation(const Eigen::Matrix3d& R, double tol = 1e-12) {
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), tol);
  EXPECT_NEAR(R.determinant(), 1.0, tol);
}

TEST(Sim3Test, ComposeInverseAndMatrix) {
  Rng rng = test_rng();
  for (int trial = 0; trial < 50; ++trial) {
    const Sim3 a = random_sim3(rng), b = random_sim3(rng);
    const Eigen::Vector3d x(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    EXPECT_LT(((a * b).apply(x) - a.apply(b.apply(x))).norm(), 1e-12);
    EXPECT_LT((a.inverse().apply(a.apply(x)) - x).norm(), 1e-12);
    const Sim3 id = a * a.inverse();
    EXPECT_NEAR(id.scale, 1.0, 1e-12);
    EXPECT_LT((id.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_LT(id.translation.norm(), 1e-12);
    EXPECT_LT(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 1e-12);
    EXPECT_LT((a.inverse().matrix() - a.matrix().inverse()).norm(), 1e-10);
    // from_matrix ∘ matrix is the identity
    const Sim3 back = Sim3::from_matrix(a.matrix());
    EXPECT_NEAR(back.scale, a.scale, 1e-12);
    EXPECT_LT((back.rotation - a.rotation).norm(), 1e-12);
    EXPECT_LT((back.translation - a.translation).norm(), 1e-15);
    const Eigen::Vector4d h = a.matrix() * x.homogeneous();
    EXPECT_LT((h.head<3>() - a.apply(x)).norm(), 1e-12);
  }
}

TEST(Sim3Test, IsometryAndPointsInPlace) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rz(0.4) * rx(-1.1);
  T.translation() = Eigen::Vector3d(0.1, 0.2, 0.3);
  const Sim3 s = Sim3::from_isometry(T);
  EXPECT_EQ(s.scale, 1.0);
  EXPECT_LT((s.matrix() - T.matrix()).norm(), 1e-15);
  EXPECT_EQ(Sim3::identity().matrix(), Eigen::Matrix4d::Identity());

  Rng rng = test_rng(2);
  Sim3 a = random_sim3(rng);
  Points3f p(5, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0.3f, -0.2f, 0.7f;
  Points3f q = p;
  a.apply(&q);
  for (int i = 0; i < 5; ++i) {
    const Eigen::Vector3d expected = a.apply(Eigen::Vector3d(p.row(i).transpose().cast<double>()));
    EXPECT_LT((q.row(i).transpose().cast<double>() - expected).norm(), 1e-6);
  }
}

TEST(RpyTest, MatchesHandBuiltExtrinsicXyz) {
  const double roll = 0.3, pitch = -0.7, yaw = 2.1;
  EXPECT_LT((rotation_from_rpy(roll, pitch, yaw) - rz(yaw) * ry(pitch) * rx(roll)).norm(), 1e-15);
  // roll π/2 alone maps +y to +z; yaw π/2 alone maps +x to +y
  EXPECT_LT((rotation_from_rpy(kPi / 2, 0, 0) * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  EXPECT_LT((rotation_from_rpy(0, 0, kPi / 2) * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
  // pitch π/2 alone maps +z to +x
  EXPECT_LT((rotation_from_rpy(0, kPi / 2, 0) * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 1e-15);
}

TEST(RpyTest, RpyFromRotationInverts) {
  Rng rng = test_rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    const double r = rng.uniform(-kPi, kPi), p = rng.uniform(-kPi / 2, kPi / 2), y = rng.uniform(-kPi, kPi);
    const Eigen::Vector3d rpy = rpy_from_rotation(rotation_from_rpy(r, p, y));
    EXPECT_NEAR(rpy[0], r, 1e-9);
    EXPECT_NEAR(rpy[1], p, 1e-9);
    EXPECT_NEAR(rpy[2], y, 1e-9);
  }
  // gimbal lock: the angles differ but reproduce the rotation, pitch is exact
  for (double p : {kPi / 2, -kPi / 2}) {
    const Eigen::Matrix3d R = rotation_from_rpy(0.4, p, -1.2);
    const Eigen::Vector3d rpy = rpy_from_rotation(R);
    EXPECT_NEAR(rpy[1], p, 1e-9);
    EXPECT_LT((rotation_from_rpy(rpy[0], rpy[1], rpy[2]) - R).norm(), 1e-9);
  }
}

TEST(AxisAngleTest, KnownRotations) {
  EXPECT_EQ(rotation_from_axis_angle(Eigen::Vector3d::Zero()), Eigen::Matrix3d::Identity());
  EXPECT_LT((rotation_from_axis_angle({0, 0, kPi / 2}) * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(),
            1e-15);
  EXPECT_LT((rotation_from_axis_angle({0.7, 0, 0}) - rx(0.7)).norm(), 1e-15);
  EXPECT_LT((rotation_from_axis_angle({0, -0.7, 0}) - ry(-0.7)).norm(), 1e-15);
  const Eigen::Vector3d w(0.3, -0.4, 1.2);
  const Eigen::Matrix3d R = rotation_from_axis_angle(w);
  expect_rotation(R);
  EXPECT_LT((R * w - w).norm(), 1e-15);  // the axis is fixed
  EXPECT_NEAR(rotation_angle_between(Eigen::Matrix3d::Identity(), R), w.norm(), 1e-12);
}

TEST(RotationAngleTest, KnownAngles) {
  EXPECT_NEAR(rotation_angle_between(Eigen::Matrix3d::Identity(), rz(0.3)), 0.3, 1e-12);
  EXPECT_NEAR(rotation_angle_between(rz(0.3), Eigen::Matrix3d::Identity()), 0.3, 1e-12);
  EXPECT_NEAR(rotation_angle_between(rz(1.0), rz(-0.5)), 1.5, 1e-12);
  EXPECT_NEAR(rotation_angle_between(Eigen::Matrix3d::Identity(), rx(kPi)), kPi, 1e-12);
  EXPECT_NEAR(rotation_angle_between(ry(2.5), ry(-2.5)), 2 * kPi - 5.0, 1e-12);  // wraps through π
  EXPECT_NEAR(rotation_angle_between(rx(1e-7), Eigen::Matrix3d::Identity()), 1e-7, 1e-15);
  const Eigen::Matrix3d a = rotation_from_rpy(0.1, 0.2, 0.3);
  EXPECT_NEAR(rotation_angle_between(a, a), 0.0, 1e-15);
  EXPECT_NEAR(rotation_angle_between(a, a * rotation_from_axis_angle({0.5, 0.5, -0.5})), std::sqrt(0.75), 1e-12);
}

TEST(RandomRotationTest, OrthonormalDeterministicAndUnbiased) {
  Rng rng = test_rng(4), same = test_rng(4);
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d R = random_rotation(rng);
    expect_rotation(R);
    ASSERT_EQ(R, random_rotation(same));
    sum += R;
  }
  // E[R] = 0 for the uniform (Haar) distribution; each entry has variance 1/3
  EXPECT_LT((sum / n).cwiseAbs().maxCoeff(), 5 * std::sqrt(1.0 / 3.0 / n));
  EXPECT_NE(random_rotation(rng), random_rotation(rng));
}

TEST(RandomRotationTest, BoundedAngle) {
  Rng rng = test_rng(5);
  double max_seen = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Matrix3d R = random_rotation_bounded(rng, 0.25);
    expect_rotation(R);
    const double angle = rotation_angle_between(Eigen::Matrix3d::Identity(), R);
    ASSERT_LE(angle, 0.25 + 1e-12);
    max_seen = std::max(max_seen, angle);
  }
  EXPECT_GT(max_seen, 0.24);
  EXPECT_LT((random_rotation_bounded(rng, 0.0) - Eigen::Matrix3d::Identity()).norm(), 1e-15);
}

TEST(FrameFromAxesTest, RightHandedWithXAlongAxis) {
  const Eigen::Vector3d origin(0.1, -0.2, 0.3), x_axis(2, 0, 0), z_hint(1, 0.5, 3);
  bool ok = false;
  const Eigen::Isometry3d T = frame_from_axes(origin, x_axis, z_hint, &ok);
  ASSERT_TRUE(ok);
  const Eigen::Matrix3d R = T.linear();
  expect_rotation(R);
  EXPECT_LT((R.col(0) - Eigen::Vector3d::UnitX()).norm(), 1e-15);
  // z: the part of the hint orthogonal to x, normalised
  EXPECT_LT((R.col(2) - Eigen::Vector3d(0, 0.5, 3).normalized()).norm(), 1e-15);
  EXPECT_LT((R.col(1) - R.col(2).cross(R.col(0))).norm(), 1e-15);
  EXPECT_LT((R.col(0).cross(R.col(1)) - R.col(2)).norm(), 1e-15);
  EXPECT_EQ(T.translation(), origin);
  // p_parent = T_parent_frame p_frame: the frame's +x lands along x_axis from the origin
  EXPECT_LT((T * Eigen::Vector3d(1, 0, 0) - (origin + x_axis.normalized())).norm(), 1e-15);

  // an oblique case
  const Eigen::Vector3d xa(1, 1, 0), zh(0, 0, -1);
  const Eigen::Isometry3d T2 = frame_from_axes(Eigen::Vector3d::Zero(), xa, zh, &ok);
  ASSERT_TRUE(ok);
  EXPECT_LT((T2.linear().col(0) - xa.normalized()).norm(), 1e-15);
  EXPECT_LT((T2.linear().col(2) - zh).norm(), 1e-15);
  EXPECT_LT((T2.linear().col(1) - zh.cross(xa.normalized())).norm(), 1e-15);
  (void)frame_from_axes(origin, x_axis, z_hint);  // ok may be null
}

TEST(FrameFromAxesTest, DegenerateInputFlagsAndReturnsIdentity) {
  const Eigen::Vector3d o(1, 2, 3);
  struct Case {
    Eigen::Vector3d x, z;
  };
  const std::vector<Case> cases = {
      {{0, 0, 0}, {0, 0, 1}},            // zero x
      {{1, 0, 0}, {0, 0, 0}},            // zero hint
      {{1, 0, 0}, {-3, 0, 0}},           // parallel
      {{1, 2, 3}, {2, 4, 6}},            // parallel, oblique
      {{std::nan(""), 0, 0}, {0, 0, 1}}  // not finite
  };
  for (const Case& c : cases) {
    bool ok = true;
    const Eigen::Isometry3d T = frame_from_axes(o, c.x, c.z, &ok);
    EXPECT_FALSE(ok) << c.x.transpose() << " / " << c.z.transpose();
    EXPECT_TRUE(T.isApprox(Eigen::Isometry3d::Identity()));
  }
}

TEST(TransformPointsTest, MatchesEigenAndWorksInPlace) {
  Rng rng = test_rng(6);
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = random_rotation(rng).cast<float>();
  T.translation() = Eigen::Vector3f(0.5f, -1.0f, 2.0f);
  const int n = 257;
  std::vector<float> in(3 * n), out(3 * n);
  for (float& v : in) v = float(rng.uniform(-1, 1));
  transform_points(T, in.data(), out.data(), n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f expected = T * Eigen::Vector3f(in[3 * i], in[3 * i + 1], in[3 * i + 2]);
    ASSERT_LT((Eigen::Vector3f(out[3 * i], out[3 * i + 1], out[3 * i + 2]) - expected).norm(), 1e-6f);
  }
  std::vector<float> inplace = in;
  transform_points(T, inplace.data(), inplace.data(), n);
  EXPECT_EQ(inplace, out);
  transform_points(T, in.data(), out.data(), 0);  // nothing to do
}

// every count from 0 to 70 (whole and partial 16-point blocks of the vector path, and the
// scalar path below 4 points) gives the bits of the scalar expression, out of place and in
// place, and writes nothing past the last point
TEST(TransformPointsTest, EveryCountGivesTheScalarBitsAndStaysInBounds) {
  Rng rng = test_rng(7);
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = random_rotation(rng).cast<float>();
  T.translation() = Eigen::Vector3f(-0.25f, 0.125f, 3.0f);
  const Eigen::Matrix3f R = T.linear();
  const Eigen::Vector3f t = T.translation();
  constexpr float kGuard = -1234.5f;
  for (int n = 0; n <= 70; ++n) {
    std::vector<float> in(size_t(3 * n)), out(size_t(3 * n + 48), kGuard), expected(size_t(3 * n));
    for (float& v : in) v = float(rng.uniform(-2, 2));
    for (int i = 0; i < n; ++i) {
      const float x = in[size_t(3 * i)], y = in[size_t(3 * i + 1)], z = in[size_t(3 * i + 2)];
      for (int r = 0; r < 3; ++r) expected[size_t(3 * i + r)] = R(r, 0) * x + R(r, 1) * y + R(r, 2) * z + t[r];
    }
    // bit patterns, not float ==: a −0 where the scalar code gives +0 would differ
    const auto same_bits = [&](const std::vector<float>& got) {
      return expected.empty() || std::memcmp(got.data(), expected.data(), expected.size() * sizeof(float)) == 0;
    };
    transform_points(T, in.data(), out.data(), n);
    ASSERT_TRUE(same_bits(out)) << n << " points";
    for (size_t k = size_t(3 * n); k < out.size(); ++k) ASSERT_EQ(out[k], kGuard) << n << " points, float " << k;
    transform_points(T, in.data(), in.data(), n);
    ASSERT_TRUE(same_bits(in)) << n << " points in place";
  }
}

}  // namespace
}  // namespace gala::geometry
