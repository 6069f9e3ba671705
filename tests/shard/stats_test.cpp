// Exact statistics: sums are exact, merges are order-independent to the bit, and the
// figures match a direct computation.
#include "shard/stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <vector>

#include "core/rng.h"
#include "shard/synthetic.h"

namespace gala::shard {
namespace {

TEST(StatsTest, ExactSumIsExactWhereDoublesAreNot) {
  ExactSum s;
  ASSERT_TRUE(s.add(1e20f));
  ASSERT_TRUE(s.add(1.0f));
  ASSERT_TRUE(s.add(-1e20f));
  EXPECT_EQ(double(s.value()), 1.0);
  double naive = 1e20f;
  naive += 1.0f;
  naive += -1e20f;
  EXPECT_EQ(naive, 0.0);  // what a double accumulator would have said
}

TEST(StatsTest, ExactSumRejectsNonFinite) {
  ExactSum s;
  EXPECT_FALSE(s.add(std::nan("")));
  EXPECT_FALSE(s.add(INFINITY));
  EXPECT_TRUE(s.add(std::ldexp(1.0, -149)));  // smallest float32 subnormal
  EXPECT_TRUE(s.add(std::ldexp(1.0, -298)));  // its square
}

// Adding and subtracting carry and borrow across limb boundaries: values over the whole
// float32 range (and their squares), added in one order and taken away in another, leave
// exactly zero; a sum that goes negative and back is exact too.
TEST(StatsTest, ExactSumCarriesAndBorrowsAcrossLimbs) {
  Rng rng(9, "exact", -1, -1, Purpose::kUser);
  std::vector<double> values;
  for (int i = 0; i < 4000; ++i) {
    const float v =
        float((rng.uniform(0, 1) < 0.5 ? -1 : 1) * std::ldexp(rng.uniform(1, 2), int(rng.uniform(-149, 127))));
    values.push_back(v);
    values.push_back(double(v) * double(v));
  }
  ExactSum s;
  for (double v : values) ASSERT_TRUE(s.add(v)) << v;
  ExactSum forward = s;
  EXPECT_NE(s.to_hex(), ExactSum().to_hex());
  for (size_t i = values.size(); i-- > 0;) ASSERT_TRUE(s.add(-values[i]));
  EXPECT_EQ(s.to_hex(), ExactSum().to_hex()) << "a residue means a lost carry or borrow";
  // below zero and back: −2^-149 three times, then +2^-149 five times = 2 · 2^-149
  ExactSum t;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(t.add(-std::ldexp(1.0, -149)));
  EXPECT_LT(double(t.value()), 0.0);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(t.add(std::ldexp(1.0, -149)));
  EXPECT_EQ(double(t.value()), std::ldexp(2.0, -149));
  // the same values in another order give the same bits
  ExactSum shuffled;
  for (size_t i = 0; i < values.size(); i += 2) ASSERT_TRUE(shuffled.add(values[i]));
  for (size_t i = 1; i < values.size(); i += 2) ASSERT_TRUE(shuffled.add(values[i]));
  EXPECT_TRUE(shuffled == forward);
}

TEST(StatsTest, HexRoundTrip) {
  ExactSum s, t;
  ASSERT_TRUE(s.add(-3.25f));
  ASSERT_TRUE(s.add(1e-30f));
  ASSERT_TRUE(ExactSum::from_hex(s.to_hex(), &t));
  EXPECT_TRUE(s == t);
  EXPECT_FALSE(ExactSum::from_hex("zz", &t));
}

TEST(StatsTest, MergeInAnyOrderGivesTheSameBits) {
  Rng rng(5, "stats", -1, -1, Purpose::kUser);
  std::vector<float> values(3000);
  for (auto& v : values) v = float(rng.normal() * std::pow(10.0, rng.uniform(-6, 6)));
  DimStats all;
  for (float v : values) all.add(v);
  // three parts merged in two different orders
  DimStats a, b, c;
  for (size_t i = 0; i < values.size(); ++i) (i % 3 == 0 ? a : i % 3 == 1 ? b : c).add(values[i]);
  DimStats abc = a, cba = c;
  abc.merge(b);
  abc.merge(c);
  cba.merge(b);
  cba.merge(a);
  for (const DimStats* m : {&abc, &cba}) {
    EXPECT_EQ(m->count, all.count);
    EXPECT_TRUE(m->sum == all.sum);
    EXPECT_TRUE(m->sum_sq == all.sum_sq);
    EXPECT_EQ(m->min, all.min);
    EXPECT_EQ(m->max, all.max);
    EXPECT_EQ(m->mean(), all.mean());
    EXPECT_EQ(m->std(), all.std());
  }
}

TEST(StatsTest, MeanAndStdMatchTwoPass) {
  std::vector<float> values = {0.5f, 1.5f, -2.0f, 4.0f, 3.25f};
  DimStats s;
  for (float v : values) s.add(v);
  double mean = 0;
  for (float v : values) mean += v;
  mean /= values.size();
  double var = 0;
  for (float v : values) var += (v - mean) * (v - mean);
  var /= values.size();
  EXPECT_DOUBLE_EQ(s.mean(), mean);
  EXPECT_NEAR(s.std(), std::sqrt(var), 1e-12);
  EXPECT_EQ(s.min, -2.0);
  EXPECT_EQ(s.max, 4.0);
}

TEST(StatsTest, DatasetStatsMergeEqualsOnePassAndRoundTripsJson) {
  const Episode e1 = synthetic_gripper_episode("g1");
  const Episode e2 = synthetic_gripper_episode("g2", {.seed = 9});
  const Episode h1 = synthetic_hand_episode("h1");
  DatasetStats one, p1, p2;
  for (const Episode* e : {&e1, &h1, &e2}) ASSERT_TRUE(one.add_episode(*e).is_ok());
  ASSERT_TRUE(p1.add_episode(e2).is_ok());
  ASSERT_TRUE(p2.add_episode(h1).is_ok());
  ASSERT_TRUE(p2.add_episode(e1).is_ok());
  ASSERT_TRUE(p1.merge(p2).is_ok());
  EXPECT_EQ(one.to_json().dump(), p1.to_json().dump());
  auto back = DatasetStats::from_json(one.to_json());
  ASSERT_TRUE(back.is_ok()) << back.status().to_string();
  EXPECT_EQ(back->to_json().dump(), one.to_json().dump());

  const auto& g = one.by_embodiment().at("synthetic_gripper");
  EXPECT_EQ(g.episodes, 2u);
  EXPECT_EQ(g.frames, uint64_t(e1.num_frames() + e2.num_frames()));
  EXPECT_EQ(g.clouds.valid_clouds, g.frames);  // right side only
  const auto& grip = g.state.dims.back();      // gripper position ramps 0 → 1
  EXPECT_EQ(grip.min, 0.0);
  EXPECT_EQ(grip.max, 1.0);
  const auto& h = one.by_embodiment().at("synthetic_hand");
  EXPECT_LT(h.clouds.valid_clouds, 2 * h.frames);  // the left hand is missing for a while
  EXPECT_GT(h.clouds.max_radius_m, 0.1f);
  EXPECT_LT(h.clouds.max_radius_m, 0.25f);
}

TEST(StatsTest, NameMismatchIsAnError) {
  DatasetStats s;
  Episode a = synthetic_gripper_episode("a");
  ASSERT_TRUE(s.add_episode(a).is_ok());
  a.state_names[0] = "renamed";
  const Status st = s.add_episode(a);
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("state_names of embodiment synthetic_gripper differ"), std::string::npos)
      << st.to_string();
  EXPECT_EQ(st.where().field, "state_names");
}

}  // namespace
}  // namespace gala::shard
