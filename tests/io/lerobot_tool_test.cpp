// `gala-convert lerobot` as a program: v2.1 and v3.0 datasets in one batch with camera
// frames, `gala-check --strict` clean; --part 0/2 + 1/2 + merge give the one-job
// dataset; a second run resumes; damaged datasets (no info.json, a truncated Parquet
// file) fail their inputs with the file named while the batch goes on.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "../embodiment/arm_hand_model.h"
#include "lerobot_fixture.h"
#include "shard/manifest.h"
#include "shard/reader.h"
#include "temp_dir.h"
#include "tool_run.h"

namespace gala {
namespace {

namespace fs = std::filesystem;
namespace ts = gala::test_support;
using ::testing::HasSubstr;

double value(int64_t e, int f, int i) { return 0.1 * double(e) + 0.06 * f + 0.04 * i; }

ts::LrSpec spec(const std::string& version, std::vector<ts::LrEpisode> episodes) {
  ts::LrSpec s;
  s.version = version;
  s.state_names = s.action_names = {"a1", "a2", "a3", "f1", "f2"};
  s.state = value;
  s.action = value;
  s.episodes = std::move(episodes);
  s.video = true;
  return s;
}

struct Datasets {
  fs::path dir, spec, v21, v30;
};

Datasets write_datasets(const std::string& tag) {
  Datasets s;
  s.dir = ts::scratch_dir("lerobot_tool_" + tag);
  s.spec = ts::write_arm_hand(s.dir / "spec", "    wrist_pose: {from: kinematics}\n");
  s.v21 = ts::write_lerobot(s.dir / "data" / "a_v21", spec("v2.1", {{0, 6, "pick", 0}, {1, 7, "place", 1}}));
  s.v30 = ts::write_lerobot(s.dir / "data" / "b_v30",
                            spec("v3.0", {{0, 5, "open", 0}, {1, 8, "close", 1}, {2, 6, "open", 0}}));
  return s;
}

std::string convert(const Datasets& s, const std::string& out, const std::string& extra, bool quiet = true) {
  return std::string("gala-convert lerobot ") + (quiet ? "-q " : "") + "--num-points 1024 --images --group-size 2 -e " + s.spec.string() + " -o " + out +
         " " + extra;
}

/// id → fingerprint of a converted dataset's manifest.
std::map<std::string, uint64_t> fingerprints(const fs::path& out) {
  const auto m = value_or_throw(shard::Manifest::load((out / "manifest.json").string()));
  std::map<std::string, uint64_t> ids;
  for (const auto& e : m.episodes) ids[e.id] = e.fingerprint;
  return ids;
}

TEST(LeRobotToolTest, ConvertsBothVersionsWithImagesAndPassesStrictCheck) {
  const Datasets s = write_datasets("both");
  const fs::path out = s.dir / "out";
  const auto run = ts::run_tool(convert(s, out.string(), s.v21.string() + " " + s.v30.string()));
  ASSERT_EQ(run.code, 0) << run.out;
  const auto check = ts::run_tool("gala-check --strict -q " + out.string());
  EXPECT_EQ(check.code, 0) << check.out;
  const auto ids = fingerprints(out);
  EXPECT_EQ(ids.size(), 5u);
  EXPECT_TRUE(ids.count("a_v21_episode_000001"));
  EXPECT_TRUE(ids.count("b_v30_episode_000002"));
  auto ds = value_or_throw(shard::Dataset::open(out.string()));
  auto ep = value_or_throw(ds.episode(ds.find("b_v30_episode_000001")));
  EXPECT_EQ(ep.header().at("language"), "close");
  EXPECT_EQ(ep.num_frames(), 8);
  EXPECT_EQ(ep.header().at("source_path"), (s.v30 / "data" / "chunk-000" / "file-000.parquet").string());
}

TEST(LeRobotToolTest, PartsMergeToTheOneJobDatasetAndASecondRunResumes) {
  const Datasets s = write_datasets("parts");
  const std::string inputs = (s.dir / "data").string() + "/*";  // a glob of dataset folders
  const fs::path one = s.dir / "one", parts = s.dir / "parts";
  ASSERT_EQ(ts::run_tool(convert(s, one.string(), "'" + inputs + "'")).code, 0);
  for (const char* part : {"0/2", "1/2"}) {
    const auto r = ts::run_tool(convert(s, parts.string(), "--part " + std::string(part) + " '" + inputs + "'"));
    ASSERT_EQ(r.code, 0) << r.out;
  }
  const auto merge = ts::run_tool("gala-convert merge " + parts.string());
  ASSERT_EQ(merge.code, 0) << merge.out;
  EXPECT_EQ(fingerprints(parts), fingerprints(one));
  // run again: every group is done
  const auto again = ts::run_tool(convert(s, one.string(), "'" + inputs + "'", false));
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_THAT(again.out, HasSubstr("5 inputs, 0 converted, 5 already done"));
}

TEST(LeRobotToolTest, DamagedDatasetsFailTheirInputsAndTheBatchGoesOn) {
  const Datasets s = write_datasets("damaged");
  fs::create_directories(s.dir / "data" / "c_empty" / "meta");  // no info.json
  const fs::path f1 = s.v21 / "data" / "chunk-000" / "episode_000001.parquet";
  fs::resize_file(f1, fs::file_size(f1) - 20);  // the footer's end is gone
  const fs::path out = s.dir / "out";
  const auto run = ts::run_tool(convert(s, out.string(), "'" + (s.dir / "data").string() + "/*'", false));
  EXPECT_EQ(run.code, 1) << run.out;
  EXPECT_THAT(run.out, HasSubstr("not a LeRobot dataset: meta/info.json not found, " +
                                 (s.dir / "data" / "c_empty" / "meta" / "info.json").string()));
  EXPECT_THAT(run.out, HasSubstr("cannot read Parquet: "));
  EXPECT_THAT(run.out, HasSubstr(f1.string() + ", episode a_v21_episode_000001"));
  const auto ids = fingerprints(out);
  EXPECT_EQ(ids.size(), 4u);  // the other four episodes
  EXPECT_FALSE(ids.count("a_v21_episode_000001"));
  const auto check = ts::run_tool("gala-check --strict -q " + out.string());
  EXPECT_EQ(check.code, 0) << check.out;
}

TEST(LeRobotToolTest, UsageErrors) {
  const Datasets s = write_datasets("usage");
  const auto r = ts::run_tool("gala-convert lerobot -o " + (s.dir / "o").string() + " " + s.v21.string() + " -e " +
                              s.spec.string() + " --episodes 7");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("gala-convert: error: no dataset has episode 7"));
  const auto bad = ts::run_tool("gala-convert lerobot -o " + (s.dir / "o").string() + " " + s.v21.string() + " -e " +
                                s.spec.string() + " --episodes x");
  EXPECT_EQ(bad.code, 2) << bad.out;
}

}  // namespace
}  // namespace gala
