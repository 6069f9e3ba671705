// Pair sampler against independent calculations: normalisation vs the geometry module,
// Chamfer scaling under augmentation, reversal, duplication, intervals, determinism.
#include "pairs/sampler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "geometry/chamfer.h"
#include "pairs/loader.h"
#include "test_data.h"

namespace gala::pairs {
namespace {

using testing::example_dataset;

PairSampler make(SamplerOptions o) { return value_or_throw(PairSampler::create(example_dataset(), o)); }

geometry::Points3f cloud(const float* p, int n) { return geometry::PointsMap(p, n, 3); }

int64_t find_episode(const PairSampler& s, const std::string& prefix) {
  for (int64_t e = 0; e < s.num_episodes(); ++e)
    if (s.episode_id(e).rfind(prefix, 0) == 0) return e;
  return -1;
}

TEST(PermuteIndexTest, IsABijection) {
  for (uint64_t n : {1u, 2u, 7u, 64u, 1000u}) {
    std::set<uint64_t> seen;
    for (uint64_t i = 0; i < n; ++i) seen.insert(permute_index(i, n, 42));
    EXPECT_EQ(seen.size(), n);
    EXPECT_LT(*seen.rbegin(), n);
  }
}

TEST(SamplerTest, NormalisationMatchesGeometryModuleAndMapsStoredPoints) {
  SamplerOptions o;
  o.augment = false;
  const PairSampler s = make(o);
  PairBatch b;
  b.resize(1, s.num_points());
  const int64_t e = find_episode(s, "hand");
  ASSERT_GE(e, 0);
  const auto ep_ptr = value_or_throw(s.episode(e));
  const auto& ep = *ep_ptr;
  ASSERT_TRUE(s.fill_spec({.episode = e, .start_frame = 0, .goal_frame = 5}, false, 0, 0, &b, 0).is_ok());
  for (int side = 0; side < 2; ++side) {
    ASSERT_TRUE(b.info[0].valid[side]);
    const auto n = value_or_throw(geometry::pair_normalization(cloud(ep.points(0, side_at(side)).data(), 256), {},
                                                               cloud(ep.points(5, side_at(side)).data(), 256), {}));
    EXPECT_NEAR(b.info[0].normalization[side].scale, n.scale, 1e-9 * n.scale);
    EXPECT_LT((b.info[0].normalization[side].translation - n.translation).norm(), 1e-9);
    // every emitted point is N(stored point)
    for (int i = 0; i < 256; i += 17) {
      const Eigen::Vector3d p(ep.points(5, side_at(side))[3 * i], ep.points(5, side_at(side))[3 * i + 1],
                              ep.points(5, side_at(side))[3 * i + 2]);
      const Eigen::Vector3d q = n.apply(p);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(b.goal_at(0, side_at(side))[3 * i + k], q[k], 1e-5);
    }
  }
}

TEST(SamplerTest, AugmentationScalesTheStartGoalChamferByASquaredOnly) {
  SamplerOptions o;
  o.augment_ranges.scale_min = 0.5;
  o.augment_ranges.scale_max = 2.0;
  o.augment_ranges.translation_max = Eigen::Vector3d::Constant(0.5);
  const PairSampler s = make(o);
  PairBatch plain, aug;
  plain.resize(1, s.num_points());
  aug.resize(1, s.num_points());
  int checked = 0;
  for (int64_t i = 0; i < 12; ++i) {
    const PairSpec spec = s.draw(0, i);
    ASSERT_TRUE(s.fill_spec(spec, false, i, 0, &plain, 0).is_ok());
    ASSERT_TRUE(s.fill_spec(spec, true, i, 0, &aug, 0).is_ok());
    const auto ep_ptr = value_or_throw(s.episode(spec.episode));
    const auto& ep = *ep_ptr;
    for (int side = 0; side < 2; ++side) {
      if (!aug.info[0].valid[side] || aug.info[0].duplicated[side]) continue;
      const double a = aug.info[0].augmentation[side].scale;
      const double r = aug.info[0].normalization[side].scale;
      EXPECT_NE(a, 1.0);
      const auto cd = [&](const PairBatch& b) {
        return value_or_throw(geometry::chamfer_distance(cloud(b.start_at(0, side_at(side)), 256), {},
                                                         cloud(b.goal_at(0, side_at(side)), 256), {}))
            .total();
      };
      const double raw =
          value_or_throw(geometry::chamfer_distance(cloud(ep.points(spec.start_frame, side_at(side)).data(), 256), {},
                                                    cloud(ep.points(spec.goal_frame, side_at(side)).data(), 256), {}))
              .total();
      if (raw < 1e-12) continue;  // the gripper stays closed at the end: no motion
      ++checked;
      EXPECT_NEAR(cd(plain), r * r * raw, 1e-4 * r * r * raw);
      EXPECT_NEAR(cd(aug), a * a * cd(plain), 1e-4 * a * a * cd(plain));
      // and the applied transform is recorded: undoing A ∘ N gives the stored points back
      const geometry::Sim3 inv = aug.info[0].total(side_at(side)).inverse();
      const Eigen::Vector3d back = inv.apply(Eigen::Vector3d(
          aug.start_at(0, side_at(side))[0], aug.start_at(0, side_at(side))[1], aug.start_at(0, side_at(side))[2]));
      const float* stored = ep.points(spec.start_frame, side_at(side)).data();
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[k], stored[k], 1e-5);
    }
  }
  EXPECT_GE(checked, 6);
}

TEST(SamplerTest, ReversalSwapsEnds) {
  const PairSampler s = make({});
  PairBatch fwd, rev;
  fwd.resize(1, s.num_points());
  rev.resize(1, s.num_points());
  PairSpec spec = s.draw(3, 7);
  spec.reversed = false;
  ASSERT_TRUE(s.fill_spec(spec, true, 7, 3, &fwd, 0).is_ok());
  spec.reversed = true;
  ASSERT_TRUE(s.fill_spec(spec, true, 7, 3, &rev, 0).is_ok());
  EXPECT_EQ(std::vector<float>(fwd.start), std::vector<float>(rev.goal));
  EXPECT_EQ(std::vector<float>(fwd.goal), std::vector<float>(rev.start));
  EXPECT_TRUE(rev.info[0].spec.reversed);
}

TEST(SamplerTest, ReverseProbabilityReversesAboutThatShare) {
  SamplerOptions o;
  o.reverse_probability = 0.5;
  const PairSampler s = make(o);
  int reversed = 0;
  for (int64_t i = 0; i < s.pairs_per_epoch(); ++i) reversed += s.draw(0, i).reversed;
  EXPECT_GT(reversed, s.pairs_per_epoch() / 4);
  EXPECT_LT(reversed, 3 * s.pairs_per_epoch() / 4);
}

TEST(SamplerTest, SingleArmGripperIsDuplicatedIntoBothBranches) {
  const PairSampler s = make({});
  const int64_t e = find_episode(s, "gripper");
  PairBatch b;
  b.resize(1, s.num_points());
  ASSERT_TRUE(s.fill_spec({.episode = e, .start_frame = 2, .goal_frame = 9}, true, 0, 0, &b, 0).is_ok());
  EXPECT_EQ(b.info[0].valid[0], 1);
  EXPECT_EQ(b.info[0].valid[1], 1);
  EXPECT_EQ(b.info[0].duplicated[0], 1);  // the gripper is the right side
  EXPECT_EQ(b.info[0].duplicated[1], 0);
  EXPECT_EQ(std::vector<float>(b.start_at(0, Side::kLeft), b.start_at(0, Side::kRight)),
            std::vector<float>(b.start_at(0, Side::kRight), b.start_at(0, Side::kRight) + 256 * 3));

  SamplerOptions off;
  off.duplicate_single_arm = false;
  const PairSampler s2 = make(off);
  ASSERT_TRUE(s2.fill_spec({.episode = e, .start_frame = 2, .goal_frame = 9}, true, 0, 0, &b, 0).is_ok());
  EXPECT_EQ(b.info[0].valid[0], 0);
  EXPECT_EQ(b.info[0].duplicated[0], 0);
  EXPECT_EQ(b.start_at(0, Side::kLeft)[0], 0.0f);
}

TEST(SamplerTest, MissingHandIsMaskedAndZero) {
  const PairSampler s = make({});
  const int64_t e = find_episode(s, "hand");
  const auto ep_ptr = value_or_throw(s.episode(e));
  const auto& ep = *ep_ptr;
  int f = 0;
  while (ep.valid(f, Side::kLeft)) ++f;  // the left hand goes missing for the middle third
  PairBatch b;
  b.resize(1, s.num_points());
  ASSERT_TRUE(s.fill_spec({.episode = e, .start_frame = f, .goal_frame = f + 1}, true, 0, 0, &b, 0).is_ok());
  EXPECT_EQ(b.info[0].valid[0], 0);
  EXPECT_EQ(b.info[0].valid[1], 1);
  for (int i = 0; i < 256 * 3; ++i) ASSERT_EQ(b.start_at(0, Side::kLeft)[i], 0.0f);
}

TEST(SamplerTest, GoalsStayInTheIntervalInFramesAndSeconds) {
  SamplerOptions o;
  o.interval = {IntervalUnit::kFrames, 2, 4};
  const PairSampler s = make(o);
  for (int64_t i = 0; i < s.pairs_per_epoch(); ++i) {
    const PairSpec p = s.draw(1, i);
    EXPECT_GE(p.goal_frame - p.start_frame, 2);
    EXPECT_LE(p.goal_frame - p.start_frame, 4);
  }
  o.interval = {IntervalUnit::kSeconds, 0.1, 0.3};  // 15 Hz: 2 to 4 frames
  const PairSampler t = make(o);
  for (int64_t i = 0; i < t.pairs_per_epoch(); ++i) {
    const PairSpec p = t.draw(1, i);
    const auto ep = value_or_throw(t.episode(p.episode));
    const auto ts = ep->timestamps_s();
    const double dt = ts[size_t(p.goal_frame)] - ts[size_t(p.start_frame)];
    EXPECT_GE(dt, 0.1 - 1e-9);
    EXPECT_LE(dt, 0.3 + 1e-9);
  }
}

TEST(SamplerTest, EpochVisitsEveryCandidateOnce) {
  const PairSampler s = make({});
  std::set<std::pair<int64_t, int>> starts;
  for (int64_t i = 0; i < s.pairs_per_epoch(); ++i) {
    const PairSpec p = s.draw(5, i);
    starts.insert({p.episode, p.start_frame});
  }
  EXPECT_EQ(int64_t(starts.size()), s.num_candidates());
}

TEST(SamplerTest, SubsetKeepsPointCorrespondence) {
  SamplerOptions o;
  o.num_points = 64;
  o.augment = false;
  const PairSampler s = make(o);
  EXPECT_EQ(s.num_points(), 64);
  PairBatch b;
  b.resize(1, 64);
  const int64_t e = find_episode(s, "hand");
  ASSERT_TRUE(s.fill_spec({.episode = e, .start_frame = 0, .goal_frame = 0 + 1}, false, 0, 0, &b, 0).is_ok());
  // each emitted start point is the normalised image of some stored point
  const auto ep_ptr = value_or_throw(s.episode(e));
  const auto& ep = *ep_ptr;
  const auto inv = b.info[0].total(Side::kRight).inverse();
  const Eigen::Vector3d p = inv.apply(
      Eigen::Vector3d(b.start_at(0, Side::kRight)[0], b.start_at(0, Side::kRight)[1], b.start_at(0, Side::kRight)[2]));
  double best = 1e9;
  int best_i = -1;
  for (int i = 0; i < 256; ++i) {
    const auto q = ep.points(0, Side::kRight).subspan(size_t(i) * 3, 3);
    const double d = (p - Eigen::Vector3d(q[0], q[1], q[2])).norm();
    if (d < best) best = d, best_i = i;
  }
  EXPECT_LT(best, 1e-5);
  // the goal's first point is the same stored index at the goal frame
  const auto inv_g = b.info[0].total(Side::kRight).inverse();
  const Eigen::Vector3d g = inv_g.apply(
      Eigen::Vector3d(b.goal_at(0, Side::kRight)[0], b.goal_at(0, Side::kRight)[1], b.goal_at(0, Side::kRight)[2]));
  const auto q = ep.points(1, Side::kRight).subspan(size_t(best_i) * 3, 3);
  EXPECT_LT((g - Eigen::Vector3d(q[0], q[1], q[2])).norm(), 1e-5);
}

TEST(SamplerTest, DeterministicAndLoaderThreadIndependent) {
  const PairSampler s = make({});
  PairBatch a, b;
  ASSERT_TRUE(s.make_batch(40, 8, &a).is_ok());
  ASSERT_TRUE(s.make_batch(40, 8, &b).is_ok());
  EXPECT_EQ(a.start, b.start);
  EXPECT_EQ(a.goal, b.goal);
  for (int threads : {1, 3}) {
    PairLoader loader(s, {.batch_size = 8, .first_batch = 3, .threads = threads, .capacity = 2});
    for (int k = 0; k < 4; ++k) {
      auto r = loader.next();
      ASSERT_TRUE(r.is_ok());
      PairBatch want;
      ASSERT_TRUE(s.make_batch((3 + k) * 8, 8, &want).is_ok());
      EXPECT_EQ(r->start, want.start) << threads << " threads, batch " << k;
      EXPECT_EQ(r->goal, want.goal);
    }
  }
  // one rank of three: batches 1, 4, 7, ... in order, whatever the thread count
  for (int threads : {1, 2}) {
    PairLoader loader(s, {.batch_size = 8, .first_batch = 1, .batch_stride = 3, .threads = threads, .capacity = 2});
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(loader.next_index(), 1 + 3 * k);
      auto r = loader.next();
      ASSERT_TRUE(r.is_ok());
      PairBatch want;
      ASSERT_TRUE(s.make_batch((1 + 3 * k) * 8, 8, &want).is_ok());
      EXPECT_EQ(r->start, want.start) << threads << " threads, batch " << k;
      EXPECT_EQ(r->info[0].spec.start_frame, want.info[0].spec.start_frame);
    }
  }
  // another seed gives other pairs
  SamplerOptions o;
  o.seed = 2;
  PairBatch c;
  ASSERT_TRUE(make(o).make_batch(40, 8, &c).is_ok());
  EXPECT_NE(a.start, c.start);
}

TEST(SamplerTest, BadOptionsNameTheKey) {
  SamplerOptions o;
  o.num_points = 5000;
  auto r = PairSampler::create(example_dataset(), o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "num_points");
  o = {};
  o.interval = {IntervalUnit::kFrames, 100, 200};
  r = PairSampler::create(example_dataset(), o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "interval");
  EXPECT_NE(r.status().message().find("no start frame"), std::string::npos);
}


// The episode cache bounds memory, not results: a cache that holds one episode at a time
// gives the same batches as one that holds every episode, and never holds more than its
// budget plus the episode in use.
TEST(SamplerTest, EpisodeCacheBoundsMemoryWithoutChangingPairs) {
  SamplerOptions all;
  all.num_points = 64;
  all.episode_cache_bytes = 0;  // unbounded
  SamplerOptions one = all;
  one.episode_cache_bytes = 1;  // below one episode: only the episode in use stays
  const PairSampler a = make(all), b = make(one);
  ASSERT_GT(a.num_episodes(), 2);
  const int64_t pairs = 3 * a.pairs_per_epoch() / 2;
  PairBatch x, y;
  for (int64_t first = 0; first < pairs; first += 16) {
    ASSERT_TRUE(a.make_batch(first, 16, &x).is_ok());
    ASSERT_TRUE(b.make_batch(first, 16, &y).is_ok());
    ASSERT_EQ(x.start, y.start) << "pairs from " << first;
    ASSERT_EQ(x.goal, y.goal) << "pairs from " << first;
  }
  const auto sa = a.cache_stats(), sb = b.cache_stats();
  EXPECT_EQ(sa.misses, a.num_episodes());  // each episode opened once
  EXPECT_EQ(sa.evictions, 0);
  EXPECT_GT(sb.misses, b.num_episodes());  // reopened after eviction
  EXPECT_EQ(sb.evictions, sb.misses - 1);  // one episode held at a time
  size_t largest = 0;
  for (int64_t e = 0; e < a.num_episodes(); ++e)
    largest = std::max(largest, value_or_throw(a.episode(e))->memory_bytes());
  EXPECT_LE(sb.peak_bytes, largest);
}

// Setting up reads headers, validity and timestamps only: they agree with the full
// episode, and a damaged point block is found when a pair reads it, with the reader's
// context (shard, episode), not before.
TEST(SamplerTest, SetUpReadsSummariesAndDamagedCloudsSurfaceWhenRead) {
  const shard::EpisodeSummary summary = value_or_throw(example_dataset().episode_summary(0));
  const shard::EpisodeView full = value_or_throw(example_dataset().episode(0));
  EXPECT_EQ(summary.info->id, full.id());
  ASSERT_EQ(int(summary.timestamps_s.size()), full.num_frames());
  for (int f = 0; f < full.num_frames(); ++f) {
    EXPECT_EQ(summary.timestamps_s[size_t(f)], full.timestamps_s()[size_t(f)]);
    for (const Side side : kSides) EXPECT_EQ(summary.is_valid(f, side), full.valid(f, side)) << f;
  }

  // a copy of the dataset with one flipped byte in episode 0's right-hand points
  namespace fs = std::filesystem;
  const fs::path dir = gala::test_support::scratch_dir("pairs_damaged");
  fs::copy(example_dataset().root(), dir, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  const int shard_index = example_dataset().location(0).first;
  const std::string shard_path =
      (dir / fs::path(example_dataset().shard(shard_index).path()).filename()).string();
  uint64_t offset = 0;
  for (const auto& a : full.arrays())
    if (a.name == "points/right") offset = a.offset + shard::kBlockHeaderSize + 100;
  ASSERT_GT(offset, 0u);
  {
    std::fstream f(shard_path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(std::streamoff(offset));
    const char c = char(f.get() ^ 0x40);
    f.seekp(std::streamoff(offset));
    f.put(c);
  }
  const shard::Dataset damaged = value_or_throw(shard::Dataset::open(dir.string()));
  SamplerOptions o;
  o.num_points = 64;
  const PairSampler s = value_or_throw(PairSampler::create(damaged, o));  // set-up does not read clouds
  PairBatch batch;
  s.prepare_batch(1, &batch);
  int start = -1;
  std::vector<int> goals;
  for (int f = 0; f < s.num_frames(0) && start < 0; ++f) {
    s.goals_of(0, f, &goals);
    if (!goals.empty()) start = f;
  }
  ASSERT_GE(start, 0);
  const Status st = s.fill_spec({.episode = 0, .start_frame = start, .goal_frame = goals[0]}, false, 0, 0, &batch, 0);
  ASSERT_FALSE(st.is_ok());
  EXPECT_EQ(st.code(), StatusCode::kDataLoss);
  EXPECT_EQ(st.where().path, shard_path) << st.to_string();
  EXPECT_EQ(st.where().episode, full.id());
  EXPECT_NE(st.to_string().find("checksum"), std::string::npos) << st.to_string();
}

}  // namespace
}  // namespace gala::pairs
