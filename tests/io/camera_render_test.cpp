// Tests of the point-cloud camera renderer (lib/io/camera_render): pixels where the
// intrinsics put them, the z-buffer, invalid sides, the camera rule, the synthetic
// gripper closing in the image, determinism, option errors and the example-dataset hook.
#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>

#include "temp_dir.h"
#include "io/camera_render.h"
#include "shard/reader.h"
#include "shard/synthetic.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;
using shard::Episode;

/// A camera-frame episode with `frames` frames of `points` points, all sides invalid.
Episode tiny_episode(int frames, int points) {
  Episode e;
  e.id = "tiny";
  e.dataset = "test";
  e.embodiment = "test";
  e.embodiment_kind = "gripper";
  e.fps = 10;
  e.pose_frame = "camera";
  e.num_points = points;
  e.part_names = {"a", "b"};
  e.resize(frames);
  for (int f = 0; f < frames; ++f) e.timestamps_s[size_t(f)] = 0.1 * f;
  return e;
}

/// Makes (frame, side) valid with the identity rotation at `t` (metres, camera frame).
void place(Episode* e, int frame, Side side, double x, double y, double z) {
  e->set_valid(frame, side);
  double* T = e->pose_at(frame, side).data();
  for (int i = 0; i < 16; ++i) T[i] = (i % 5 == 0) ? 1.0 : 0.0;
  T[3] = x;
  T[7] = y;
  T[11] = z;
}

cv::Mat decode(const std::string& jpg) {
  return cv::imdecode(cv::Mat(1, int(jpg.size()), CV_8U, const_cast<char*>(jpg.data())), cv::IMREAD_COLOR);
}

/// Largest per-channel difference of pixel (x, y) from an RGB colour.
int colour_distance(const cv::Mat& bgr, int x, int y, const std::array<uint8_t, 3>& rgb) {
  const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
  return std::max({std::abs(p[2] - rgb[0]), std::abs(p[1] - rgb[1]), std::abs(p[0] - rgb[2])});
}

struct Blob {
  int count = 0;
  double cx = 0, cy = 0;  // centroid, pixels
  int min_x = 1 << 30, max_x = -1, min_y = 1 << 30, max_y = -1;
};

/// Pixels within `tol` of an RGB colour (or, with `not_background`, farther than `tol`
/// from the background).
Blob find(const cv::Mat& img, const std::array<uint8_t, 3>& rgb, int tol, bool not_background = false) {
  Blob b;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const int d = colour_distance(img, x, y, rgb);
      if (not_background ? d <= tol : d > tol) continue;
      ++b.count;
      b.cx += x;
      b.cy += y;
      b.min_x = std::min(b.min_x, x);
      b.max_x = std::max(b.max_x, x);
      b.min_y = std::min(b.min_y, y);
      b.max_y = std::max(b.max_y, y);
    }
  }
  if (b.count > 0) {
    b.cx /= b.count;
    b.cy /= b.count;
  }
  return b;
}

Blob foreground(const cv::Mat& img, const RenderOptions& o) { return find(img, o.background_rgb, 40, true); }

TEST(CameraRenderTest, IntrinsicsFollowTheFieldOfView) {
  const auto k = pinhole_intrinsics(96, 80, 90);
  EXPECT_NEAR(k.fx, 48.0, 1e-12);  // (96 / 2) / tan(45°)
  EXPECT_NEAR(k.fy, 48.0, 1e-12);
  EXPECT_EQ(k.cx, 47.5);
  EXPECT_EQ(k.cy, 39.5);
}

TEST(CameraRenderTest, SinglePointLandsAtTheProjectedPixel) {
  Episode e = tiny_episode(1, 1);
  place(&e, 0, Side::kRight, 0.1, -0.06, 0.5);  // the point sits at the wrist origin
  RenderOptions o;
  o.width = 96;
  o.height = 80;
  o.fov_deg = 90;
  ASSERT_TRUE(add_rendered_camera(&e, o).is_ok());
  ASSERT_EQ(e.cameras.size(), 1u);
  const auto& cam = e.cameras[0];
  EXPECT_EQ(cam.name, "synthetic_cam");
  EXPECT_EQ(cam.width, 96);
  EXPECT_EQ(cam.height, 80);
  EXPECT_NEAR(cam.intrinsics.fx, 48.0, 1e-12);
  EXPECT_EQ(e.attributes["rendered_cameras"]["synthetic_cam"]["view"], "recorded");
  // u = 48 · 0.1 / 0.5 + 47.5 = 57.1, v = 48 · (−0.06) / 0.5 + 39.5 = 33.74 → pixel (57, 34)
  const cv::Mat img = decode(cam.jpeg[0]);
  ASSERT_EQ(img.cols, 96);
  ASSERT_EQ(img.rows, 80);
  const Blob b = find(img, render_colour_rgb(Side::kRight, 0), 60);
  ASSERT_GT(b.count, 0);
  EXPECT_NEAR(b.cx, 57.0, 0.75);
  EXPECT_NEAR(b.cy, 34.0, 0.75);
  EXPECT_LE(b.max_x - b.min_x, 3);  // a 3×3 splat, give or take JPEG blur
  // the pixel itself is the right side's part-0 colour, the corners are background
  EXPECT_LE(colour_distance(img, 57, 34, render_colour_rgb(Side::kRight, 0)), 40);
  EXPECT_LE(colour_distance(img, 2, 2, o.background_rgb), 8);
  EXPECT_LE(colour_distance(img, 93, 77, o.background_rgb), 8);
}

TEST(CameraRenderTest, PointsInTheCommonFrameAreMovedByTheWristPose) {
  Episode e = tiny_episode(1, 1);
  place(&e, 0, Side::kLeft, 0.0, 0.0, 0.4);
  double* T = e.pose_at(0, Side::kLeft).data();  // rotate 90° about camera z: common +x → camera +y
  T[0] = 0, T[1] = -1, T[4] = 1, T[5] = 0;
  e.points = {0.1f, 0, 0, 0, 0, 0};  // left: (0.1, 0, 0) in its common frame
  e.part_ids = {0, 0};
  e.part_ids[0] = 1;
  RenderOptions o;  // 96×96, 90°: fx = 48, c = 47.5
  ASSERT_TRUE(add_rendered_camera(&e, o).is_ok());
  const cv::Mat img = decode(e.cameras[0].jpeg[0]);
  // p_camera = (0, 0.1, 0.4) → u = 47.5, v = 48 · 0.25 + 47.5 = 59.5 → pixel (48, 60)
  const Blob b = find(img, render_colour_rgb(Side::kLeft, 1), 60);
  ASSERT_GT(b.count, 0);
  EXPECT_NEAR(b.cx, 48.0, 0.75);
  EXPECT_NEAR(b.cy, 60.0, 0.75);
}

TEST(CameraRenderTest, NearestPointWinsThePixel) {
  for (const bool left_in_front : {true, false}) {
    Episode e = tiny_episode(1, 1);
    // both on the optical axis: the same pixel, at depths 0.4 and 0.6
    place(&e, 0, Side::kLeft, 0, 0, left_in_front ? 0.4 : 0.6);
    place(&e, 0, Side::kRight, 0, 0, left_in_front ? 0.6 : 0.4);
    RenderOptions o;
    o.point_radius_px = 2;
    ASSERT_TRUE(add_rendered_camera(&e, o).is_ok());
    const cv::Mat img = decode(e.cameras[0].jpeg[0]);
    const auto front = render_colour_rgb(left_in_front ? Side::kLeft : Side::kRight, 0);
    const auto back = render_colour_rgb(left_in_front ? Side::kRight : Side::kLeft, 0);
    EXPECT_LE(colour_distance(img, 48, 48, front), 40) << "left in front: " << left_in_front;
    EXPECT_GT(colour_distance(img, 48, 48, back), 80) << "left in front: " << left_in_front;
  }
}

TEST(CameraRenderTest, InvalidSideDrawsNothing) {
  Episode e = tiny_episode(2, 1);
  place(&e, 0, Side::kLeft, 0, 0, 0.5);
  place(&e, 0, Side::kRight, 0.1, 0, 0.5);
  place(&e, 1, Side::kLeft, 0, 0, 0.5);
  place(&e, 1, Side::kRight, 0.1, 0, 0.5);
  e.set_valid(1, Side::kRight, 0);  // frame 1: the right side is present in the arrays but invalid
  e.set_valid(0, Side::kLeft, 0);   // frame 0: the left side likewise
  RenderOptions o;
  ASSERT_TRUE(add_rendered_camera(&e, o).is_ok());
  const cv::Mat f0 = decode(e.cameras[0].jpeg[0]), f1 = decode(e.cameras[0].jpeg[1]);
  EXPECT_EQ(find(f0, render_colour_rgb(Side::kLeft, 0), 60).count, 0);
  EXPECT_GT(find(f0, render_colour_rgb(Side::kRight, 0), 60).count, 0);
  EXPECT_GT(find(f1, render_colour_rgb(Side::kLeft, 0), 60).count, 0);
  EXPECT_EQ(find(f1, render_colour_rgb(Side::kRight, 0), 60).count, 0);
  // a frame with no valid side is plain background
  e.valid.assign(e.valid.size(), 0);
  ASSERT_TRUE(add_rendered_camera(&e, o).is_ok());
  ASSERT_EQ(e.cameras.size(), 1u);  // replaced, not added
  for (int f = 0; f < 2; ++f) EXPECT_EQ(foreground(decode(e.cameras[0].jpeg[size_t(f)]), o).count, 0) << f;
}

TEST(CameraRenderTest, WristsBehindTheCameraGiveAVirtualViewThatSeesThem) {
  Episode e = tiny_episode(2, 1);
  place(&e, 0, Side::kRight, 0.0, 0.0, -0.3);  // behind the recorded camera
  place(&e, 1, Side::kRight, 0.2, 0.0, -0.3);
  RenderOptions o;
  auto cam = choose_render_camera(e, o);
  ASSERT_TRUE(cam.is_ok()) << cam.status().to_string();
  EXPECT_TRUE(cam->virtual_view);
  // the virtual field of view, the recorded camera's axes, centred on the box of the
  // points (0.1, 0, −0.3): the points are 0.1 m off-centre, so the fit puts the camera
  // d = 0.1 · fx / (0.85 · 48) behind the centre
  const double fx = 48.0 / std::tan(std::numbers::pi / 8);
  EXPECT_NEAR(cam->intrinsics.fx, fx, 1e-9);
  EXPECT_EQ(cam->T_ref_camera[0], 1.0);
  EXPECT_EQ(cam->T_ref_camera[5], 1.0);
  EXPECT_EQ(cam->T_ref_camera[10], 1.0);
  EXPECT_NEAR(cam->T_ref_camera[3], 0.1, 1e-12);
  EXPECT_NEAR(cam->T_ref_camera[7], 0.0, 1e-12);
  EXPECT_NEAR(cam->T_ref_camera[11], -0.3 - 0.1 * fx / (0.85 * 48), 1e-9);
  ASSERT_TRUE(add_rendered_camera(&e, o).is_ok());
  EXPECT_EQ(e.attributes["rendered_cameras"]["synthetic_cam"]["view"], "virtual");
  EXPECT_NEAR(e.cameras[0].intrinsics.fx, fx, 1e-9);  // the stream stores what was used
  // frame 0 at the left edge of the central 85%, frame 1 at the right edge
  const Blob b0 = find(decode(e.cameras[0].jpeg[0]), render_colour_rgb(Side::kRight, 0), 60);
  const Blob b1 = find(decode(e.cameras[0].jpeg[1]), render_colour_rgb(Side::kRight, 0), 60);
  ASSERT_GT(b0.count, 0);
  ASSERT_GT(b1.count, 0);
  EXPECT_NEAR(b0.cx, 47.5 - 0.85 * 48, 1.0);
  EXPECT_NEAR(b1.cx, 47.5 + 0.85 * 48, 1.0);
  EXPECT_NEAR(b0.cy, 47.5, 1.0);
}

TEST(CameraRenderTest, SyntheticGripperStaysInViewAndItsPadsClose) {
  const Episode src = shard::synthetic_gripper_episode("g", {.num_frames = 30});
  Episode e = src;
  RenderOptions o;  // 96×96
  ASSERT_TRUE(add_rendered_camera(&e, o).is_ok());
  EXPECT_EQ(e.attributes["rendered_cameras"]["synthetic_cam"]["view"], "virtual");  // pose_frame world
  ASSERT_EQ(e.cameras[0].jpeg.size(), 30u);
  std::vector<int> pad_width;
  Blob first, last;
  for (int f = 0; f < 30; ++f) {
    const cv::Mat img = decode(e.cameras[0].jpeg[size_t(f)]);
    const Blob fg = foreground(img, o);
    // well inside the image: at least a few pixels from every edge, and not a speck
    ASSERT_GT(fg.count, 100) << f;
    EXPECT_GE(fg.min_x, 3) << f;
    EXPECT_GE(fg.min_y, 3) << f;
    EXPECT_LE(fg.max_x, 92) << f;
    EXPECT_LE(fg.max_y, 92) << f;
    if (f == 0) first = fg;
    if (f == 29) last = fg;
    // the two pads (right side, parts 1 and 2): their joint horizontal extent
    const Blob a = find(img, render_colour_rgb(Side::kRight, 1), 50),
               b = find(img, render_colour_rgb(Side::kRight, 2), 50);
    ASSERT_GT(a.count, 0) << f;
    ASSERT_GT(b.count, 0) << f;
    pad_width.push_back(std::max(a.max_x, b.max_x) - std::min(a.min_x, b.min_x) + 1);
  }
  // open (85 mm gap) at frame 0, closed (5 mm) from frame 20 on: the pads' span shrinks
  // by more than half (about 39 → 12 pixels), and steadily
  const std::string widths = ::testing::PrintToString(pad_width);
  EXPECT_GT(pad_width[0], 15) << widths;
  EXPECT_LT(pad_width[20], pad_width[0] / 2) << widths;
  EXPECT_LT(pad_width[10], pad_width[0]) << widths;
  EXPECT_LT(pad_width[20], pad_width[10]) << widths;
  for (int f = 1; f <= 20; ++f) EXPECT_LE(pad_width[size_t(f)], pad_width[size_t(f - 1)] + 1) << f << " " << widths;
  // and the gripper moves across the image over the episode
  EXPECT_GT(std::hypot(last.cx - first.cx, last.cy - first.cy), 5.0);
}

TEST(CameraRenderTest, SyntheticHandsUseTheRecordedCameraAndTheLeftHandGoesMissing) {
  Episode e = shard::synthetic_hand_episode("h", {.num_frames = 30});
  RenderOptions o;
  ASSERT_TRUE(add_rendered_camera(&e, o).is_ok());
  EXPECT_EQ(e.attributes["rendered_cameras"]["synthetic_cam"]["view"], "recorded");
  for (int f = 0; f < 30; ++f) {
    const cv::Mat img = decode(e.cameras[0].jpeg[size_t(f)]);
    const Blob fg = foreground(img, o);
    EXPECT_GE(fg.min_x, 2) << f;
    EXPECT_LE(fg.max_x, 93) << f;
    EXPECT_GE(fg.min_y, 2) << f;
    EXPECT_LE(fg.max_y, 93) << f;
    const Blob left_palm = find(img, render_colour_rgb(Side::kLeft, 0), 50);
    const Blob right_palm = find(img, render_colour_rgb(Side::kRight, 0), 50);
    EXPECT_GT(right_palm.count, 10) << f;
    if (e.is_valid(f, Side::kLeft)) {
      EXPECT_GT(left_palm.count, 10) << f;
      EXPECT_LT(left_palm.cx, right_palm.cx) << f;  // the left hand at camera −x
    } else {
      EXPECT_EQ(left_palm.count, 0) << f;
    }
  }
}

TEST(CameraRenderTest, SameEpisodeGivesTheSameBytes) {
  Episode a = shard::synthetic_hand_episode("h", {.num_frames = 6});
  Episode b = shard::synthetic_hand_episode("h", {.num_frames = 6, .with_images = true});
  ASSERT_TRUE(add_rendered_camera(&a).is_ok());
  ASSERT_TRUE(add_rendered_camera(&b).is_ok());  // replaces the blob stream of the same name
  ASSERT_EQ(b.cameras.size(), 1u);
  EXPECT_EQ(a.cameras[0].jpeg, b.cameras[0].jpeg);
  EXPECT_EQ(a.attributes, b.attributes);
  for (const auto& jpg : a.cameras[0].jpeg) EXPECT_FALSE(decode(jpg).empty());
  // another name adds a second stream
  RenderOptions other;
  other.camera = "wide";
  other.fov_deg = 120;
  ASSERT_TRUE(add_rendered_camera(&a, other).is_ok());
  ASSERT_EQ(a.cameras.size(), 2u);
  EXPECT_EQ(a.cameras[1].name, "wide");
  EXPECT_NE(a.cameras[1].jpeg, a.cameras[0].jpeg);
}

TEST(CameraRenderTest, BadOptionsAreInvalidArgumentsNamingTheField) {
  Episode e = shard::synthetic_gripper_episode("g", {.num_frames = 3, .num_points = 16});
  auto field_of = [&](const RenderOptions& o) {
    const Status s = add_rendered_camera(&e, o);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.to_string();
    return s.where().field;
  };
  RenderOptions o;
  o.width = 0;
  EXPECT_EQ(field_of(o), "width");
  o = {};
  o.height = 5000;
  EXPECT_EQ(field_of(o), "height");
  o = {};
  o.fov_deg = 0;
  EXPECT_EQ(field_of(o), "fov_deg");
  o.fov_deg = std::nan("");
  EXPECT_EQ(field_of(o), "fov_deg");
  o = {};
  o.virtual_fov_deg = 170;
  EXPECT_EQ(field_of(o), "virtual_fov_deg");
  o = {};
  o.jpeg_quality = 101;
  EXPECT_EQ(field_of(o), "jpeg_quality");
  o = {};
  o.point_radius_px = -1;
  EXPECT_EQ(field_of(o), "point_radius_px");
  o = {};
  o.camera = "";
  EXPECT_EQ(field_of(o), "camera");
  o.camera = "a/b";
  EXPECT_EQ(field_of(o), "camera");
  const Status s = add_rendered_camera(&e, {.width = 0});
  EXPECT_NE(s.message().find("image width 0 is not in 1..4096"), std::string::npos) << s.to_string();
  EXPECT_TRUE(e.cameras.empty());  // nothing stored on error
  EXPECT_EQ(add_rendered_camera(nullptr).code(), StatusCode::kInvalidArgument);
  auto frame = render_frame_jpeg(e, value_or_throw(choose_render_camera(e, {})), 3, {});
  EXPECT_EQ(frame.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(frame.status().where().frame, 3);
}

TEST(CameraRenderTest, ExampleDatasetPrepareHookStoresDecodableFrames) {
  const fs::path dir = gala::test_support::scratch_dir("render");
  shard::ExampleDatasetOptions o;
  o.gripper_episodes = 1;
  o.hand_episodes = 1;
  o.episode.num_frames = 5;
  o.episode.num_points = 256;
  RenderOptions r;
  r.width = r.height = 64;
  o.prepare = [&](Episode& e) { return add_rendered_camera(&e, r); };
  ASSERT_TRUE(shard::write_example_dataset(dir.string(), o).is_ok());
  auto ds = shard::Dataset::open(dir.string());
  ASSERT_TRUE(ds.is_ok()) << ds.status().to_string();
  for (int i = 0; i < 2; ++i) {
    auto ep = ds->episode(i);
    ASSERT_TRUE(ep.is_ok()) << ep.status().to_string();
    for (int f = 0; f < 5; ++f) {
      auto jpg = ep->image("synthetic_cam", f);
      ASSERT_TRUE(jpg.is_ok()) << jpg.status().to_string();
      const cv::Mat img = decode(std::string(*jpg));
      ASSERT_EQ(img.cols, 64);
      ASSERT_EQ(img.rows, 64);
      EXPECT_GT(foreground(img, r).count, 20);
    }
  }
  // an error from the hook stops the writing and names the episode
  o.prepare = [](Episode&) { return invalid_argument("no", {.field = "x"}); };
  const auto bad = shard::write_example_dataset((dir / "bad").string(), o);
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().where().episode, "gripper-000");
  fs::remove_all(dir);
}

// writes each synthetic episode's rendered frames as one contact sheet (10 frames a row,
// 3× enlarged) into the folder $GALA_RENDER_DUMP: a look at the pictures, no assertions
TEST(CameraRenderTest, ContactSheetWhenAsked) {
  const char* out = std::getenv("GALA_RENDER_DUMP");
  if (out == nullptr) GTEST_SKIP() << "set GALA_RENDER_DUMP to a folder to write contact sheets";
  fs::create_directories(out);
  for (Episode e : {shard::synthetic_gripper_episode("gripper"), shard::synthetic_hand_episode("hand")}) {
    ASSERT_TRUE(add_rendered_camera(&e).is_ok());
    std::vector<cv::Mat> rows, row;
    for (size_t f = 0; f < e.cameras[0].jpeg.size(); ++f) {
      row.push_back(decode(e.cameras[0].jpeg[f]));
      if (row.size() == 10 || f + 1 == e.cameras[0].jpeg.size()) {
        while (row.size() < 10) row.push_back(cv::Mat::zeros(row[0].size(), row[0].type()));
        cv::Mat r;
        cv::hconcat(row, r);
        rows.push_back(r);
        row.clear();
      }
    }
    cv::Mat sheet, big;
    cv::vconcat(rows, sheet);
    cv::resize(sheet, big, {}, 3, 3, cv::INTER_NEAREST);
    cv::imwrite((fs::path(out) / (e.id + ".png")).string(), big);
  }
}

}  // namespace
}  // namespace gala::io
