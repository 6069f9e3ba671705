// Retrieval metrics against a ranking worked out by hand.
#include "eval/retrieval.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace gala::eval {
namespace {

// A: a1 grasp (1,0), a2 release (0,1); B: b1 grasp (1,0), b2 release (0,1), b3 grasp (0.6,0.8).
// A→B: a1 ranks b1,b3,b2 (R@1 1, P@3 2/3, AP 1); a2 ranks b2,b3,b1 (1, 1/3, 1)
//      → macro over classes R@1 1, P 1/2, mAP 1.
// B→A: b1 ranks a1,a2 (1, 1/2, 1); b2 ranks a2,a1 (1, 1/2, 1); b3 ranks a2,a1 (0, 1/2, 1/2)
//      → grasp (0.5, 0.5, 0.75), release (1, 0.5, 1) → R@1 0.75, P 0.5, mAP 0.875.
std::vector<RetrievalItem> worked_example() {
  return {{"A", "grasp", {1, 0}},   {"A", "release", {0, 1}},  {"B", "grasp", {1, 0}},
          {"B", "release", {0, 1}}, {"B", "grasp", {0.6f, 0.8f}}};
}

TEST(RetrievalTest, MatchesTheWorkedExample) {
  auto r = cross_embodiment_retrieval(worked_example());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(r->pairs.size(), 2u);
  const auto& ab = r->pairs[0];
  EXPECT_EQ(ab.query_embodiment, "A");
  EXPECT_DOUBLE_EQ(ab.recall_at_1, 1.0);
  EXPECT_NEAR(ab.precision_at_k, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(ab.mean_ap, 1.0);
  const auto& ba = r->pairs[1];
  EXPECT_DOUBLE_EQ(ba.recall_at_1, 0.75);
  EXPECT_NEAR(ba.precision_at_k, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(ba.mean_ap, 0.875);
  EXPECT_DOUBLE_EQ(r->recall_at_1, 0.875);
  EXPECT_NEAR(r->precision_at_k, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(r->mean_ap, 0.9375);
  EXPECT_NE(r->to_text().find("87.50"), std::string::npos) << r->to_text();
}

TEST(RetrievalTest, CosineIgnoresFeatureScale) {
  auto items = worked_example();
  for (auto& it : items)
    for (auto& v : it.feature) v *= 7.5f;
  auto r = cross_embodiment_retrieval(items);
  ASSERT_TRUE(r.is_ok());
  EXPECT_DOUBLE_EQ(r->mean_ap, 0.9375);
}

TEST(RetrievalTest, NeverRetrievesWithinTheSameEmbodiment) {
  // within A the duplicate of a1 would be a perfect match; across embodiments it is not there
  auto items = worked_example();
  items.push_back({"A", "grasp", {1, 0}});
  items.push_back({"C", "release", {1, 0}});  // a misleading gallery
  auto r = cross_embodiment_retrieval(items);
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->pairs.size(), 6u);
  for (const auto& p : r->pairs) EXPECT_NE(p.query_embodiment, p.gallery_embodiment);
  // A→C: only the release query has a positive in C, and it ranks first (the only item)
  const auto it = std::find_if(r->pairs.begin(), r->pairs.end(),
                               [](const PairMetrics& p) { return p.query_embodiment == "A" && p.gallery_embodiment == "C"; });
  ASSERT_NE(it, r->pairs.end());
  EXPECT_EQ(it->queries, 1);
  EXPECT_EQ(it->skipped, 2);
  EXPECT_DOUBLE_EQ(it->recall_at_1, 1.0);
}

TEST(RetrievalTest, AveragePrecision) {
  EXPECT_DOUBLE_EQ(average_precision({0, 1, 0, 1}), 0.5);
  EXPECT_DOUBLE_EQ(average_precision({1, 1, 0}), 1.0);
  EXPECT_DOUBLE_EQ(average_precision({0, 0}), 0.0);
}

TEST(RetrievalTest, BadInputNamesTheItem) {
  auto items = worked_example();
  items[3].feature = {0, 0};
  auto r = cross_embodiment_retrieval(items);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("item 3 (B, release)"), std::string::npos) << r.status().message();
  items = worked_example();
  items[1].feature = {1, 2, 3};
  EXPECT_FALSE(cross_embodiment_retrieval(items).is_ok());
  EXPECT_FALSE(cross_embodiment_retrieval({{"A", "grasp", {1}}, {"A", "hold", {1}}}).is_ok());
}

TEST(RetrievalTest, LoadsJsonLines) {
  const auto path = std::filesystem::temp_directory_path() / ("gala_ret_" + std::to_string(::getpid()) + ".jsonl");
  std::ofstream(path) << "{\"embodiment\": \"A\", \"label\": \"grasp\", \"feature\": [1, 0]}\n\n"
                      << "{\"embodiment\": \"B\", \"label\": \"grasp\", \"feature\": [0.5, 0.5]}\n"
                      << "{\"embodiment\": \"B\", \"feature\": [1]}\n";
  auto items = load_retrieval_items(path.string());
  ASSERT_FALSE(items.is_ok());
  EXPECT_NE(items.status().message().find("line 4"), std::string::npos) << items.status().message();
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace gala::eval
