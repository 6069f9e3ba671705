// MANO keypoint fitting: analytic Jacobians of the 21 keypoints with respect to local
// rotation increments (R ← R·exp(δ)), evaluated on the 16 joints and the 5 tip vertices only
// (no mesh skinning); Levenberg–Marquardt per frame on block-sparse normal equations (3×3
// blocks, fingers first, so the Cholesky factor has no fill-in between fingers when the tips'
// pose blend shapes do not couple them); shape by one linear least-squares step per round.
#include "human/mano_fit.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "human/units.h"

namespace gala::human {
namespace {

// Unknowns in 3-column blocks: 0..14 joints 1..15 (rotation increments), 15 the global
// rotation increment, 16 the translation (metres). Public Jacobian columns: see public_col.
constexpr int kBlocks = 17;
constexpr int kRootBlock = 15;
constexpr int kTransBlock = 16;
constexpr int kTips = 5;

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Betas = Eigen::Matrix<double, kNumBetas, 1>;
using Points21 = Eigen::Matrix<double, kNumKeypoints, 3, Eigen::RowMajor>;  // MANO order, metres

int block_of(int joint) { return joint == 0 ? kRootBlock : joint - 1; }
int public_col(int block) { return block < kRootBlock ? 6 + 3 * block : block == kRootBlock ? 0 : 3; }

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Mat3 so3_exp(const Vec3& w) {
  const double t = w.norm();
  if (t < 1e-12) return Mat3::Identity() + skew(w);
  return Eigen::AngleAxisd(t, w / t).toRotationMatrix();
}

}  // namespace

namespace detail {

// one tip vertex: skinning weights and pose blend shapes rearranged per joint j as three
// 3×3 matrices M[b] with M[b](:, a) = posedirs(:, 9(j−1) + 3a + b), so that
// posedirs_j · flat(R_j − I) = Σ_b M[b] (R_j(:, b) − e_b), metres per unit entry
struct TipData {
  int vertex = 0;
  std::array<double, kNumJoints> weight{};
  std::array<std::array<Mat3, 3>, kNumPoseJoints> M;
  std::array<Vec3, kNumPoseJoints> M_trace;        // Σ_b M[b](:, b)
  std::array<int, kNumPoseJoints> blend_joints{};  // joints (1..15) with nonzero blend shapes
  int num_blend_joints = 0;
};

struct FitModel {
  const ManoModel* model = nullptr;
  std::array<TipData, kTips> tips;
  // Jacobian pattern per keypoint (MANO order): nonzero blocks, ascending; slot of a block
  std::array<std::array<int, kBlocks>, kNumKeypoints> blocks{};
  std::array<int, kNumKeypoints> num_blocks{};
  std::array<std::array<int, kBlocks>, kNumKeypoints> slot{};  // −1 when the block is zero
  // pattern of the Cholesky factor (upper blocks, with fill-in): row I's blocks K > I
  std::array<std::array<int, kBlocks>, kBlocks> upper{};
  std::array<int, kBlocks> num_upper{};
};

}  // namespace detail

namespace {

using detail::FitModel;
using detail::TipData;

void fill_tip(const ManoModel& m, int t, TipData* tip, std::array<bool, kBlocks>* used) {
  const ManoArrays& a = m.arrays();
  tip->vertex = m.tip_vertices()[t];
  (*used)[kTransBlock] = true;
  for (int j = 0; j < kNumJoints; ++j) {
    tip->weight[j] = a.weights(tip->vertex, j);
    if (tip->weight[j] != 0.0)
      for (int p = j; p >= 0; p = kManoParents[p]) (*used)[block_of(p)] = true;
  }
  for (int j = 1; j < kNumJoints; ++j) {
    const Eigen::Matrix<double, 3, 9> P = a.posedirs.block<3, 9>(3 * tip->vertex, 9 * (j - 1));
    auto& M = tip->M[j - 1];
    for (int b = 0; b < 3; ++b)
      for (int r = 0; r < 3; ++r) M[b].col(r) = P.col(3 * r + b);
    tip->M_trace[j - 1] = M[0].col(0) + M[1].col(1) + M[2].col(2);
    if (P.isZero(0)) continue;
    tip->blend_joints[tip->num_blend_joints++] = j;
    (*used)[block_of(j)] = true;
  }
}

// symbolic block Cholesky: the normal matrix's pattern, then the fill-in of elimination in
// block order
void fill_factor_pattern(FitModel* fm) {
  std::array<std::array<bool, kBlocks>, kBlocks> nz{};
  for (int b = 0; b < kBlocks; ++b) nz[b][b] = true;
  for (int k = 0; k < kNumKeypoints; ++k)
    for (int i = 0; i < fm->num_blocks[k]; ++i)
      for (int j = i; j < fm->num_blocks[k]; ++j) nz[fm->blocks[k][i]][fm->blocks[k][j]] = true;
  for (int J = 0; J < kBlocks; ++J) {
    int n = 0;
    for (int K = J + 1; K < kBlocks; ++K)
      if (nz[J][K]) fm->upper[J][n++] = K;
    fm->num_upper[J] = n;
    for (int a = 0; a < n; ++a)
      for (int b = a; b < n; ++b) nz[fm->upper[J][a]][fm->upper[J][b]] = true;
  }
}

FitModel make_fit_model(const ManoModel& m) {
  FitModel fm;
  fm.model = &m;
  std::array<std::array<bool, kBlocks>, kNumKeypoints> used{};
  for (int i = 0; i < kNumJoints; ++i) {
    used[i][kTransBlock] = true;
    for (int p = kManoParents[i]; p >= 0; p = kManoParents[p]) used[i][block_of(p)] = true;
  }
  for (int t = 0; t < kTips; ++t) fill_tip(m, t, &fm.tips[t], &used[kNumJoints + t]);
  for (int k = 0; k < kNumKeypoints; ++k) {
    int n = 0;
    fm.slot[k].fill(-1);
    for (int b = 0; b < kBlocks; ++b)
      if (used[k][b]) {
        fm.slot[k][b] = n;
        fm.blocks[k][n++] = b;
      }
    fm.num_blocks[k] = n;
  }
  fill_factor_pattern(&fm);
  return fm;
}

// per-shape data: rest joints and the tip vertices' rest positions, metres (model frame)
struct Shape {
  Joints16 J;
  std::array<Vec3, kTips> tip_rest;
};

Shape make_shape(const FitModel& fm, const Betas& betas) {
  const ManoModel& m = *fm.model;
  Shape s;
  s.J = m.rest_joints(betas);
  const ManoArrays& a = m.arrays();
  for (int t = 0; t < kTips; ++t) {
    const int v = fm.tips[t].vertex;
    for (int c = 0; c < 3; ++c) s.tip_rest[t][c] = a.v_template(v, c) + a.shapedirs.row(3 * v + c).dot(betas);
  }
  return s;
}

struct State {
  std::array<Mat3, kNumJoints> R;
  Vec3 t = Vec3::Zero();
};

// forward kinematics of one state: what the keypoints and their Jacobian need
struct Pose {
  std::array<Mat3, kNumJoints> A;                     // joint frame → camera rotation
  std::array<Vec3, kNumJoints> o;                     // joint positions before translation, metres
  std::array<Mat3, kTips> B;                          // Σ_i w_i A_i per tip
  std::array<std::array<Vec3, kNumJoints>, kTips> y;  // per tip, joint i's transform of it (w_i ≠ 0)
  Points21 P;                                         // keypoints, MANO order, camera frame, metres
};

void forward(const FitModel& fm, const Shape& s, const State& x, Pose* q) {
  for (int j = 0; j < kNumJoints; ++j) {
    const int p = kManoParents[j];
    if (p < 0) {
      q->A[j] = x.R[j];
      q->o[j] = s.J.row(j).transpose();
    } else {
      q->A[j].noalias() = q->A[p] * x.R[j];
      q->o[j].noalias() = q->A[p] * (s.J.row(j) - s.J.row(p)).transpose();
      q->o[j] += q->o[p];
    }
    q->P.row(j) = (q->o[j] + x.t).transpose();
  }
  for (int t = 0; t < kTips; ++t) {
    const TipData& tip = fm.tips[t];
    Vec3 vp = s.tip_rest[t];  // rest tip with pose blend shapes, Σ_b M_b (R(:, b) − e_b)
    for (int n = 0; n < tip.num_blend_joints; ++n) {
      const int j = tip.blend_joints[n];
      const auto& M = tip.M[j - 1];
      vp.noalias() += M[0] * x.R[j].col(0) + M[1] * x.R[j].col(1) + M[2] * x.R[j].col(2);
      vp -= tip.M_trace[j - 1];
    }
    Vec3 p = Vec3::Zero();
    Mat3 B = Mat3::Zero();
    for (int i = 0; i < kNumJoints; ++i) {
      const double w = tip.weight[i];
      if (w == 0.0) continue;
      Vec3& y = q->y[t][i];
      y.noalias() = q->A[i] * (vp - s.J.row(i).transpose());
      y += q->o[i];
      p += w * y;
      B += w * q->A[i];
    }
    q->B[t] = B;
    q->P.row(kNumJoints + t) = (p + x.t).transpose();
  }
}

// d keypoint / d block, per keypoint and slot of FitModel::blocks (unweighted, metres per
// radian or per metre)
struct Jacobian {
  std::array<std::array<Mat3, kBlocks>, kNumKeypoints> J;
};

// −[u]× A, column by column: A(:, c) × u
Mat3 cross_left(const Vec3& u, const Mat3& A) {
  Mat3 out;
  for (int c = 0; c < 3; ++c) out.col(c) = A.col(c).cross(u);
  return out;
}

void tip_jacobian(const FitModel& fm, const State& x, const Pose& q, int t, std::array<Mat3, kBlocks>* J) {
  const TipData& tip = fm.tips[t];
  const auto& slot = fm.slot[kNumJoints + t];
  std::array<Vec3, kNumJoints> acc;
  for (auto& v : acc) v.setZero();
  for (int i = 0; i < kNumJoints; ++i) {
    const double w = tip.weight[i];
    if (w == 0.0) continue;
    for (int a = i; a >= 0; a = kManoParents[a]) acc[a] += w * (q.y[t][i] - q.o[a]);
  }
  for (int n = 0; n < fm.num_blocks[kNumJoints + t]; ++n) (*J)[n].setZero();
  (*J)[slot[kTransBlock]].setIdentity();
  for (int a = 0; a < kNumJoints; ++a)
    if (slot[block_of(a)] >= 0 && !acc[a].isZero(0)) (*J)[slot[block_of(a)]] = cross_left(acc[a], q.A[a]);
  // pose blend shapes: d/dδ_k of Σ_b M_b R(:, b) with R ← R·exp(δ), R·[e_k]× = columns below
  for (int n = 0; n < tip.num_blend_joints; ++n) {
    const int j = tip.blend_joints[n];
    const auto& M = tip.M[j - 1];
    const Mat3& R = x.R[j];
    Mat3 D;
    D.col(0).noalias() = M[1] * R.col(2) - M[2] * R.col(1);
    D.col(1).noalias() = M[2] * R.col(0) - M[0] * R.col(2);
    D.col(2).noalias() = M[0] * R.col(1) - M[1] * R.col(0);
    (*J)[slot[block_of(j)]].noalias() += q.B[t] * D;
  }
}

void jacobian(const FitModel& fm, const State& x, const Pose& q, Jacobian* jac) {
  for (int i = 0; i < kNumJoints; ++i) {
    auto& J = jac->J[i];
    const auto& slot = fm.slot[i];
    J[slot[kTransBlock]].setIdentity();
    for (int a = kManoParents[i]; a >= 0; a = kManoParents[a])
      J[slot[block_of(a)]] = cross_left(q.o[i] - q.o[a], q.A[a]);
  }
  for (int t = 0; t < kTips; ++t) tip_jacobian(fm, x, q, t, &jac->J[kNumJoints + t]);
}

// w = log(R) (radians) and, when `Jinv` is set, the inverse right Jacobian at w, sharing
// θ and its sine and cosine (one atan2 instead of acos, sin, cos, sin)
Vec3 log_rotation(const Mat3& R, Mat3* Jinv) {
  const double c = std::clamp((R.trace() - 1.0) * 0.5, -1.0, 1.0);
  const Vec3 v(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));  // 2 sin θ · axis
  const double s = std::min(0.5 * v.norm(), 1.0);
  const double angle = std::atan2(s, c);
  if (angle >= M_PI - 1e-4) {  // near π: the general functions handle the axis
    const Vec3 w = axis_angle_from_rotation(R);
    if (Jinv) *Jinv = so3_right_jacobian_inverse(w);
    return w;
  }
  const Vec3 w = angle < 1e-6 ? Vec3(0.5 * v) : Vec3(v * (angle / (2.0 * s)));
  if (Jinv) {
    const Mat3 W = skew(w);
    const double t = w.norm();
    const double coef = t < 1e-5 ? 1.0 / 12.0 : 1.0 / (t * t) - (1.0 + c) / (2.0 * t * s);
    *Jinv = Mat3::Identity() + 0.5 * W + coef * W * W;
  }
  return w;
}

// target data of one frame in MANO order
struct Target {
  Points21 p;
  Eigen::Matrix<double, kNumKeypoints, 1> w;  // sqrt of weights, 0 = unused
  int used = 0;
};

// one evaluated state: keypoints, pose prior residual and the total cost (m²)
struct Eval {
  State x;
  Pose q;
  std::array<Vec3, kNumPoseJoints> prior_r;  // metres
  std::array<Mat3, kNumPoseJoints> prior_J;  // filled by linearise
  double cost = 0;
};

// normal equations JᵀJ δ = −Jᵀr in 3×3 blocks; only the factor pattern's upper blocks are used
struct Normal {
  std::array<std::array<Mat3, kBlocks>, kBlocks> H;
  std::array<Vec3, kBlocks> g;
};

void zero_pattern(const FitModel& fm, Normal* n) {
  for (int I = 0; I < kBlocks; ++I) {
    n->H[I][I].setZero();
    for (int a = 0; a < fm.num_upper[I]; ++a) n->H[I][fm.upper[I][a]].setZero();
    n->g[I].setZero();
  }
}

void assemble(const FitModel& fm, const Target& tg, const Eval& e, const Jacobian& jac, Normal* n) {
  zero_pattern(fm, n);
  for (int k = 0; k < kNumKeypoints; ++k) {
    const double ww = tg.w[k] * tg.w[k];
    if (ww == 0.0) continue;
    const Vec3 r = ww * (e.q.P.row(k) - tg.p.row(k)).transpose();
    const int nb = fm.num_blocks[k] - 1;  // the last block is the translation, J = I
    const auto& blocks = fm.blocks[k];
    const auto& J = jac.J[k];
    for (int ia = 0; ia < nb; ++ia) {
      const int a = blocks[ia];
      const Mat3 Jw = ww * J[ia];
      n->g[a].noalias() += J[ia].transpose() * r;
      for (int ib = ia; ib < nb; ++ib) n->H[a][blocks[ib]].noalias() += Jw.transpose() * J[ib];
      n->H[a][kTransBlock] += Jw.transpose();
    }
    n->g[kTransBlock] += r;
    n->H[kTransBlock][kTransBlock].diagonal().array() += ww;
  }
  for (int j = 0; j < kNumPoseJoints; ++j) {
    const Mat3& Jp = e.prior_J[j];
    n->H[j][j].noalias() += Jp.transpose() * Jp;
    n->g[j].noalias() += Jp.transpose() * e.prior_r[j];
  }
}

// in place: the upper 3×3 Cholesky factor of a symmetric positive-definite block (upper part
// read); false when a pivot is not positive
bool cholesky3(Mat3* A) {
  Mat3& a = *A;
  if (!(a(0, 0) > 0)) return false;
  const double u00 = std::sqrt(a(0, 0)), u01 = a(0, 1) / u00, u02 = a(0, 2) / u00;
  const double d1 = a(1, 1) - u01 * u01;
  if (!(d1 > 0)) return false;
  const double u11 = std::sqrt(d1), u12 = (a(1, 2) - u01 * u02) / u11;
  const double d2 = a(2, 2) - u02 * u02 - u12 * u12;
  if (!(d2 > 0)) return false;
  a << u00, u01, u02, 0, u11, u12, 0, 0, std::sqrt(d2);
  return true;
}

// Uᵀ x = b in place for each column of b, U upper triangular 3×3 (forward substitution)
template <typename M>
void solve_upper_transposed(const Mat3& U, M* b) {
  for (int c = 0; c < b->cols(); ++c) {
    auto x = b->col(c);
    x[0] = x[0] / U(0, 0);
    x[1] = (x[1] - U(0, 1) * x[0]) / U(1, 1);
    x[2] = (x[2] - U(0, 2) * x[0] - U(1, 2) * x[1]) / U(2, 2);
  }
}

// U x = b in place, U upper triangular 3×3 (back substitution)
void solve_upper(const Mat3& U, Vec3* b) {
  Vec3& x = *b;
  x[2] = x[2] / U(2, 2);
  x[1] = (x[1] - U(1, 2) * x[2]) / U(1, 1);
  x[0] = (x[0] - U(0, 1) * x[1] - U(0, 2) * x[2]) / U(0, 0);
}

// the step δ of (H + λ·diag(H) + 1e-12·I) δ = −g by a block Cholesky factor UᵀU in the
// precomputed pattern; false when the damped matrix is not positive definite
bool damped_step(const FitModel& fm, const Normal& n, double lambda, std::array<Vec3, kBlocks>* d) {
  std::array<std::array<Mat3, kBlocks>, kBlocks> U;
  for (int I = 0; I < kBlocks; ++I) {
    U[I][I] = n.H[I][I];
    U[I][I].diagonal() += lambda * n.H[I][I].diagonal() + Vec3::Constant(1e-12);
    for (int a = 0; a < fm.num_upper[I]; ++a) U[I][fm.upper[I][a]] = n.H[I][fm.upper[I][a]];
  }
  std::array<Vec3, kBlocks> y = n.g;
  for (int J = 0; J < kBlocks; ++J) {
    if (!cholesky3(&U[J][J])) return false;
    const auto& up = fm.upper[J];
    const int nu = fm.num_upper[J];
    for (int a = 0; a < nu; ++a) solve_upper_transposed(U[J][J], &U[J][up[a]]);
    for (int a = 0; a < nu; ++a)
      for (int b = a; b < nu; ++b) U[up[a]][up[b]].noalias() -= U[J][up[a]].transpose() * U[J][up[b]];
    solve_upper_transposed(U[J][J], &y[J]);  // forward substitution Uᵀ y = g, pushed to later blocks
    for (int a = 0; a < nu; ++a) y[up[a]].noalias() -= U[J][up[a]].transpose() * y[J];
  }
  std::array<Vec3, kBlocks>& z = *d;  // back substitution U z = y, then δ = −z
  for (int J = kBlocks - 1; J >= 0; --J) {
    Vec3 r = y[J];
    for (int a = 0; a < fm.num_upper[J]; ++a) r.noalias() -= U[J][fm.upper[J][a]] * z[fm.upper[J][a]];
    solve_upper(U[J][J], &r);
    z[J] = r;
  }
  bool finite = true;
  for (Vec3& v : z) {
    v = -v;
    finite = finite && v.allFinite();
  }
  return finite;
}

// the absolute cost decrease (m²) below which a nearly Gauss–Newton step ends a solve
constexpr double kConvergedDecrease = 1e-10;
// the relative cost decrease below which a nearly Gauss–Newton step ends a solve
constexpr double kConvergedRelative = 3e-4;

struct Solver {
  const FitModel& fm;
  const FitOptions& opt;

  // keypoints, pose prior (residual and its Jacobian) and cost of e->x
  void evaluate(const Shape& s, const Target& tg, Eval* e) const {
    forward(fm, s, e->x, &e->q);
    double c = 0;
    for (int k = 0; k < kNumKeypoints; ++k) c += tg.w[k] * tg.w[k] * (e->q.P.row(k) - tg.p.row(k)).squaredNorm();
    const double sp = opt.pose_prior_weight;
    const Eigen::VectorXd& mean = fm.model->arrays().hands_mean;
    for (int j = 1; j < kNumJoints; ++j) {
      Mat3 Jinv;
      const Vec3 w = log_rotation(e->x.R[j], &Jinv);
      const Vec3 d = opt.prior_toward_hands_mean ? Vec3(w - mean.segment<3>(3 * (j - 1))) : w;
      e->prior_r[j - 1] = sp * d;
      e->prior_J[j - 1] = sp * Jinv;
      c += e->prior_r[j - 1].squaredNorm();
    }
    e->cost = c;
  }

  static void apply(const State& x, const std::array<Vec3, kBlocks>& d, State* y) {
    for (int j = 0; j < kNumJoints; ++j) y->R[j].noalias() = x.R[j] * so3_exp(d[block_of(j)]);
    y->t = x.t + d[kTransBlock];
  }

  // one LM iteration's step search from `cur` into `trial`, raising the damping *lambda until
  // the cost decreases (*used: the damping of the accepted step); false when none does
  bool step(const Shape& s, const Target& tg, const Normal& n, const Eval& cur, double* lambda, double* used,
            Eval* trial) const {
    for (int tries = 0; tries < 8; ++tries) {
      std::array<Vec3, kBlocks> d;
      if (!damped_step(fm, n, *lambda, &d)) {
        *lambda *= 10;
        continue;
      }
      apply(cur.x, d, &trial->x);
      evaluate(s, tg, trial);
      if (trial->cost < cur.cost) {
        *used = *lambda;
        *lambda = std::max(*lambda * 0.3, 1e-9);
        return true;
      }
      *lambda *= 10;
    }
    return false;
  }

  // Levenberg–Marquardt from *x; returns the iterations used, the final keypoints in *P
  int solve(const Shape& s, const Target& tg, State* x, int max_iter, Points21* P = nullptr) const {
    std::array<Eval, 2> ev;
    int cur = 0;
    ev[0].x = *x;
    evaluate(s, tg, &ev[0]);
    Jacobian jac;
    jacobian(fm, ev[0].x, ev[0].q, &jac);
    Normal n;
    double lambda = 1e-3;
    int it = 0;
    for (; it < max_iter; ++it) {
      assemble(fm, tg, ev[cur], jac, &n);
      double lambda_used = 0;
      if (!step(s, tg, n, ev[cur], &lambda, &lambda_used, &ev[1 - cur])) break;
      // stop on a relative decrease below 1e-6, an absolute one below 1e-12 m², or, for a
      // nearly Gauss–Newton step (λ ≤ 1e-2), one below (10 µm)² or below 3e-4 of the cost:
      // LM converges at least linearly there, so what remains is of the order of the last
      // decrease (keypoints move by micrometres, or the cost by a fraction of a percent)
      const double c = ev[cur].cost, c_new = ev[1 - cur].cost;
      const double decrease = c - c_new;
      const double rel = decrease / std::max(c, 1e-300);
      const bool small = lambda_used <= 1e-2 && (decrease < kConvergedDecrease || rel < kConvergedRelative);
      cur = 1 - cur;
      if (small || rel < 1e-6 || decrease < 1e-12 || c_new < 1e-14) {
        ++it;
        break;
      }
      jacobian(fm, ev[cur].x, ev[cur].q, &jac);
    }
    *x = ev[cur].x;
    if (P) *P = ev[cur].q.P;
    return it;
  }

  // rigid start: Kabsch of the wrist and four MCPs (rigid with the root at zero articulation)
  State rigid_start(const Shape& s, const Target& tg) const {
    State x;
    for (auto& R : x.R) R.setIdentity();
    const std::array<int, 5> ids = {0, 1, 4, 7, 10};
    Vec3 ms = Vec3::Zero(), mt = Vec3::Zero();
    double wsum = 0;
    for (int i : ids) {
      const double w = tg.w[i] > 0 ? 1.0 : 0.0;
      ms += w * s.J.row(i).transpose();
      mt += w * tg.p.row(i).transpose();
      wsum += w;
    }
    if (wsum < 3) return x;
    ms /= wsum;
    mt /= wsum;
    Mat3 C = Mat3::Zero();
    for (int i : ids)
      if (tg.w[i] > 0) C += (tg.p.row(i).transpose() - mt) * (s.J.row(i).transpose() - ms).transpose();
    Eigen::JacobiSVD<Mat3> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Mat3 D = Mat3::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
    const Mat3 R = svd.matrixU() * D * svd.matrixV().transpose();
    x.R[0] = R;
    // p = R (q − J0) + J0 + t  must equal R q + (mt − R ms)
    const Vec3 J0 = s.J.row(0).transpose();
    x.t = mt - R * ms + R * J0 - J0;
    return x;
  }
};

Target make_target(const HandObservation& obs, const FitOptions& opt, double scale, double* mean_conf, bool* palm_ok) {
  const Keypoints21 mano = openpose_to_mano(obs.keypoints * scale);
  Target tg;
  tg.p = mano;
  double csum = 0;
  for (int i = 0; i < kNumKeypoints; ++i) {
    const int mi = kManoToOpenPose[i];  // OpenPose i ↔ MANO mi
    const double c = obs.confidence[i];
    csum += std::isfinite(c) ? c : 0.0;
    const bool usable = std::isfinite(c) && c >= opt.min_keypoint_confidence && obs.keypoints.row(i).allFinite();
    tg.w[mi] = usable ? std::sqrt(std::max(0.0, opt.keypoint_weights[i] * c)) : 0.0;
    if (!usable) tg.p.row(mi).setZero();
    tg.used += usable && tg.w[mi] > 0;
  }
  *mean_conf = csum / kNumKeypoints;
  *palm_ok = tg.w[0] > 0 && tg.w[1] > 0 && tg.w[4] > 0 && tg.w[7] > 0 && tg.used >= 8;
  return tg;
}

void errors_mm(const Points21& P, const Target& tg, double* mean_mm, double* max_mm) {
  double sum = 0, mx = 0;
  int n = 0;
  for (int k = 0; k < kNumKeypoints; ++k) {
    if (tg.w[k] <= 0) continue;
    const double e = (P.row(k) - tg.p.row(k)).norm() * 1e3;
    sum += e;
    mx = std::max(mx, e);
    ++n;
  }
  *mean_mm = n ? sum / n : 0.0;
  *max_mm = mx;
}

State state_of(const ManoParams& p) {
  State x;
  x.R = p.pose.rotations;
  x.t = p.trans;
  return x;
}

}  // namespace

std::string_view fit_status_name(FitStatus s) {
  switch (s) {
    case FitStatus::kOk:
      return "ok";
    case FitStatus::kMissing:
      return "missing";
    case FitStatus::kNonFinite:
      return "non-finite";
    case FitStatus::kLowConfidence:
      return "low-confidence";
    case FitStatus::kHighResidual:
      return "high-residual";
  }
  return "unknown";
}

Keypoints21 mano_keypoints(const ManoModel& model, const ManoParams& params) {
  const FitModel fm = make_fit_model(model);
  Pose q;
  forward(fm, make_shape(fm, params.betas), state_of(params), &q);
  return mano_to_openpose(q.P);
}

Eigen::Matrix<double, 3 * kNumKeypoints, 51> mano_keypoints_jacobian(const ManoModel& model, const ManoParams& params) {
  const FitModel fm = make_fit_model(model);
  const State x = state_of(params);
  Pose q;
  forward(fm, make_shape(fm, params.betas), x, &q);
  Jacobian jac;
  jacobian(fm, x, q, &jac);
  Eigen::Matrix<double, 3 * kNumKeypoints, 51> out = Eigen::Matrix<double, 3 * kNumKeypoints, 51>::Zero();
  for (int i = 0; i < kNumKeypoints; ++i) {
    const int k = kManoToOpenPose[i];
    for (int n = 0; n < fm.num_blocks[k]; ++n) out.block<3, 3>(3 * i, public_col(fm.blocks[k][n])) = jac.J[k][n];
  }
  return out;
}

ManoFitter::ManoFitter(const ManoModel& model, FitOptions options)
    : model_(&model),
      options_(std::move(options)),
      fit_model_(std::make_shared<const FitModel>(make_fit_model(model))) {}

FrameFit ManoFitter::fit_frame(const HandObservation& obs, const Betas& betas, const ManoParams* warm) const {
  FrameFit out;
  out.params.betas = betas;
  if (warm) {
    out.params = *warm;
    out.params.betas = betas;
  }
  if (!obs.present) {
    out.status = FitStatus::kMissing;
    return out;
  }
  double mean_conf = 0;
  bool palm_ok = false;
  const Target tg = make_target(obs, options_, 1.0, &mean_conf, &palm_ok);
  if (!palm_ok) {
    out.status = obs.keypoints.allFinite() ? FitStatus::kLowConfidence : FitStatus::kNonFinite;
    return out;
  }
  const Solver solver{*fit_model_, options_};
  const Shape s = make_shape(*fit_model_, betas);
  State x = warm ? state_of(*warm) : solver.rigid_start(s, tg);
  Points21 P;
  out.iterations = solver.solve(s, tg, &x, options_.max_iterations, &P);
  double mean_mm = 0, max_mm = 0;
  errors_mm(P, tg, &mean_mm, &max_mm);
  if (warm && mean_mm > options_.retry_residual_mm) {
    State y = solver.rigid_start(s, tg);
    out.iterations += solver.solve(s, tg, &y, options_.max_iterations, &P);
    double m2 = 0, x2 = 0;
    errors_mm(P, tg, &m2, &x2);
    if (m2 < mean_mm) {
      x = y;
      mean_mm = m2;
      max_mm = x2;
    }
  }
  out.params.pose.rotations = x.R;
  out.params.trans = x.t;
  out.params.betas = betas;
  out.residual_mm = mean_mm;
  out.max_error_mm = max_mm;
  if (mean_conf < options_.min_mean_confidence)
    out.status = FitStatus::kLowConfidence;
  else if (mean_mm > options_.max_residual_mm)
    out.status = FitStatus::kHighResidual;
  else
    out.status = FitStatus::kOk;
  out.valid = out.status == FitStatus::kOk;
  return out;
}

Betas ManoFitter::fit_shape(std::span<const HandObservation> frames) const {
  const FitModel& fm = *fit_model_;
  const Solver solver{fm, options_};
  Betas beta = Betas::Zero();
  std::vector<Target> targets;
  for (const HandObservation& o : frames) {
    if (!o.present) continue;
    double mc = 0;
    bool ok = false;
    Target t = make_target(o, options_, 1.0, &mc, &ok);
    if (ok && mc >= options_.min_mean_confidence) targets.push_back(t);
  }
  if (targets.empty()) return beta;
  // evenly spread subset
  std::vector<Target> sel;
  const int n = std::min<int>(options_.shape_frames, int(targets.size()));
  for (int i = 0; i < n; ++i) sel.push_back(targets[size_t((long(i) * long(targets.size())) / n)]);
  std::vector<State> poses(sel.size());
  Shape s = make_shape(fm, beta);
  for (size_t f = 0; f < sel.size(); ++f) {
    poses[f] = solver.rigid_start(s, sel[f]);
    solver.solve(s, sel[f], &poses[f], options_.max_iterations);
  }
  constexpr int kRes = 3 * kNumKeypoints;
  auto residuals = [&](const Betas& b, Eigen::VectorXd* r) {
    const Shape sd = make_shape(fm, b);
    r->resize(Eigen::Index(sel.size()) * kRes + kNumBetas);
    Pose q;
    for (size_t f = 0; f < sel.size(); ++f) {
      forward(fm, sd, poses[f], &q);
      for (int k = 0; k < kNumKeypoints; ++k)
        for (int d = 0; d < 3; ++d)
          (*r)[Eigen::Index(f) * kRes + 3 * k + d] = sel[f].w[k] * (q.P(k, d) - sel[f].p(k, d));
    }
    r->tail<kNumBetas>() = options_.shape_prior_weight * b;
  };
  for (int round = 0; round < options_.shape_rounds; ++round) {
    // with the poses fixed the keypoints are affine in the betas (rest joints, tip rest
    // vertices and forward kinematics are linear in them), so unit differences give the
    // exact Jacobian and one Gauss–Newton step is the least-squares solution
    Eigen::VectorXd r0, rb;
    residuals(beta, &r0);
    Eigen::MatrixXd J(r0.size(), kNumBetas);
    for (int b = 0; b < kNumBetas; ++b) {
      residuals(beta + Betas::Unit(b), &rb);
      J.col(b) = rb - r0;
    }
    Eigen::Matrix<double, kNumBetas, kNumBetas> H = J.transpose() * J;
    H.diagonal().array() += 1e-12;
    const Betas step = -H.ldlt().solve(J.transpose() * r0);
    Eigen::VectorXd r1;
    residuals(beta + step, &r1);
    if (step.allFinite() && r1.squaredNorm() < r0.squaredNorm()) beta += step;
    if (round + 1 == options_.shape_rounds) break;  // the poses only feed the next round
    s = make_shape(fm, beta);
    for (size_t f = 0; f < sel.size(); ++f) solver.solve(s, sel[f], &poses[f], options_.max_iterations);
  }
  return beta;
}

Result<SequenceFit> ManoFitter::fit_sequence(std::span<const HandObservation> frames) const {
  SequenceFit out;
  std::vector<Keypoints21> present;
  for (const auto& o : frames)
    if (o.present) present.push_back(o.keypoints);
  if (present.empty()) {
    out.frames.resize(frames.size());
    for (auto& f : out.frames) f.status = FitStatus::kMissing;
    return out;
  }
  GALA_ASSIGN_OR_RETURN(LengthUnit unit, detect_keypoint_unit(present));
  std::vector<HandObservation> scaled;
  std::span<const HandObservation> use = frames;
  if (unit == LengthUnit::kMillimetres) {
    scaled.assign(frames.begin(), frames.end());
    for (auto& o : scaled) o.keypoints *= 1e-3;
    use = scaled;
    out.converted_from_millimetres = true;
  }
  if (options_.fit_shape) out.betas = fit_shape(use);
  out.frames.reserve(use.size());
  const FrameFit* last = nullptr;
  for (size_t i = 0; i < use.size(); ++i) {
    out.frames.push_back(fit_frame(use[i], out.betas, last ? &last->params : nullptr));
    const FrameFit& f = out.frames.back();
    // warm-start from the last fitted frame unless its fit was poor
    if ((f.status == FitStatus::kOk || f.status == FitStatus::kLowConfidence) && f.iterations > 0) last = &f;
    out.num_valid += f.valid;
  }
  return out;
}

}  // namespace gala::human
