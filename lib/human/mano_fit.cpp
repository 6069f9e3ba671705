// MANO keypoint fitting: analytic Jacobians of the 21 keypoints with respect to local
// rotation increments (R ← R·exp(δ)), Levenberg–Marquardt per frame, shape by Gauss–Newton.
#include "human/mano_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "human/units.h"

namespace gala::human {
namespace {

constexpr int kParams = 6 + kNumArticulation;  // δ0 (3), t (3), δ1..δ15 (45)
constexpr int kRes = 3 * kNumKeypoints;
using JacK = Eigen::Matrix<double, kRes, kParams>;
using Vec51 = Eigen::Matrix<double, kParams, 1>;
using Betas = Eigen::Matrix<double, kNumBetas, 1>;

int col_of(int joint) { return joint == 0 ? 0 : 6 + 3 * (joint - 1); }

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w) {
  const double t = w.norm();
  if (t < 1e-12) return Eigen::Matrix3d::Identity() + skew(w);
  return Eigen::AngleAxisd(t, w / t).toRotationMatrix();
}

// per-shape data: rest joints and the tip vertices' rest positions, blend rows, weights
struct ShapeData {
  Joints16 J;
  std::array<Eigen::Vector3d, 5> tip_rest;
  std::array<Eigen::Matrix<double, 3, kNumPoseFeatures>, 5> tip_posedirs;
  std::array<Eigen::Matrix<double, 1, kNumJoints>, 5> tip_weights;
};

ShapeData make_shape(const ManoModel& m, const Betas& betas) {
  ShapeData s;
  s.J = m.rest_joints(betas);
  const ManoArrays& a = m.arrays();
  for (int t = 0; t < 5; ++t) {
    const int v = m.tip_vertices()[t];
    for (int c = 0; c < 3; ++c) s.tip_rest[t][c] = a.v_template(v, c) + a.shapedirs.row(3 * v + c).dot(betas);
    s.tip_posedirs[t] = a.posedirs.middleRows<3>(3 * v);
    s.tip_weights[t] = a.weights.row(v);
  }
  return s;
}

struct State {
  std::array<Eigen::Matrix3d, kNumJoints> R;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

// keypoints in MANO order (16 joints + 5 tips), optionally with their Jacobian
void evaluate(const ShapeData& s, const State& x, Eigen::Matrix<double, kNumKeypoints, 3>* P, JacK* Jac) {
  std::array<Eigen::Matrix3d, kNumJoints> A;
  std::array<Eigen::Vector3d, kNumJoints> o;
  for (int j = 0; j < kNumJoints; ++j) {
    const int p = kManoParents[j];
    if (p < 0) {
      A[j] = x.R[j];
      o[j] = s.J.row(j).transpose();
    } else {
      A[j] = A[p] * x.R[j];
      o[j] = A[p] * (s.J.row(j) - s.J.row(p)).transpose() + o[p];
    }
  }
  if (Jac) Jac->setZero();
  for (int i = 0; i < kNumJoints; ++i) {
    P->row(i) = (o[i] + x.t).transpose();
    if (!Jac) continue;
    Jac->block<3, 3>(3 * i, 3).setIdentity();
    for (int a = kManoParents[i]; a >= 0; a = kManoParents[a])
      Jac->block<3, 3>(3 * i, col_of(a)) = -skew(o[i] - o[a]) * A[a];
  }
  // pose features f = flat(R_j − I), j = 1..15
  Eigen::Matrix<double, kNumPoseFeatures, 1> f;
  for (int j = 1; j < kNumJoints; ++j)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) f[9 * (j - 1) + 3 * a + b] = x.R[j](a, b) - (a == b ? 1.0 : 0.0);
  static const std::array<Eigen::Matrix3d, 3> E = {skew(Eigen::Vector3d::UnitX()), skew(Eigen::Vector3d::UnitY()),
                                                   skew(Eigen::Vector3d::UnitZ())};
  for (int t = 0; t < 5; ++t) {
    const int row = kNumJoints + t;
    const Eigen::Vector3d vp = s.tip_rest[t] + s.tip_posedirs[t] * f;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Eigen::Matrix3d B = Eigen::Matrix3d::Zero();
    std::array<Eigen::Vector3d, kNumJoints> acc;
    for (auto& v : acc) v.setZero();
    for (int i = 0; i < kNumJoints; ++i) {
      const double w = s.tip_weights[t][i];
      if (w == 0.0) continue;
      const Eigen::Vector3d y = A[i] * (vp - s.J.row(i).transpose()) + o[i];
      p += w * y;
      B += w * A[i];
      if (Jac)
        for (int a = i; a >= 0; a = kManoParents[a]) acc[a] += w * (y - o[a]);
    }
    P->row(row) = (p + x.t).transpose();
    if (!Jac) continue;
    Jac->block<3, 3>(3 * row, 3).setIdentity();
    for (int a = 0; a < kNumJoints; ++a)
      if (!acc[a].isZero(0)) Jac->block<3, 3>(3 * row, col_of(a)) = -skew(acc[a]) * A[a];
    for (int j = 1; j < kNumJoints; ++j) {
      const auto Pj = s.tip_posedirs[t].middleCols<9>(9 * (j - 1));
      if (Pj.isZero(0)) continue;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Matrix3d D = x.R[j] * E[k];
        Eigen::Matrix<double, 9, 1> df;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) df[3 * a + b] = D(a, b);
        Jac->block<3, 1>(3 * row, col_of(j) + k) += B * (Pj * df);
      }
    }
  }
}

// target data of one frame in MANO order
struct Target {
  Eigen::Matrix<double, kNumKeypoints, 3> p;
  Eigen::Matrix<double, kNumKeypoints, 1> w;  // sqrt of weights, 0 = unused
  int used = 0;
};

struct Solver {
  const ManoModel& m;
  const FitOptions& opt;

  double cost(const ShapeData& s, const State& x, const Target& tg, Eigen::Matrix<double, kRes, 1>* r, JacK* J,
              Eigen::Matrix<double, kNumArticulation, 1>* rp,
              Eigen::Matrix<double, kNumArticulation, kNumArticulation>* Jp) const {
    Eigen::Matrix<double, kNumKeypoints, 3> P;
    evaluate(s, x, &P, J);
    double c = 0;
    for (int k = 0; k < kNumKeypoints; ++k)
      for (int d = 0; d < 3; ++d) {
        const double e = tg.w[k] * (P(k, d) - tg.p(k, d));
        (*r)[3 * k + d] = e;
        c += e * e;
      }
    if (J)
      for (int k = 0; k < kNumKeypoints; ++k) J->middleRows<3>(3 * k) *= tg.w[k];
    const double sp = opt.pose_prior_weight;
    if (Jp) Jp->setZero();
    for (int j = 1; j < kNumJoints; ++j) {
      const Eigen::Vector3d w = axis_angle_from_rotation(x.R[j]);
      const Eigen::Vector3d d =
          opt.prior_toward_hands_mean ? Eigen::Vector3d(w - m.arrays().hands_mean.segment<3>(3 * (j - 1))) : w;
      rp->segment<3>(3 * (j - 1)) = sp * d;
      c += sp * sp * d.squaredNorm();
      if (Jp) Jp->block<3, 3>(3 * (j - 1), 3 * (j - 1)) = sp * so3_right_jacobian_inverse(w);
    }
    return c;
  }

  State apply(const State& x, const Vec51& d) const {
    State y = x;
    y.R[0] = x.R[0] * so3_exp(d.segment<3>(0));
    y.t = x.t + d.segment<3>(3);
    for (int j = 1; j < kNumJoints; ++j) y.R[j] = x.R[j] * so3_exp(d.segment<3>(col_of(j)));
    return y;
  }

  // Levenberg–Marquardt from x; returns iterations used
  int solve(const ShapeData& s, const Target& tg, State* x, int max_iter) const {
    Eigen::Matrix<double, kRes, 1> r, r2;
    Eigen::Matrix<double, kNumArticulation, 1> rp, rp2;
    JacK J;
    Eigen::Matrix<double, kNumArticulation, kNumArticulation> Jp;
    double lambda = 1e-3;
    double c = cost(s, *x, tg, &r, &J, &rp, &Jp);
    int it = 0;
    for (; it < max_iter; ++it) {
      // normal equations by 3×3 blocks: J is block-sparse (a joint keypoint depends on its
      // ancestors only) and the prior's Jacobian is block-diagonal
      Eigen::Matrix<double, kParams, kParams> H = Eigen::Matrix<double, kParams, kParams>::Zero();
      Vec51 g = Vec51::Zero();
      for (int k = 0; k < kNumKeypoints; ++k) {
        std::array<int, kParams / 3> blocks;
        int n = 0;
        for (int b = 0; b < kParams / 3; ++b)
          if (!J.block<3, 3>(3 * k, 3 * b).isZero(0)) blocks[size_t(n++)] = b;
        for (int ia = 0; ia < n; ++ia) {
          const int a = blocks[size_t(ia)];
          const auto Ja = J.block<3, 3>(3 * k, 3 * a);
          g.segment<3>(3 * a).noalias() += Ja.transpose() * r.segment<3>(3 * k);
          for (int ib = ia; ib < n; ++ib) {
            const int b = blocks[size_t(ib)];
            H.block<3, 3>(3 * a, 3 * b).noalias() += Ja.transpose() * J.block<3, 3>(3 * k, 3 * b);
          }
        }
      }
      H.triangularView<Eigen::StrictlyLower>() = H.transpose();
      for (int j = 0; j < kNumPoseJoints; ++j) {
        const auto Jpj = Jp.block<3, 3>(3 * j, 3 * j);
        H.block<3, 3>(6 + 3 * j, 6 + 3 * j).noalias() += Jpj.transpose() * Jpj;
        g.segment<3>(6 + 3 * j).noalias() += Jpj.transpose() * rp.segment<3>(3 * j);
      }
      bool accepted = false;
      double c_new = c;
      State y;
      for (int tries = 0; tries < 8 && !accepted; ++tries) {
        Eigen::Matrix<double, kParams, kParams> Hd = H;
        for (int i = 0; i < kParams; ++i) Hd(i, i) += lambda * H(i, i) + 1e-12;
        const Vec51 d = -Hd.ldlt().solve(g);
        if (!d.allFinite()) {
          lambda *= 10;
          continue;
        }
        y = apply(*x, d);
        c_new = cost(s, y, tg, &r2, nullptr, &rp2, nullptr);
        if (c_new < c) {
          accepted = true;
          lambda = std::max(lambda * 0.3, 1e-9);
        } else {
          lambda *= 10;
        }
      }
      if (!accepted) break;
      // stop on a relative decrease below 1e-6 or an absolute one below 1e-12 m²
      const double decrease = c - c_new;
      const double rel = decrease / std::max(c, 1e-300);
      *x = y;
      c = cost(s, *x, tg, &r, &J, &rp, &Jp);
      if (rel < 1e-6 || decrease < 1e-12 || c < 1e-14) {
        ++it;
        break;
      }
    }
    return it;
  }

  // rigid start: Kabsch of the wrist and four MCPs (rigid with the root at zero articulation)
  State rigid_start(const ShapeData& s, const Target& tg) const {
    State x;
    for (auto& R : x.R) R.setIdentity();
    const std::array<int, 5> ids = {0, 1, 4, 7, 10};
    Eigen::Vector3d ms = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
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
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (int i : ids)
      if (tg.w[i] > 0) C += (tg.p.row(i).transpose() - mt) * (s.J.row(i).transpose() - ms).transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
    const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
    x.R[0] = R;
    // p = R (q − J0) + J0 + t  must equal R q + (mt − R ms)
    const Eigen::Vector3d J0 = s.J.row(0).transpose();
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

void errors_mm(const ShapeData& s, const State& x, const Target& tg, double* mean_mm, double* max_mm) {
  Eigen::Matrix<double, kNumKeypoints, 3> P;
  evaluate(s, x, &P, nullptr);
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
  const ShapeData s = make_shape(model, params.betas);
  Eigen::Matrix<double, kNumKeypoints, 3> P;
  evaluate(s, state_of(params), &P, nullptr);
  Keypoints21 k = P;
  return mano_to_openpose(k);
}

Eigen::Matrix<double, 3 * kNumKeypoints, 51> mano_keypoints_jacobian(const ManoModel& model, const ManoParams& params) {
  const ShapeData s = make_shape(model, params.betas);
  Eigen::Matrix<double, kNumKeypoints, 3> P;
  JacK J;
  evaluate(s, state_of(params), &P, &J);
  JacK out;
  for (int i = 0; i < kNumKeypoints; ++i) out.middleRows<3>(3 * i) = J.middleRows<3>(3 * kManoToOpenPose[i]);
  return out;
}

ManoFitter::ManoFitter(const ManoModel& model, FitOptions options) : model_(&model), options_(std::move(options)) {}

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
  const Solver solver{*model_, options_};
  const ShapeData s = make_shape(*model_, betas);
  State x = warm ? state_of(*warm) : solver.rigid_start(s, tg);
  out.iterations = solver.solve(s, tg, &x, options_.max_iterations);
  double mean_mm = 0, max_mm = 0;
  errors_mm(s, x, tg, &mean_mm, &max_mm);
  if (warm && mean_mm > options_.retry_residual_mm) {
    State y = solver.rigid_start(s, tg);
    out.iterations += solver.solve(s, tg, &y, options_.max_iterations);
    double m2 = 0, x2 = 0;
    errors_mm(s, y, tg, &m2, &x2);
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
  const Solver solver{*model_, options_};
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
  ShapeData s = make_shape(*model_, beta);
  for (size_t f = 0; f < sel.size(); ++f) {
    poses[f] = solver.rigid_start(s, sel[f]);
    solver.solve(s, sel[f], &poses[f], options_.max_iterations);
  }
  auto residuals = [&](const Betas& b, Eigen::VectorXd* r) {
    const ShapeData sd = make_shape(*model_, b);
    r->resize(Eigen::Index(sel.size()) * kRes + kNumBetas);
    for (size_t f = 0; f < sel.size(); ++f) {
      Eigen::Matrix<double, kNumKeypoints, 3> P;
      evaluate(sd, poses[f], &P, nullptr);
      for (int k = 0; k < kNumKeypoints; ++k)
        for (int d = 0; d < 3; ++d) (*r)[Eigen::Index(f) * kRes + 3 * k + d] = sel[f].w[k] * (P(k, d) - sel[f].p(k, d));
    }
    r->tail<kNumBetas>() = options_.shape_prior_weight * b;
  };
  for (int round = 0; round < options_.shape_rounds; ++round) {
    for (int gn = 0; gn < 3; ++gn) {
      Eigen::VectorXd r0, rp, rm;
      residuals(beta, &r0);
      Eigen::MatrixXd J(r0.size(), kNumBetas);
      const double h = 1e-3;
      for (int b = 0; b < kNumBetas; ++b) {
        Betas bp = beta, bm = beta;
        bp[b] += h;
        bm[b] -= h;
        residuals(bp, &rp);
        residuals(bm, &rm);
        J.col(b) = (rp - rm) / (2 * h);
      }
      Eigen::Matrix<double, kNumBetas, kNumBetas> H = J.transpose() * J;
      H.diagonal().array() += 1e-12;
      const Betas step = -H.ldlt().solve(J.transpose() * r0);
      Eigen::VectorXd r1;
      residuals(beta + step, &r1);
      if (!step.allFinite() || r1.squaredNorm() >= r0.squaredNorm()) break;
      beta += step;
    }
    s = make_shape(*model_, beta);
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
