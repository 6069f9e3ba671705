// Tests of the EgoDex reader and converter on files written in the native layout in code:
// synthetic MANO keypoints placed in an ARKit-like world, fitted back and converted.
#include "temp_dir.h"
#include "deadline.h"
#include "tool_run.h"
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <set>
#include <opencv2/videoio.hpp>

#include "../human/test_util.h"
#include "core/file.h"
#include "human/egodex.h"
#include "human/hand_frame.h"
#include "io/egodex_file.h"
#include "shard/reader.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;

// cleaned up when the test process exits
fs::path temp_dir(const std::string& name) { return gala::test_support::scratch_dir("egodex_" + name); }

const HumanModels& models() {
  static const HumanModels m = value_or_throw(HumanModels::synthetic());
  return m;
}

void put_f32(hid_t loc, const std::string& name, std::vector<hsize_t> dims, const std::vector<float>& v) {
  hid_t sp = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
  hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  hid_t ds = H5Dcreate2(loc, name.c_str(), H5T_IEEE_F32LE, sp, lcpl, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Dclose(ds);
  H5Pclose(lcpl);
  H5Sclose(sp);
}
void put_str_attr(hid_t obj, const char* name, const std::string& value) {
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  hid_t sp = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(obj, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
  const char* c = value.c_str();
  H5Awrite(a, t, &c);
  H5Aclose(a);
  H5Sclose(sp);
  H5Tclose(t);
}

Eigen::Matrix4d world_camera(int f, bool arkit_axes) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() =
      (Eigen::AngleAxisd(0.3 + 0.02 * f, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(0.5 + 0.01 * f, 1.4, -0.2);
  if (arkit_axes) T = T * Eigen::Vector4d(1, -1, -1, 1).asDiagonal();  // the same camera, ARKit axes
  return T;
}

// the true camera-frame keypoints of each hand in frame f
human::Keypoints21 true_keypoints(Side side, int f) {
  human::ManoParams p = human::testing::example_params(models().get(side), 0.15 * f + index_of(side), 0.5);
  if (side == Side::kLeft) p.trans.x() -= 0.2;
  return human::mano_keypoints(models().get(side), p);
}

struct EgoDexSpec {
  int frames = 16;
  bool confidences = true;
  std::vector<int> low_confidence_frames;  // right hand
  bool arkit_axes = false;
  std::string drop_dataset;  // a dataset left out
  bool bad_shape = false;    // rightHand stored as (N, 16)
  int nan_camera_frame = -1;
  bool nan_right_hand = false;  // every right-hand joint NaN on every frame
  std::vector<std::pair<std::string, std::string>> attrs = {{"llm_description", "pour water into the cup"},
                                                            {"llm_description2", "pour water back"},
                                                            {"which_llm_description", "2"},
                                                            {"llm_type", "reversible"}};
};

std::string write_egodex(const fs::path& path, const EgoDexSpec& s) {
  fs::create_directories(path.parent_path());
  hid_t f = H5Fcreate(path.string().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const hsize_t N = hsize_t(s.frames);
  std::vector<float> cam(N * 16);
  for (int t = 0; t < s.frames; ++t) {
    Eigen::Matrix<double, 4, 4, Eigen::RowMajor> T = world_camera(t, s.arkit_axes);
    if (t == s.nan_camera_frame) T(0, 3) = std::nan("");
    for (int i = 0; i < 16; ++i) cam[size_t(t) * 16 + size_t(i)] = float(T.data()[i]);
  }
  put_f32(f, "transforms/camera", {N, 4, 4}, cam);
  put_f32(f, "camera/intrinsic", {3, 3}, {736.6339f, 0, 960, 0, 736.6339f, 540, 0, 0, 1});
  for (const Side side : kSides) {
    const Side hs = side;
    const auto names = human::egodex_keypoint_joints(hs);
    std::vector<std::vector<float>> poses(21, std::vector<float>(N * 16));
    for (int t = 0; t < s.frames; ++t) {
      const human::Keypoints21 kp = true_keypoints(side, t);
      for (int k = 0; k < 21; ++k) {
        Eigen::Matrix4d Tcj = Eigen::Matrix4d::Identity();
        Tcj.topLeftCorner<3, 3>() =
            Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
        Tcj.topRightCorner<3, 1>() = kp.row(k).transpose();
        const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> Twj = world_camera(t, false) * Tcj;
        for (int i = 0; i < 16; ++i)
          poses[size_t(k)][size_t(t) * 16 + size_t(i)] =
              side == Side::kRight && s.nan_right_hand ? NAN : float(Twj.data()[i]);
      }
    }
    for (int k = 0; k < 21; ++k) {
      const std::string name = "transforms/" + names[size_t(k)];
      if (name == s.drop_dataset) continue;
      if (s.bad_shape && k == 0 && side == Side::kRight)
        put_f32(f, name, {N, 16}, poses[size_t(k)]);
      else
        put_f32(f, name, {N, 4, 4}, poses[size_t(k)]);
      if (s.confidences) {
        std::vector<float> c(N, 0.9f);
        if (side == Side::kRight)
          for (int t : s.low_confidence_frames) c[size_t(t)] = 0.1f;
        put_f32(f, "confidences/" + names[size_t(k)], {N}, c);
      }
    }
    for (const auto& n : human::egodex_unused_joints(hs)) put_f32(f, "transforms/" + n, {N, 4, 4}, poses[0]);
  }
  put_f32(f, "transforms/leftShoulder", {N, 4, 4}, cam);  // body joints are ignored
  for (const auto& [k, v] : s.attrs) put_str_attr(f, k.c_str(), v);
  H5Fclose(f);
  return path.string();
}

TEST(EgoDexFile, JointsAreMovedIntoTheCameraFrame) {
  const fs::path d = temp_dir("read");
  for (bool arkit : {false, true}) {
    EgoDexSpec s;
    s.arkit_axes = arkit;
    const EgoDexFile f = value_or_throw(read_egodex_file(write_egodex(d / "task" / "3.hdf5", s)));
    EXPECT_EQ(f.num_frames, 16);
    EXPECT_EQ(f.converted_from_arkit_axes, arkit);
    ASSERT_TRUE(f.intrinsics.has_value());
    EXPECT_NEAR(f.intrinsics->cx, 960, 1e-9);
    EXPECT_TRUE(f.has_confidences[0]);
    for (const Side side : kSides)
      for (int t : {0, 7, 15}) {
        const human::Keypoints21 kp = true_keypoints(side, t);
        EXPECT_LT((f.hands[size_t(side)][size_t(t)].keypoints - kp).cwiseAbs().maxCoeff(), 2e-6 * 10)
            << "side " << side << " frame " << t << " arkit " << arkit;
        EXPECT_NEAR(f.hands[size_t(side)][size_t(t)].confidence[3], 0.9, 1e-6);
      }
    EXPECT_EQ(f.description.text, "pour water back");
    EXPECT_EQ(f.description.attribute, "llm_description2");
  }
  // older files: no confidences (all 1)
  EgoDexSpec old;
  old.confidences = false;
  old.attrs = {{"description", "open the drawer"}, {"type", "basic"}};
  const EgoDexFile f = value_or_throw(read_egodex_file(write_egodex(d / "task" / "4.hdf5", old)));
  EXPECT_FALSE(f.has_confidences[1]);
  EXPECT_EQ(f.hands[1][0].confidence[5], 1.0);
  EXPECT_EQ(f.description.text, "open the drawer");
  EXPECT_EQ(f.description.attribute, "description");
  fs::remove_all(d);
}

TEST(EgoDexFile, DescriptionSelection) {
  using J = nlohmann::json;
  auto pick = [](const J& a) { return select_egodex_description(a); };
  EXPECT_EQ(pick(J{{"llm_description", "a"},
                   {"llm_description2", "b"},
                   {"which_llm_description", "1"},
                   {"llm_type", "reversible"}})
                .text,
            "a");
  EXPECT_EQ(pick(J{{"llm_description", "a"},
                   {"llm_description2", "b"},
                   {"which_llm_description", 2},
                   {"llm_type", "reversible"}})
                .attribute,
            "llm_description2");
  // not reversible: the first description whatever `which` says
  EXPECT_EQ(
      pick(
          J{{"llm_description", "a"}, {"llm_description2", "b"}, {"which_llm_description", "2"}, {"llm_type", "basic"}})
          .text,
      "a");
  // new names win over old ones; old names alone
  EXPECT_EQ(pick(J{{"llm_description", "new"}, {"description", "old"}}).text, "new");
  EXPECT_EQ(pick(J{{"description", "old"}, {"description2", "old2"}, {"type", "reversible"}}).text, "old");
  EXPECT_EQ(pick(J{{"description", "old"}, {"description2", "old2"}, {"which_description", "2"}}).text, "old2");
  const EgoDexDescription none = pick(J::object());
  EXPECT_EQ(none.text, "");
  EXPECT_EQ(none.attribute, "");
}

TEST(EgoDexConvert, FitsWithinTwoMillimetresAndMasksLowConfidence) {
  const fs::path d = temp_dir("convert");
  EgoDexSpec s;
  s.low_confidence_frames = {5, 6};
  const std::string path = write_egodex(d / "part3" / "pour" / "12.hdf5", s);
  EgoDexConvertOptions eo;
  HumanConvertOptions o;
  const shard::Episode e = value_or_throw(convert_egodex(path, models(), eo, o));
  EXPECT_EQ(e.id, "part3_pour_12");  // <split>_<task>_<k>
  EXPECT_EQ(e.dataset, "egodex");
  EXPECT_EQ(e.language, "pour water back");
  EXPECT_DOUBLE_EQ(e.fps, 30);
  const auto& fit = e.attributes["fit"];
  int within = 0, fitted = 0;
  for (const Side side : kSides) {
    const auto& sa = fit[to_string(side)];
    for (int t = 0; t < 16; ++t) {
      const bool low = side == Side::kRight && (t == 5 || t == 6);
      EXPECT_EQ(e.is_valid(t, side), !low) << "side " << side << " frame " << t;
      if (low) {
        EXPECT_EQ(sa["status"][t], int(human::FitStatus::kLowConfidence));
        continue;
      }
      ++fitted;
      const double r = sa["residual_mm"][t];
      within += r < 2.0;
      // the wrist pose follows the hand frame of the true keypoints
      bool ok = false;
      const Eigen::Isometry3d T = human::hand_frame_from_keypoints(true_keypoints(side, t), side, &ok);
      const double* P = e.pose_at(t, side).data();
      EXPECT_LT((Eigen::Vector3d(P[3], P[7], P[11]) - T.translation()).norm(), 0.004);
      EXPECT_LT((Eigen::Vector3d(P[0], P[4], P[8]) - T.rotation().col(0)).norm(), 0.1);
    }
  }
  EXPECT_GE(within, int(0.95 * fitted)) << within << " of " << fitted << " frames within 2 mm";
  EXPECT_EQ(fit["status_names"][3], "low-confidence");
  // the masked frames, by side and reason, for the run summary
  EXPECT_EQ(e.attributes["masked"], nlohmann::json::parse(R"({"right": {"low-confidence": 2}})"));
  // a stricter residual threshold marks more frames invalid
  eo.fit.max_residual_mm = 1e-4;
  const shard::Episode strict = value_or_throw(convert_egodex(path, models(), eo, o));
  int valid = 0;
  for (uint8_t v : strict.valid) valid += v;
  EXPECT_EQ(valid, 0);
  EXPECT_EQ(strict.attributes["fit"]["right"]["status"][0], int(human::FitStatus::kHighResidual));
  fs::remove_all(d);
}

TEST(EgoDexConvert, CameraFramesFromThePairedVideo) {
  const fs::path d = temp_dir("video");
  EgoDexSpec s;
  s.frames = 4;
  const std::string path = write_egodex(d / "wipe" / "2.hdf5", s);
  {
    cv::VideoWriter w((d / "wipe" / "2.mp4").string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 30,
                      cv::Size(640, 360));
    ASSERT_TRUE(w.isOpened());
    for (int f = 0; f < 4; ++f) w.write(cv::Mat(360, 640, CV_8UC3, cv::Scalar(10, 50 * f, 90)));
  }
  HumanConvertOptions o;
  o.images = true;
  o.image_width = 320;
  const shard::Episode e = value_or_throw(convert_egodex(path, models(), {}, o));
  ASSERT_EQ(e.cameras.size(), 1u);
  EXPECT_EQ(e.cameras[0].height, 180);
  for (const auto& j : e.cameras[0].jpeg) EXPECT_FALSE(j.empty());
  // camera/intrinsic refers to the video's own size: halved with the image
  EXPECT_NEAR(e.cameras[0].intrinsics.fx, 736.6339 / 2, 1e-3);
  EXPECT_NEAR(e.cameras[0].intrinsics.cx, (960 + 0.5) / 2 - 0.5, 1e-9);
  fs::remove_all(d);
}

TEST(EgoDexConvert, AHandThatIsNaNEverywhereIsMaskedAndReported) {
  const fs::path d = temp_dir("nanhand");
  EgoDexSpec s;
  s.frames = 8;
  s.nan_right_hand = true;
  const std::string path = write_egodex(d / "part1" / "task" / "0.hdf5", s);
  const shard::Episode e = value_or_throw(convert_egodex(path, models(), {}, {}));
  for (int t = 0; t < s.frames; ++t) {
    EXPECT_TRUE(e.is_valid(t, Side::kLeft)) << t;
    EXPECT_FALSE(e.is_valid(t, Side::kRight)) << t;
  }
  EXPECT_EQ(e.attributes["masked"], nlohmann::json::parse(R"({"right": {"non-finite": 8}})"));
  // the tool says so in its summary (a warning: the hand has no cloud at all)
  const auto r = gala::test_support::run_tool("gala-convert egodex " + path + " -o " + (d / "out").string() +
                                              " --synthetic-mano -q");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("warning: masked: " + path +
                       ", episode part1_task_0: right hand masked on 8 of 8 frames (non-finite 8)"),
            std::string::npos)
      << r.out;
  fs::remove_all(d);
}

TEST(EgoDexConvert, TruncatedFileFailsNamingItAndDoesNotHang) {
  const fs::path d = temp_dir("truncated");
  const std::string path = write_egodex(d / "part1" / "task" / "0.hdf5", EgoDexSpec{.frames = 4});
  const std::string whole = value_or_throw(read_file(path));
  for (const size_t cut : {size_t(1), size_t(512), whole.size() / 4, whole.size() / 2, whole.size() - 1}) {
    ASSERT_TRUE(write_file_atomic(path, std::string_view(whole).substr(0, cut)).is_ok());
    const Status st = gala::testing::within_deadline(60, "convert_egodex on a truncated file",
                                                     [&] { return convert_egodex(path, models(), {}, {}).status(); });
    ASSERT_FALSE(st.is_ok()) << "cut at " << cut;
    EXPECT_EQ(st.where().path, path) << st.to_string();
  }
  fs::remove_all(d);
}

TEST(EgoDexConvert, BadInputsHaveClearMessages) {
  const fs::path d = temp_dir("bad");
  auto error_of = [&](const EgoDexSpec& s, const std::string& name) {
    const auto r = convert_egodex(write_egodex(d / "t" / (name + ".hdf5"), s), models(), {}, {});
    return r.is_ok() ? std::string("ok") : r.status().to_string();
  };
  auto has = [](const std::string& msg, const std::string& want) {
    EXPECT_NE(msg.find(want), std::string::npos) << msg << "\n  expected: " << want;
  };
  EgoDexSpec missing;
  missing.drop_dataset = "transforms/leftHand";
  has(error_of(missing, "missing"), "hand 'left' is missing: no dataset 'transforms/leftHand'");
  EgoDexSpec joint;
  joint.drop_dataset = "transforms/rightIndexFingerTip";
  has(error_of(joint, "joint"), "joint 'rightIndexFingerTip' of the right hand is missing");
  EgoDexSpec shape;
  shape.bad_shape = true;
  has(error_of(shape, "shape"), "dataset 'transforms/rightHand' has shape (16, 16), expected (N, 4, 4)");
  EgoDexSpec nan;
  nan.nan_camera_frame = 4;
  has(error_of(nan, "nan"), "camera pose is not finite");
  has(error_of(nan, "nan2"), "frame 4, field transforms/camera");
  {
    // write without the camera: a file that is not EgoDex
    const std::string p = (d / "t" / "nocam.hdf5").string();
    hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    put_f32(f, "transforms/leftHand", {1, 4, 4}, std::vector<float>(16, 0.f));
    H5Fclose(f);
    const auto r = read_egodex_file(p);
    ASSERT_FALSE(r.is_ok());
    has(r.status().to_string(), "not an EgoDex file: no dataset 'transforms/camera'");
  }
  // images need the paired video
  HumanConvertOptions o;
  o.images = true;
  const auto r = convert_egodex(write_egodex(d / "t" / "novideo.hdf5", EgoDexSpec{}), models(), {}, o);
  ASSERT_FALSE(r.is_ok());
  has(r.status().to_string(), "novideo.mp4");
  fs::remove_all(d);
}

int run_tool(const std::string& args, std::string* out) {
  const auto r = gala::test_support::run_tool(args);
  *out += r.out;
  return r.code;
}

TEST(EgoDexConvertTool, PartsGiveTheBytesOfOneJobAndPassGalaCheck) {
  const fs::path d = temp_dir("tool");
  EgoDexSpec s;
  s.frames = 8;
  // the same task in two splits, as EgoDex's part1…part5 have
  write_egodex(d / "raw" / "part1" / "task_a" / "0.hdf5", s);
  write_egodex(d / "raw" / "part2" / "task_a" / "0.hdf5", s);
  const std::string in = "'" + (d / "raw").string() + "/*/*/*.hdf5'";
  const std::string common = " --synthetic-mano --group-size 1 -q --min-confidence 0.3 --max-residual-mm 8";
  std::string out;
  ASSERT_EQ(run_tool("gala-convert egodex " + in + " -o " + (d / "one").string() + common, &out), 0) << out;
  for (int part = 0; part < 2; ++part)
    ASSERT_EQ(run_tool("gala-convert egodex " + in + " -o " + (d / "two").string() + common + " --part " +
                           std::to_string(part) + "/2",
                       &out),
              0)
        << out;
  ASSERT_EQ(run_tool("gala-convert merge " + (d / "two").string(), &out), 0) << out;
  int shards = 0;
  for (const auto& f : fs::directory_iterator(d / "one")) {
    if (f.path().extension() != ".gshard") continue;
    ++shards;
    EXPECT_EQ(*read_file(f.path().string()), *read_file((d / "two" / f.path().filename()).string())) << f.path();
  }
  EXPECT_EQ(shards, 2);
  // ids keep the split: no collision between the two task_a/0 files
  const auto ds = *shard::Dataset::open((d / "one").string());
  std::set<std::string> ids;
  for (int64_t e = 0; e < ds.num_episodes(); ++e) ids.insert(ds.episode(e)->id());
  EXPECT_EQ(ids, (std::set<std::string>{"part1_task_a_0", "part2_task_a_0"}));
  out.clear();
  EXPECT_EQ(run_tool("gala-check " + (d / "one").string(), &out), 0) << out;
  out.clear();
  EXPECT_EQ(
      run_tool("gala-convert egodex " + in + " -o " + (d / "u").string() + " -q --synthetic-mano --min-confidence 2",
               &out),
      2)
      << out;
  fs::remove_all(d);
}

}  // namespace
}  // namespace gala::io
