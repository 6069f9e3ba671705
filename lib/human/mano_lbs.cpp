// MANO skinning: v = Σ_j w_j · G_j · [I | −J_j] · (T + S·β + P·(R − I)), smplx conventions.
#include "human/mano_lbs.h"

namespace gala::human {
namespace {

#if defined(__x86_64__) && defined(__GNUC__)
#define GALA_HUMAN_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define GALA_HUMAN_CLONES
#endif

// y[0..n) += Σ_k P[:, k] · f[k] for a column-major n×135 P, summed in k order for every
// element: each pass keeps one element in a register over 15 columns (C++ evaluates the
// sum left to right, and the float stored between passes is exact, so the rounding is that
// of plain sequential accumulation). The order does not depend on the vector width, so the
// AVX2 clone gives the same bytes as the baseline one. Fifteen columns per pass read the
// 1.26 MB of MANO's posedirs at about the cache's streaming rate; five were 25% slower.
GALA_HUMAN_CLONES void blend_add(const float* __restrict P, int64_t n, const float* __restrict f, float* __restrict y) {
  constexpr int kGroup = 15;
  static_assert(kNumPoseFeatures % kGroup == 0);
  for (int k = 0; k < kNumPoseFeatures; k += kGroup) {
    const float* c = P + k * n;
    const float* g = f + k;
    for (int64_t i = 0; i < n; ++i) {
      float s = y[i];
      for (int j = 0; j < kGroup; ++j) s = s + c[j * n + i] * g[j];
      y[i] = s;
    }
  }
}

}  // namespace

ManoWorkspace::ManoWorkspace(const ManoModel& model) {
  const int V = model.num_vertices();
  cached_betas.setZero();
  v_shaped.resize(3 * V);
  v_posed.resize(3 * V);
  vertices.resize(V, 3);
  rest_joints.setZero();
  pose_features.setZero();
  joints.setZero();
  keypoints.setZero();
  for (auto& T : joint_transforms) T.setIdentity();
}

void mano_pose_joints(const ManoModel& model, const ManoParams& params, const LbsOptions& options, ManoWorkspace* ws) {
  const bool shape_blend = options.shape_blend_shapes;
  if (!ws->shape_cached || ws->cached_shape_blend != shape_blend || ws->cached_betas != params.betas) {
    const Eigen::Matrix<double, kNumBetas, 1> b =
        shape_blend ? params.betas : Eigen::Matrix<double, kNumBetas, 1>::Zero();
    ws->v_shaped = model.v_template_f();
    if (shape_blend) ws->v_shaped.noalias() += model.shapedirs_f() * b.cast<float>();
    ws->rest_joints = model.rest_joints(b);
    ws->cached_betas = params.betas;
    ws->cached_shape_blend = shape_blend;
    ws->shape_cached = true;
  }
  const Joints16& J = ws->rest_joints;
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Isometry3d local;
    local.linear() = params.pose.rotations[j];
    ws->local_rotations[j] = params.pose.rotations[j];
    const int p = kManoParents[j];
    if (p < 0) {
      local.translation() = J.row(j).transpose() + params.trans;
      ws->joint_transforms[j] = local;
    } else {
      local.translation() = (J.row(j) - J.row(p)).transpose();
      ws->joint_transforms[j] = ws->joint_transforms[p] * local;
    }
    ws->joints.row(j) = ws->joint_transforms[j].translation().transpose();
  }
}

void mano_skin(const ManoModel& model, const LbsOptions& options, const Eigen::Isometry3d& T_out_camera,
               ManoWorkspace* ws) {
  const int V = model.num_vertices();
  const Joints16& J = ws->rest_joints;
  if (options.pose_blend_shapes) {
    for (int j = 1; j < kNumJoints; ++j) {
      const Eigen::Matrix3d& Rl = ws->local_rotations[j];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) ws->pose_features[9 * (j - 1) + 3 * a + b] = float(Rl(a, b) - (a == b ? 1.0 : 0.0));
    }
    ws->v_posed = ws->v_shaped;
    blend_add(model.posedirs_f().data(), ws->v_posed.size(), ws->pose_features.data(), ws->v_posed.data());
  } else {
    ws->v_posed = ws->v_shaped;
  }

  // skinning transforms A_j = T_out_camera · G_j · [I | −J_j], as 3×4 float, row-major
  alignas(32) float A[kNumJoints][12];
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Isometry3d Aj = T_out_camera * ws->joint_transforms[j];
    Aj.translation() -= Aj.linear() * J.row(j).transpose();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) A[j][4 * r + c] = float(Aj.linear()(r, c));
      A[j][4 * r + 3] = float(Aj.translation()[r]);
    }
  }
  const int32_t* begin = model.weight_begin().data();
  const uint8_t* joint = model.weight_joint().data();
  const float* value = model.weight_value().data();
  const float* vp = ws->v_posed.data();
  double* out = ws->vertices.data();
  for (int v = 0; v < V; ++v) {
    float M[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (int32_t k = begin[v]; k < begin[v + 1]; ++k) {
      const float w = value[k];
      const float* Aj = A[joint[k]];
      for (int e = 0; e < 12; ++e) M[e] += w * Aj[e];
    }
    const float x = vp[3 * v], y = vp[3 * v + 1], z = vp[3 * v + 2];
    out[3 * v + 0] = M[0] * x + M[1] * y + M[2] * z + M[3];
    out[3 * v + 1] = M[4] * x + M[5] * y + M[6] * z + M[7];
    out[3 * v + 2] = M[8] * x + M[9] * y + M[10] * z + M[11];
  }

  // keypoints in the camera frame: joints, then the tip vertices skinned in double
  Keypoints21 mano_order;
  mano_order.topRows<kNumJoints>() = ws->joints;
  for (int t = 0; t < 5; ++t) {
    const int v = model.tip_vertices()[t];
    const Eigen::Vector3d x(vp[3 * v], vp[3 * v + 1], vp[3 * v + 2]);
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int32_t k = begin[v]; k < begin[v + 1]; ++k) {
      const int j = joint[k];
      p += double(value[k]) * (ws->joint_transforms[j] * (x - J.row(j).transpose()));
    }
    mano_order.row(kNumJoints + t) = p.transpose();
  }
  ws->keypoints = mano_to_openpose(mano_order);
}

void mano_forward(const ManoModel& model, const ManoParams& params, const LbsOptions& options, ManoWorkspace* ws) {
  mano_pose_joints(model, params, options, ws);
  mano_skin(model, options, Eigen::Isometry3d::Identity(), ws);
}

}  // namespace gala::human
