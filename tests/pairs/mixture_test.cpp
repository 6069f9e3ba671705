// Dataset mixtures: the shares of the pairs follow the weights, each dataset keeps its own
// interval rule, pairs are a function of the global index alone, one source is the plain
// sampler, and bad mixtures name the entry at fault.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "pairs/loader.h"
#include "pairs/sampler.h"
#include "test_data.h"

namespace gala::pairs {
namespace {

// A: 2 gripper episodes of 20 frames, 256 points; B: 2 hand episodes of 30 frames, 128
// points; C: one of each, 26 frames, 256 points. All at the example's 15 Hz.
const shard::Dataset& mix_dataset(char which) {
  const auto write = [](const char* tag, int grippers, int hands, int frames, int points, uint64_t seed) {
    const auto dir = gala::test_support::scratch_dir(std::string("pairs_mix_") + tag);
    shard::ExampleDatasetOptions o;
    o.gripper_episodes = grippers;
    o.hand_episodes = hands;
    o.episode.num_frames = frames;
    o.episode.num_points = points;
    o.episode.seed = seed;
    value_or_throw(shard::write_example_dataset(dir.string(), o));
    return value_or_throw(shard::Dataset::open(dir.string()));
  };
  static const shard::Dataset a = write("a", 2, 0, 20, 256, 11);
  static const shard::Dataset b = write("b", 0, 2, 30, 128, 12);
  static const shard::Dataset c = write("c", 1, 1, 26, 256, 13);
  return which == 'a' ? a : which == 'b' ? b : c;
}

// the interval rules of the three-way mixture: A the data section's, B and C their own
const IntervalRange kDefaultInterval{IntervalUnit::kFrames, 1, 4};
const IntervalRange kIntervalB{IntervalUnit::kFrames, 5, 9};
const IntervalRange kIntervalC{IntervalUnit::kSeconds, 0.4, 0.7};

std::vector<SamplerSource> three_way(double wa = 3, double wb = 1, double wc = 1) {
  return {{.dataset = mix_dataset('a'), .weight = wa},
          {.dataset = mix_dataset('b'), .weight = wb, .interval = kIntervalB},
          {.dataset = mix_dataset('c'), .weight = wc, .interval = kIntervalC}};
}

SamplerOptions mix_options() {
  SamplerOptions o;
  o.interval = kDefaultInterval;
  o.num_points = 32;
  return o;
}

// 10 000 pairs through the loader (100 batches of 100): the measured share of each dataset
// is within 2 percentage points of weight / Σ weights, for 3:1:1 and for 1:2:5.
TEST(MixtureTest, SharesFollowTheWeights) {
  for (const auto& w : std::vector<std::array<double, 3>>{{3, 1, 1}, {1, 2, 5}}) {
    const PairSampler s = value_or_throw(PairSampler::create(three_way(w[0], w[1], w[2]), mix_options()));
    ASSERT_EQ(s.num_datasets(), 3);
    PairLoader loader(s, {.batch_size = 100, .threads = 2});
    int64_t counts[3] = {0, 0, 0};
    for (int b = 0; b < 100; ++b) {
      const PairBatch batch = value_or_throw(loader.next());
      for (const PairInfo& info : batch.info) {
        ASSERT_GE(info.spec.dataset, 0);
        ASSERT_LT(info.spec.dataset, 3);
        ++counts[info.spec.dataset];
        // the episode lies in its dataset's ordinal range
        EXPECT_EQ(s.dataset_of(info.spec.episode), info.spec.dataset);
      }
    }
    const double total = w[0] + w[1] + w[2];
    for (int d = 0; d < 3; ++d) {
      const double measured = double(counts[d]) / 10000, wanted = w[size_t(d)] / total;
      EXPECT_NEAR(s.share(d), wanted, 1e-12);
      EXPECT_NEAR(measured, wanted, 0.02) << "dataset " << d << " of weights " << w[0] << ":" << w[1] << ":" << w[2];
      const std::string key = "share_" + std::to_string(int(w[0])) + std::to_string(int(w[1])) +
                              std::to_string(int(w[2])) + "_" + std::to_string(d);
      RecordProperty(key, std::to_string(measured));
      std::printf("weights %g:%g:%g dataset %d: %lld of 10000 pairs = %.4f (weight share %.4f)\n", w[0], w[1], w[2], d,
                  static_cast<long long>(counts[d]), measured, wanted);
    }
  }
}

// Each dataset's pairs keep its own interval: A the data section's 1–4 frames, B its 5–9
// frames, C 0.4–0.7 s between the frames' timestamps; B's extremes are both drawn (the
// rule, not a coincidence of short episodes, bounds them).
TEST(MixtureTest, EachDatasetKeepsItsOwnInterval) {
  const PairSampler s = value_or_throw(PairSampler::create(three_way(), mix_options()));
  EXPECT_EQ(s.interval(0).max, kDefaultInterval.max);
  EXPECT_EQ(s.interval(1).min, kIntervalB.min);
  EXPECT_EQ(s.interval(2).unit, IntervalUnit::kSeconds);
  int lo[3] = {1000, 1000, 1000}, hi[3] = {0, 0, 0};
  for (int64_t k = 0; k < 4000; ++k) {
    const PairSpec p = s.draw(k / s.pairs_per_epoch(), k % s.pairs_per_epoch());
    const int span = p.goal_frame - p.start_frame;
    lo[p.dataset] = std::min(lo[p.dataset], span);
    hi[p.dataset] = std::max(hi[p.dataset], span);
    if (p.dataset == 2) {
      const auto ep = value_or_throw(s.episode(p.episode));
      const double dt = ep->timestamps_s()[size_t(p.goal_frame)] - ep->timestamps_s()[size_t(p.start_frame)];
      ASSERT_GE(dt, kIntervalC.min - 1e-9) << "pair " << k;
      ASSERT_LE(dt, kIntervalC.max + 1e-9) << "pair " << k;
    }
  }
  EXPECT_GE(lo[0], 1);
  EXPECT_LE(hi[0], 4);
  EXPECT_EQ(lo[1], 5);
  EXPECT_EQ(hi[1], 9);
  // 15 Hz: 0.4–0.7 s is 6–10 frames
  EXPECT_GE(lo[2], 6);
  EXPECT_LE(hi[2], 10);
}

// Batch b is a function of (seed, b): the same bytes on 1 or 3 loader threads, and the
// same as make_batch of its pairs.
TEST(MixtureTest, BatchesDoNotDependOnLoaderThreads) {
  const PairSampler s = value_or_throw(PairSampler::create(three_way(), mix_options()));
  PairLoader one(s, {.batch_size = 16, .threads = 1});
  PairLoader three(s, {.batch_size = 16, .threads = 3, .capacity = 6});
  for (int b = 0; b < 12; ++b) {
    const PairBatch x = value_or_throw(one.next());
    const PairBatch y = value_or_throw(three.next());
    PairBatch z;
    ASSERT_TRUE(s.make_batch(int64_t(b) * 16, 16, &z).is_ok());
    ASSERT_EQ(x.start, y.start) << "batch " << b;
    ASSERT_EQ(x.goal, y.goal) << "batch " << b;
    ASSERT_EQ(x.start, z.start) << "batch " << b;
    for (int i = 0; i < 16; ++i) {
      EXPECT_EQ(x.info[size_t(i)].spec.dataset, y.info[size_t(i)].spec.dataset);
      EXPECT_EQ(x.info[size_t(i)].spec.episode, y.info[size_t(i)].spec.episode);
      EXPECT_EQ(x.info[size_t(i)].spec.goal_frame, z.info[size_t(i)].spec.goal_frame);
    }
  }
}

// The sampler's episode ordinals run over the datasets in order, and the cache opens the
// right dataset's episode for each: frames, points and embodiment agree.
TEST(MixtureTest, EpisodeOrdinalsSpanTheDatasetsInOrder) {
  const PairSampler s = value_or_throw(PairSampler::create(three_way(), mix_options()));
  ASSERT_EQ(s.num_episodes(), 6);
  EXPECT_EQ(s.first_episode(0), 0);
  EXPECT_EQ(s.first_episode(1), 2);
  EXPECT_EQ(s.first_episode(2), 4);
  const int frames[6] = {20, 20, 30, 30, 26, 26};
  const int points[6] = {256, 256, 128, 128, 256, 256};
  for (int64_t e = 0; e < 6; ++e) {
    const auto ep = value_or_throw(s.episode(e));
    EXPECT_EQ(ep->num_frames(), frames[e]) << "episode " << e;
    EXPECT_EQ(s.num_frames(e), frames[e]);
    EXPECT_EQ(int(ep->points(0, Side::kLeft).size() + ep->points(0, Side::kRight).size()) / 6, points[e]);
    EXPECT_EQ(ep->id(), s.episode_id(e));
    EXPECT_EQ(ep->embodiment(), s.embodiment(e));
  }
  EXPECT_EQ(s.embodiment(0), "synthetic_gripper");
  EXPECT_EQ(s.embodiment(2), "synthetic_hand");
  // fill_spec names the dataset from the episode, whatever the caller's spec says
  PairBatch b;
  s.prepare_batch(1, &b);
  ASSERT_TRUE(s.fill_spec({.episode = 3, .start_frame = 0, .goal_frame = 6}, false, 0, 0, &b, 0).is_ok());
  EXPECT_EQ(b.info[0].spec.dataset, 1);
}

// A mixture of one dataset draws exactly the plain sampler's pairs (whatever its weight).
TEST(MixtureTest, OneSourceIsThePlainSampler) {
  SamplerOptions o = mix_options();
  o.reverse_probability = 0.3;
  const PairSampler plain = value_or_throw(PairSampler::create(mix_dataset('c'), o));
  const PairSampler mixed = value_or_throw(PairSampler::create({{.dataset = mix_dataset('c'), .weight = 7}}, o));
  EXPECT_EQ(mixed.pairs_per_epoch(), plain.pairs_per_epoch());
  PairBatch x, y;
  ASSERT_TRUE(plain.make_batch(5, 64, &x).is_ok());
  ASSERT_TRUE(mixed.make_batch(5, 64, &y).is_ok());
  EXPECT_EQ(x.start, y.start);
  EXPECT_EQ(x.goal, y.goal);
  for (const PairInfo& info : y.info) EXPECT_EQ(info.spec.dataset, 0);
}

// Without num_points, a mixture's epoch is every dataset's candidates together.
TEST(MixtureTest, EpochCoversEveryDatasetsCandidates) {
  const PairSampler s = value_or_throw(PairSampler::create(three_way(), mix_options()));
  int64_t sum = 0;
  for (int d = 0; d < 3; ++d) {
    const PairSampler alone = value_or_throw(PairSampler::create({three_way()[size_t(d)]}, mix_options()));
    EXPECT_EQ(s.num_candidates(d), alone.num_candidates());
    sum += alone.num_candidates();
  }
  EXPECT_EQ(s.num_candidates(), sum);
  EXPECT_EQ(s.pairs_per_epoch(), sum);
}

TEST(MixtureTest, BadMixturesNameTheEntry) {
  const SamplerOptions o = mix_options();
  auto r = PairSampler::create(std::vector<SamplerSource>{}, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "datasets");
  for (double w : {0.0, -1.0, std::nan("")}) {
    r = PairSampler::create(three_way(3, w, 1), o);
    ASSERT_FALSE(r.is_ok()) << "weight " << w;
    EXPECT_EQ(r.status().where().field, "datasets/1/weight");
    EXPECT_EQ(r.status().where().path, mix_dataset('b').root());
  }
  // C's own interval is impossible: min above max
  auto sources = three_way();
  sources[2].interval = IntervalRange{IntervalUnit::kFrames, 5, 2};
  r = PairSampler::create(sources, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "datasets/2/interval");
  // B's interval longer than its episodes: no candidate in B (A and C have some)
  sources = three_way();
  sources[1].interval = IntervalRange{IntervalUnit::kFrames, 40, 50};
  r = PairSampler::create(sources, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "datasets/1/interval");
  EXPECT_EQ(r.status().where().path, mix_dataset('b').root());
  EXPECT_NE(r.status().message().find("no start frame"), std::string::npos);
  // more points than B stores; every stored point with counts that differ
  SamplerOptions many = o;
  many.num_points = 200;
  r = PairSampler::create(three_way(), many);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "num_points");
  EXPECT_EQ(r.status().where().path, mix_dataset('b').root());
  SamplerOptions all = o;
  all.num_points = 0;
  r = PairSampler::create(three_way(), all);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "num_points");
  EXPECT_NE(r.status().message().find("one stored count"), std::string::npos);
  // A and C store 256 points each: every stored point works for them
  EXPECT_EQ(value_or_throw(PairSampler::create({three_way()[0], three_way()[2]}, all)).num_points(), 256);
}

}  // namespace
}  // namespace gala::pairs
