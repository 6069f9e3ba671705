// Runs the built tools as a user would and checks exit codes (0 ok, 1 findings or
// failure, 2 usage), messages and the files they write.
#include "tool_run.h"
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/file.h"
#include "io/camera_render.h"
#include "io/cloud_export.h"
#include "shard/reader.h"

namespace {

namespace fs = std::filesystem;

using gala::test_support::ToolRun;
inline ToolRun run(const std::string& args) { return gala::test_support::run_tool(args); }

std::string fmt_name(const std::string& codec, const std::string& dtype, bool images) {
  return "opts-" + codec + "-" + dtype + (images ? "-images" : "");
}

class ToolsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("gala_tools_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const ToolRun r = run("gala-make-example " + ds() + " --grippers 2 --hands 2 --frames 12 --images");
    ASSERT_EQ(r.code, 0) << r.out;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string ds() { return (dir_ / "ds").string(); }
  static fs::path dir_;
};
fs::path ToolsTest::dir_;

TEST_F(ToolsTest, MakeExampleWritesShardsAndManifest) {
  EXPECT_TRUE(fs::exists(dir_ / "ds" / "manifest.json"));
  EXPECT_TRUE(fs::exists(dir_ / "ds" / "shard-00000.gshard"));
  const auto j = nlohmann::json::parse(*gala::read_file(ds() + "/manifest.json"));
  EXPECT_EQ(j["counts"]["episodes"], 4);
  EXPECT_EQ(j["counts"]["frames"], 48);
  EXPECT_EQ(j["created_by"], "gala-make-example");
}

TEST_F(ToolsTest, CheckCleanDatasetExitsZero) {
  const ToolRun r = run("gala-check -q " + ds());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("checked 1 shards, 4 episodes, 48 frames"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("no findings"), std::string::npos) << r.out;
}

TEST_F(ToolsTest, EveryStorageOptionOfMakeExamplePassesGalaCheck) {
  for (const char* codec : {"none", "zstd"})
    for (const char* dtype : {"f32", "f16"})
      for (const char* images : {"", " --images --image-size 32"}) {
        const std::string out = (dir_ / fmt_name(codec, dtype, *images != 0)).string();
        const std::string opts = std::string(" --codec ") + codec + " --points-dtype " + dtype + images;
        ToolRun r = run("gala-make-example " + out + " --grippers 1 --hands 1 --frames 6" + opts);
        ASSERT_EQ(r.code, 0) << opts << "\n" << r.out;
        r = run("gala-check -q " + out);
        EXPECT_EQ(r.code, 0) << opts << "\n" << r.out;
        EXPECT_NE(r.out.find("no findings"), std::string::npos) << opts << "\n" << r.out;
        fs::remove_all(out);
      }
}

TEST_F(ToolsTest, CheckDamagedShardExitsOneAndNamesIt) {
  const std::string copy = (dir_ / "damaged").string();
  fs::remove_all(copy);
  fs::copy(ds(), copy);
  const std::string shard = copy + "/shard-00000.gshard";
  std::string bytes = *gala::read_file(shard);
  bytes[bytes.size() / 2] ^= 0x5a;
  ASSERT_TRUE(gala::write_file_atomic(shard, bytes).is_ok());
  const ToolRun r = run("gala-check -q " + copy);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("error: "), std::string::npos);
  EXPECT_NE(r.out.find(shard), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[checksum]"), std::string::npos) << r.out;
  // the JSON report says the same
  const ToolRun j = run("gala-check --json " + copy);
  EXPECT_EQ(j.code, 1);
  const auto report = nlohmann::json::parse(j.out);
  EXPECT_FALSE(report["ok"]);
  EXPECT_EQ(report["findings"][0]["shard"], shard);
}

TEST_F(ToolsTest, CheckTruncatedShardExitsOne) {
  const std::string shard = (dir_ / "cut.gshard").string();
  const std::string bytes = *gala::read_file(ds() + "/shard-00000.gshard");
  ASSERT_TRUE(gala::write_file_atomic(shard, bytes.substr(0, bytes.size() - 100)).is_ok());
  const ToolRun r = run("gala-check -q " + shard);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("truncated"), std::string::npos) << r.out;
}

TEST_F(ToolsTest, CheckUsageErrorsExitTwo) {
  ToolRun r = run("gala-check");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("gala-check: error: inputs is required"), std::string::npos) << r.out;
  r = run("gala-check --no-such-flag " + ds());
  EXPECT_EQ(r.code, 2) << r.out;
  r = run("gala-check " + (dir_ / "missing").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("no such file or folder"), std::string::npos) << r.out;
  r = run("gala-check --help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--json"), std::string::npos);
}

TEST_F(ToolsTest, InspectSummarisesDatasetAndEpisode) {
  ToolRun r = run("gala-inspect " + ds());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("synthetic_gripper"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("gripper_position"), std::string::npos) << r.out;
  r = run("gala-inspect " + ds() + " --episode hand-001 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["episode_id"], "hand-001");
  EXPECT_EQ(j["num_frames"], 12);
  EXPECT_EQ(j["valid_frames"]["right"], 12);
  EXPECT_EQ(j["valid_frames"]["left"], 8);  // missing for the middle third
  EXPECT_EQ(j["cameras"][0]["name"], "synthetic_cam");
  EXPECT_EQ(j["cameras"][0]["frames_with_images"], 12);  // rendered: every frame has one
  EXPECT_EQ(j["cameras"][0]["poses"], false);
  r = run("gala-inspect " + ds() + "/shard-00000.gshard --episode '#0'");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("episode gripper-000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("camera    synthetic_cam 96x96, images in 12/12 frames, no poses"), std::string::npos) << r.out;
}

TEST_F(ToolsTest, InspectExportsPlyAndPcdThatPclReadsBack) {
  const std::string ply = (dir_ / "f.ply").string(), pcd = (dir_ / "f.pcd").string();
  ToolRun r = run("gala-inspect " + ds() + " -e hand-000 -f 0 --export " + ply);
  ASSERT_EQ(r.code, 0) << r.out;
  auto n = gala::io::count_cloud_points(ply);
  ASSERT_TRUE(n.is_ok()) << n.status().to_string();
  EXPECT_EQ(*n, 2 * 1024);  // both hands valid at frame 0
  r = run("gala-inspect " + ds() + " -e hand-000 -f 5 --side left --export " + pcd);
  EXPECT_EQ(r.code, 1) << r.out;  // the left hand is missing at frame 5
  EXPECT_NE(r.out.find("no valid cloud"), std::string::npos) << r.out;
  r = run("gala-inspect " + ds() + " -e gripper-000 -f 5 --export " + pcd);
  ASSERT_EQ(r.code, 0) << r.out;
  n = gala::io::count_cloud_points(pcd);
  ASSERT_TRUE(n.is_ok());
  EXPECT_EQ(*n, 1024);
}

TEST_F(ToolsTest, InspectErrors) {
  ToolRun r = run("gala-inspect " + ds() + " -e nope");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("gala-inspect: error: no episode 'nope'"), std::string::npos) << r.out;
  r = run("gala-inspect " + ds() + " --export x.ply");
  EXPECT_EQ(r.code, 2) << r.out;
  r = run("gala-inspect " + ds() + " -e hand-000 -f 999 --export " + (dir_ / "x.ply").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("frame out of range"), std::string::npos) << r.out;
  r = run("gala-inspect " + ds() + " -e hand-000 --export " + (dir_ / "x.xyz").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("use .ply or .pcd"), std::string::npos) << r.out;
  r = run("gala-inspect " + (dir_ / "missing").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("no such file"), std::string::npos) << r.out;
}

TEST_F(ToolsTest, MakeExampleIsDeterministic) {
  const std::string a = (dir_ / "a").string(), b = (dir_ / "b").string();
  ASSERT_EQ(run("gala-make-example " + a + " --grippers 1 --hands 1 --frames 5 --codec zstd").code, 0);
  ASSERT_EQ(run("gala-make-example " + b + " --grippers 1 --hands 1 --frames 5 --codec zstd").code, 0);
  EXPECT_EQ(*gala::read_file(a + "/shard-00000.gshard"), *gala::read_file(b + "/shard-00000.gshard"));
  EXPECT_EQ(*gala::read_file(a + "/manifest.json"), *gala::read_file(b + "/manifest.json"));
  const ToolRun r = run("gala-make-example " + a + " --codec lz4");
  EXPECT_EQ(r.code, 2) << r.out;
}

// A v1 dataset rewritten by the tool is a v2 dataset that gala-check passes, with the
// input's storage unless told otherwise; bad uses exit 1 or 2 with the reason.
TEST_F(ToolsTest, ConvertRewriteTurnsAV1DatasetIntoAV2OneThatPassesGalaCheck) {
  const std::string v1 = std::string(GALA_SOURCE_DIR) + "/tests/fixtures/shard-v1/zstd-f16.gshard";
  const std::string out = (dir_ / "rewritten").string();
  ToolRun r = run("gala-convert rewrite -q " + v1 + " -o " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("2 episodes, 8 frames, 1 shards"), std::string::npos) << r.out;
  r = run("gala-check -q --points 64 " + out);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("no findings"), std::string::npos) << r.out;
  const std::string shard = *gala::read_file(out + "/shard-00000.gshard");
  EXPECT_EQ(uint8_t(shard[8]), 2u) << "format_version";
  EXPECT_EQ(uint8_t(shard[24]) & 1u, 1u) << "zstd kept";
  // f32 and a stronger zstd level: other bytes, the same content
  const std::string f32 = (dir_ / "rewritten-f32").string();
  r = run("gala-convert rewrite -q " + out + " -o " + f32 + " --points-dtype f32 --zstd-level 19");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(run("gala-check -q --points 64 " + f32).code, 0);
  r = run("gala-convert rewrite -q " + out + " -o " + f32);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("output folder already holds a dataset"), std::string::npos) << r.out;
  r = run("gala-convert rewrite -q " + out + " -o " + (dir_ / "x").string() + " --zstd-level 30");
  EXPECT_EQ(r.code, 2) << r.out;
  r = run("gala-convert rewrite -q " + (dir_ / "missing").string() + " -o " + (dir_ / "y").string());
  EXPECT_EQ(r.code, 1) << r.out;
}

// --zstd-level changes the bytes, not the content, and is part of the config hash
// unless it is the default
TEST_F(ToolsTest, ConvertZstdLevelChangesBytesNotContent) {
  std::ofstream(dir_ / "g.txt") << "gripper 20\n";
  const std::string in = (dir_ / "g.txt").string();
  auto convert = [&](const std::string& name, const std::string& opts) {
    const std::string out = (dir_ / name).string();
    const ToolRun r = run("gala-convert synthetic -q " + in + " -o " + out + " --codec zstd " + opts);
    EXPECT_EQ(r.code, 0) << r.out;
    return nlohmann::json::parse(*gala::read_file(out + "/manifest.json"));
  };
  const auto dflt = convert("lvl-default", ""), three = convert("lvl-3", "--zstd-level 3"),
             one = convert("lvl-1", "--zstd-level 1");
  EXPECT_EQ(dflt["config_hash"], three["config_hash"]);
  EXPECT_EQ(dflt["shards"][0]["xxh64"], three["shards"][0]["xxh64"]);
  EXPECT_NE(dflt["config_hash"], one["config_hash"]);
  EXPECT_NE(dflt["shards"][0]["xxh64"], one["shards"][0]["xxh64"]);
  EXPECT_EQ(dflt["episodes"][0]["fingerprint"], one["episodes"][0]["fingerprint"]) << "same content";
  EXPECT_EQ(dflt["statistics"], one["statistics"]);
}

// --render-camera: every converted episode gets a stream of real JPEG frames of the
// requested size, identical to what io::add_rendered_camera gives, and the option is in
// the config hash
TEST_F(ToolsTest, ConvertRenderCameraAddsARenderedStream) {
  std::ofstream(dir_ / "g.txt") << "gripper 12\n";
  const std::string in = (dir_ / "g.txt").string();
  const std::string plain = (dir_ / "plain").string(), cam = (dir_ / "cam").string();
  ToolRun r = run("gala-convert synthetic -q " + in + " -o " + plain);
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("gala-convert synthetic -q " + in + " -o " + cam + " --render-camera ego --render-size 32");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(run("gala-check -q --points 0 " + cam).code, 0);
  auto ds = gala::shard::Dataset::open(cam);
  ASSERT_TRUE(ds.is_ok()) << ds.status().to_string();
  auto ep = ds->episode(0);
  ASSERT_TRUE(ep.is_ok());
  auto reference = gala::shard::Dataset::open(plain)->episode(0)->to_episode();
  ASSERT_TRUE(reference.is_ok());
  ASSERT_TRUE(gala::io::add_rendered_camera(&*reference, {.camera = "ego", .width = 32, .height = 32}).is_ok());
  for (int f : {0, 6, 11}) {
    auto jpeg = ep->image("ego", f);
    ASSERT_TRUE(jpeg.is_ok()) << jpeg.status().to_string();
    ASSERT_GT(jpeg->size(), 100u);
    EXPECT_EQ(uint8_t((*jpeg)[0]), 0xFF);  // JPEG start-of-image
    EXPECT_EQ(uint8_t((*jpeg)[1]), 0xD8);
    EXPECT_EQ(std::string(*jpeg), reference->cameras.at(0).jpeg.at(size_t(f))) << "frame " << f;
  }
  const auto hash = [](const std::string& d) {
    return nlohmann::json::parse(*gala::read_file(d + "/manifest.json"))["config_hash"];
  };
  EXPECT_NE(hash(plain), hash(cam));
  r = run("gala-convert synthetic -q " + in + " -o " + (dir_ / "bad").string() + " --render-size 32");
  EXPECT_EQ(r.code, 2) << "--render-size needs --render-camera: " << r.out;
}

}  // namespace
