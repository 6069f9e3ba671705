// gala-embodiment run as a user would: the printout and JSON against the model and the
// clouds (a tiny hand written here and every shipped spec), --check's exit codes and the
// axis it names, --render's files, sizes and pixels, usage errors, and the real Allegro
// hand from the dex-urdf collection when the test models are present.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "../embodiment/tiny_hand.h"
#include "embodiment/describe.h"
#include "temp_dir.h"
#include "tool_run.h"

namespace {

namespace fs = std::filesystem;
namespace ge = gala::embodiment;
using gala::test_support::run_tool;
using gala::test_support::ToolRun;

const fs::path kShipped = fs::path(GALA_SOURCE_DIR) / "embodiments";

// the JSON a run prints, without the "gala-embodiment: ..." lines of stderr mixed in
nlohmann::json run_json(const std::string& args, int expected_code = 0) {
  const ToolRun r = run_tool("gala-embodiment " + args + " --json");
  EXPECT_EQ(r.code, expected_code) << r.out;
  std::string json;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("gala-embodiment: ", 0) != 0) json += line + "\n";
  try {
    return nlohmann::json::parse(json);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not JSON: " << e.what() << "\n" << r.out;
    return {};
  }
}

std::vector<fs::path> shipped_specs() {
  std::vector<fs::path> out;
  for (const auto& entry : fs::directory_iterator(kShipped))
    if (fs::exists(entry.path() / "embodiment.yaml")) out.push_back(entry.path());
  std::sort(out.begin(), out.end());
  return out;
}

const nlohmann::json* joint_json(const nlohmann::json& j, const std::string& name) {
  for (const auto& o : j["embodiment"]["joints"])
    if (o["name"] == name) return &o;
  return nullptr;
}

TEST(EmbodimentToolTest, TinyHandJsonIsTheModelAndTheCloud) {
  const fs::path dir = gala::test_support::scratch_dir("embtool_tiny");
  const fs::path spec = ge::testing::write_tiny_hand(dir);
  const nlohmann::json j = run_json(dir.string());
  ASSERT_TRUE(j.contains("embodiment"));
  for (const auto& tj : ge::testing::kTinyJoints) {
    const nlohmann::json* o = joint_json(j, tj.name);
    ASSERT_NE(o, nullptr) << tj.name;
    EXPECT_EQ((*o)["type"], tj.type);
    EXPECT_EQ((*o)["unit"], std::string(tj.type) == "prismatic" ? "m" : "rad");
    EXPECT_DOUBLE_EQ((*o)["lower"].get<double>(), tj.lower);
    EXPECT_DOUBLE_EQ((*o)["upper"].get<double>(), tj.upper);
  }
  // mimic from the URDF, coupling from the spec
  const auto& mimic = j["embodiment"]["mimic"];
  ASSERT_EQ(mimic.size(), 2u);
  std::map<std::string, nlohmann::json> rules;
  for (const auto& m : mimic) rules[m["joint"]] = m;
  EXPECT_EQ(rules["ring_joint"]["follows"], "middle_joint");
  EXPECT_EQ(rules["ring_joint"]["source"], "model");
  EXPECT_DOUBLE_EQ(rules["ring_joint"]["multiplier"].get<double>(), 0.9);
  EXPECT_EQ(rules["pad_joint"]["source"], "spec");
  EXPECT_DOUBLE_EQ(rules["pad_joint"]["multiplier"].get<double>(), 0.002);
  // the extent is the min/max of the zero-pose cloud the library poses
  auto e = ge::Embodiment::load(spec);
  ASSERT_TRUE(e.is_ok());
  auto cloud = ge::posed_cloud(**e, gala::Side::kRight, (*e)->neutral());
  ASSERT_TRUE(cloud.is_ok());
  const auto& side = j["embodiment"]["sides"]["right"];
  for (int a = 0; a < 3; ++a) {
    float lo = 1e9f, hi = -1e9f;
    for (const auto& p : cloud->points) {
      lo = std::min(lo, p[a]);
      hi = std::max(hi, p[a]);
    }
    EXPECT_DOUBLE_EQ(side["extent"]["min"][a].get<double>(), double(lo)) << a;
    EXPECT_DOUBLE_EQ(side["extent"]["max"][a].get<double>(), double(hi)) << a;
    EXPECT_NEAR(hi, ge::testing::kTinyMax[a], 0.004) << a;
  }
  int points = 0;
  for (const auto& p : side["parts"]) points += p["points"].get<int>();
  EXPECT_EQ(points, 800);
  EXPECT_EQ(side["root_link"], "wrist");

  // the text names the tree, limits and rules
  const ToolRun t = run_tool("gala-embodiment " + dir.string());
  EXPECT_EQ(t.code, 0) << t.out;
  EXPECT_NE(t.out.find("thumb_joint (revolute) -> thumb"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("[0, 1.2] rad"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("pad_joint = 0.002 * middle_joint + 0   (spec couplings)"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("x  [+0.00"), std::string::npos) << t.out;
}

TEST(EmbodimentToolTest, ShippedSpecsPrintTheModelsJointsAndPassTheCheck) {
  for (const fs::path& dir : shipped_specs()) {
    SCOPED_TRACE(dir.string());
    const nlohmann::json j = run_json(dir.string());
    auto e = ge::Embodiment::load(dir);
    ASSERT_TRUE(e.is_ok());
    const ge::KinematicModel& m = (*e)->model();
    int movable = 0;
    for (const auto& ji : m.joints()) {
      const nlohmann::json* o = joint_json(j, ji.name);
      ASSERT_NE(o, nullptr) << ji.name;
      if (ji.type == ge::JointType::kFixed) continue;
      ++movable;
      EXPECT_EQ((*o)["limited"].get<bool>(), ji.limited) << ji.name;
      if (ji.limited) {
        EXPECT_DOUBLE_EQ((*o)["lower"].get<double>(), ji.lower) << ji.name;
        EXPECT_DOUBLE_EQ((*o)["upper"].get<double>(), ji.upper) << ji.name;
      }
      EXPECT_EQ((*o).contains("mimic"), ji.mimic_of >= 0) << ji.name;
    }
    EXPECT_EQ(movable, m.num_positions());
    EXPECT_EQ(j["embodiment"]["gripper"].is_null(), !(*e)->spec().gripper.has_value());
    for (const auto& [side, s] : j["embodiment"]["sides"].items()) {
      int points = 0;
      for (const auto& p : s["parts"]) points += p["points"].get<int>();
      EXPECT_EQ(points, (*e)->num_points()) << side;
    }
    const ToolRun c = run_tool("gala-embodiment " + dir.string() + " --check");
    EXPECT_EQ(c.code, 0) << c.out;
    EXPECT_NE(c.out.find(": pass"), std::string::npos) << c.out;
    EXPECT_EQ(c.out.find("FAIL"), std::string::npos) << c.out;
  }
  // a known limit as the docs give it
  const ToolRun x = run_tool("gala-embodiment " + (kShipped / "xhand_right").string());
  EXPECT_NE(x.out.find("right_hand_index_joint1       revolute    [0, 1.92] rad"), std::string::npos) << x.out;
  const ToolRun g = run_tool("gala-embodiment " + (kShipped / "robotiq_2f85").string());
  EXPECT_NE(g.out.find("finger_joint: open 0 rad, closed 0.81 rad"), std::string::npos) << g.out;
}

TEST(EmbodimentToolTest, CheckFailsOnAFrameTurned90DegreesAboutZ) {
  // the tiny hand, common frame turned about z
  const fs::path dir = gala::test_support::scratch_dir("embtool_rotz");
  ge::testing::write_tiny_hand(dir, "{rpy: [0, 0, 1.5707963267948966]}");
  const ToolRun r = run_tool("gala-embodiment " + dir.string() + " --check");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("+x FAIL"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("gala-embodiment: error: axes check failed on +x (angle "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("°), side right, " + (dir / "embodiment.yaml").string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("x_axis: [1, 0, 0], z_axis: [0, 0, 1]"), std::string::npos) << r.out;
  const nlohmann::json j = run_json(dir.string() + " --check", 1);
  EXPECT_FALSE(j["check"]["ok"].get<bool>());
  EXPECT_EQ(j["check"]["sides"][0]["findings"][0]["axis"], "+x");
  EXPECT_FALSE(j["check"]["sides"][0]["findings"][0]["ok"].get<bool>());
  EXPECT_NEAR(j["check"]["sides"][0]["findings"][0]["angle_deg"].get<double>(), 90, 1.0);

  // the shipped XHand with its frame turned the same way: common x = the old y
  const fs::path xdir = gala::test_support::scratch_dir("embtool_xhand_rotz");
  std::ifstream in(kShipped / "xhand_right" / "embodiment.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const std::string from = "      x_axis: [0, 0, 1]";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "      x_axis: [0, -1, 0]");
  text.replace(text.find("model: model.urdf"), 17, "model: " + (kShipped / "xhand_right" / "model.urdf").string());
  std::ofstream(xdir / "embodiment.yaml") << text;
  const ToolRun x = run_tool("gala-embodiment " + xdir.string() + " --check");
  EXPECT_EQ(x.code, 1) << x.out;
  EXPECT_NE(x.out.find("axes check failed on +x"), std::string::npos) << x.out;
  EXPECT_NE(x.out.find("x_axis: [0, 0, 1], z_axis: [1, 0, 0]"), std::string::npos) << x.out;
}

TEST(EmbodimentToolTest, RenderWritesThreeDocumentedPicturesPerSide) {
  const fs::path dir = gala::test_support::scratch_dir("embtool_render");
  const fs::path spec = ge::testing::write_tiny_hand(dir / "spec");
  const nlohmann::json j = run_json((dir / "spec").string() + " --render " + (dir / "views").string());
  ASSERT_EQ(j["render"].size(), 3u);
  EXPECT_FALSE(j.contains("embodiment"));  // --render alone prints no description
  auto e = ge::Embodiment::load(spec);
  ASSERT_TRUE(e.is_ok());
  const char* poses[3] = {"zero", "mid", "limit"};
  const ge::ReferencePose ref[3] = {ge::ReferencePose::kZero, ge::ReferencePose::kMid, ge::ReferencePose::kLimit};
  for (int k = 0; k < 3; ++k) {
    const auto& f = j["render"][k];
    const fs::path png = dir / "views" / (std::string("tinyhand-right-") + poses[k] + ".png");
    EXPECT_EQ(f["path"], png.string());
    EXPECT_EQ(f["pose"], poses[k]);
    const cv::Mat m = cv::imread(png.string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(m.empty()) << png;
    // documented size: 3 panels of 400 px + a 240 px legend, 400 px + a 24 px title
    EXPECT_EQ(m.cols, 1440);
    EXPECT_EQ(m.rows, 424);
    EXPECT_EQ(f["width"], 1440);
    EXPECT_EQ(f["height"], 424);
    // the documented projection of the top view (x right, y up): the cloud point nearest
    // the cloud's centroid lands on a painted pixel, the panel's corner stays background
    auto cloud = ge::posed_cloud(**e, gala::Side::kRight, ge::reference_pose(**e, ref[k]));
    ASSERT_TRUE(cloud.is_ok());
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& p : cloud->points) centroid += p.cast<double>();
    centroid /= double(cloud->points.size());
    Eigen::Vector3d nearest = cloud->points[0].cast<double>();
    for (const auto& p : cloud->points)
      if ((p.cast<double>() - centroid).norm() < (nearest - centroid).norm()) nearest = p.cast<double>();
    const double s = f["px_per_m"].get<double>();
    const Eigen::Vector3d c(f["center"][0].get<double>(), f["center"][1].get<double>(), f["center"][2].get<double>());
    const int col = int(std::lround(199.5 + s * (nearest.x() - c.x())));
    const int row = int(std::lround(24 + 199.5 - s * (nearest.y() - c.y())));
    const cv::Vec3b white(255, 255, 255);
    EXPECT_NE(m.at<cv::Vec3b>(row, col), white) << poses[k] << " at " << col << "," << row;
    EXPECT_EQ(m.at<cv::Vec3b>(24 + 5, 400 - 6), white) << poses[k];
    EXPECT_EQ(m.at<cv::Vec3b>(m.rows - 3, 400 - 6), white) << poses[k];
    // the three poses differ (the fingers move), the layout does not
    EXPECT_EQ(f["px_per_m"], j["render"][0]["px_per_m"]);
  }
  const cv::Mat zero = cv::imread((dir / "views" / "tinyhand-right-zero.png").string());
  const cv::Mat limit = cv::imread((dir / "views" / "tinyhand-right-limit.png").string());
  EXPECT_GT(cv::norm(zero, limit, cv::NORM_L1), 0.0);

  // --panel sets the size
  const ToolRun r = run_tool("gala-embodiment " + (dir / "spec").string() + " --render " + (dir / "small").string() +
                             " --panel 200");
  EXPECT_EQ(r.code, 0) << r.out;
  const cv::Mat small = cv::imread((dir / "small" / "tinyhand-right-mid.png").string());
  EXPECT_EQ(small.cols, 3 * 200 + 240);
  EXPECT_EQ(small.rows, 200 + 24);
}

TEST(EmbodimentToolTest, UsageAndErrors) {
  EXPECT_EQ(run_tool("gala-embodiment").code, 2);
  const ToolRun bogus = run_tool("gala-embodiment x --bogus");
  EXPECT_EQ(bogus.code, 2);
  EXPECT_NE(bogus.out.find("gala-embodiment: error:"), std::string::npos) << bogus.out;
  EXPECT_EQ(run_tool("gala-embodiment x --panel 10").code, 2);
  EXPECT_EQ(run_tool("gala-embodiment a b").code, 2);
  const ToolRun help = run_tool("gala-embodiment --help");
  EXPECT_EQ(help.code, 0);
  for (const char* opt : {"--json", "--render", "--check", "--panel", "--describe", "--no-cache"})
    EXPECT_NE(help.out.find(opt), std::string::npos) << opt;

  const fs::path dir = gala::test_support::scratch_dir("embtool_errors");
  const ToolRun missing = run_tool("gala-embodiment " + (dir / "nothing").string());
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.out.find("gala-embodiment: error: embodiment spec not found, " + (dir / "nothing").string()),
            std::string::npos)
      << missing.out;
  // a spec naming a link the model lacks: the key and the file
  ge::testing::write_tiny_hand(dir / "bad");
  std::ofstream(dir / "bad" / "embodiment.yaml")
      << ge::testing::tiny_hand_spec("{}").replace(ge::testing::tiny_hand_spec("{}").find("root_link: wrist"), 16,
                                                   "root_link: elbow");
  const ToolRun bad = run_tool("gala-embodiment " + (dir / "bad").string() + " --check");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("gala-embodiment: error: invalid embodiment spec: /sides/right/root_link"), std::string::npos)
      << bad.out;
  EXPECT_NE(bad.out.find("elbow"), std::string::npos) << bad.out;
  EXPECT_NE(bad.out.find((dir / "bad" / "embodiment.yaml").string()), std::string::npos) << bad.out;
}

TEST(EmbodimentToolTest, RealAllegroHandPassesTheCheckWithItsFrame) {
  const fs::path allegro = ge::testing::test_models_dir() / "dex-urdf/robots/hands/allegro_hand";
  if (!fs::exists(allegro / "allegro_hand_right.urdf"))
    GTEST_SKIP() << "the dex-urdf test models are missing: no " << allegro.string()
                 << " (set GALA_TEST_MODELS to the folder holding dex-urdf/)";
  const fs::path dir = gala::test_support::scratch_dir("embtool_allegro");
  std::ofstream(dir / "embodiment.yaml") << ge::testing::allegro_right_spec(allegro);
  const ToolRun ok = run_tool("gala-embodiment " + dir.string() + " --check --describe");
  EXPECT_EQ(ok.code, 0) << ok.out;
  EXPECT_NE(ok.out.find("axes check, side right: pass"), std::string::npos) << ok.out;
  // 16 joints, the Allegro's limits (joint_12.0 is the thumb's rotation, 0.263 … 1.396 rad)
  EXPECT_NE(ok.out.find("joints (16 movable)"), std::string::npos) << ok.out;
  EXPECT_NE(ok.out.find("[0.263, 1.396] rad"), std::string::npos) << ok.out;
  // the thumb is found without a name: the tip farthest from the others
  EXPECT_NE(ok.out.find("thumb link_15.0_tip left out, farthest from the other tips"), std::string::npos) << ok.out;
  // the wrist's own frame (fingers along its +z) fails on +x and names the right frame
  std::ofstream(dir / "embodiment.yaml") << ge::testing::allegro_right_spec(allegro, "{}");
  const ToolRun wrong = run_tool("gala-embodiment " + dir.string() + " --check");
  EXPECT_EQ(wrong.code, 1) << wrong.out;
  EXPECT_NE(wrong.out.find("axes check failed on +x"), std::string::npos) << wrong.out;
  EXPECT_NE(wrong.out.find("x_axis: [0, 0, 1], z_axis: [1, 0, 0]"), std::string::npos) << wrong.out;
}

}  // namespace
