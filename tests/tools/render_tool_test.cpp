// gala-render as a program: each subcommand's file, read back (PNG sizes, MP4 frame
// counts with cv::VideoCapture), and its errors in the house style.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "temp_dir.h"
#include "tool_run.h"

namespace {

using gala::test_support::run_tool;

const std::filesystem::path& example() {
  static const std::filesystem::path dir = [] {
    const auto d = gala::test_support::scratch_dir("render_tool") / "data";
    const auto r = run_tool("gala-make-example " + d.string() + " --grippers 1 --hands 1 --frames 10 --points 128 --images");
    if (r.code != 0) throw std::runtime_error(r.out);
    return d;
  }();
  return dir;
}

TEST(RenderToolTest, SheetGridAndPairWritePngs) {
  const auto out = example().parent_path();
  auto r = run_tool("gala-render sheet " + example().string() + " " + (out / "sheet.png").string() +
                    " -e hand-000 --count 4 --columns 2 --panel-px 100");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("contact sheet of episode hand-000"), std::string::npos) << r.out;
  cv::Mat m = cv::imread((out / "sheet.png").string());
  ASSERT_FALSE(m.empty());
  EXPECT_EQ(m.cols, 2 * 300);  // left, right and the camera, 100 px each
  EXPECT_EQ(m.rows, 24 + 2 * (18 + 100));

  r = run_tool("gala-render grid " + example().string() + " " + (out / "grid.png").string() + " --camera none");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("each of 2 embodiments"), std::string::npos) << r.out;
  m = cv::imread((out / "grid.png").string());
  ASSERT_FALSE(m.empty());
  EXPECT_EQ(m.cols, 2 * 2 * 240);  // two cells, each as wide as the two-hand one

  r = run_tool("gala-render pair " + example().string() + " " + (out / "pair.png").string() + " --index 2 --seed 4");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("wrote pair 2"), std::string::npos) << r.out;
  m = cv::imread((out / "pair.png").string());
  ASSERT_FALSE(m.empty());
  EXPECT_EQ(m.cols, 64 + 6 * 240);
}

TEST(RenderToolTest, VideoHasOneFramePerEpisodeFrame) {
  const auto path = example().parent_path() / "hand.mp4";
  const auto r = run_tool("gala-render video " + example().string() + " " + path.string() +
                          " -e hand-000 --panel-px 96 --view top -q");
  ASSERT_EQ(r.code, 0) << r.out;
  cv::VideoCapture cap(path.string());
  ASSERT_TRUE(cap.isOpened());
  int n = 0;
  cv::Mat m;
  while (cap.read(m)) ++n;
  EXPECT_EQ(n, 10);
  EXPECT_EQ(m.empty() ? int(cap.get(cv::CAP_PROP_FRAME_WIDTH)) : m.cols, 3 * 96);
  EXPECT_NEAR(cap.get(cv::CAP_PROP_FPS), 15, 0.01);
}

TEST(RenderToolTest, ErrorsNameWhatAndWhere) {
  const auto out = (example().parent_path() / "x.png").string();
  auto r = run_tool("gala-render sheet " + example().string() + " " + out + " -e nope");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("gala-render: error: no episode 'nope', " + example().string()), std::string::npos) << r.out;
  r = run_tool("gala-render sheet " + example().string() + " " + out + " -e hand-000 --frames 0,99");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("frame 99 out of range"), std::string::npos) << r.out;
  r = run_tool("gala-render sheet " + example().string() + " " + out + " -e gripper-000 --camera head");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("no camera 'head'"), std::string::npos) << r.out;
  r = run_tool("gala-render sheet " + example().string() + " " + out + " --view diagonal");
  EXPECT_EQ(r.code, 2) << r.out;
  r = run_tool("gala-render video /no/such/dataset " + out);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("gala-render: error:"), std::string::npos) << r.out;
  r = run_tool("gala-render");
  EXPECT_EQ(r.code, 2) << r.out;
}

}  // namespace
