// describe.h and render.h, the library behind gala-embodiment: what the description says
// against what the model and clouds are, reference poses, the axes check on correct and
// wrong frames (and on every shipped spec), the renderer's projection, and PNG bytes that a
// real decoder reads back pixel for pixel.
#include "embodiment/describe.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <numbers>
#include <random>

#include "arm_hand_model.h"
#include "core/rng.h"
#include "embodiment/render.h"
#include "test_util.h"
#include "tiny_hand.h"

namespace gala::embodiment {
namespace {

namespace fs = std::filesystem;
using testing::shipped;
using testing::TempDir;

std::shared_ptr<const Embodiment> load_or_die(const fs::path& p) {
  auto e = Embodiment::load(p);
  EXPECT_TRUE(e.is_ok()) << e.status().to_string();
  return e.is_ok() ? *e : nullptr;
}

std::shared_ptr<const Embodiment> tiny(const TempDir& dir, const std::string& frame = "{}",
                                       const std::string& side = "right") {
  return load_or_die(testing::write_tiny_hand(dir.path(), frame, side));
}

const JointDescription* find_joint(const EmbodimentDescription& d, const std::string& name) {
  for (const auto& j : d.joints)
    if (j.name == name) return &j;
  return nullptr;
}

const AxisFinding* finding(const AxesReport& r, const std::string& axis) {
  for (const auto& f : r.findings)
    if (f.axis == axis) return &f;
  return nullptr;
}

TEST(DescribeTest, JointsLimitsRulesAndTreeAreTheModels) {
  TempDir dir("describe_tiny");
  auto e = tiny(dir);
  ASSERT_TRUE(e);
  const EmbodimentDescription d = describe(*e);
  EXPECT_EQ(d.name, "tinyhand");
  EXPECT_EQ(d.kind, "dexterous_hand");
  EXPECT_EQ(d.points, 800);
  for (const auto& tj : testing::kTinyJoints) {
    const JointDescription* j = find_joint(d, tj.name);
    ASSERT_NE(j, nullptr) << tj.name;
    EXPECT_STREQ(to_string(j->type), tj.type);
    EXPECT_TRUE(j->limited);
    EXPECT_DOUBLE_EQ(j->lower, tj.lower) << tj.name;
    EXPECT_DOUBLE_EQ(j->upper, tj.upper) << tj.name;
    EXPECT_STREQ(joint_unit(j->type), std::string(tj.type) == "prismatic" ? "m" : "rad");
  }
  // the ring follows the middle finger by the URDF's mimic tag, the pad by the spec's coupling
  const JointDescription* ring = find_joint(d, "ring_joint");
  EXPECT_TRUE(ring->mimic);
  EXPECT_EQ(ring->follows, "middle_joint");
  EXPECT_DOUBLE_EQ(ring->multiplier, 0.9);
  EXPECT_DOUBLE_EQ(ring->offset, 0.05);
  EXPECT_EQ(ring->rule_source, "model");
  const JointDescription* pad = find_joint(d, "pad_joint");
  EXPECT_TRUE(pad->mimic);
  EXPECT_EQ(pad->follows, "middle_joint");
  EXPECT_DOUBLE_EQ(pad->multiplier, 0.002);
  EXPECT_EQ(pad->rule_source, "spec");
  EXPECT_FALSE(find_joint(d, "index_joint")->mimic);
  EXPECT_EQ(find_joint(d, "index_joint")->axis, Eigen::Vector3d(0, -1, 0));
  // tree: middle_tip hangs on middle through the fixed middle_tip_joint, middle on palm
  auto index_of_link = [&](const std::string& n) {
    return int(std::find(d.links.begin(), d.links.end(), n) - d.links.begin());
  };
  const int tip = index_of_link("middle_tip");
  ASSERT_LT(tip, int(d.links.size()));
  EXPECT_EQ(d.links[d.link_parent[tip]], "middle");
  EXPECT_EQ(d.joints[d.link_joint[tip]].name, "middle_tip_joint");
  EXPECT_EQ(d.joints[d.link_joint[tip]].type, JointType::kFixed);
  EXPECT_EQ(d.links[d.link_parent[index_of_link("middle")]], "palm");
  EXPECT_EQ(d.link_parent[index_of_link("wrist")], -1);

  // the printout says the same
  const std::string text = format_description(d);
  EXPECT_NE(text.find("index_joint (revolute) -> index"), std::string::npos) << text;
  EXPECT_NE(text.find("[-0.2, 1.6] rad"), std::string::npos) << text;
  EXPECT_NE(text.find("[0, 0.004] m"), std::string::npos) << text;
  EXPECT_NE(text.find("ring_joint = 0.9 * middle_joint + 0.05   (model mimic)"), std::string::npos) << text;
  EXPECT_NE(text.find("pad_joint = 0.002 * middle_joint + 0   (spec couplings)"), std::string::npos) << text;
  EXPECT_NE(text.find("gripper: none"), std::string::npos);
}

TEST(DescribeTest, MjcfWeldedBodiesHangBelowTheirParents) {
  TempDir dir("describe_mjcf_twin");
  auto e = load_or_die(test_support::write_arm_hand_mjcf(dir.path(), ""));
  ASSERT_TRUE(e);
  const EmbodimentDescription d = describe(*e);
  auto at = [&](const std::string& n) { return int(std::find(d.links.begin(), d.links.end(), n) - d.links.begin()); };
  // the palm is welded to link3 and finger2_tip to finger2 (no joint), yet both have their parent
  for (const auto& [child, parent] : {std::pair{"palm", "link3"}, std::pair{"finger2_tip", "finger2"}}) {
    ASSERT_GE(d.link_parent[at(child)], 0) << child;
    EXPECT_EQ(d.links[d.link_parent[at(child)]], parent) << child;
    EXPECT_EQ(d.link_joint[at(child)], -1) << child;
  }
  EXPECT_EQ(d.link_parent[at("base")], -1);
  const std::string text = format_description(d);
  EXPECT_NE(text.find("a3 (revolute) -> link3\n  |           `-- (welded) -> palm\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("welded bodies"), std::string::npos) << text;
}

TEST(DescribeTest, PartsAndExtentAreTheClouds) {
  TempDir dir("describe_extent");
  auto e = tiny(dir);
  ASSERT_TRUE(e);
  const EmbodimentDescription d = describe(*e);
  ASSERT_EQ(d.sides.size(), 1u);
  const SideDescription& s = d.sides[0];
  EXPECT_EQ(s.side, Side::kRight);
  EXPECT_EQ(s.root_link, "wrist");
  ASSERT_EQ(s.parts.size(), 10u);
  int total = 0;
  for (size_t p = 0; p < s.parts.size(); ++p) {
    EXPECT_EQ(s.parts[p].part, int(p));
    EXPECT_EQ(s.parts[p].link, e->spec().side(Side::kRight).links[p]);
    EXPECT_EQ(s.parts[p].points, e->cloud(Side::kRight).allocation()[p]);
    total += s.parts[p].points;
  }
  EXPECT_EQ(total, 800);
  EXPECT_TRUE(s.parts[3].tip);   // index_tip
  EXPECT_FALSE(s.parts[2].tip);  // index
  // the extent is the zero-pose cloud's, and that cloud lies on the geometry
  auto zero = posed_cloud(*e, Side::kRight, e->neutral());
  ASSERT_TRUE(zero.is_ok());
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (const auto& p : zero->points) {
    lo = lo.cwiseMin(p.cast<double>());
    hi = hi.cwiseMax(p.cast<double>());
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_DOUBLE_EQ(s.extent_min[a], lo[a]);
    EXPECT_DOUBLE_EQ(s.extent_max[a], hi[a]);
    // 800 samples reach within a few millimetres of the surfaces' bounds, never beyond
    EXPECT_GE(s.extent_min[a], testing::kTinyMin[a] - 1e-6) << a;
    EXPECT_LE(s.extent_min[a], testing::kTinyMin[a] + 0.004) << a;
    EXPECT_LE(s.extent_max[a], testing::kTinyMax[a] + 1e-6) << a;
    EXPECT_GE(s.extent_max[a], testing::kTinyMax[a] - 0.004) << a;
  }
  // JSON carries the same numbers
  const nlohmann::json j = to_json(d);
  EXPECT_DOUBLE_EQ(j["sides"]["right"]["extent"]["max"][0].get<double>(), s.extent_max.x());
  EXPECT_EQ(j["sides"]["right"]["parts"][3]["link"], "index_tip");
  EXPECT_EQ(j["sides"]["right"]["T_root_common"][0][0].get<double>(), 1.0);
}

TEST(DescribeTest, ReferencePoses) {
  TempDir dir("describe_poses");
  auto e = tiny(dir);
  ASSERT_TRUE(e);
  const KinematicModel& m = e->model();
  const auto mid = reference_pose(*e, ReferencePose::kMid);
  const auto lim = reference_pose(*e, ReferencePose::kLimit);
  const auto closing = closing_pose(*e);
  const int index = m.find_position("index_joint"), thumb = m.find_position("thumb_joint");
  EXPECT_DOUBLE_EQ(mid[index], 0.7);
  EXPECT_DOUBLE_EQ(mid[thumb], 0.6);
  EXPECT_DOUBLE_EQ(lim[index], 1.6);  // the limit farther from 0
  EXPECT_DOUBLE_EQ(lim[thumb], 1.2);
  EXPECT_DOUBLE_EQ(closing[index], 1.6);
  EXPECT_EQ(reference_pose(*e, ReferencePose::kZero), e->neutral());

  // a gripper block: mid = half closed, limit = closed
  auto g = load_or_die(shipped("robotiq_2f85"));
  ASSERT_TRUE(g);
  const int f = g->model().find_position("finger_joint");
  EXPECT_DOUBLE_EQ(reference_pose(*g, ReferencePose::kMid)[f], 0.405);
  EXPECT_DOUBLE_EQ(reference_pose(*g, ReferencePose::kLimit)[f], 0.81);
  EXPECT_DOUBLE_EQ(closing_pose(*g)[f], 0.81);

  // the Fourier hand's ranges are negative: its limit pose curls the fingers (lower limits)
  auto fh = load_or_die(shipped("fourier_hand_right"));
  ASSERT_TRUE(fh);
  EXPECT_DOUBLE_EQ(reference_pose(*fh, ReferencePose::kLimit)[fh->model().find_position("R_index_proximal_joint")],
                   -1.57);
  // an abduction joint (±0.175) stays at 0 in the closing pose
  auto xh = load_or_die(shipped("xhand_right"));
  ASSERT_TRUE(xh);
  EXPECT_DOUBLE_EQ(closing_pose(*xh)[xh->model().find_position("right_hand_index_bend_joint")], 0.0);
  EXPECT_DOUBLE_EQ(closing_pose(*xh)[xh->model().find_position("right_hand_index_joint1")], 1.92);
}

TEST(AxesCheckTest, CorrectFramePassesWithMeasuredAngles) {
  TempDir dir("axes_ok");
  auto e = tiny(dir);
  ASSERT_TRUE(e);
  auto r = check_axes(*e, Side::kRight);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_TRUE(r->ok());
  const AxisFinding* x = finding(*r, "+x");
  const AxisFinding* z = finding(*r, "+z");
  const AxisFinding* y = finding(*r, "+y");
  ASSERT_TRUE(x && z && y);
  EXPECT_TRUE(x->checked && z->checked && y->checked);
  EXPECT_LT(x->angle_deg, 1.0);  // the finger tips' centroid lies on +x
  EXPECT_LT(z->angle_deg, 1.0);  // curling moves them straight up
  EXPECT_NE(x->message.find("thumb thumb_tip left out, named"), std::string::npos) << x->message;
  EXPECT_NE(x->message.find("ok"), std::string::npos);
  EXPECT_NE(y->message.find("on -y"), std::string::npos) << y->message;
  EXPECT_TRUE(r->has_suggestion);
  EXPECT_TRUE(r->suggestion_snapped);
  EXPECT_EQ(r->suggested_x_axis, Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(r->suggested_z_axis, Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(r->first_failure(), nullptr);
}

TEST(AxesCheckTest, RotatedAboutZFailsOnXAndSuggestsTheFrame) {
  TempDir dir("axes_rotz");
  auto e = tiny(dir, "{rpy: [0, 0, 1.5707963267948966]}");
  ASSERT_TRUE(e);
  auto r = check_axes(*e, Side::kRight);
  ASSERT_TRUE(r.is_ok());
  EXPECT_FALSE(r->ok());
  const AxisFinding* x = finding(*r, "+x");
  EXPECT_FALSE(x->ok);
  EXPECT_NEAR(x->angle_deg, 90, 1.0);
  EXPECT_NEAR(x->direction.y(), -1, 0.01);  // the fingers lie along common -y
  EXPECT_NE(x->message.find("FAIL"), std::string::npos);
  ASSERT_NE(r->first_failure(), nullptr);
  EXPECT_EQ(r->first_failure()->axis, "+x");
  // +z is untouched by a turn about z
  EXPECT_TRUE(finding(*r, "+z")->ok);
  // the suggestion is the root frame's own axes, the frame that passes
  EXPECT_EQ(r->suggested_x_axis, Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(r->suggested_z_axis, Eigen::Vector3d(0, 0, 1));
}

TEST(AxesCheckTest, UpsideDownFailsOnZAndAMirroredSideOnY) {
  TempDir dir("axes_flip");
  auto e = tiny(dir, "{x_axis: [1, 0, 0], z_axis: [0, 0, -1]}");
  ASSERT_TRUE(e);
  auto r = check_axes(*e, Side::kRight);
  ASSERT_TRUE(r.is_ok());
  EXPECT_TRUE(finding(*r, "+x")->ok);
  EXPECT_FALSE(finding(*r, "+z")->ok);
  EXPECT_NEAR(finding(*r, "+z")->angle_deg, 180, 1.0);
  EXPECT_EQ(r->first_failure()->axis, "+z");

  // the right hand's model declared as a left side: thumb on -y where a left one is on +y
  TempDir dir2("axes_left");
  auto l = tiny(dir2, "{}", "left");
  ASSERT_TRUE(l);
  auto rl = check_axes(*l, Side::kLeft);
  ASSERT_TRUE(rl.is_ok());
  EXPECT_TRUE(finding(*rl, "+x")->ok);
  EXPECT_TRUE(finding(*rl, "+z")->ok);
  EXPECT_FALSE(finding(*rl, "+y")->ok);
  EXPECT_NE(finding(*rl, "+y")->message.find("a left hand's thumb belongs on +y"), std::string::npos);
  // and there is no right side to check
  EXPECT_FALSE(check_axes(*l, Side::kRight).is_ok());
}

TEST(AxesCheckTest, EveryShippedSpecPasses) {
  int sides = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(GALA_SOURCE_DIR) / "embodiments")) {
    if (!fs::exists(entry.path() / "embodiment.yaml")) continue;
    auto e = load_or_die(entry.path());
    ASSERT_TRUE(e) << entry.path();
    for (Side s : {Side::kLeft, Side::kRight}) {
      if (!e->has_side(s)) continue;
      ++sides;
      auto r = check_axes(*e, s);
      ASSERT_TRUE(r.is_ok()) << entry.path();
      EXPECT_TRUE(r->ok()) << entry.path() << "\n" << format_axes_report(*r);
      for (const auto& f : r->findings) {
        EXPECT_TRUE(f.checked) << entry.path() << ": " << f.message;
        if (f.axis != "+y") {
          EXPECT_LT(f.angle_deg, 5.0) << entry.path() << ": " << f.message;
        }
      }
      // the shipped frames are what the measurement suggests
      EXPECT_TRUE(r->suggestion_snapped) << entry.path();
      const Eigen::Matrix3d R = e->spec().side(s).T_root_common.linear();
      EXPECT_TRUE(r->suggested_x_axis.isApprox(R.col(0), 1e-9)) << entry.path();
      EXPECT_TRUE(r->suggested_z_axis.isApprox(R.col(2), 1e-9)) << entry.path();
    }
  }
  EXPECT_EQ(sides, 6);
}

TEST(AxesCheckTest, GripperPadsCloseInTheXYPlane) {
  auto g = load_or_die(shipped("robotiq_2f85"));
  ASSERT_TRUE(g);
  auto r = check_axes(*g, Side::kRight);
  ASSERT_TRUE(r.is_ok());
  EXPECT_TRUE(r->ok());
  EXPECT_LT(finding(*r, "+z")->angle_deg, 1.0);
  EXPECT_NE(finding(*r, "+z")->message.find("gripper open -> closed"), std::string::npos);
  EXPECT_EQ(finding(*r, "+y"), nullptr);  // no thumb rule for a gripper
}

// ---- rendering ----

TEST(RenderTest, EveryPointProjectsInsideItsPanelOntoAPaintedPixel) {
  TempDir dir("render_tiny");
  auto e = tiny(dir);
  ASSERT_TRUE(e);
  auto cloud = posed_cloud(*e, Side::kRight, reference_pose(*e, ReferencePose::kMid));
  ASSERT_TRUE(cloud.is_ok());
  RenderOptions o;
  auto layout = fit_layout({&*cloud}, o);
  ASSERT_TRUE(layout.is_ok());
  EXPECT_EQ(layout->width(), 3 * 400 + 240);
  EXPECT_EQ(layout->height(), 400 + 24);
  const Image img = render_cloud(*cloud, e->cloud(Side::kRight).part_names(), *layout, "tiny");
  ASSERT_EQ(img.width, 1440);
  ASSERT_EQ(img.height, 424);
  const std::array<uint8_t, 3> bg = o.background;
  for (int v = 0; v < 3; ++v) {
    const View view = View(v);
    const int x0 = v * o.panel_px;
    for (const auto& p : cloud->points) {
      const Eigen::Vector2d px = layout->project(view, p.cast<double>());
      const int x = int(std::lround(px.x())), y = int(std::lround(px.y()));
      ASSERT_GE(x, x0 + 31);
      ASSERT_LT(x, x0 + o.panel_px - 31);
      ASSERT_GE(y, o.title_px + 31);
      ASSERT_LT(y, o.title_px + o.panel_px - 31);
      EXPECT_NE(img.pixel(x, y), bg) << to_string(view) << " at " << x << "," << y;
    }
    // the panel's top-right corner is empty
    EXPECT_EQ(img.pixel(x0 + o.panel_px - 8, o.title_px + 8), bg) << to_string(view);
  }
  // the top view maps +x to the right and +y up, at the same scale as the side view
  const Eigen::Vector2d a = layout->project(View::kTop, {0, 0, 0}), b = layout->project(View::kTop, {0.01, 0.02, 0});
  EXPECT_NEAR(b.x() - a.x(), 0.01 * layout->px_per_m, 1e-9);
  EXPECT_NEAR(b.y() - a.y(), -0.02 * layout->px_per_m, 1e-9);
  const Eigen::Vector2d c = layout->project(View::kFront, {0, 0.01, 0.02});
  const Eigen::Vector2d o0 = layout->project(View::kFront, {0, 0, 0});
  EXPECT_NEAR(c.x() - o0.x(), 0.01 * layout->px_per_m, 1e-9);
  EXPECT_NEAR(c.y() - o0.y(), -0.02 * layout->px_per_m, 1e-9);
  // the common x axis is drawn red from the origin in the top view
  const Eigen::Vector2d mid_x = layout->project(View::kTop, {0.5 * layout->scale_bar_m, 0, 0});
  const auto red = img.pixel(int(std::lround(mid_x.x())), int(std::lround(mid_x.y())));
  EXPECT_EQ(red, (std::array<uint8_t, 3>{220, 0, 0}));
}

TEST(RenderTest, ScaleBarIsARoundLengthNotOverAQuarterPanel) {
  PosedCloud c;
  c.points = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(0.2f, 0.01f, 0.01f)};
  c.parts = {0, 0};
  auto l = fit_layout({&c});
  ASSERT_TRUE(l.is_ok());
  // half extent 0.1 m over 200 − 32 px: 1680 px/m; a quarter panel is 0.0595 m → 5 cm
  EXPECT_NEAR(l->px_per_m, 168 / 0.1, 1e-3);  // 0.2f is not exactly 0.2
  EXPECT_DOUBLE_EQ(l->scale_bar_m, 0.05);
  RenderOptions bad;
  bad.panel_px = 10;
  EXPECT_FALSE(fit_layout({&c}, bad).is_ok());
}

TEST(RenderTest, PngDecodesToTheSamePixels) {
  for (int kind = 0; kind < 3; ++kind) {
    Image img;
    img.width = kind == 2 ? 1 : 301;
    img.height = kind == 2 ? 1 : 77;
    img.rgb.assign(size_t(img.width) * img.height * 3, 255);
    std::mt19937 rng(7 + kind);
    if (kind == 0)  // noise: literals
      for (auto& v : img.rgb) v = uint8_t(rng());
    if (kind == 1)  // flat with a few stripes
      for (int y = 10; y < 20; ++y)
        for (int x = 0; x < img.width; ++x) img.rgb[(size_t(y) * img.width + x) * 3 + 1] = uint8_t(x % 7 * 30);
    const std::string png = value_or_throw(encode_png(img));
    const cv::Mat raw(1, int(png.size()), CV_8UC1, const_cast<char*>(png.data()));
    const cv::Mat dec = cv::imdecode(raw, cv::IMREAD_COLOR);
    ASSERT_FALSE(dec.empty()) << kind;
    ASSERT_EQ(dec.cols, img.width);
    ASSERT_EQ(dec.rows, img.height);
    int diff = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        const cv::Vec3b bgr = dec.at<cv::Vec3b>(y, x);
        const auto rgb = img.pixel(x, y);
        diff += bgr[2] != rgb[0] || bgr[1] != rgb[1] || bgr[0] != rgb[2];
      }
    EXPECT_EQ(diff, 0) << kind;
    if (kind == 1) {
      EXPECT_LT(png.size(), img.rgb.size() / 10);  // flat images compress
    }
  }
}

TEST(RenderTest, RenderEmbodimentWritesThreePosesPerSide) {
  TempDir dir("render_files");
  auto e = load_or_die(shipped("robotiq_2f85"));
  ASSERT_TRUE(e);
  auto files = render_embodiment(*e, dir.path() / "views");
  ASSERT_TRUE(files.is_ok()) << files.status().to_string();
  ASSERT_EQ(files->size(), 3u);
  const char* poses[3] = {"zero", "mid", "limit"};
  for (int k = 0; k < 3; ++k) {
    const auto& f = (*files)[size_t(k)];
    EXPECT_EQ(f.path, dir.path() / "views" / (std::string("robotiq_2f85-right-") + poses[k] + ".png"));
    const cv::Mat m = cv::imread(f.path.string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(m.empty()) << f.path;
    EXPECT_EQ(m.cols, 1440);
    EXPECT_EQ(m.rows, 424);
    // the three poses share one layout, so the open and closed pictures compare directly
    EXPECT_EQ(f.layout.px_per_m, (*files)[0].layout.px_per_m);
  }
  // the closed gripper's pads sit nearer the middle (y = 0) than the open one's: count
  // painted pixels of the pad colours far out along y in the top view
  auto pad_pixels_far_out = [&](const std::string& path, const RenderLayout& l) {
    const cv::Mat m = cv::imread(path, cv::IMREAD_COLOR);
    int n = 0;
    const auto c5 = part_colour(5), c10 = part_colour(10);  // the two finger pads
    const double y_px = 0.03 * l.px_per_m;                  // 3 cm from the axis
    const Eigen::Vector2d o = l.project(View::kTop, Eigen::Vector3d::Zero());
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < l.options.panel_px; ++x) {
        if (std::abs(y - o.y()) < y_px) continue;
        const cv::Vec3b p = m.at<cv::Vec3b>(y, x);
        for (const auto& c : {c5, c10}) {
          // shaded by depth: a multiple (0.6–1) of the part colour
          const double s = c[0] ? p[2] / double(c[0]) : 0;
          if (s >= 0.59 && s <= 1.01 && std::abs(p[1] - s * c[1]) < 2.5 && std::abs(p[0] - s * c[2]) < 2.5) ++n;
        }
      }
    return n;
  };
  const int open = pad_pixels_far_out((*files)[0].path.string(), (*files)[0].layout);
  const int closed = pad_pixels_far_out((*files)[2].path.string(), (*files)[2].layout);
  EXPECT_GT(open, 50);
  EXPECT_EQ(closed, 0);
}

}  // namespace
}  // namespace gala::embodiment
