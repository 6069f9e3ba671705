// Surface sampling (on-surface, area-proportional, uniform in a triangle, deterministic),
// re-evaluation on moved vertices, largest-remainder budgets and farthest-point sampling
// against a brute-force reference.
#include "geometry/sampling.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <set>

namespace gala::geometry {
namespace {

Rng test_rng(uint64_t seed = 7) { return Rng(seed, "sampling-test", 0, 1, Purpose::kSurfaceSample); }

TriangleMesh two_part_mesh() {
  TriangleMesh m = TriangleMesh::sphere(0.03, 2);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.1, 0, 0);
  m.append(TriangleMesh::cylinder(0.01, 0.08, 12).transformed(T));
  return m;
}

TEST(SampleSurfaceTest, ExactCountAndEverySampleOnItsFace) {
  const TriangleMesh mesh = two_part_mesh();
  Rng rng = test_rng();
  auto r = sample_surface(mesh, 1000, rng);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const SurfaceSamples& s = *r;
  ASSERT_EQ(s.size(), 1000);
  ASSERT_EQ(s.barycentric.rows(), 1000);
  ASSERT_EQ(s.points.rows(), 1000);
  for (int i = 0; i < s.size(); ++i) {
    const int f = s.face[size_t(i)];
    ASSERT_GE(f, 0);
    ASSERT_LT(f, mesh.num_faces());
    const Eigen::Vector3d a = mesh.vertices.row(mesh.faces(f, 0)).transpose();
    const Eigen::Vector3d b = mesh.vertices.row(mesh.faces(f, 1)).transpose();
    const Eigen::Vector3d c = mesh.vertices.row(mesh.faces(f, 2)).transpose();
    const Eigen::Vector3f w = s.barycentric.row(i).transpose();
    EXPECT_GE(w.minCoeff(), 0.0f);
    EXPECT_NEAR(w.sum(), 1.0f, 1e-6f);
    const Eigen::Vector3d p = s.points.row(i).transpose().cast<double>();
    // on the face's plane and equal to the barycentric combination
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    EXPECT_NEAR(n.dot(p - a), 0.0, 1e-8);
    EXPECT_LT((p - (w[0] * a + w[1] * b + w[2] * c)).norm(), 1e-8);
  }
}

TEST(SampleSurfaceTest, SameKeySameBytesOtherKeyOtherSamples) {
  const TriangleMesh mesh = two_part_mesh();
  Rng r1 = test_rng(1), r2 = test_rng(1), r3 = test_rng(2);
  const SurfaceSamples a = value_or_throw(sample_surface(mesh, 1024, r1));
  const SurfaceSamples b = value_or_throw(sample_surface(mesh, 1024, r2));
  const SurfaceSamples c = value_or_throw(sample_surface(mesh, 1024, r3));
  EXPECT_EQ(a.face, b.face);
  EXPECT_EQ(std::memcmp(a.points.data(), b.points.data(), sizeof(float) * 1024 * 3), 0);
  EXPECT_EQ(std::memcmp(a.barycentric.data(), b.barycentric.data(), sizeof(float) * 1024 * 3), 0);
  EXPECT_NE(a.face, c.face);
  EXPECT_NE(std::memcmp(a.points.data(), c.points.data(), sizeof(float) * 1024 * 3), 0);
  // three uniforms per sample: both streams end at the same place
  EXPECT_EQ(r1.next_u64(), r2.next_u64());
  Rng fresh = test_rng(1);
  for (int i = 0; i < 3 * 1024; ++i) fresh.uniform();
  Rng after = test_rng(1);
  (void)value_or_throw(sample_surface(mesh, 1024, after));
  EXPECT_EQ(fresh.next_u64(), after.next_u64());
}

TEST(SampleSurfaceTest, SamplesSplitByArea) {
  // cube of area 6 and cube of area 2, far apart: 3:1
  TriangleMesh m = TriangleMesh::box({1, 1, 1});
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(5, 0, 0);
  const double side = 1.0 / std::sqrt(3.0);
  m.append(TriangleMesh::box({side, side, side}).transformed(T));
  ASSERT_NEAR(m.area(), 8.0, 1e-12);
  const int n = 20000;
  Rng rng = test_rng(3);
  const SurfaceSamples s = value_or_throw(sample_surface(m, n, rng));
  int big = 0;
  for (int i = 0; i < n; ++i) big += s.face[size_t(i)] < 12 ? 1 : 0;
  // binomial sd sqrt(0.75 · 0.25 / n) ≈ 0.0031: five sd
  EXPECT_NEAR(double(big) / n, 0.75, 0.0155);
  // every side of the big cube gets about a sixth of its samples
  std::vector<int> per_face(24, 0);
  for (int i = 0; i < n; ++i) ++per_face[size_t(s.face[size_t(i)])];
  for (int side_index = 0; side_index < 6; ++side_index) {
    const double frac = double(per_face[size_t(2 * side_index)] + per_face[size_t(2 * side_index + 1)]) / n;
    EXPECT_NEAR(frac, 0.125, 0.012) << "side " << side_index;  // 0.75 / 6, five sd
  }
}

TEST(SampleSurfaceTest, UniformInsideATriangle) {
  TriangleMesh tri;
  tri.vertices.resize(3, 3);
  tri.vertices << 0, 0, 0, 2, 0, 0, 0, 1, 0;
  tri.faces.resize(1, 3);
  tri.faces << 0, 1, 2;
  const int n = 40000;
  Rng rng = test_rng(4);
  const SurfaceSamples s = value_or_throw(sample_surface(tri, n, rng));
  // mean barycentric is the centroid; the medial triangle (all weights ≤ 1/2) holds 1/4
  const Eigen::RowVector3d mean = s.barycentric.cast<double>().colwise().mean();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean[k], 1.0 / 3.0, 0.006);  // sd ≈ 0.0012
  int medial = 0;
  for (int i = 0; i < n; ++i) medial += s.barycentric.row(i).maxCoeff() <= 0.5f ? 1 : 0;
  EXPECT_NEAR(double(medial) / n, 0.25, 0.011);  // sd ≈ 0.0022
}

TEST(SampleSurfaceTest, ZeroAreaFacesAreNeverHit) {
  TriangleMesh m;
  m.vertices.resize(4, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0;
  m.faces.resize(3, 3);
  m.faces << 0, 1, 3,  // collinear: zero area
      0, 1, 2,         //
      1, 3, 0;         // zero area again, last
  Rng rng = test_rng(5);
  const SurfaceSamples s = value_or_throw(sample_surface(m, 5000, rng));
  for (int f : s.face) ASSERT_EQ(f, 1);
}

TEST(SampleSurfaceTest, Errors) {
  Rng rng = test_rng();
  const TriangleMesh box = TriangleMesh::box({1, 1, 1});
  auto r = sample_surface(box, -1, rng);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "sample count -1 is negative");

  TriangleMesh flat = TriangleMesh::box({1, 1, 0});
  flat.vertices.col(2).setZero();
  flat.vertices.col(1).setZero();
  r = sample_surface(flat, 10, rng);
  EXPECT_EQ(r.status().message(), "mesh has zero surface area");
  r = sample_surface(TriangleMesh{}, 10, rng);
  EXPECT_EQ(r.status().message(), "mesh has zero surface area");

  TriangleMesh bad = box;
  bad.faces(0, 0) = 100;
  r = sample_surface(bad, 10, rng);
  EXPECT_EQ(r.status().message(), "face 0 has vertex index 100 outside [0, 8)");

  r = sample_surface(box, 0, rng);
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->size(), 0);
}

TEST(InterpolateSamplesTest, ReproducesAndFollowsTheMesh) {
  const TriangleMesh mesh = two_part_mesh();
  Rng rng = test_rng(6);
  const SurfaceSamples s = value_or_throw(sample_surface(mesh, 1024, rng));
  Points3f out;
  interpolate_samples(mesh.vertices, mesh.faces, s, &out);
  ASSERT_EQ(out.rows(), 1024);
  // the same formula on the same vertices: the same bytes
  EXPECT_EQ(std::memcmp(out.data(), s.points.data(), sizeof(float) * 1024 * 3), 0);

  const Eigen::RowVector3d t(0.25, -0.5, 1.0);
  const Points3d moved = mesh.vertices.rowwise() + t;
  interpolate_samples(moved, mesh.faces, s, &out);
  for (int i = 0; i < 1024; ++i) {
    ASSERT_LT((out.row(i).cast<double>() - (s.points.row(i).cast<double>() + t)).norm(), 1e-6);
  }

  // a rotated and stretched mesh (not rigid): samples follow the affine map
  Eigen::Matrix3d A;
  A << 1.5, 0.2, 0, 0, 0.8, 0.1, 0.3, 0, 1.1;
  const Points3d deformed = mesh.vertices * A.transpose();
  interpolate_samples(deformed, mesh.faces, s, &out);
  for (int i = 0; i < 1024; ++i) {
    const Eigen::Vector3d expected = A * s.points.row(i).transpose().cast<double>();
    ASSERT_LT((out.row(i).transpose().cast<double>() - expected).norm(), 1e-7);
  }
}

TEST(AllocateByWeightTest, HandComputedLargestRemainder) {
  auto alloc = [](std::vector<double> w, int total) { return value_or_throw(allocate_by_weight(w, total)); };
  // quotas 3.33 each: one leftover, to the lowest index
  EXPECT_EQ(alloc({1, 1, 1}, 10), (std::vector<int>{4, 3, 3}));
  // quotas 3.5, 2.1, 1.4: floors 3 2 1, leftover to the .5
  EXPECT_EQ(alloc({5, 3, 2}, 7), (std::vector<int>{4, 2, 1}));
  // quotas 7.5, 2.5: tie on the fraction goes to the lower index
  EXPECT_EQ(alloc({3, 1}, 10), (std::vector<int>{8, 2}));
  // quotas 3.67 each: two leftovers, to the two lowest indices
  EXPECT_EQ(alloc({1, 1, 1}, 11), (std::vector<int>{4, 4, 3}));
  // quotas 2.5, 2.5, 5: one leftover, tie to the lower index
  EXPECT_EQ(alloc({1, 1, 2}, 10), (std::vector<int>{3, 2, 5}));
  // quotas 1.4, 2.1, 3.5 (weights in another order): the .5 wins
  EXPECT_EQ(alloc({2, 3, 5}, 7), (std::vector<int>{1, 2, 4}));
  // quotas 9.90, 0.099, 0: the small part is raised to one, the big one gives it
  EXPECT_EQ(alloc({100, 1, 0}, 10), (std::vector<int>{9, 1, 0}));
  // fewer points than parts: the heaviest parts first, ties to the lower index
  EXPECT_EQ(alloc({1, 3, 2}, 1), (std::vector<int>{0, 1, 0}));
  EXPECT_EQ(alloc({2, 2, 1}, 2), (std::vector<int>{1, 1, 0}));
  EXPECT_EQ(alloc({1, 1, 1}, 3), (std::vector<int>{1, 1, 1}));
  EXPECT_EQ(alloc({0, 5}, 0), (std::vector<int>{0, 0}));
  EXPECT_EQ(alloc({0, 5, 0}, 1024), (std::vector<int>{0, 1024, 0}));
}

TEST(AllocateByWeightTest, SumsExactlyOnRandomWeights) {
  Rng rng(11, "alloc", -1, -1, Purpose::kSynthetic);
  for (int trial = 0; trial < 500; ++trial) {
    const int parts = 1 + int(rng.below(30));
    std::vector<double> w(static_cast<size_t>(parts));
    int positive = 0;
    for (auto& x : w) {
      x = rng.uniform() < 0.2 ? 0.0 : std::pow(10.0, rng.uniform(-6, 2));
      positive += x > 0;
    }
    if (positive == 0) w[0] = 1, positive = 1;
    const int total = int(rng.below(3000));
    const std::vector<int> a = value_or_throw(allocate_by_weight(w, total));
    ASSERT_EQ(std::accumulate(a.begin(), a.end(), 0), total);
    double wsum = std::accumulate(w.begin(), w.end(), 0.0);
    for (int i = 0; i < parts; ++i) {
      const double quota = total * w[size_t(i)] / wsum;
      if (w[size_t(i)] == 0) {
        ASSERT_EQ(a[size_t(i)], 0);
      } else if (total >= positive) {
        ASSERT_GE(a[size_t(i)], 1);
        // at most one above the quota's ceiling; below its floor only by donations
        ASSERT_LE(a[size_t(i)], std::ceil(quota) + 1e-9);
        ASSERT_GE(a[size_t(i)], std::floor(quota) - positive);
      }
    }
  }
}

TEST(AllocateByWeightTest, Errors) {
  EXPECT_EQ(allocate_by_weight({1, -1}, 5).status().message(), "weight 1 is negative");
  EXPECT_EQ(allocate_by_weight({std::nan(""), 1}, 5).status().message(), "weight 0 is not finite");
  EXPECT_EQ(allocate_by_weight({1, std::numeric_limits<double>::infinity()}, 5).status().message(),
            "weight 1 is not finite");
  EXPECT_EQ(allocate_by_weight({0, 0}, 5).status().message(), "all weights are zero");
  EXPECT_EQ(allocate_by_weight({}, 5).status().message(), "all weights are zero");
  EXPECT_EQ(allocate_by_weight({1}, -2).status().message(), "point total -2 is negative");
  EXPECT_EQ(allocate_by_weight({1}, -2).status().code(), StatusCode::kInvalidArgument);
}

// the definition, evaluated from scratch each step
std::vector<int32_t> fps_reference(const Points3f& p, int k, int start) {
  std::vector<int32_t> chosen = {start};
  std::vector<bool> taken(size_t(p.rows()), false);
  taken[size_t(start)] = true;
  while (int(chosen.size()) < std::min<int>(k, int(p.rows()))) {
    float best = -1;
    int best_i = -1;
    for (int i = 0; i < p.rows(); ++i) {
      if (taken[size_t(i)]) continue;
      float nearest = std::numeric_limits<float>::infinity();
      for (int c : chosen) {
        const float dx = p(i, 0) - p(c, 0), dy = p(i, 1) - p(c, 1), dz = p(i, 2) - p(c, 2);
        nearest = std::min(nearest, dx * dx + dy * dy + dz * dz);
      }
      if (nearest > best) best = nearest, best_i = i;
    }
    chosen.push_back(best_i);
    taken[size_t(best_i)] = true;
  }
  return chosen;
}

Points3f random_cloud(Rng& rng, int n, double extent = 1.0) {
  Points3f p(n, 3);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) p(i, k) = float(rng.uniform(-extent, extent));
  }
  return p;
}

TEST(FarthestPointSamplingTest, MatchesBruteForceReference) {
  Rng rng(12, "fps", -1, -1, Purpose::kSynthetic);
  for (int trial = 0; trial < 6; ++trial) {
    const int n = 200 + int(rng.below(400));
    Points3f p = random_cloud(rng, n);
    // snap a third of the points to a coarse grid so that distance ties occur
    for (int i = 0; i < n / 3; ++i) p.row(i) = (p.row(i) * 4).array().round().matrix() / 4;
    const int k = 1 + int(rng.below(80));
    const int start = int(rng.below(uint64_t(n)));
    EXPECT_EQ(farthest_point_sampling(p, k, start), fps_reference(p, k, start)) << "trial " << trial;
  }
}

TEST(FarthestPointSamplingTest, CubeCornersComeFirst) {
  // the centre, then interior points, then the 8 corners of [-1, 1]^3 at the end
  Rng rng(13, "fps-cube", -1, -1, Purpose::kSynthetic);
  Points3f p(1 + 100 + 8, 3);
  p.row(0) << 0, 0, 0;
  p.middleRows(1, 100) = random_cloud(rng, 100, 0.5);
  for (int c = 0; c < 8; ++c) p.row(101 + c) << (c & 1 ? 1 : -1), (c & 2 ? 1 : -1), (c & 4 ? 1 : -1);
  const std::vector<int32_t> idx = farthest_point_sampling(p, 10, 0);
  ASSERT_EQ(idx.size(), 10u);
  // every corner is 3 (squared) from the chosen centre, no interior point more than 0.75:
  // the corners come next, tied, so in index order
  EXPECT_EQ(idx, (std::vector<int32_t>{0, 101, 102, 103, 104, 105, 106, 107, 108, idx[9]}));
  EXPECT_LT(idx[9], 101);
  // from a corner: the opposite corner (12 away) first, then the other six
  const std::vector<int32_t> from_corner = farthest_point_sampling(p, 8, 101);
  ASSERT_EQ(from_corner.size(), 8u);
  EXPECT_EQ(from_corner[1], 108);
  std::set<int32_t> corners(from_corner.begin(), from_corner.end());
  std::set<int32_t> expected;
  for (int c = 0; c < 8; ++c) expected.insert(101 + c);
  EXPECT_EQ(corners, expected);
}

TEST(FarthestPointSamplingTest, EdgeCases) {
  Rng rng(14, "fps-edges", -1, -1, Purpose::kSynthetic);
  const Points3f p = random_cloud(rng, 20);
  // k ≥ N: every index once
  std::vector<int32_t> all = farthest_point_sampling(p, 50, 3);
  ASSERT_EQ(all.size(), 20u);
  EXPECT_EQ(all[0], 3);
  EXPECT_EQ(std::set<int32_t>(all.begin(), all.end()).size(), 20u);
  // identical points: distinct indices in index order
  const Points3f same = Points3f::Constant(6, 3, 0.5f);
  EXPECT_EQ(farthest_point_sampling(same, 4, 2), (std::vector<int32_t>{2, 0, 1, 3}));
  EXPECT_TRUE(farthest_point_sampling(p, 0).empty());
  EXPECT_TRUE(farthest_point_sampling(p, 5, 20).empty());
  EXPECT_TRUE(farthest_point_sampling(p, 5, -1).empty());
  EXPECT_TRUE(farthest_point_sampling(Points3f(0, 3), 5).empty());
  // a row-major block of a bigger array works through Eigen::Ref
  EXPECT_EQ(farthest_point_sampling(p.topRows(10), 4, 0), fps_reference(Points3f(p.topRows(10)), 4, 0));
}

// the stencil path against a plain scalar loop of the documented formula, bit for bit, on
// random meshes and random barycentrics (faces on the last vertex row included, odd counts)
TEST(InterpolateSamplesTest, StencilMatchesScalarReferenceBitForBit) {
  std::mt19937_64 gen(12345);
  std::uniform_real_distribution<double> coord(-2.0, 2.0), scale_exp(-12.0, 6.0), unit(0.0, 1.0);
  for (const int num_vertices : {3, 4, 7, 778}) {
    Points3d vertices(num_vertices, 3);
    for (int v = 0; v < num_vertices; ++v)
      for (int c = 0; c < 3; ++c) vertices(v, c) = coord(gen) * std::exp2(scale_exp(gen));
    const int num_faces = 2 * num_vertices;
    Faces faces(num_faces, 3);
    std::uniform_int_distribution<int32_t> vertex(0, num_vertices - 1);
    for (int f = 0; f < num_faces; ++f)
      for (int k = 0; k < 3; ++k) faces(f, k) = vertex(gen);
    faces(0, 2) = num_vertices - 1;  // the last row, read without padding
    for (const int n : {0, 1, 2, 5, 1023}) {
      SurfaceSamples s;
      s.face.resize(size_t(n));
      s.barycentric.resize(n, 3);
      std::uniform_int_distribution<int32_t> face(0, num_faces - 1);
      for (int i = 0; i < n; ++i) {
        s.face[size_t(i)] = i == n - 1 ? 0 : face(gen);
        const float w1 = float(unit(gen)), w2 = float(unit(gen) * (1.0 - double(w1)));
        s.barycentric.row(i) << std::max(0.0f, 1.0f - w1 - w2), w1, w2;
      }
      Points3f reference(n, 3);
      for (int i = 0; i < n; ++i) {
        for (int c = 0; c < 3; ++c) {
          double sum = double(s.barycentric(i, 0)) * vertices(faces(s.face[size_t(i)], 0), c);
          sum = sum + double(s.barycentric(i, 1)) * vertices(faces(s.face[size_t(i)], 1), c);
          sum = sum + double(s.barycentric(i, 2)) * vertices(faces(s.face[size_t(i)], 2), c);
          reference(i, c) = float(sum);
        }
      }
      const SampleStencil stencil = make_sample_stencil(faces, s);
      ASSERT_EQ(stencil.size(), n);
      Points3f by_stencil, by_faces;
      interpolate_samples(vertices, stencil, &by_stencil);
      interpolate_samples(vertices, faces, s, &by_faces);
      ASSERT_EQ(by_stencil.rows(), n);
      ASSERT_EQ(by_faces.rows(), n);
      if (n == 0) continue;
      EXPECT_EQ(std::memcmp(by_stencil.data(), reference.data(), sizeof(float) * size_t(n) * 3), 0)
          << num_vertices << " vertices, " << n << " samples";
      EXPECT_EQ(std::memcmp(by_faces.data(), reference.data(), sizeof(float) * size_t(n) * 3), 0)
          << num_vertices << " vertices, " << n << " samples";
    }
  }
}

}  // namespace
}  // namespace gala::geometry
