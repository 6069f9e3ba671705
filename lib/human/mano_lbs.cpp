// MANO skinning: v = Σ_j w_j · G_j · [I | −J_j] · (T + S·β + P·(R − I)), smplx conventions.
#include "human/mano_lbs.h"

namespace gala::human {
namespace {

#if defined(__x86_64__) && defined(__GNUC__)
#define GALA_HUMAN_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define GALA_HUMAN_CLONES
#endif

constexpr int kGroup = 15;  // pose features per pass
static_assert(kNumPoseFeatures % kGroup == 0);

// y[0..n) += Σ_k P[:, k] · f[k] for a column-major n×135 P, summed in k order for every
// element: each pass keeps one element in a register over 15 columns (C++ evaluates the
// sum left to right, and the float stored between passes is exact, so the rounding is that
// of plain sequential accumulation). The order does not depend on the vector width, so the
// AVX2 clone gives the same bytes as the baseline one. Fifteen columns per pass read the
// 1.26 MB of MANO's posedirs at about the cache's streaming rate; five were 25% slower.
GALA_HUMAN_CLONES void blend_add(const float* __restrict P, int64_t n, const float* __restrict f, float* __restrict y) {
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

// blend_add for four frames in one pass: every element of every frame is summed in the
// same order as blend_add sums it (same bits); each loaded P element serves four
// independent sums, which keeps the adders busy where one frame waits on its own sum.
GALA_HUMAN_CLONES void blend_add4(const float* __restrict P, int64_t n, const float* const* f, float* const* y) {
  float* __restrict y0 = y[0];
  float* __restrict y1 = y[1];
  float* __restrict y2 = y[2];
  float* __restrict y3 = y[3];
  for (int k = 0; k < kNumPoseFeatures; k += kGroup) {
    const float* c = P + k * n;
    float g0[kGroup], g1[kGroup], g2[kGroup], g3[kGroup];
    for (int j = 0; j < kGroup; ++j) g0[j] = f[0][k + j], g1[j] = f[1][k + j], g2[j] = f[2][k + j], g3[j] = f[3][k + j];
    for (int64_t i = 0; i < n; ++i) {
      float s0 = y0[i], s1 = y1[i], s2 = y2[i], s3 = y3[i];
      for (int j = 0; j < kGroup; ++j) {
        const float cj = c[j * n + i];
        s0 = s0 + cj * g0[j];
        s1 = s1 + cj * g1[j];
        s2 = s2 + cj * g2[j];
        s3 = s3 + cj * g3[j];
      }
      y0[i] = s0, y1[i] = s1, y2[i] = s2, y3[i] = s3;
    }
  }
}

// v_posed = v_shaped (+ posedirs · (R − I) when pose blend shapes are on) for every
// workspace, four frames per pass over posedirs and the rest one by one.
void pose_blend(const ManoModel& model, const LbsOptions& options, std::span<ManoWorkspace* const> ws) {
  for (ManoWorkspace* w : ws) {
    w->v_posed = w->v_shaped;
    if (!options.pose_blend_shapes) continue;
    for (int j = 1; j < kNumJoints; ++j) {
      const Eigen::Matrix3d& Rl = w->local_rotations[j];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) w->pose_features[9 * (j - 1) + 3 * a + b] = float(Rl(a, b) - (a == b ? 1.0 : 0.0));
    }
  }
  if (!options.pose_blend_shapes) return;
  const float* P = model.posedirs_f().data();
  const int64_t n = 3 * int64_t(model.num_vertices());
  size_t i = 0;
  for (; i + 4 <= ws.size(); i += 4) {
    const float* f[4];
    float* y[4];
    for (size_t q = 0; q < 4; ++q) f[q] = ws[i + q]->pose_features.data(), y[q] = ws[i + q]->v_posed.data();
    blend_add4(P, n, f, y);
  }
  for (; i < ws.size(); ++i) blend_add(P, n, ws[i]->pose_features.data(), ws[i]->v_posed.data());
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

namespace {

// one float per frame of a skinning tile: eight frames side by side in a GNU vector (its
// arithmetic is IEEE per lane, so each lane rounds as the scalar code does), one frame plain
template <int BT>
struct Lanes;
template <>
struct Lanes<1> {
  using type = float;
};
template <>
struct Lanes<8> {
  typedef float type __attribute__((vector_size(32)));
};
template <int BT>
using LanesT = typename Lanes<BT>::type;

// lane b of a tile value (written through set_lane: clang binds no reference to a
// vector element)
inline float get_lane(float x, int) { return x; }
inline void set_lane(float& x, int, float v) { x = v; }
template <typename V>
float get_lane(const V& x, int b) {
  return x[b];
}
template <typename V>
void set_lane(V& x, int b, float v) {
  x[b] = v;
}

// skinning transforms A_j = T_out_camera · G_j · [I | −J_j] of frame b of a tile, as 3×4
// float row-major: A[j][e] holds entry e of every frame of the tile
template <typename V>
void skin_transforms(const Eigen::Isometry3d& T_out_camera, const ManoWorkspace& ws, int b, V (*A)[12]) {
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Isometry3d Aj = T_out_camera * ws.joint_transforms[j];
    Aj.translation() -= Aj.linear() * ws.rest_joints.row(j).transpose();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) set_lane(A[j][4 * r + c], b, float(Aj.linear()(r, c)));
      set_lane(A[j][4 * r + 3], b, float(Aj.translation()[r]));
    }
  }
}

// vertices of BT frames: v = (Σ_k w_k A_{j_k}) · [v_posed; 1], every lane in the order and
// rounding of a single frame (inlined into the cloned wrappers below: clang clones no
// templates)
template <int BT>
__attribute__((always_inline)) inline void skin_vertices(const ManoModel& model, const LanesT<BT> (*A)[12],
                                                         const float* const* vp, double* const* out) {
  using V = LanesT<BT>;
  const int32_t* begin = model.weight_begin().data();
  const uint8_t* joint = model.weight_joint().data();
  const float* value = model.weight_value().data();
  for (int v = 0; v < model.num_vertices(); ++v) {
    V M[12] = {};
    for (int32_t k = begin[v]; k < begin[v + 1]; ++k) {
      const float w = value[k];
      const V* Aj = A[joint[k]];
      for (int e = 0; e < 12; ++e) M[e] += w * Aj[e];
    }
    V x, y, z;
    for (int b = 0; b < BT; ++b) {
      set_lane(x, b, vp[b][3 * v]);
      set_lane(y, b, vp[b][3 * v + 1]);
      set_lane(z, b, vp[b][3 * v + 2]);
    }
    for (int r = 0; r < 3; ++r) {
      V o = M[4 * r] * x + M[4 * r + 1] * y + M[4 * r + 2] * z + M[4 * r + 3];
      for (int b = 0; b < BT; ++b) out[b][3 * v + r] = get_lane(o, b);
    }
  }
}
GALA_HUMAN_CLONES void skin_vertices_8(const ManoModel& model, const LanesT<8> (*A)[12], const float* const* vp,
                                       double* const* out) {
  skin_vertices<8>(model, A, vp, out);
}
GALA_HUMAN_CLONES void skin_vertices_1(const ManoModel& model, const LanesT<1> (*A)[12], const float* const* vp,
                                       double* const* out) {
  skin_vertices<1>(model, A, vp, out);
}

// the 21 keypoints in the camera frame: joints, then the tip vertices skinned in double
void skin_keypoints(const ManoModel& model, ManoWorkspace* ws) {
  const int32_t* begin = model.weight_begin().data();
  const uint8_t* joint = model.weight_joint().data();
  const float* value = model.weight_value().data();
  const float* vp = ws->v_posed.data();
  Keypoints21 mano_order;
  mano_order.topRows<kNumJoints>() = ws->joints;
  for (int t = 0; t < 5; ++t) {
    const int v = model.tip_vertices()[t];
    const Eigen::Vector3d x(vp[3 * v], vp[3 * v + 1], vp[3 * v + 2]);
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int32_t k = begin[v]; k < begin[v + 1]; ++k) {
      const int j = joint[k];
      p += double(value[k]) * (ws->joint_transforms[j] * (x - ws->rest_joints.row(j).transpose()));
    }
    mano_order.row(kNumJoints + t) = p.transpose();
  }
  ws->keypoints = mano_to_openpose(mano_order);
}

// skinning of v_posed and the keypoints for a tile of BT frames
template <int BT>
void skin_tile(const ManoModel& model, const Eigen::Isometry3d* T_out_camera, ManoWorkspace* const* ws) {
  LanesT<BT> A[kNumJoints][12];
  const float* vp[BT];
  double* out[BT];
  for (int b = 0; b < BT; ++b) {
    skin_transforms(T_out_camera[b], *ws[b], b, A);
    vp[b] = ws[b]->v_posed.data();
    out[b] = ws[b]->vertices.data();
  }
  if constexpr (BT == 8)
    skin_vertices_8(model, A, vp, out);
  else
    skin_vertices_1(model, A, vp, out);
  for (int b = 0; b < BT; ++b) skin_keypoints(model, ws[b]);
}

constexpr int kSkinTile = 8;  // frames per skinning tile

}  // namespace

void mano_skin_batch(const ManoModel& model, const LbsOptions& options, std::span<const Eigen::Isometry3d> T_out_camera,
                     std::span<ManoWorkspace* const> ws) {
  pose_blend(model, options, ws);
  size_t i = 0;
  for (; i + kSkinTile <= ws.size(); i += kSkinTile) skin_tile<kSkinTile>(model, &T_out_camera[i], &ws[i]);
  for (; i < ws.size(); ++i) skin_tile<1>(model, &T_out_camera[i], &ws[i]);
}

void mano_skin(const ManoModel& model, const LbsOptions& options, const Eigen::Isometry3d& T_out_camera,
               ManoWorkspace* ws) {
  mano_skin_batch(model, options, std::span(&T_out_camera, 1), std::span(&ws, 1));
}

void mano_forward(const ManoModel& model, const ManoParams& params, const LbsOptions& options, ManoWorkspace* ws) {
  mano_pose_joints(model, params, options, ws);
  mano_skin(model, options, Eigen::Isometry3d::Identity(), ws);
}

}  // namespace gala::human
