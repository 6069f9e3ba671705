// Shared helpers of the human tests: synthetic models and a reference LBS written with
// plain loops over the raw arrays (independent of the library's fast path).
#pragma once

#include <cmath>

#include "geometry/transform.h"
#include "human/mano_model.h"
#include "human/mano_pose.h"
#include "human/mano_synthetic.h"

namespace gala::human::testing {

inline const ManoModel& right_model() {
  static const ManoModel m = value_or_throw(make_synthetic_mano(Side::kRight));
  return m;
}
inline const ManoModel& left_model() {
  static const ManoModel m = value_or_throw(make_synthetic_mano(Side::kLeft));
  return m;
}

/// Reference LBS in double from the arrays: smplx's recipe step by step.
inline geometry::Points3d reference_lbs(const ManoArrays& a, const ManoParams& p, bool pose_blend = true,
                                        Joints16* joints_out = nullptr) {
  const int V = int(a.v_template.rows());
  geometry::Points3d vs(V, 3);
  for (int v = 0; v < V; ++v)
    for (int c = 0; c < 3; ++c) {
      double x = a.v_template(v, c);
      for (int b = 0; b < kNumBetas; ++b) x += a.shapedirs(3 * v + c, b) * p.betas[b];
      vs(v, c) = x;
    }
  Joints16 J = Joints16::Zero();
  for (int j = 0; j < kNumJoints; ++j)
    for (int v = 0; v < V; ++v) J.row(j) += a.j_regressor(j, v) * vs.row(v);
  std::vector<double> f(kNumPoseFeatures);
  for (int j = 1; j < kNumJoints; ++j)
    for (int r = 0; r < 3; ++r)
      for (int q = 0; q < 3; ++q) f[9 * (j - 1) + 3 * r + q] = p.pose.rotations[j](r, q) - (r == q ? 1 : 0);
  geometry::Points3d vp = vs;
  if (pose_blend)
    for (int v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < kNumPoseFeatures; ++k) vp(v, c) += a.posedirs(3 * v + c, k) * f[k];
  std::array<Eigen::Matrix4d, kNumJoints> G;
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Matrix4d L = Eigen::Matrix4d::Identity();
    L.topLeftCorner<3, 3>() = p.pose.rotations[j];
    const int par = a.parents[j];
    L.topRightCorner<3, 1>() = par < 0 ? Eigen::Vector3d(J.row(j)) : Eigen::Vector3d(J.row(j) - J.row(par));
    G[j] = par < 0 ? L : Eigen::Matrix4d(G[par] * L);
  }
  if (joints_out)
    for (int j = 0; j < kNumJoints; ++j) joints_out->row(j) = (G[j].topRightCorner<3, 1>() + p.trans).transpose();
  geometry::Points3d out(V, 3);
  for (int v = 0; v < V; ++v) {
    Eigen::Vector3d acc = Eigen::Vector3d::Zero();
    for (int j = 0; j < kNumJoints; ++j) {
      const Eigen::Vector3d rest = vp.row(v).transpose() - J.row(j).transpose();
      acc += a.weights(v, j) * (G[j].topLeftCorner<3, 3>() * rest + G[j].topRightCorner<3, 1>());
    }
    out.row(v) = (acc + p.trans).transpose();
  }
  return out;
}

/// A smooth, moderately articulated pose: flexion of every finger joint about the
/// model's flexion axis (from hands_mean), spread, and a global rotation.
inline ManoParams example_params(const ManoModel& m, double phase, double flex = 0.6) {
  std::array<double, 48> aa{};
  const Eigen::Vector3d g =
      Eigen::Vector3d(0.4 * std::sin(phase), 0.3 * std::cos(0.7 * phase), 0.5 * std::sin(0.3 * phase + 1));
  for (int c = 0; c < 3; ++c) aa[c] = g[c];
  for (int j = 1; j < kNumJoints; ++j) {
    Eigen::Vector3d axis = m.arrays().hands_mean.segment<3>(3 * (j - 1));
    if (axis.norm() > 0) axis.normalize();
    const double ang = flex * (0.5 + 0.5 * std::sin(phase + 0.4 * j));
    Eigen::Vector3d w = ang * axis;
    w += 0.05 * Eigen::Vector3d(std::sin(phase * 1.3 + j), std::cos(phase + 2 * j), 0.0);
    for (int c = 0; c < 3; ++c) aa[3 * j + c] = w[c];
  }
  ManoParams p;
  p.pose = value_or_throw(ManoPose::from_axis_angle(aa, m, HandMean::kFlat));
  p.betas << 0.8, -0.5, 0.3, 0.4, -0.2, 0.5, -0.3, 0.1, 0.2, -0.1;
  p.trans = Eigen::Vector3d(0.05 * std::sin(phase), -0.03, 0.45 + 0.05 * std::cos(phase));
  return p;
}

}  // namespace gala::human::testing

// allocation counter of the test binary (defined in mano_lbs_test.cpp)
#include <atomic>
extern std::atomic<bool> g_count;
extern std::atomic<long> g_allocs;
