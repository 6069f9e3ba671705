// gala-pairs run as a program: exit codes (0 ok, 1 failure, 2 usage), messages, and a
// pair file that reads back with the requested pairs.
#include "tool_run.h"
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/bytes.h"
#include "core/file.h"
#include "pairs/image.h"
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

// one gripper episode of 10 frames with camera "wrist": 20×14 PNG frames, a different
// gradient per frame, so that every image of a pair names its frame
const shard::Dataset& camera_dataset() {
  static const shard::Dataset ds = testing::camera_dataset(
      {.name = "cli_camera",
       .camera = "wrist",
       .frames = 10,
       .width = 20,
       .height = 14,
       .pixel = [](int f, int x, int y) { return cv::Vec3b(uchar(12 * x), uchar(17 * y), uchar(25 * f)); }});
  return ds;
}

TEST(PairsCliTest, CameraWritesVersionTwoWithTheDatasetsFrames) {
  const shard::Dataset& ds = camera_dataset();
  const std::string out = ds.root() + "/../cam-" + std::to_string(::getpid()) + ".gpairs";
  ToolRun r = run("gala-pairs " + ds.root() + " " + out +
                  " --count 9 --points 16 --max 4 --reverse-probability 0.5 --camera wrist --image-size 8");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("wrote 9 pairs of 16 points per cloud and 8x8 images from camera wrist (9 with images)"),
            std::string::npos)
      << r.out;
  const std::string bytes = *read_file(out);
  const auto* h = reinterpret_cast<const unsigned char*>(bytes.data());
  EXPECT_EQ(get_le<uint16_t>(h, 8), 2);
  EXPECT_EQ(get_le<uint32_t>(h, 48), 8u);
  const PairSet set = value_or_throw(read_pair_file(out));
  ASSERT_EQ(set.pairs.size, 9);
  ASSERT_EQ(set.pairs.image_size, 8);
  EXPECT_EQ(set.description["sampler"]["camera"], "wrist");
  EXPECT_EQ(set.description["sampler"]["image_size"], 8);
  const auto ep = value_or_throw(ds.episode(0));
  std::vector<uint8_t> want(set.pairs.image_bytes());
  int reversed = 0;
  for (int i = 0; i < 9; ++i) {
    const PairInfo& p = set.pairs.info[size_t(i)];
    ASSERT_EQ(p.image_valid, 1) << "pair " << i;
    reversed += p.spec.reversed;
    // the emitted start is goal_frame's when the pair is reversed
    const int start = p.spec.reversed ? p.spec.goal_frame : p.spec.start_frame;
    const int goal = p.spec.reversed ? p.spec.start_frame : p.spec.goal_frame;
    ASSERT_TRUE(decode_square_rgb(value_or_throw(ep.image("wrist", start)), 8, want.data()).is_ok());
    EXPECT_TRUE(std::equal(want.begin(), want.end(), set.pairs.start_image_at(i))) << "pair " << i;
    ASSERT_TRUE(decode_square_rgb(value_or_throw(ep.image("wrist", goal)), 8, want.data()).is_ok());
    EXPECT_TRUE(std::equal(want.begin(), want.end(), set.pairs.goal_image_at(i))) << "pair " << i;
  }
  EXPECT_GT(reversed, 0);
  EXPECT_LT(reversed, 9);
  // without --camera the same dataset gives a version-1 file
  ASSERT_EQ(run("gala-pairs " + ds.root() + " " + out + " --count 9 --points 16 --max 4").code, 0);
  const std::string plain = *read_file(out);
  EXPECT_EQ(get_le<uint16_t>(reinterpret_cast<const unsigned char*>(plain.data()), 8), 1);
  EXPECT_EQ(value_or_throw(read_pair_file(out)).pairs.image_size, 0);
  std::filesystem::remove(out);
}

TEST(PairsCliTest, CameraOptionsAreChecked) {
  const std::string ds = camera_dataset().root();
  ToolRun r = run("gala-pairs " + ds + " /tmp/none.gpairs --image-size 16");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--image-size requires --camera"), std::string::npos) << r.out;
  r = run("gala-pairs " + ds + " /tmp/none.gpairs --camera wrist --image-size 0");
  EXPECT_EQ(r.code, 2) << r.out;
  r = run("gala-pairs " + ds + " /tmp/none.gpairs --camera exterior");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("gala-pairs: error: no episode has a camera stream named 'exterior'"), std::string::npos)
      << r.out;
}

}  // namespace
}  // namespace gala::pairs
