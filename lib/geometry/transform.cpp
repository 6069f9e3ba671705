// Sim(3) algebra, frames from axes, Euler/axis-angle conversions, random rotations and
// the float point-transform kernel.
#include "geometry/transform.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define GALA_TRANSFORM_AVX512 1
#endif

namespace gala::geometry {

Sim3 Sim3::from_isometry(const Eigen::Isometry3d& T) {
  Sim3 s;
  s.rotation = T.linear();
  s.translation = T.translation();
  return s;
}

Sim3 Sim3::from_matrix(const Eigen::Matrix4d& m) {
  Sim3 s;
  const Eigen::Matrix3d sR = m.topLeftCorner<3, 3>();
  s.scale = std::cbrt(sR.determinant());
  s.rotation = sR / s.scale;
  s.translation = m.topRightCorner<3, 1>();
  return s;
}

Eigen::Matrix4d Sim3::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Sim3 Sim3::inverse() const {
  // x = R^T (y - t) / s
  Sim3 inv;
  inv.scale = 1.0 / scale;
  inv.rotation = rotation.transpose();
  inv.translation = -inv.scale * (inv.rotation * translation);
  return inv;
}

Sim3 Sim3::operator*(const Sim3& b) const {
  Sim3 c;
  c.scale = scale * b.scale;
  c.rotation = rotation * b.rotation;
  c.translation = scale * (rotation * b.translation) + translation;
  return c;
}

void Sim3::apply(Points3f* points) const {
  for (Eigen::Index i = 0; i < points->rows(); ++i) {
    const Eigen::Vector3d p = points->row(i).transpose().cast<double>();
    points->row(i) = apply(p).transpose().cast<float>();
  }
}

Eigen::Isometry3d frame_from_axes(const Eigen::Vector3d& origin, const Eigen::Vector3d& x_axis,
                                  const Eigen::Vector3d& z_hint, bool* ok) {
  // relative tolerance on |x| and on the sine of the angle between x and the z hint
  constexpr double kTolerance = 1e-9;
  if (ok) *ok = false;
  const double x_norm = x_axis.norm(), z_norm = z_hint.norm();
  if (!std::isfinite(x_norm) || !std::isfinite(z_norm) || !origin.allFinite()) return Eigen::Isometry3d::Identity();
  if (x_norm <= 0 || z_norm <= 0) return Eigen::Isometry3d::Identity();
  const Eigen::Vector3d x = x_axis / x_norm;
  const Eigen::Vector3d z_perp = z_hint - z_hint.dot(x) * x;
  if (z_perp.norm() <= kTolerance * z_norm) return Eigen::Isometry3d::Identity();
  const Eigen::Vector3d z = z_perp.normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = origin;
  if (ok) *ok = true;
  return T;
}

Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& R) {
  // R = Rz Ry Rx: R(2,0) = -sin(pitch), R(2,1)/R(2,2) = tan(roll), R(1,0)/R(0,0) = tan(yaw)
  const double cos_pitch = std::hypot(R(0, 0), R(1, 0));
  const double pitch = std::atan2(-R(2, 0), cos_pitch);
  if (cos_pitch < 1e-10) {
    // gimbal lock: only yaw − roll (or yaw + roll) is defined; report roll = 0
    return {0.0, pitch, std::atan2(-R(0, 1), R(1, 1))};
  }
  return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
}

Eigen::Matrix3d rotation_from_axis_angle(const Eigen::Vector3d& axis_angle) {
  const double angle = axis_angle.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, axis_angle / angle).toRotationMatrix();
}

double rotation_angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // via the quaternion of a^T b: 2 atan2(|v|, |w|) is accurate near 0 and near π
  const Eigen::Quaterniond q(Eigen::Matrix3d(a.transpose() * b));
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

Eigen::Matrix3d random_rotation(Rng& rng) {
  const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const double t2 = 2.0 * std::numbers::pi * u2, t3 = 2.0 * std::numbers::pi * u3;
  const Eigen::Quaterniond q(b * std::cos(t3), a * std::sin(t2), a * std::cos(t2), b * std::sin(t3));
  return q.toRotationMatrix();
}

Eigen::Matrix3d random_rotation_bounded(Rng& rng, double max_angle_rad) {
  // axis uniform on the sphere (z uniform in [-1, 1], azimuth uniform), then the angle
  const double z = rng.uniform(-1.0, 1.0);
  const double azimuth = rng.uniform(0.0, 2.0 * std::numbers::pi);
  const double angle = rng.uniform(-max_angle_rad, max_angle_rad);
  const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
  const Eigen::Vector3d axis(rho * std::cos(azimuth), rho * std::sin(azimuth), z);
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

using RowMajor4d = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;

Eigen::Matrix4d load_pose_matrix(std::span<const double, 16> row_major) {
  return Eigen::Map<const RowMajor4d>(row_major.data());
}
Eigen::Isometry3d load_pose(std::span<const double, 16> row_major) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = pose_rotation(row_major);
  T.translation() = pose_translation(row_major);
  return T;
}
Eigen::Matrix3d pose_rotation(std::span<const double, 16> row_major) {
  return Eigen::Map<const RowMajor4d>(row_major.data()).topLeftCorner<3, 3>();
}
Eigen::Vector3d pose_translation(std::span<const double, 16> row_major) {
  return {row_major[3], row_major[7], row_major[11]};
}
void store_pose(const Eigen::Isometry3d& T, std::span<double, 16> row_major) { store_pose(T.matrix(), row_major); }
void store_pose(const Eigen::Matrix4d& T, std::span<double, 16> row_major) {
  Eigen::Map<RowMajor4d>(row_major.data()) = T;
}

namespace {

#if GALA_TRANSFORM_AVX512
// Sixteen interleaved points are 48 floats, three 16-lane registers. Output lane l of
// register o is coordinate r = (16o + l) mod 3 of point p = (16o + l) div 3, so it needs
// x, y and z of point p, which lie in at most two adjacent input registers: one
// two-source permute per output register and coordinate gathers them.
struct Avx512Tables {
  int32_t index[3][3][16];  // [o][c]: source lane of coordinate c, 0–15 register lo, 16–31 lo + 1
  int lo[3][3];             // [o][c]: first of the two input registers
  int32_t row[3][16];       // [o]: r of each lane
};

constexpr Avx512Tables make_avx512_tables() {
  Avx512Tables t{};
  for (int o = 0; o < 3; ++o) {
    for (int c = 0; c < 3; ++c) {
      int lo = 2;
      for (int l = 0; l < 16; ++l) lo = std::min(lo, (3 * ((16 * o + l) / 3) + c) / 16);
      lo = std::min(lo, 1);
      t.lo[o][c] = lo;
      for (int l = 0; l < 16; ++l) t.index[o][c][l] = 3 * ((16 * o + l) / 3) + c - 16 * lo;
    }
    for (int l = 0; l < 16; ++l) t.row[o][l] = (16 * o + l) % 3;
  }
  return t;
}
constexpr Avx512Tables kAvx512 = make_avx512_tables();

// the scalar loop's arithmetic per lane, ((R(r,0)·x + R(r,1)·y) + R(r,2)·z) + t(r), without
// contraction (-ffp-contract=off and separate intrinsics), so the bytes are the same; a
// last partial block goes through masked loads and stores
__attribute__((target("avx512f"))) void transform_points_avx512(const float (&R)[3][3], const float (&t)[3],
                                                               const float* in, float* out, int64_t n) {
  __m512 A[3][3], B[3];  // the coefficient of each lane (maskz: GCC 12 warns on the unmasked form's undefined source)
  for (int o = 0; o < 3; ++o) {
    const __m512i row = _mm512_loadu_si512(kAvx512.row[o]);
    for (int c = 0; c < 3; ++c)
      A[o][c] = _mm512_maskz_permutexvar_ps(0xFFFF, row, _mm512_setr_ps(R[0][c], R[1][c], R[2][c], 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                                                          0, 0, 0));
    B[o] = _mm512_maskz_permutexvar_ps(0xFFFF, row, _mm512_setr_ps(t[0], t[1], t[2], 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0));
  }
  __m512i index[3][3];
  for (int o = 0; o < 3; ++o)
    for (int c = 0; c < 3; ++c) index[o][c] = _mm512_loadu_si512(kAvx512.index[o][c]);
  for (int64_t i = 0; i < n; i += 16) {
    const int64_t floats = 3 * std::min<int64_t>(16, n - i);
    __mmask16 mask[3];
    for (int o = 0; o < 3; ++o) {
      const int64_t k = std::clamp<int64_t>(floats - 16 * o, 0, 16);
      mask[o] = __mmask16(k == 16 ? 0xFFFFu : (1u << k) - 1u);
    }
    // every input register is loaded before anything is stored: in and out may alias
    __m512 v[3];
    for (int o = 0; o < 3; ++o) v[o] = _mm512_maskz_loadu_ps(mask[o], in + 3 * i + 16 * o);
    for (int o = 0; o < 3; ++o) {
      __m512 xyz[3];
      for (int c = 0; c < 3; ++c) {
        const int lo = kAvx512.lo[o][c];
        xyz[c] = _mm512_permutex2var_ps(v[lo], index[o][c], v[lo + 1]);
      }
      __m512 s = _mm512_add_ps(_mm512_mul_ps(A[o][0], xyz[0]), _mm512_mul_ps(A[o][1], xyz[1]));
      s = _mm512_add_ps(_mm512_add_ps(s, _mm512_mul_ps(A[o][2], xyz[2])), B[o]);
      _mm512_mask_storeu_ps(out + 3 * i + 16 * o, mask[o], s);
    }
  }
}

bool have_avx512() {
  static const bool have = __builtin_cpu_supports("avx512f");
  return have;
}
#endif

}  // namespace

void transform_points(const Eigen::Isometry3f& T, const float* in, float* out, int64_t n) {
  const Eigen::Matrix3f R = T.linear();
  const Eigen::Vector3f t = T.translation();
#if GALA_TRANSFORM_AVX512
  if (n >= 4 && have_avx512()) {
    const float Rm[3][3] = {{R(0, 0), R(0, 1), R(0, 2)}, {R(1, 0), R(1, 1), R(1, 2)}, {R(2, 0), R(2, 1), R(2, 2)}};
    const float tv[3] = {t[0], t[1], t[2]};
    transform_points_avx512(Rm, tv, in, out, n);
    return;
  }
#endif
  const float r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2);
  const float r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2);
  const float r20 = R(2, 0), r21 = R(2, 1), r22 = R(2, 2);
  const float t0 = t[0], t1 = t[1], t2 = t[2];
  for (int64_t i = 0; i < n; ++i) {
    // read the whole point before writing: in and out may alias
    const float x = in[3 * i], y = in[3 * i + 1], z = in[3 * i + 2];
    out[3 * i] = r00 * x + r01 * y + r02 * z + t0;
    out[3 * i + 1] = r10 * x + r11 * y + r12 * z + t1;
    out[3 * i + 2] = r20 * x + r21 * y + r22 * z + t2;
  }
}

}  // namespace gala::geometry
