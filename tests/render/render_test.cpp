// gala::render: views and projection, point splats, axes, PNG and MP4 files.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>

#include "render/canvas.h"
#include "render/image.h"
#include "render/palette.h"
#include "render/video.h"
#include "render/view.h"
#include "temp_dir.h"

namespace gala::render {
namespace {

const Rgb kWhite = {255, 255, 255};

void expect_vec(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const char* what) {
  EXPECT_LT((a - b).norm(), 1e-12) << what << ": " << a.transpose() << " vs " << b.transpose();
}

TEST(ViewTest, NamedViewsLookAlongTheDocumentedAxes) {
  const ViewAxes top = named_view("top").value(), side = named_view("side").value(), front = named_view("front").value();
  expect_vec(top.right, Eigen::Vector3d::UnitX(), "top right");
  expect_vec(top.up, Eigen::Vector3d::UnitY(), "top up");
  expect_vec(top.toward, Eigen::Vector3d::UnitZ(), "top toward");
  expect_vec(side.right, Eigen::Vector3d::UnitX(), "side right");
  expect_vec(side.up, Eigen::Vector3d::UnitZ(), "side up");
  expect_vec(side.toward, -Eigen::Vector3d::UnitY(), "side toward");
  expect_vec(front.right, Eigen::Vector3d::UnitY(), "front right");
  expect_vec(front.up, Eigen::Vector3d::UnitZ(), "front up");
  const ViewAxes o = named_view("oblique").value();
  EXPECT_NEAR(o.toward.z(), std::sin(25 * M_PI / 180), 1e-12);  // above the x-y plane
  EXPECT_LT(o.toward.y(), 0);                                      // on the -y side
  EXPECT_NEAR(o.right.cross(o.up).dot(o.toward), 1.0, 1e-12);      // right-handed
  const auto bad = named_view("diagonal");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().to_string().find("unknown view 'diagonal'"), std::string::npos);
}

TEST(ViewTest, AKnownPointProjectsToItsPixelAndIsPainted) {
  Viewport v;
  v.panel = {10, 20, 101, 101};  // centre pixel (60, 70)
  v.axes = named_view("top").value();
  v.px_per_m = 1000;
  const Eigen::Vector2d px = v.project({0.01, 0.02, 0.5});  // 10 px right, 20 px up; depth does not move it
  EXPECT_DOUBLE_EQ(px.x(), 70);
  EXPECT_DOUBLE_EQ(px.y(), 50);
  Image img(130, 140, kWhite);
  // two points on the same pixel: the nearer (larger z, toward the viewer) wins wherever it lies in the list
  const std::vector<float> xyz = {0.01f, 0.02f, 0.3f, 0.01f, 0.02f, 0.1f, -0.03f, 0.0f, 0.2f};
  const std::vector<Rgb> colours = {{10, 200, 30}, {200, 10, 30}, {0, 0, 250}};
  draw_points(&img, v, xyz, colours, {.radius_px = 2, .shade_by_depth = false});
  EXPECT_EQ(img.pixel(70, 50), (Rgb{10, 200, 30}));
  EXPECT_EQ(img.pixel(72, 50), (Rgb{10, 200, 30}));  // a disc of radius 2
  EXPECT_EQ(img.pixel(73, 50), kWhite);
  EXPECT_EQ(img.pixel(30, 70), (Rgb{0, 0, 250}));  // (-0.03, 0): 30 px left of the centre
  // shading: the nearest point keeps its colour, the farthest gets 0.6 of it
  Image shaded(130, 140, kWhite);
  draw_points(&shaded, v, xyz, colours, {.radius_px = 0, .shade_by_depth = true});
  EXPECT_EQ(shaded.pixel(70, 50), (Rgb{10, 200, 30}));
  EXPECT_NEAR(shaded.pixel(30, 70)[2], 250 * (0.6 + 0.4 * 0.5), 1.0);  // halfway in depth (float inputs)
  // clipped to the panel: a point outside it paints nothing
  Image clipped(130, 140, kWhite);
  const std::vector<float> out = {0.06f, 0.0f, 0.0f};  // 60 px right: column 120, outside [10, 111)
  draw_points(&clipped, v, out, std::vector<Rgb>{{1, 2, 3}}, {.radius_px = 3});
  for (int x = 100; x < 130; ++x) EXPECT_EQ(clipped.pixel(x, 70), kWhite) << x;
}

TEST(ViewTest, AxesEndsAreTheirColoursAndTheLineOfSightAxisIsACircle) {
  Viewport v;
  v.panel = {0, 0, 201, 201};
  v.axes = named_view("top").value();
  v.px_per_m = 1000;
  Image img(201, 201, kWhite);
  draw_axes(&img, v, {0.0, 0.0, 0.0}, 0.05 * Eigen::Matrix3d::Identity());
  // x: 50 px to the right of the centre (100, 100); y: 50 px up
  EXPECT_EQ(img.pixel(100 + 45, 100), axis_colour(0));
  EXPECT_EQ(img.pixel(100 + 50, 100), axis_colour(0));  // the axis end
  EXPECT_EQ(img.pixel(100, 100 - 45), axis_colour(1));
  EXPECT_EQ(img.pixel(100, 100 - 50), axis_colour(1));
  // z points at the viewer: a circle of radius 6 with a dot
  EXPECT_EQ(img.pixel(100 - 6, 100), axis_colour(2));
  EXPECT_EQ(img.pixel(100, 100 + 6), axis_colour(2));
  EXPECT_EQ(img.pixel(100, 100), axis_colour(2));  // the dot: z points at the viewer
  EXPECT_EQ(img.pixel(100 - 12, 100 + 12), kWhite);  // outside the ring
  EXPECT_EQ(axis_colour(0), (Rgb{220, 0, 0}));
  EXPECT_EQ(axis_colour(1), (Rgb{0, 160, 0}));
  EXPECT_EQ(axis_colour(2), (Rgb{0, 0, 230}));
}

TEST(ViewTest, FitKeepsEveryPointInsideTheMargin) {
  const std::vector<Eigen::Vector3d> pts = {{0, 0, 0}, {0.2, 0.01, 0.3}, {-0.05, 0.08, -0.1}};
  const Viewport v = fit_viewport({5, 7, 300, 200}, named_view("oblique").value(), pts, 24);
  for (const auto& p : pts) {
    const Eigen::Vector2d px = v.project(p);
    EXPECT_GE(px.x(), 5 + 24 - 1e-9);
    EXPECT_LE(px.x(), 5 + 300 - 1 - 24 + 1e-9);
    EXPECT_GE(px.y(), 7 + 24 - 1e-9);
    EXPECT_LE(px.y(), 7 + 200 - 1 - 24 + 1e-9);
  }
  EXPECT_DOUBLE_EQ(round_length(0.0595), 0.05);
  EXPECT_DOUBLE_EQ(round_length(0.3), 0.2);
  EXPECT_DOUBLE_EQ(round_length(0.0011), 0.001);
  EXPECT_EQ(length_label(0.05), "5 cm");
  EXPECT_EQ(length_label(0.002), "2 mm");
}

TEST(PaletteTest, SidesHaveTheirOwnColours) {
  EXPECT_EQ(side_part_colour(Side::kRight, 0), (Rgb{220, 50, 40}));
  EXPECT_EQ(side_part_colour(Side::kLeft, 0), (Rgb{40, 80, 225}));
  EXPECT_EQ(side_part_colour(Side::kRight, 6), side_part_colour(Side::kRight, 0));
  for (int p = 0; p < 6; ++p) EXPECT_NE(side_part_colour(Side::kLeft, p), side_part_colour(Side::kRight, p)) << p;
  EXPECT_EQ(part_colour(20), part_colour(0));
}

TEST(ImageTest, PngAndPasteKeepPixels) {
  Image a(7, 5, {1, 2, 3});
  a.set(6, 4, {200, 100, 50});
  const Image b = decode_image(encode_png(a).value()).value();
  ASSERT_EQ(b.width, 7);
  ASSERT_EQ(b.height, 5);
  EXPECT_EQ(b.rgb, a.rgb);
  Image big(10, 10, kWhite);
  paste(&big, a, 5, 7);  // clipped: columns 5-9, rows 7-9
  EXPECT_EQ(big.pixel(5, 7), (Rgb{1, 2, 3}));
  EXPECT_EQ(big.pixel(4, 7), kWhite);
  EXPECT_FALSE(decode_image("not an image").is_ok());
  EXPECT_FALSE(encode_png(Image()).is_ok());
}

TEST(VideoTest, AnMp4ReadsBackWithEveryFrame) {
  const auto dir = test_support::scratch_dir("render_video");
  const auto path = dir / "seven.mp4";
  auto w = VideoWriter::open(path, 64, 48, 12.5);
  ASSERT_TRUE(w.is_ok()) << w.status().to_string();
  for (int k = 0; k < 7; ++k) {
    Image f(64, 48, {uint8_t(30 * k), 128, uint8_t(250 - 30 * k)});
    ASSERT_TRUE(w->write(f).is_ok());
  }
  EXPECT_FALSE(w->write(Image(32, 48, kWhite)).is_ok());  // another size
  EXPECT_FALSE(std::filesystem::exists(path));            // written under a temporary name until closed
  ASSERT_TRUE(w->close().is_ok());
  EXPECT_EQ(w->frames_written(), 7);
  cv::VideoCapture cap(path.string());
  ASSERT_TRUE(cap.isOpened());
  EXPECT_EQ(int(cap.get(cv::CAP_PROP_FRAME_COUNT)), 7);
  EXPECT_NEAR(cap.get(cv::CAP_PROP_FPS), 12.5, 0.01);
  int n = 0;
  cv::Mat m;
  while (cap.read(m)) {
    ASSERT_EQ(m.cols, 64);
    ASSERT_EQ(m.rows, 48);
    const cv::Vec3b c = m.at<cv::Vec3b>(24, 32);  // BGR; lossy, so near the written colour
    EXPECT_NEAR(c[2], 30 * n, 12) << n;
    EXPECT_NEAR(c[0], 250 - 30 * n, 12) << n;
    ++n;
  }
  EXPECT_EQ(n, 7);
  // odd sizes and bad rates are refused, naming the file
  const auto odd = VideoWriter::open(dir / "odd.mp4", 63, 48, 10);
  ASSERT_FALSE(odd.is_ok());
  EXPECT_NE(odd.status().to_string().find("odd.mp4"), std::string::npos);
  EXPECT_FALSE(VideoWriter::open(dir / "rate.mp4", 64, 48, 0).is_ok());
}

}  // namespace
}  // namespace gala::render
