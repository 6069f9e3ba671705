// Pair-set files: round trip, and a distinct data_loss per damaged field.
#include "pairs/pair_file.h"

#include <gtest/gtest.h>

#include "core/file.h"
#include "test_data.h"

namespace gala::pairs {
namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("gala_pairfile_" + std::to_string(::getpid()) + name)).string();
}

TEST(PairFileTest, RoundTripKeepsEverything) {
  const PairSampler s = value_or_throw(PairSampler::create(testing::example_dataset(), {.num_points = 32}));
  const PairSet set = value_or_throw(sample_pair_set(s, 10, 6));
  const std::string path = temp_path("a.gpairs");
  ASSERT_TRUE(write_pair_file(path, set).is_ok());
  const PairSet back = value_or_throw(read_pair_file(path));
  EXPECT_EQ(back.episode_ids, set.episode_ids);
  EXPECT_EQ(back.description, set.description);
  EXPECT_EQ(back.pairs.size, 6);
  EXPECT_EQ(back.pairs.num_points, 32);
  EXPECT_EQ(back.pairs.start, set.pairs.start);
  EXPECT_EQ(back.pairs.goal, set.pairs.goal);
  for (int i = 0; i < 6; ++i) {
    const auto &a = set.pairs.info[size_t(i)], &b = back.pairs.info[size_t(i)];
    EXPECT_EQ(a.spec.episode, b.spec.episode);
    EXPECT_EQ(a.spec.start_frame, b.spec.start_frame);
    EXPECT_EQ(a.spec.goal_frame, b.spec.goal_frame);
    EXPECT_EQ(a.valid[1], b.valid[1]);
    EXPECT_EQ(a.duplicated[0], b.duplicated[0]);
    EXPECT_EQ(a.language_hash, b.language_hash);
    EXPECT_EQ(a.total(1).matrix(), b.total(1).matrix());
  }
  std::filesystem::remove(path);
}

TEST(PairFileTest, DamageIsReportedWithTheField) {
  const PairSampler s = value_or_throw(PairSampler::create(testing::example_dataset(), {.num_points = 16}));
  const std::string path = temp_path("b.gpairs");
  ASSERT_TRUE(write_pair_file(path, value_or_throw(sample_pair_set(s, 0, 3))).is_ok());
  const std::string good = *read_file(path);
  const auto damaged = [&](size_t at) {
    std::string b = good;
    b[at] ^= 0x10;
    EXPECT_TRUE(write_file_atomic(path, b).is_ok());
    auto r = read_pair_file(path);
    EXPECT_FALSE(r.is_ok());
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
    return r.status().where().field;
  };
  EXPECT_EQ(damaged(0), "header.magic");
  EXPECT_EQ(damaged(20), "header.checksum");
  EXPECT_EQ(damaged(good.size() - 5), "payload_checksum");
  ASSERT_TRUE(write_file_atomic(path, good.substr(0, good.size() - 64)).is_ok());
  EXPECT_EQ(read_pair_file(path).status().where().field, "header.num_pairs");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace gala::pairs
