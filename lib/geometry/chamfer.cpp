// Masked symmetric Chamfer distance. Both paths score a pair with the same squared
// distance function, so the brute-force loop and the nanoflann search agree exactly.
#include "geometry/chamfer.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <nanoflann.hpp>

namespace gala::geometry {
namespace {

// valid points of one cloud, packed xyz (float, as stored) for the kd-tree and as
// double structure-of-arrays for the brute-force loop
struct Cloud {
  std::vector<float> xyz;
  std::vector<double> x, y, z;

  size_t kdtree_get_point_count() const { return x.size(); }
  float kdtree_get_pt(uint32_t i, size_t dim) const { return xyz[3 * size_t(i) + dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

// the one pair score: float inputs, differences and sum in double, x then y then z
inline double squared_distance(double ax, double ay, double az, double bx, double by, double bz) {
  const double dx = ax - bx, dy = ay - by, dz = az - bz;
  return dx * dx + dy * dy + dz * dz;
}

// nanoflann metric over Cloud that scores leaves with squared_distance
struct Metric {
  using ElementType = float;
  using DistanceType = double;
  const Cloud& cloud;
  explicit Metric(const Cloud& c) : cloud(c) {}
  double evalMetric(const float* a, uint32_t b, size_t) const {
    const float* p = &cloud.xyz[3 * size_t(b)];
    return squared_distance(a[0], a[1], a[2], p[0], p[1], p[2]);
  }
  template <typename U, typename V>
  double accum_dist(U a, V b, size_t) const {
    const double d = double(a) - double(b);
    return d * d;
  }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<Metric, Cloud, 3, uint32_t>;

Result<Cloud> gather(const Eigen::Ref<const Points3f>& points, std::span<const uint8_t> mask, const char* name) {
  if (!mask.empty() && Eigen::Index(mask.size()) != points.rows()) {
    return invalid_argument(std::string(name) + "_mask has " + std::to_string(mask.size()) + " bytes for " +
                            std::to_string(points.rows()) + " points");
  }
  Cloud c;
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (!mask.empty() && mask[size_t(i)] == 0) continue;
    if (!points.row(i).allFinite()) {
      return invalid_argument(std::string(name) + " point " + std::to_string(i) + " is not finite");
    }
    for (int k = 0; k < 3; ++k) c.xyz.push_back(points(i, k));
    c.x.push_back(points(i, 0));
    c.y.push_back(points(i, 1));
    c.z.push_back(points(i, 2));
  }
  if (c.x.empty()) return invalid_argument(std::string(name) + " has no valid point");
  return c;
}

// two double lanes (GCC/Clang vector extension); lane-wise IEEE arithmetic, and a minimum
// does not depend on the order it is taken in, so this equals the scalar loop exactly
typedef double D2 __attribute__((vector_size(16)));

inline D2 load2(const double* p) {
  D2 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// squared distance from every point of `from` to its nearest point of `to`
std::vector<double> nearest_brute(const Cloud& from, const Cloud& to) {
  const size_t n = from.x.size(), m = to.x.size(), m4 = m / 4 * 4;
  std::vector<double> out(n);
  const double* bx = to.x.data();
  const double* by = to.y.data();
  const double* bz = to.z.data();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    const double ax = from.x[i], ay = from.y[i], az = from.z[i];
    const D2 vx = {ax, ax}, vy = {ay, ay}, vz = {az, az};
    D2 best0 = {kInf, kInf}, best1 = best0;
    for (size_t j = 0; j < m4; j += 4) {
      // same operations, in the same order, as squared_distance
      D2 dx = vx - load2(bx + j), dy = vy - load2(by + j), dz = vz - load2(bz + j);
      const D2 d0 = dx * dx + dy * dy + dz * dz;
      best0 = d0 < best0 ? d0 : best0;
      dx = vx - load2(bx + j + 2), dy = vy - load2(by + j + 2), dz = vz - load2(bz + j + 2);
      const D2 d1 = dx * dx + dy * dy + dz * dz;
      best1 = d1 < best1 ? d1 : best1;
    }
    double best = kInf;
    for (size_t j = m4; j < m; ++j) {
      const double d = squared_distance(ax, ay, az, bx[j], by[j], bz[j]);
      best = d < best ? d : best;
    }
    for (int l = 0; l < 2; ++l) {
      best = best0[l] < best ? best0[l] : best;
      best = best1[l] < best ? best1[l] : best;
    }
    out[i] = best;
  }
  return out;
}

std::vector<double> nearest_kdtree(const Cloud& from, const Cloud& to) {
  const KdTree tree(3, to, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  const size_t n = from.x.size();
  std::vector<double> out(n);
  for (size_t i = 0; i < n; ++i) {
    uint32_t index = 0;
    double dist = 0;
    nanoflann::KNNResultSet<double, uint32_t> result(1);
    result.init(&index, &dist);
    tree.findNeighbors(result, &from.xyz[3 * i], nanoflann::SearchParams());
    out[i] = dist;
  }
  return out;
}

double mean(const std::vector<double>& squared, bool as_squared) {
  double sum = 0;
  for (double d : squared) sum += as_squared ? d : std::sqrt(d);
  return sum / double(squared.size());
}

}  // namespace

Result<ChamferResult> chamfer_distance(const Eigen::Ref<const Points3f>& a, std::span<const uint8_t> a_mask,
                                       const Eigen::Ref<const Points3f>& b, std::span<const uint8_t> b_mask,
                                       const ChamferOptions& options) {
  GALA_ASSIGN_OR_RETURN(const Cloud ca, gather(a, a_mask, "a"));
  GALA_ASSIGN_OR_RETURN(const Cloud cb, gather(b, b_mask, "b"));
  const int64_t pairs = int64_t(ca.x.size()) * int64_t(cb.x.size());
  const bool brute = pairs <= options.brute_force_max_pairs;
  ChamferResult r;
  r.a_to_b = mean(brute ? nearest_brute(ca, cb) : nearest_kdtree(ca, cb), options.squared);
  r.b_to_a = mean(brute ? nearest_brute(cb, ca) : nearest_kdtree(cb, ca), options.squared);
  return r;
}

}  // namespace gala::geometry
