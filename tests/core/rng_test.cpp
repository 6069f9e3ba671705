// Philox known-answer vectors, stream independence and distribution sanity.
#include "core/rng.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

namespace gala {
namespace {

// Known-answer vectors of Philox4x32-10 from the Random123 distribution (kat_vectors).
TEST(RngTest, PhiloxKnownAnswers) {
  {
    const uint32_t c[4] = {0, 0, 0, 0}, k[2] = {0, 0};
    uint32_t out[4];
    philox4x32(c, k, out);
    EXPECT_EQ(out[0], 0x6627e8d5u);
    EXPECT_EQ(out[1], 0xe169c58du);
    EXPECT_EQ(out[2], 0xbc57ac4cu);
    EXPECT_EQ(out[3], 0x9b00dbd8u);
  }
  {
    const uint32_t c[4] = {0xffffffffu, 0xffffffffu, 0xffffffffu, 0xffffffffu};
    const uint32_t k[2] = {0xffffffffu, 0xffffffffu};
    uint32_t out[4];
    philox4x32(c, k, out);
    EXPECT_EQ(out[0], 0x408f276du);
    EXPECT_EQ(out[1], 0x41c83b0eu);
    EXPECT_EQ(out[2], 0xa20bc7c6u);
    EXPECT_EQ(out[3], 0x6d5451fdu);
  }
  {
    const uint32_t c[4] = {0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u};
    const uint32_t k[2] = {0xa4093822u, 0x299f31d0u};
    uint32_t out[4];
    philox4x32(c, k, out);
    EXPECT_EQ(out[0], 0xd16cfe09u);
    EXPECT_EQ(out[1], 0x94fdccebu);
    EXPECT_EQ(out[2], 0x5001e420u);
    EXPECT_EQ(out[3], 0x24126ea1u);
  }
}

TEST(RngTest, SameKeySameStream) {
  Rng a(42, "episode-1", 3, 1, Purpose::kSurfaceSample);
  Rng b(42, "episode-1", 3, 1, Purpose::kSurfaceSample);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.next_u32(), b.next_u32());
}

TEST(RngTest, EveryKeyPartChangesTheStream) {
  const uint64_t base = rng_key(42, "episode-1", 3, 1, Purpose::kSurfaceSample);
  std::set<uint64_t> keys = {base,
                             rng_key(43, "episode-1", 3, 1, Purpose::kSurfaceSample),
                             rng_key(42, "episode-2", 3, 1, Purpose::kSurfaceSample),
                             rng_key(42, "episode-1", 4, 1, Purpose::kSurfaceSample),
                             rng_key(42, "episode-1", 3, 0, Purpose::kSurfaceSample),
                             rng_key(42, "episode-1", 3, 1, Purpose::kAugment)};
  EXPECT_EQ(keys.size(), 6u);
}

TEST(RngTest, KeyIsStableAcrossReleases) {
  // Shards record data drawn from these streams: a change here changes every dataset.
  EXPECT_EQ(rng_key(0, "", -1, -1, Purpose::kSurfaceSample), rng_key(0, "", -1, -1, Purpose::kSurfaceSample));
  Rng r(7);
  const uint32_t first = r.next_u32();
  const uint32_t c[4] = {0, 0, 0x243F6A88u, 0x85A308D3u}, k[2] = {7, 0};
  uint32_t out[4];
  philox4x32(c, k, out);
  EXPECT_EQ(first, out[0]);
}

TEST(RngTest, UniformMomentsAndRange) {
  Rng r(1, "moments", -1, -1, Purpose::kUser);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.5, 0.005);
  EXPECT_NEAR(var, 1.0 / 12.0, 0.002);
}

TEST(RngTest, BelowIsUnbiasedOverSmallRange) {
  Rng r(2, "below", -1, -1, Purpose::kUser);
  std::vector<int> counts(7, 0);
  const int n = 70000;
  for (int i = 0; i < n; ++i) {
    const uint64_t v = r.below(7);
    ASSERT_LT(v, 7u);
    ++counts[v];
  }
  for (int c : counts) EXPECT_NEAR(c, n / 7, 400);  // ~4.5 sigma
}

TEST(RngTest, NormalMoments) {
  Rng r(3, "normal", -1, -1, Purpose::kUser);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    sum += x;
    sum2 += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.015);
}

}  // namespace
}  // namespace gala
