// Manifest JSON round trip, schema messages and merging of part manifests.
#include "shard/manifest.h"

#include <gtest/gtest.h>

#include "shard/synthetic.h"

namespace gala::shard {
namespace {

Manifest sample_manifest(const std::string& prefix, const std::vector<std::string>& ids) {
  Manifest m;
  m.tool_version = "0.1.0";
  m.created_by = "test";
  m.config_hash = "00112233445566ff";
  m.shards.push_back({prefix + "-00000.gshard", 1000, 0xfeed, uint32_t(ids.size()), 30 * ids.size()});
  uint32_t k = 0;
  for (const auto& id : ids) {
    m.episodes.push_back({id, "synthetic_droid", "synthetic_gripper", 0, k++, 30, 0xabc});
    EXPECT_TRUE(m.statistics.add_episode(synthetic_gripper_episode(id)).is_ok());
  }
  return m;
}

TEST(ManifestTest, JsonRoundTrip) {
  const Manifest m = sample_manifest("shard", {"a", "b"});
  const auto j = m.to_json();
  EXPECT_EQ(j["counts"]["episodes"], 2);
  EXPECT_EQ(j["counts"]["by_embodiment"]["synthetic_gripper"]["frames"], 60);
  auto back = Manifest::from_json(j, "manifest.json");
  ASSERT_TRUE(back.is_ok()) << back.status().to_string();
  EXPECT_EQ(back->to_json().dump(), j.dump());
}

TEST(ManifestTest, SchemaViolationNamesTheKey) {
  auto j = sample_manifest("shard", {"a"}).to_json();
  j["shards"][0]["xxh64"] = "not-hex";
  auto r = Manifest::from_json(j, "/data/manifest.json");
  ASSERT_FALSE(r.is_ok());
  const std::string msg = r.status().to_string();
  EXPECT_NE(msg.find("/shards/0/xxh64"), std::string::npos) << msg;
  EXPECT_NE(msg.find("/data/manifest.json"), std::string::npos) << msg;
  j = sample_manifest("shard", {"a"}).to_json();
  j.erase("episodes");
  r = Manifest::from_json(j, "m.json");
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("episodes"), std::string::npos) << r.status().message();
}

TEST(ManifestTest, MergeConcatenatesAndRebasesShards) {
  auto m = merge_manifests({sample_manifest("part-0", {"a", "b"}), sample_manifest("part-1", {"c"})});
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  ASSERT_EQ(m->shards.size(), 2u);
  ASSERT_EQ(m->episodes.size(), 3u);
  EXPECT_EQ(m->episodes[2].id, "c");
  EXPECT_EQ(m->episodes[2].shard, 1u);
  EXPECT_EQ(m->statistics.by_embodiment().at("synthetic_gripper").episodes, 3u);
  // the merged statistics equal the one-pass statistics exactly
  EXPECT_EQ(m->statistics.to_json().dump(), sample_manifest("x", {"a", "b", "c"}).statistics.to_json().dump());
}

TEST(ManifestTest, MergeRejectsDuplicatesAndMixedConfigs) {
  auto dup = merge_manifests({sample_manifest("p0", {"a"}), sample_manifest("p1", {"a"})});
  ASSERT_FALSE(dup.is_ok());
  EXPECT_EQ(dup.status().where().episode, "a");
  Manifest other = sample_manifest("p1", {"b"});
  other.config_hash = "ffffffffffffffff";
  auto mixed = merge_manifests({sample_manifest("p0", {"a"}), other});
  ASSERT_FALSE(mixed.is_ok());
  EXPECT_NE(mixed.status().message().find("different configs"), std::string::npos);
}

}  // namespace
}  // namespace gala::shard
