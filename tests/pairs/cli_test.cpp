// gala-pairs run as a program: exit codes (0 ok, 1 failure, 2 usage), messages, and a
// pair file that reads back with the requested pairs.
#include "tool_run.h"
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>

#include "pairs/pair_file.h"
#include "test_data.h"

namespace gala::pairs {
namespace {

using gala::test_support::ToolRun;
inline ToolRun run(const std::string& args) { return gala::test_support::run_tool(args); }

TEST(PairsCliTest, WritesAReadablePairFile) {
  const std::string ds = testing::example_dataset().root();
  const std::string out = ds + "/../eval-" + std::to_string(::getpid()) + ".gpairs";
  ToolRun r = run("gala-pairs " + ds + " " + out + " --count 10 --points 32 --min 2 --max 5 --seed 9");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("wrote 10 pairs of 32 points"), std::string::npos) << r.out;
  const PairSet set = value_or_throw(read_pair_file(out));
  EXPECT_EQ(set.pairs.size, 10);
  EXPECT_EQ(set.pairs.num_points, 32);
  EXPECT_EQ(set.description["sampler"]["seed"], 9);
  EXPECT_EQ(set.description["created_by"], "gala-pairs");
  EXPECT_EQ(set.description["dataset_manifest_hash"].get<std::string>().size(), 16u);
  for (const auto& p : set.pairs.info) {
    EXPECT_GE(p.spec.goal_frame - p.spec.start_frame, 2);
    EXPECT_LE(p.spec.goal_frame - p.spec.start_frame, 5);
  }
  // the same options give the same bytes
  const std::string again = out + ".2";
  ASSERT_EQ(run("gala-pairs " + ds + " " + again + " --count 10 --points 32 --min 2 --max 5 --seed 9").code, 0);
  EXPECT_EQ(value_or_throw(read_pair_file(again)).pairs.start, set.pairs.start);
  std::filesystem::remove(out);
  std::filesystem::remove(again);
}

TEST(PairsCliTest, ExitCodes) {
  const std::string ds = testing::example_dataset().root();
  EXPECT_EQ(run("gala-pairs " + ds).code, 2);
  EXPECT_EQ(run("gala-pairs a b --unit minutes").code, 2);
  ToolRun r = run("gala-pairs " + ds + " /tmp/none.gpairs --min 100 --max 200");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("gala-pairs: error: no start frame"), std::string::npos) << r.out;
  r = run("gala-pairs /nonexistent /tmp/none.gpairs");
  EXPECT_EQ(r.code, 1) << r.out;
}

}  // namespace
}  // namespace gala::pairs
