// Masked Chamfer distance against an in-test brute force, kd-tree vs brute-force paths,
// hand-computed values and the error messages.
#include "geometry/chamfer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "core/rng.h"

namespace gala::geometry {
namespace {

Rng test_rng(uint64_t seed) { return Rng(seed, "chamfer-test", -1, -1, Purpose::kSynthetic); }

Points3f random_cloud(Rng& rng, int n, float extent) {
  Points3f p(n, 3);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) p(i, k) = float(rng.uniform(-extent, extent));
  }
  return p;
}

std::vector<uint8_t> random_mask(Rng& rng, int n, double keep) {
  std::vector<uint8_t> m(static_cast<size_t>(n));
  for (auto& b : m) b = rng.uniform() < keep ? uint8_t(1 + rng.below(255)) : 0;
  m[0] = 1;  // at least one valid point
  return m;
}

// mean over valid `from` of the (squared) distance to the nearest valid `to`
double directed(const Points3f& from, const std::vector<uint8_t>& fm, const Points3f& to,
                const std::vector<uint8_t>& tm, bool squared) {
  double sum = 0;
  int count = 0;
  for (int i = 0; i < from.rows(); ++i) {
    if (!fm.empty() && !fm[size_t(i)]) continue;
    double best = std::numeric_limits<double>::infinity();
    for (int j = 0; j < to.rows(); ++j) {
      if (!tm.empty() && !tm[size_t(j)]) continue;
      best = std::min(best, (from.row(i).cast<double>() - to.row(j).cast<double>()).squaredNorm());
    }
    sum += squared ? best : std::sqrt(best);
    ++count;
  }
  return sum / count;
}

ChamferOptions brute(bool squared = true) { return {.squared = squared, .brute_force_max_pairs = INT64_MAX}; }
ChamferOptions kdtree(bool squared = true) { return {.squared = squared, .brute_force_max_pairs = 0}; }

TEST(ChamferTest, MatchesBruteForceReferenceWithMasks) {
  Rng rng = test_rng(1);
  for (int trial = 0; trial < 8; ++trial) {
    const int na = 50 + int(rng.below(400)), nb = 50 + int(rng.below(400));
    const Points3f a = random_cloud(rng, na, 0.1f), b = random_cloud(rng, nb, 0.12f);
    const std::vector<uint8_t> am = random_mask(rng, na, 0.7), bm = random_mask(rng, nb, 0.5);
    for (bool squared : {true, false}) {
      for (const ChamferOptions& opt : {brute(squared), kdtree(squared)}) {
        const ChamferResult r = value_or_throw(chamfer_distance(a, am, b, bm, opt));
        const double ab = directed(a, am, b, bm, squared), ba = directed(b, bm, a, am, squared);
        EXPECT_NEAR(r.a_to_b, ab, 1e-12 * ab);
        EXPECT_NEAR(r.b_to_a, ba, 1e-12 * ba);
        EXPECT_DOUBLE_EQ(r.total(), r.a_to_b + r.b_to_a);
      }
    }
  }
}

TEST(ChamferTest, KdTreeAndBruteForceAgreeExactly) {
  Rng rng = test_rng(2);
  for (int trial = 0; trial < 6; ++trial) {
    const int na = 100 + int(rng.below(1500)), nb = 100 + int(rng.below(1500));
    Points3f a = random_cloud(rng, na, 1.0f), b = random_cloud(rng, nb, 1.0f);
    // grid-snapped halves: many exact ties and exact duplicates
    if (trial % 2) {
      a = (a * 5).array().round().matrix() / 5;
      b = (b * 5).array().round().matrix() / 5;
    }
    const std::vector<uint8_t> am = random_mask(rng, na, 0.8), bm = random_mask(rng, nb, 0.8);
    for (bool squared : {true, false}) {
      const ChamferResult x = value_or_throw(chamfer_distance(a, am, b, bm, brute(squared)));
      const ChamferResult y = value_or_throw(chamfer_distance(a, am, b, bm, kdtree(squared)));
      EXPECT_EQ(x.a_to_b, y.a_to_b) << "trial " << trial;
      EXPECT_EQ(x.b_to_a, y.b_to_a) << "trial " << trial;
    }
  }
  // the default threshold picks the kd-tree for 1500 × 1000 > 2^20 pairs: same numbers
  const Points3f a = random_cloud(rng, 1500, 0.1f), b = random_cloud(rng, 1000, 0.1f);
  const ChamferResult def = value_or_throw(chamfer_distance(a, {}, b, {}));
  const ChamferResult bf = value_or_throw(chamfer_distance(a, {}, b, {}, brute()));
  EXPECT_EQ(def.a_to_b, bf.a_to_b);
  EXPECT_EQ(def.b_to_a, bf.b_to_a);
}

TEST(ChamferTest, SelfDistanceIsZero) {
  Rng rng = test_rng(3);
  const Points3f a = random_cloud(rng, 700, 0.2f);
  for (const ChamferOptions& opt : {brute(), kdtree(), brute(false), kdtree(false)}) {
    const ChamferResult r = value_or_throw(chamfer_distance(a, {}, a, {}, opt));
    EXPECT_EQ(r.a_to_b, 0.0);
    EXPECT_EQ(r.b_to_a, 0.0);
  }
}

TEST(ChamferTest, HandComputedValues) {
  Points3f a(1, 3), b(2, 3);
  a << 0, 0, 0;
  b << 3, 4, 0, 0, 0, 1;
  for (const ChamferOptions& opt : {brute(false), kdtree(false)}) {
    const ChamferResult r = value_or_throw(chamfer_distance(a, {}, b, {}, opt));
    EXPECT_DOUBLE_EQ(r.a_to_b, 1.0);
    EXPECT_DOUBLE_EQ(r.b_to_a, 3.0);  // (5 + 1) / 2
  }
  for (const ChamferOptions& opt : {brute(true), kdtree(true)}) {
    const ChamferResult r = value_or_throw(chamfer_distance(a, {}, b, {}, opt));
    EXPECT_DOUBLE_EQ(r.a_to_b, 1.0);
    EXPECT_DOUBLE_EQ(r.b_to_a, 13.0);  // (25 + 1) / 2
    // swapping the clouds swaps the directions
    const ChamferResult s = value_or_throw(chamfer_distance(b, {}, a, {}, opt));
    EXPECT_EQ(s.a_to_b, r.b_to_a);
    EXPECT_EQ(s.b_to_a, r.a_to_b);
  }
  // masking out (0, 0, 1) leaves only the 3-4-5 point
  const std::vector<uint8_t> bm = {1, 0};
  const ChamferResult m = value_or_throw(chamfer_distance(a, {}, b, bm, brute(false)));
  EXPECT_DOUBLE_EQ(m.a_to_b, 5.0);
  EXPECT_DOUBLE_EQ(m.b_to_a, 5.0);
}

TEST(ChamferTest, Errors) {
  const Points3f a = Points3f::Zero(4, 3);
  const std::vector<uint8_t> none(4, 0), short_mask(3, 1);
  auto r = chamfer_distance(a, none, a, {});
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "a has no valid point");
  EXPECT_EQ(chamfer_distance(a, {}, a, none).status().message(), "b has no valid point");
  EXPECT_EQ(chamfer_distance(a, {}, Points3f(0, 3), {}).status().message(), "b has no valid point");
  EXPECT_EQ(chamfer_distance(a, short_mask, a, {}).status().message(), "a_mask has 3 bytes for 4 points");
  EXPECT_EQ(chamfer_distance(a, {}, a, short_mask).status().message(), "b_mask has 3 bytes for 4 points");
  Points3f bad = a;
  bad(2, 0) = std::nanf("");
  EXPECT_EQ(chamfer_distance(a, {}, bad, {}).status().message(), "b point 2 is not finite");
  // a NaN under a zero mask byte is ignored
  const std::vector<uint8_t> skip_nan = {1, 1, 0, 1};
  EXPECT_TRUE(chamfer_distance(a, {}, bad, skip_nan).is_ok());
}

}  // namespace
}  // namespace gala::geometry
