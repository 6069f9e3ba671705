// gala::preview: frame pictures (known points on their pixels, axes at the wrist, invalid
// sides marked, camera frames), contact sheets, MP4 videos, pair pictures, grids.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "geometry/transform.h"
#include "preview/episode_pictures.h"
#include "preview/pair_picture.h"
#include "render/palette.h"
#include "shard/synthetic.h"
#include "shard/writer.h"
#include "temp_dir.h"

namespace gala::preview {
namespace {

using render::Rgb;

shard::Dataset write_dataset(const std::string& tag, const std::vector<shard::Episode>& episodes) {
  const auto dir = test_support::scratch_dir(tag);
  auto w = value_or_throw(shard::DatasetWriter::create(dir.string(), {}));
  for (const auto& e : episodes) throw_if_error(w.add(e));
  value_or_throw(w.finish());
  return value_or_throw(shard::Dataset::open(dir.string()));
}

Rgb pixel(const render::Image& img, const Eigen::Vector2d& p) {
  return img.pixel(int(std::lround(p.x())), int(std::lround(p.y())));
}

// a hand episode whose right cloud at frame 0 is every point at one known spot, part 2
constexpr float kSpot[3] = {0.03f, -0.04f, 0.01f};
shard::Episode spot_episode() {
  shard::Episode e = shard::synthetic_hand_episode("spot", {.num_frames = 12, .num_points = 64});
  auto p = e.points_at(0, Side::kRight);
  auto parts = e.part_ids_at(0, Side::kRight);
  for (int i = 0; i < e.num_points; ++i) {
    for (int k = 0; k < 3; ++k) p[size_t(3 * i + k)] = kSpot[k];
    parts[size_t(i)] = 2;
  }
  return e;
}

TEST(EpisodePictureTest, AKnownPointLandsOnItsProjectionInItsSideColour) {
  const auto ds = write_dataset("preview_spot", {spot_episode()});
  const auto e = value_or_throw(ds.episode(0));
  PictureOptions o;
  o.view = render::named_view("top").value();
  const auto r = value_or_throw(EpisodeRenderer::create(e, o));
  ASSERT_TRUE(r.viewport(Side::kLeft) && r.viewport(Side::kRight));
  EXPECT_EQ(r.width(), 2 * 240);  // left, right; the synthetic episode has no camera
  EXPECT_EQ(r.height(), EpisodeRenderer::kLabelPx + 240);
  EXPECT_FALSE(r.camera_panel());
  const render::Viewport v = *r.viewport(Side::kRight);
  EXPECT_EQ(v.panel.x, 240);  // right after the left panel
  const auto img = value_or_throw(r.frame(0));
  ASSERT_EQ(img.width, r.width());
  const Eigen::Vector2d px = v.project({kSpot[0], kSpot[1], kSpot[2]});
  EXPECT_TRUE(v.panel.contains(int(px.x()), int(px.y())));
  // one depth for every point: no shading, the exact colour of right part 2
  EXPECT_EQ(pixel(img, px), render::side_part_colour(Side::kRight, 2));
  EXPECT_EQ(render::side_part_colour(Side::kRight, 2), (Rgb{60, 200, 80}));
  // the common frame's x axis from the wrist (the origin) is red along its length
  const Eigen::Vector2d mid_x = v.project({0.5 * r.axis_length_m(), 0, 0});
  EXPECT_EQ(pixel(img, mid_x), render::axis_colour(0));
  // the left panel uses the left side's colours: some pixel of it is left part 0's blue, shaded
  int blueish = 0;
  const render::Viewport lv = *r.viewport(Side::kLeft);
  for (int y = lv.panel.y; y < lv.panel.y + lv.panel.height; ++y)
    for (int x = lv.panel.x; x < lv.panel.x + lv.panel.width; ++x) {
      const Rgb c = img.pixel(x, y);
      blueish += c[2] > 100 && c[0] < 60 && c[1] < 110;
    }
  EXPECT_GT(blueish, 20);
}

TEST(EpisodePictureTest, AnInvalidSideIsGreyedAndCrossed) {
  // the synthetic left hand is missing for the middle third of the episode
  const shard::Episode src = shard::synthetic_hand_episode("gap", {.num_frames = 12, .num_points = 64});
  int gap = -1;
  for (int f = 0; f < 12 && gap < 0; ++f)
    if (!src.valid[shard::Episode::slot(f, Side::kLeft)]) gap = f;
  ASSERT_GE(gap, 0);
  const auto ds = write_dataset("preview_gap", {src});
  const auto e = value_or_throw(ds.episode(0));
  const auto r = value_or_throw(EpisodeRenderer::create(e, {}));
  const auto img = value_or_throw(r.frame(gap));
  const render::Rect p = r.viewport(Side::kLeft)->panel;
  const Rgb red = {200, 0, 0}, grey = {236, 236, 236};
  // the diagonals' pixels are red; away from them the panel is grey
  EXPECT_EQ(img.pixel(p.x + 40, p.y + 40), red);
  EXPECT_EQ(img.pixel(p.x + p.width - 41, p.y + 40), red);
  EXPECT_EQ(img.pixel(p.x + p.width / 2, p.y + 40), grey);
  // the label bar says which side is invalid, in red
  int red_label = 0;
  for (int y = 0; y < EpisodeRenderer::kLabelPx; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Rgb c = img.pixel(x, y);
      red_label += c[0] > 150 && c[1] < 90 && c[2] < 90;
    }
  EXPECT_GT(red_label, 10);
  // a valid frame has no cross and no red label
  const auto ok = value_or_throw(r.frame(0));
  EXPECT_NE(ok.pixel(p.x + 40, p.y + 40), red);
}

TEST(EpisodePictureTest, ReferenceSpaceDrawsTheAxesAtTheWrist) {
  shard::Episode src = shard::synthetic_gripper_episode("placed", {.num_frames = 6, .num_points = 64});
  src.pose_frame = "world";
  // the wrist 0.3 m along +x, 0.1 m up, turned 90 degrees about z: its x axis points along world +y
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.3, 0.0, 0.1);
  for (int f = 0; f < 6; ++f) geometry::store_pose(T, src.pose_at(f, Side::kRight));
  const auto ds = write_dataset("preview_placed", {src});
  const auto e = value_or_throw(ds.episode(0));
  PictureOptions o;
  o.space = Space::kReference;
  o.view = render::named_view("top").value();
  const auto r = value_or_throw(EpisodeRenderer::create(e, o));
  const auto v = *r.viewport(Side::kRight);
  const auto img = value_or_throw(r.frame(3));
  const Eigen::Vector2d along_x = v.project(T * Eigen::Vector3d(0.5 * r.axis_length_m(), 0, 0));
  const Eigen::Vector2d along_y = v.project(T * Eigen::Vector3d(0, 0.5 * r.axis_length_m(), 0));
  EXPECT_EQ(pixel(img, along_x), render::axis_colour(0));
  EXPECT_EQ(pixel(img, along_y), render::axis_colour(1));
  // the wrist's x axis runs up the image (world +y) from the wrist
  EXPECT_LT(along_x.y(), v.project(T.translation()).y() - 5);
}

TEST(EpisodePictureTest, CameraFramesAppearBesideTheClouds) {
  shard::Episode src = shard::synthetic_gripper_episode("cam", {.num_frames = 4, .num_points = 32});
  shard::CameraStream cam;
  cam.name = "wrist_cam";
  cam.width = 20;
  cam.height = 10;
  for (int f = 0; f < 4; ++f) {
    cv::Mat m(10, 20, CV_8UC3, cv::Scalar(40 * f, 100, 200));  // BGR
    std::vector<uchar> png;
    cv::imencode(".png", m, png);
    cam.jpeg.push_back(f == 2 ? std::string() : std::string(png.begin(), png.end()));
  }
  src.cameras.push_back(cam);
  const auto ds = write_dataset("preview_cam", {src});
  const auto e = value_or_throw(ds.episode(0));
  const auto r = value_or_throw(EpisodeRenderer::create(e, {}));
  EXPECT_EQ(r.camera(), "wrist_cam");
  ASSERT_TRUE(r.camera_panel());
  const render::Rect c = *r.camera_panel();
  EXPECT_EQ(c.x, 240);  // after the gripper's one (right) panel
  const auto img = value_or_throw(r.frame(1));
  // the 2:1 image fills the panel's width, centred vertically; its colour is the frame's (RGB)
  EXPECT_EQ(img.pixel(c.x + c.width / 2, c.y + c.height / 2), (Rgb{200, 100, 40}));
  EXPECT_EQ(img.pixel(c.x + c.width / 2, c.y + 20), (Rgb{255, 255, 255}));  // above the image
  const auto missing = value_or_throw(r.frame(2));
  EXPECT_EQ(missing.pixel(c.x + c.width / 2, c.y + 30), (Rgb{236, 236, 236}));  // "no image"
  PictureOptions none;
  none.camera = "none";
  EXPECT_FALSE(value_or_throw(EpisodeRenderer::create(e, none)).camera_panel());
  PictureOptions unknown;
  unknown.camera = "head_cam";
  const auto bad = EpisodeRenderer::create(e, unknown);
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().to_string().find("no camera 'head_cam'"), std::string::npos);
  EXPECT_NE(bad.status().to_string().find("episode cam"), std::string::npos);
}

TEST(EpisodePictureTest, SheetAndVideoShowTheChosenFrames) {
  const auto ds = write_dataset("preview_sheet", {shard::synthetic_hand_episode("h", {.num_frames = 9, .num_points = 64})});
  const auto e = value_or_throw(ds.episode(0));
  SheetOptions s;
  s.count = 5;
  s.columns = 3;
  s.picture.panel_px = 100;
  const auto sheet = value_or_throw(episode_sheet(e, s));
  EXPECT_EQ(sheet.width, 3 * 200);
  EXPECT_EQ(sheet.height, 24 + 2 * (EpisodeRenderer::kLabelPx + 100));
  s.frames = {0, 9};
  const auto bad = episode_sheet(e, s);
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().to_string().find("frame 9 out of range"), std::string::npos);

  const auto dir = test_support::scratch_dir("preview_video");
  VideoOptions vo;
  vo.picture.panel_px = 100;
  EXPECT_EQ(value_or_throw(episode_video(e, dir / "all.mp4", vo)), 9);
  vo.first = 2;
  vo.last = 6;
  vo.fps = 5;
  EXPECT_EQ(value_or_throw(episode_video(e, dir / "part.mp4", vo)), 5);
  for (const auto& [name, frames, fps] : {std::tuple{"all.mp4", 9, 15.0}, std::tuple{"part.mp4", 5, 5.0}}) {
    cv::VideoCapture cap((dir / name).string());
    ASSERT_TRUE(cap.isOpened()) << name;
    int n = 0;
    cv::Mat m;
    while (cap.read(m)) {
      EXPECT_EQ(m.cols, 200);
      EXPECT_EQ(m.rows, EpisodeRenderer::kLabelPx + 100);
      ++n;
    }
    EXPECT_EQ(n, frames) << name;
    EXPECT_NEAR(cap.get(cv::CAP_PROP_FPS), fps, 0.01) << name;
  }
  vo.last = 9;
  EXPECT_FALSE(episode_video(e, dir / "bad.mp4", vo).is_ok());
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.mp4"));
}

TEST(PairPictureTest, StagesFollowTheSamplersRecordedTransforms) {
  shard::ExampleDatasetOptions x;
  x.gripper_episodes = 1;
  x.hand_episodes = 1;
  x.episode.num_frames = 12;
  x.episode.num_points = 64;
  const auto dir = test_support::scratch_dir("preview_pairs");
  value_or_throw(shard::write_example_dataset(dir.string(), x));
  const auto ds = value_or_throw(shard::Dataset::open(dir.string()));
  pairs::SamplerOptions so;
  so.seed = 3;
  const auto sampler = value_or_throw(pairs::PairSampler::create(ds, so));
  for (int64_t k = 0; k < 4; ++k) {
    const auto pic = value_or_throw(pair_picture(sampler, k, {}));
    pairs::PairBatch batch;
    sampler.prepare_batch(1, &batch);
    ASSERT_TRUE(sampler.fill(k, &batch, 0).is_ok());
    const pairs::PairInfo& info = batch.info[0];
    EXPECT_EQ(pic.info.spec.start_frame, info.spec.start_frame);
    EXPECT_EQ(pic.info.spec.goal_frame, info.spec.goal_frame);
    const int rows = info.valid[0] + info.valid[1];
    ASSERT_EQ(pic.panels.size(), size_t(6 * rows));
    EXPECT_EQ(pic.image.height, 24 + 18 + rows * 240);
    for (const PairPanel& p : pic.panels) {
      EXPECT_TRUE(info.valid[index_of(p.side)]);
      EXPECT_EQ(p.frame, p.goal == info.spec.reversed ? info.spec.start_frame : info.spec.goal_frame);
      // the drawn frame's origin is where the stage's transform puts the wrist: the axes start there
      geometry::Sim3 T;
      if (p.stage == PairStage::kNormalized) T = info.normalization[index_of(p.side)];
      if (p.stage == PairStage::kAugmented) T = info.total(p.side);
      const Eigen::Vector3d o = T.apply(Eigen::Vector3d::Zero());
      const Eigen::Vector3d ex = T.apply(Eigen::Vector3d::UnitX()) - o;
      // a point 0.5 axis lengths along the drawn x axis is red, unless x runs along the line of sight
      const double axis = (p.viewport.project(o + 1e-3 * ex) - p.viewport.project(o)).norm();
      if (axis < 0.3 * 1e-3 * ex.norm() * p.viewport.px_per_m) continue;
      int red = 0;
      for (double t = 0.3; t < 0.8; t += 0.1) {
        // the stored stage's axis length, carried through T
        const Rgb c = pixel(pic.image, p.viewport.project(o + t * 0.05 * ex));
        red += c == render::axis_colour(0);
      }
      EXPECT_GT(red, 0) << int(p.stage) << " " << p.goal;
    }
    // the augmented stage's emitted points are the sampler's: A∘N of the stored start cloud
    for (const Side s : kSides) {
      if (!info.valid[index_of(s)] || info.duplicated[index_of(s)]) continue;
      const auto ep = value_or_throw(sampler.episode(info.spec.episode));
      const int f = info.spec.reversed ? info.spec.goal_frame : info.spec.start_frame;
      const auto stored = ep->points(f, s);
      const float* emitted = batch.start_at(0, s);
      const Eigen::Vector3d q = info.total(s).apply(Eigen::Vector3d(stored[0], stored[1], stored[2]));
      EXPECT_NEAR(q.x(), emitted[0], 1e-4);
      EXPECT_NEAR(q.z(), emitted[2], 1e-4);
    }
  }
}

TEST(GridTest, OneCellPerEmbodimentAtAValidFrame) {
  shard::ExampleDatasetOptions x;
  x.gripper_episodes = 2;
  x.hand_episodes = 2;
  x.episode.num_frames = 12;
  x.episode.num_points = 64;
  const auto dir = test_support::scratch_dir("preview_grid");
  value_or_throw(shard::write_example_dataset(dir.string(), x));
  const auto ds = value_or_throw(shard::Dataset::open(dir.string()));
  GridOptions o;
  o.picture.view = render::named_view("top").value();
  o.picture.axis_length_m = 0.04;
  const Grid g = value_or_throw(dataset_grid(ds, o));
  ASSERT_EQ(g.cells.size(), 2u);
  EXPECT_NE(g.cells[0].embodiment, g.cells[1].embodiment);
  for (const GridCell& c : g.cells) {
    const auto e = value_or_throw(ds.episode(c.episode));
    EXPECT_EQ(e.embodiment(), c.embodiment);
    // the frame shows every side the episode ever has valid
    for (const Side s : kSides) {
      bool ever = false;
      for (int f = 0; f < e.num_frames(); ++f) ever |= e.valid(f, s);
      EXPECT_EQ(e.valid(c.frame, s), ever) << c.embodiment;
      if (!ever) continue;
      ASSERT_TRUE(c.viewport[index_of(s)]);
      const render::Viewport& v = *c.viewport[index_of(s)];
      EXPECT_TRUE(c.rect.contains(v.panel.x, v.panel.y));
      // the wrist's x axis is drawn in this cell, and so is the first point
      EXPECT_EQ(pixel(g.image, v.project({0.02, 0, 0})), render::axis_colour(0)) << c.embodiment;
      const auto p = e.points(c.frame, s);
      EXPECT_NE(pixel(g.image, v.project({p[0], p[1], p[2]})), (Rgb{255, 255, 255})) << c.embodiment;
    }
  }
  EXPECT_EQ(g.image.width, 2 * std::max(g.cells[0].rect.width, g.cells[1].rect.width));
}

}  // namespace
}  // namespace gala::preview
