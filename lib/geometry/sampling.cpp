// Area-weighted surface sampling with stored barycentrics, largest-remainder point
// budgets, and farthest-point sampling over a structure-of-arrays copy of the cloud.
#include "geometry/sampling.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>

namespace gala::geometry {
namespace {

// one shared formula, so sampled points and re-evaluated points are the same bytes
inline void eval_sample(const Points3d& vertices, const Faces& faces, int32_t face, float w0, float w1, float w2,
                        float* out_xyz) {
  const auto v0 = vertices.row(faces(face, 0));
  const auto v1 = vertices.row(faces(face, 1));
  const auto v2 = vertices.row(faces(face, 2));
  for (int c = 0; c < 3; ++c) out_xyz[c] = float(double(w0) * v0[c] + double(w1) * v1[c] + double(w2) * v2[c]);
}

#if defined(__x86_64__) && defined(__GNUC__)
#define GALA_GEOMETRY_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define GALA_GEOMETRY_CLONES
#endif

// one sample's (x, y, z, pad) in four double lanes (GNU vector: AVX on the avx2 clone, two
// SSE2 halves on the default one), lane-wise IEEE arithmetic as in eval_sample
typedef double D4 __attribute__((vector_size(32)));
typedef float F4 __attribute__((vector_size(16)));

// row r of a V×3 row-major array as (x, y, z, next row's x); the last row pads with 0
// (written through a pointer: no vector return value in the default clone's ABI)
inline void load_row(const double* v, int64_t last, int32_t r, D4* x) {
  const double* p = v + 3 * int64_t(r);
  if (r < last) {
    std::memcpy(x, p, sizeof *x);
  } else {
    *x = D4{p[0], p[1], p[2], 0.0};
  }
}

// out[3i + c] = float(w0 · v0[c] + w1 · v1[c] + w2 · v2[c]), summed left to right as
// eval_sample does; lane 3 is discarded (the 16-byte store of sample i is overwritten by
// sample i + 1, the last sample stores 12 bytes)
GALA_GEOMETRY_CLONES void interpolate_stencil(const double* v, int64_t num_vertices, const int32_t* idx,
                                              const double* w, int64_t n, float* out) {
  const int64_t last = num_vertices - 1;
  for (int64_t i = 0; i < n; ++i) {
    const int32_t* r = idx + 3 * i;
    const double* wi = w + 3 * i;
    D4 a, b, c;
    load_row(v, last, r[0], &a);
    load_row(v, last, r[1], &b);
    load_row(v, last, r[2], &c);
    const D4 w0 = {wi[0], wi[0], wi[0], wi[0]}, w1 = {wi[1], wi[1], wi[1], wi[1]}, w2 = {wi[2], wi[2], wi[2], wi[2]};
    const D4 s = w0 * a + w1 * b + w2 * c;
    const F4 f = __builtin_convertvector(s, F4);
    std::memcpy(out + 3 * i, &f, i + 1 < n ? sizeof f : 3 * sizeof(float));
  }
}

// four float lanes (GCC/Clang vector extension: SSE on x86-64, NEON on arm64, scalar
// code elsewhere); lane-wise IEEE arithmetic, so results equal the scalar loop's

inline F4 splat(float v) { return F4{v, v, v, v}; }
inline F4 load4(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// d = min(d, |p - c|²) for four points; returns max(running_max, new d) per lane
inline F4 update4(const float* x, const float* y, const float* z, float* d, F4 cx, F4 cy, F4 cz, F4 running_max) {
  const F4 dx = load4(x) - cx, dy = load4(y) - cy, dz = load4(z) - cz;
  const F4 dist = dx * dx + dy * dy + dz * dz;
  const F4 old = load4(d);
  const F4 v = dist < old ? dist : old;
  std::memcpy(d, &v, sizeof v);
  return v > running_max ? v : running_max;
}

}  // namespace

Result<SurfaceSamples> sample_surface(const TriangleMesh& mesh, int n, Rng& rng) {
  if (n < 0) return invalid_argument("sample count " + std::to_string(n) + " is negative");
  GALA_RETURN_IF_ERROR(mesh.validate());
  const Eigen::VectorXd areas = mesh.face_areas();
  const int num_faces = mesh.num_faces();
  std::vector<double> cumulative(static_cast<size_t>(num_faces));
  double total = 0;
  int last_positive = -1;
  for (int f = 0; f < num_faces; ++f) {
    total += areas[f];
    cumulative[size_t(f)] = total;
    if (areas[f] > 0) last_positive = f;
  }
  if (!(total > 0) || last_positive < 0) return invalid_argument("mesh has zero surface area");
  if (!std::isfinite(total)) return invalid_argument("mesh surface area is not finite");

  SurfaceSamples s;
  s.face.resize(size_t(n));
  s.barycentric.resize(n, 3);
  s.points.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    // face: first one whose cumulative area exceeds u (zero-area faces are never hit)
    const double u = rng.uniform() * total;
    int f = int(std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin());
    f = std::min(f, last_positive);  // u may round up to the total
    // uniform on the triangle: s = sqrt(r1), (1 - s, s(1 - r2), s r2)
    const double r1 = rng.uniform(), r2 = rng.uniform();
    const double sq = std::sqrt(r1);
    const float w1 = float(sq * (1.0 - r2));
    const float w2 = float(sq * r2);
    const float w0 = std::max(0.0f, 1.0f - w1 - w2);
    s.face[size_t(i)] = f;
    s.barycentric.row(i) << w0, w1, w2;
    eval_sample(mesh.vertices, mesh.faces, f, w0, w1, w2, s.points.row(i).data());
  }
  return s;
}

void interpolate_samples(const Points3d& vertices, const Faces& faces, const SurfaceSamples& samples, Points3f* out) {
  const int n = samples.size();
  out->resize(n, 3);
  for (int i = 0; i < n; ++i) {
    eval_sample(vertices, faces, samples.face[size_t(i)], samples.barycentric(i, 0), samples.barycentric(i, 1),
                samples.barycentric(i, 2), out->row(i).data());
  }
}

SampleStencil make_sample_stencil(const Faces& faces, const SurfaceSamples& samples) {
  const size_t n = size_t(samples.size());
  SampleStencil s;
  s.vertex.resize(3 * n);
  s.weight.resize(3 * n);
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      s.vertex[3 * i + size_t(k)] = faces(samples.face[i], k);
      s.weight[3 * i + size_t(k)] = double(samples.barycentric(Eigen::Index(i), k));
    }
  }
  return s;
}

void interpolate_samples(const Points3d& vertices, const SampleStencil& stencil, Points3f* out) {
  out->resize(stencil.size(), 3);
  interpolate_samples(vertices, stencil, out->data());
}

void interpolate_samples(const Points3d& vertices, const SampleStencil& stencil, float* out) {
  const int n = stencil.size();
  if (n == 0) return;
  interpolate_stencil(vertices.data(), vertices.rows(), stencil.vertex.data(), stencil.weight.data(), n, out);
}

Result<std::vector<int>> allocate_by_weight(const std::vector<double>& weights, int total) {
  if (total < 0) return invalid_argument("point total " + std::to_string(total) + " is negative");
  const size_t parts = weights.size();
  double sum = 0;
  int positive = 0;
  for (size_t i = 0; i < parts; ++i) {
    if (!std::isfinite(weights[i])) return invalid_argument("weight " + std::to_string(i) + " is not finite");
    if (weights[i] < 0) return invalid_argument("weight " + std::to_string(i) + " is negative");
    sum += weights[i];
    if (weights[i] > 0) ++positive;
  }
  if (positive == 0) return invalid_argument("all weights are zero");

  std::vector<int> alloc(parts, 0);
  // weighted parts in index order, the order in which ties are broken
  std::vector<size_t> order;
  for (size_t i = 0; i < parts; ++i) {
    if (weights[i] > 0) order.push_back(i);
  }
  // no more points than weighted parts: one each to the heaviest parts
  if (total <= positive) {
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return weights[a] > weights[b]; });
    for (int r = 0; r < total; ++r) alloc[order[size_t(r)]] = 1;
    return alloc;
  }

  // largest remainder: floors of the quotas, then the leftover to the largest fractions
  std::vector<double> quota(parts, 0.0), frac(parts, 0.0);
  int64_t leftover = total;
  for (size_t i = 0; i < parts; ++i) {
    quota[i] = double(total) * weights[i] / sum;
    const double whole = std::floor(quota[i]);
    alloc[i] = int(whole);
    frac[i] = quota[i] - whole;
    leftover -= alloc[i];
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return frac[a] > frac[b]; });
  // leftover < |order| in exact arithmetic; the cycling below only absorbs rounding
  for (size_t r = 0; leftover > 0; ++r, --leftover) ++alloc[order[r % order.size()]];
  for (size_t r = order.size(); leftover < 0;) {
    r = (r == 0 ? order.size() : r) - 1;
    if (alloc[order[r]] > 0) {
      --alloc[order[r]];
      ++leftover;
    }
  }

  // every weighted part gets a point: it takes one from the part furthest above its quota
  for (size_t i = 0; i < parts; ++i) {
    if (weights[i] <= 0 || alloc[i] > 0) continue;
    size_t donor = parts;
    for (size_t j = 0; j < parts; ++j) {
      if (alloc[j] <= 1) continue;
      if (donor == parts || alloc[j] - quota[j] > alloc[donor] - quota[donor]) donor = j;
    }
    --alloc[donor];  // a donor exists because total > the number of weighted parts
    alloc[i] = 1;
  }
  return alloc;
}

std::vector<int32_t> farthest_point_sampling(const Eigen::Ref<const Points3f>& points, int k, int start_index) {
  const int64_t n = points.rows();
  if (k <= 0 || n == 0 || start_index < 0 || start_index >= n) return {};
  const int64_t m = std::min<int64_t>(k, n);
  std::vector<float> xs(static_cast<size_t>(n)), ys(static_cast<size_t>(n)), zs(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    xs[size_t(i)] = points(i, 0);
    ys[size_t(i)] = points(i, 1);
    zs[size_t(i)] = points(i, 2);
  }
  // squared distance to the chosen set; chosen points hold -1 so they are never re-picked
  std::vector<float> nearest(static_cast<size_t>(n), std::numeric_limits<float>::infinity());
  std::vector<int32_t> chosen;
  chosen.reserve(size_t(m));
  int64_t current = start_index;
  chosen.push_back(int32_t(current));
  nearest[size_t(current)] = -1.0f;
  float* __restrict d = nearest.data();
  const float* __restrict x = xs.data();
  const float* __restrict y = ys.data();
  const float* __restrict z = zs.data();
  const int64_t n8 = n / 8 * 8;
  for (int64_t j = 1; j < m; ++j) {
    const float cx = x[current], cy = y[current], cz = z[current];
    // update the distances and track their maximum, 2 × 4 lanes at a time
    const F4 vx = splat(cx), vy = splat(cy), vz = splat(cz);
    F4 max0 = splat(-1.0f), max1 = max0;
    for (int64_t i = 0; i < n8; i += 8) {
      max0 = update4(x + i, y + i, z + i, d + i, vx, vy, vz, max0);
      max1 = update4(x + i + 4, y + i + 4, z + i + 4, d + i + 4, vx, vy, vz, max1);
    }
    float best = -1.0f;
    for (int64_t i = n8; i < n; ++i) {
      const float dx = x[i] - cx, dy = y[i] - cy, dz = z[i] - cz;
      const float dist = dx * dx + dy * dy + dz * dz;
      d[i] = dist < d[i] ? dist : d[i];
      best = d[i] > best ? d[i] : best;
    }
    for (int l = 0; l < 4; ++l) {
      best = max0[l] > best ? max0[l] : best;
      best = max1[l] > best ? max1[l] : best;
    }
    // the lowest index holding the maximum (an unchosen one: it is >= 0)
    int64_t next = 0;
    while (d[next] != best) ++next;
    current = next;
    chosen.push_back(int32_t(current));
    d[current] = -1.0f;
  }
  return chosen;
}

}  // namespace gala::geometry
