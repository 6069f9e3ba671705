// LeRobot datasets written in the test (v2.1 and v3.0, Parquet through Arrow, MP4 through
// OpenCV), read end to end: joint values → the clouds Embodiment::compute_cloud gives
// for them, arm forward kinematics as the wrist pose, timestamps, language and ids per
// episode, v3.0 files split into their episodes, camera frames at the rows' timestamps,
// a GR-1-style dataset with modality.json driving both shipped Fourier hands with
// wrist-pose columns, and the messages of damaged datasets.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>

#include "../embodiment/arm_hand_model.h"
#include "core/log.h"
#include "geometry/transform.h"
#include "io/lerobot.h"
#include "io/lerobot_parquet.h"
#include "lerobot_fixture.h"
#include "temp_dir.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;
namespace emb = gala::embodiment;
namespace ts = gala::test_support;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

fs::path scratch(const std::string& tag) { return ts::scratch_dir("lerobot_" + tag); }

std::shared_ptr<const emb::Embodiment> load(const fs::path& spec) {
  return value_or_throw(emb::Embodiment::load(spec));
}

/// The cloud compute_cloud gives for one row of named values (q from the spec's sources).
std::vector<float> expected_cloud(const emb::Embodiment& e, Side side, const std::vector<std::string>& names,
                                  const std::vector<double>& row) {
  std::vector<double> q = e.neutral();
  for (const auto& src : e.joint_sources()) {
    const auto it = std::find(names.begin(), names.end(), src.source);
    if (it == names.end()) throw std::runtime_error("no column " + src.source);
    q[size_t(e.model().find_position(src.joint))] = src.scale * row[size_t(it - names.begin())] + src.offset;
  }
  auto ws = e.make_workspace();
  std::vector<float> xyz(size_t(e.num_points()) * 3);
  std::vector<uint8_t> parts(size_t(e.num_points()));
  throw_if_error(e.compute_cloud(q, side, *ws, xyz, parts));
  return xyz;
}

double max_diff(std::span<const float> a, const std::vector<float>& b) {
  double worst = 0;
  for (size_t i = 0; i < b.size(); ++i) worst = std::max(worst, double(std::abs(a[i] - b[i])));
  return worst;
}

/// The mean BGR colour of a stored JPEG.
cv::Scalar mean_colour(const std::string& jpeg) {
  const cv::Mat img = cv::imdecode(std::vector<uchar>(jpeg.begin(), jpeg.end()), cv::IMREAD_COLOR);
  return cv::mean(img);
}

void expect_colour(const std::string& jpeg, const cv::Scalar& want, const std::string& what) {
  const cv::Scalar got = mean_colour(jpeg);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], want[c], 5.5) << what << ", channel " << c;
}

// ---------------------------------------------------------------------------------------
// v2.1: arm + hand, columns by info.json names, arm FK wrist pose, video per episode

double arm_value(int64_t e, int f, int i) { return 0.1 * double(e) + 0.07 * f + 0.05 * i; }

ts::LrSpec arm_spec(const std::string& version) {
  ts::LrSpec s;
  s.version = version;
  s.state_names = s.action_names = {"a1", "a2", "a3", "f1", "f2"};
  s.state = arm_value;
  s.action = [](int64_t e, int f, int i) { return arm_value(e, f + 1, i); };
  s.episodes = {{0, 6, "pick the cube", 0}, {1, 8, "open the drawer", 1}};
  s.video = true;
  return s;
}

TEST(LeRobotTest, V21EpisodeGivesTheCloudsPosesTimesAndFramesOfItsRows) {
  const fs::path dir = scratch("v21");
  const auto e = load(ts::write_arm_hand(dir / "spec", "    wrist_pose: {from: kinematics}\n"));
  const fs::path root = ts::write_lerobot(dir / "toy_v21", arm_spec("v2.1"));
  const LeRobotDataset ds = value_or_throw(load_lerobot_dataset(root));
  EXPECT_EQ(ds.version, "v2.1");
  EXPECT_EQ(ds.fps, 20);
  ASSERT_EQ(ds.episodes.size(), 2u);
  EXPECT_THAT(ds.video_keys, ElementsAre("observation.images.ego_view"));

  LeRobotOptions o;
  o.episode.embodiments = {e};
  o.images = true;
  o.video.width = 0;
  const shard::Episode ep = value_or_throw(read_lerobot_episode(ds, 1, o));
  EXPECT_EQ(ep.id, "toy_v21_episode_000001");
  EXPECT_EQ(ep.dataset, "toy_v21");
  EXPECT_EQ(ep.language, "open the drawer");
  EXPECT_EQ(ep.source_path, ts::lr_v21_data_file(root, 1).string());
  EXPECT_EQ(ep.fps, 20);
  EXPECT_EQ(ep.pose_frame, "world");
  ASSERT_EQ(ep.num_frames(), 8);
  EXPECT_THAT(ep.state_names, ElementsAre("a1", "a2", "a3", "f1", "f2"));
  EXPECT_THAT(ep.action_names, ElementsAre("action.a1", "action.a2", "action.a3", "action.f1", "action.f2"));
  EXPECT_EQ(ep.attributes["lerobot"]["episode_index"], 1);
  EXPECT_EQ(ep.attributes["lerobot"]["codebase_version"], "v2.1");
  const std::vector<std::string> names = {"a1", "a2", "a3", "f1", "f2"};
  for (int f = 0; f < 8; ++f) {
    EXPECT_DOUBLE_EQ(ep.timestamps_s[size_t(f)], double(float(f / 20.0))) << f;
    std::vector<double> row;
    for (int i = 0; i < 5; ++i) row.push_back(double(float(arm_value(1, f, i))));  // float32 in the file
    for (int i = 0; i < 5; ++i) EXPECT_EQ(ep.state[size_t(f) * 5 + size_t(i)], float(row[size_t(i)]));
    EXPECT_EQ(ep.action[size_t(f) * 5], float(arm_value(1, f + 1, 0)));
    EXPECT_LT(max_diff(ep.points_at(f, Side::kRight), expected_cloud(*e, Side::kRight, names, row)), 1e-6) << f;
    const Eigen::Isometry3d want = ts::arm_hand_T_base_palm(row[0], row[1], row[2]) * ts::arm_hand_T_root_common();
    const Eigen::Isometry3d got = geometry::load_pose(ep.pose_at(f, Side::kRight));
    EXPECT_LT((got.translation() - want.translation()).norm(), 1e-9) << f;
    EXPECT_LT(ts::rotation_angle_between(got.linear(), want.linear()), 1e-9) << f;
  }
  // the camera: frame f is the video frame at timestamp f, in its colours
  ASSERT_EQ(ep.cameras.size(), 1u);
  EXPECT_EQ(ep.cameras[0].name, "ego_view");
  EXPECT_EQ(ep.cameras[0].width, 64);
  ASSERT_EQ(ep.cameras[0].jpeg.size(), 8u);
  for (int f = 0; f < 8; ++f) expect_colour(ep.cameras[0].jpeg[size_t(f)], ts::frame_colour(1, f), "frame " + std::to_string(f));
  EXPECT_EQ(ep.attributes["cameras"]["ego_view"]["video_key"], "observation.images.ego_view");

  // the other episode: its own task and rows
  const shard::Episode ep0 = value_or_throw(read_lerobot_episode(ds, 0, o));
  EXPECT_EQ(ep0.language, "pick the cube");
  EXPECT_EQ(ep0.num_frames(), 6);
  EXPECT_EQ(ep0.state[5], float(arm_value(0, 1, 0)));
}

TEST(LeRobotTest, IndexNamesAndAnExplicitPrefix) {
  const fs::path dir = scratch("names");
  const fs::path root = ts::write_lerobot(dir / "ds", arm_spec("v2.1"));
  const LeRobotDataset ds = value_or_throw(load_lerobot_dataset(root));
  LeRobotColumns c;
  c.feature_names = false;
  const JointLog log = value_or_throw(read_lerobot_joint_log(ds, 0, c));
  EXPECT_THAT(log.native_state, ElementsAre("observation.state.0", "observation.state.1", "observation.state.2",
                                            "observation.state.3", "observation.state.4"));
  EXPECT_THAT(log.native_action, ElementsAre("action.0", "action.1", "action.2", "action.3", "action.4"));
  EXPECT_EQ(log.find("next.done"), -1);  // bookkeeping is not a value column
  EXPECT_EQ(log.find("frame_index"), -1);
  EXPECT_EQ(log.rows(), 6);
  EXPECT_FLOAT_EQ(float(log.at(2, log.find("observation.state.3"))), float(arm_value(0, 2, 3)));
}

// ---------------------------------------------------------------------------------------
// v3.0: many episodes per data and video file

double v3_value(int64_t e, int f, int i) { return 0.05 * double(e) + 0.02 * f + 0.01 * i; }

TEST(LeRobotTest, V30SplitsMultiEpisodeFilesIntoTheirEpisodes) {
  const fs::path dir = scratch("v30");
  const auto e = load(ts::write_arm_hand(dir / "spec", "    wrist_pose: {from: kinematics}\n"));
  ts::LrSpec s = arm_spec("v3.0");
  s.state = v3_value;
  s.action = v3_value;
  // two data files: episodes 0+1, then 2; lengths across row groups of 4
  s.episodes = {{0, 7, "stack the cups", 0}, {1, 5, "wipe the table", 1}, {2, 9, "stack the cups", 0}};
  const fs::path root = ts::write_lerobot(dir / "toy_v30", s);
  const LeRobotDataset ds = value_or_throw(load_lerobot_dataset(root));
  EXPECT_TRUE(ds.v3());
  ASSERT_EQ(ds.episodes.size(), 3u);
  EXPECT_EQ(ds.tasks.at(1), "wipe the table");
  EXPECT_EQ(ds.episodes[1].data_file, root / "data" / "chunk-000" / "file-000.parquet");
  EXPECT_EQ(ds.episodes[2].data_file, root / "data" / "chunk-000" / "file-001.parquet");
  EXPECT_DOUBLE_EQ(ds.episodes[1].videos[0].from_s, 7 / 20.0);

  LeRobotOptions o;
  o.episode.embodiments = {e};
  o.images = true;
  const std::vector<std::string> names = {"a1", "a2", "a3", "f1", "f2"};
  for (const auto& want : s.episodes) {
    const shard::Episode ep = value_or_throw(read_lerobot_episode(ds, want.index, o));
    const std::string what = "episode " + std::to_string(want.index);
    EXPECT_EQ(ep.id, fmt::format("toy_v30_episode_{:06d}", want.index)) << what;
    EXPECT_EQ(ep.language, want.task) << what;
    ASSERT_EQ(ep.num_frames(), want.frames) << what;
    EXPECT_EQ(ep.timestamps_s.front(), 0) << what;
    for (int f = 0; f < want.frames; ++f) {
      std::vector<double> row;
      for (int i = 0; i < 5; ++i) row.push_back(double(float(v3_value(want.index, f, i))));
      EXPECT_EQ(ep.state[size_t(f) * 5 + 4], float(row[4])) << what << ", frame " << f;
      EXPECT_LT(max_diff(ep.points_at(f, Side::kRight), expected_cloud(*e, Side::kRight, names, row)), 1e-6)
          << what << ", frame " << f;
      expect_colour(ep.cameras.at(0).jpeg[size_t(f)], ts::frame_colour(want.index, f),
                    what + ", frame " + std::to_string(f));
    }
  }
  const shard::Episode ep1 = value_or_throw(read_lerobot_episode(ds, 1, o));
  EXPECT_EQ(ep1.attributes["lerobot"]["rows"], nlohmann::json({7, 12}));
  EXPECT_DOUBLE_EQ(ep1.attributes["cameras"]["ego_view"]["from_timestamp"].get<double>(), 0.35);
}

TEST(LeRobotTest, FramesAtTimestampsPickTheNearestFrameWithinTheTolerance) {
  const fs::path dir = scratch("video");
  ts::LrSpec s = arm_spec("v2.1");
  s.episodes = {{0, 12, "t", 0}};
  ts::write_lerobot(dir / "ds", s);
  const fs::path mp4 = dir / "ds" / "videos" / "chunk-000" / "observation.images.ego_view" / "episode_000000.mp4";
  // 20 fps: 0.26 s is nearest frame 5 (0.25 s), 0.49 s nearest 10; a frame picked twice
  const std::vector<double> times = {0.26, 0.26, 0.49};
  const VideoJpeg v = value_or_throw(read_video_jpeg_at(mp4, times, 0.02));
  ASSERT_EQ(v.jpeg.size(), 3u);
  EXPECT_NEAR(v.frame_time_s[0], 0.25, 1e-9);
  EXPECT_NEAR(v.frame_time_s[2], 0.50, 1e-9);
  expect_colour(v.jpeg[0], ts::frame_colour(0, 5), "0.26 s");
  expect_colour(v.jpeg[2], ts::frame_colour(0, 10), "0.49 s");
  EXPECT_EQ(v.jpeg[0], v.jpeg[1]);
  const auto far = read_video_jpeg_at(mp4, times, 1e-4);
  ASSERT_FALSE(far.is_ok());
  EXPECT_EQ(far.status().to_string(),
            "no video frame within 0.0001 s of 0.26 s (nearest at 0.25 s), " + mp4.string() + ", frame 0");

  // a long concatenated v3.0 video: the third episode starts at 3 s, reached by a seek
  ts::LrSpec l = arm_spec("v3.0");
  l.episodes = {{0, 30, "t", 0}, {1, 30, "t", 0}, {2, 30, "t", 0}};
  l.episodes_per_file = 3;
  const LeRobotDataset ds = value_or_throw(load_lerobot_dataset(ts::write_lerobot(dir / "long", l)));
  EXPECT_DOUBLE_EQ(ds.episodes[2].videos[0].from_s, 3.0);
  std::vector<double> at;
  for (int f = 0; f < 30; ++f) at.push_back(3.0 + double(float(f / 20.0)));
  const VideoJpeg third = value_or_throw(read_video_jpeg_at(ds.episodes[2].videos[0].file, at, 1e-4));
  for (int f = 0; f < 30; ++f) {
    EXPECT_NEAR(third.frame_time_s[size_t(f)], 3.0 + f / 20.0, 1e-6) << f;
    expect_colour(third.jpeg[size_t(f)], ts::frame_colour(2, f), "episode 2, frame " + std::to_string(f));
  }
}

// ---------------------------------------------------------------------------------------
// GR-1 style: modality.json slices, both Fourier hands, wrist-pose columns

const char* kGr1Modality = R"({
  "state": {"left_arm": {"start": 0, "end": 7}, "left_hand": {"start": 7, "end": 13},
            "left_leg": {"start": 13, "end": 19}, "neck": {"start": 19, "end": 22},
            "right_arm": {"start": 22, "end": 29}, "right_hand": {"start": 29, "end": 35},
            "right_leg": {"start": 35, "end": 41}, "waist": {"start": 41, "end": 44},
            "left_wrist": {"start": 44, "end": 51}, "right_wrist": {"start": 51, "end": 58}},
  "action": {"left_hand": {"start": 0, "end": 6}, "right_hand": {"start": 6, "end": 12}},
  "video": {"ego_view": {"original_key": "observation.images.ego_view"}},
  "annotation": {"human.action.task_description": {}}
})";

/// The logged wrist pose of a side at frame f: position (m) and a unit quaternion wxyz.
Eigen::Isometry3d gr1_wrist(int side, int f) {
  return ts::urdf_origin({0.3 + 0.01 * f, side ? -0.2 : 0.2, 0.9 - 0.02 * f}, {0.1 * f, side ? 0.4 : -0.4, 0.2});
}

double gr1_state(int f, int i) {
  if (i >= 44) {  // wrist poses
    const int side = i >= 51 ? 1 : 0, k = i - (side ? 51 : 44);
    const Eigen::Isometry3d T = gr1_wrist(side, f);
    const Eigen::Quaterniond q(T.linear());
    const double v[7] = {T.translation().x(), T.translation().y(), T.translation().z(), q.w(), q.x(), q.y(), q.z()};
    return v[k];
  }
  return 0.05 + 0.01 * (i % 13) + 0.04 * f;  // radians, in every Fourier hand range
}

/// A shipped Fourier hand spec with a wrist pose from the `<side>_wrist` slice (of: root_link).
fs::path fourier_with_wrist(const fs::path& dir, const std::string& side) {
  const fs::path shipped = fs::path(GALA_SOURCE_DIR) / "embodiments" / ("fourier_hand_" + side);
  std::ifstream in(shipped / "embodiment.yaml");
  std::string yaml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  yaml = std::regex_replace(yaml, std::regex("model: model.urdf"), "model: " + (shipped / "model.urdf").string());
  const std::string w = side + "_wrist.";
  const std::string block = "    wrist_pose:\n      from: columns\n      of: root_link\n      position: {columns: [" + w +
                            "0, " + w + "1, " + w + "2]}\n      rotation: {type: quaternion, order: wxyz, columns: [" +
                            w + "3, " + w + "4, " + w + "5, " + w + "6]}\n";
  const size_t tips = yaml.find("    tip_links:");
  const size_t end = yaml.find('\n', tips);
  yaml.insert(end + 1, block);
  fs::create_directories(dir);
  std::ofstream(dir / "embodiment.yaml") << yaml;
  return dir / "embodiment.yaml";
}

TEST(LeRobotTest, Gr1ModalityDrivesBothHandsWithTheirWristPoses) {
  const fs::path dir = scratch("gr1");
  const auto left = load(fourier_with_wrist(dir / "left", "left"));
  const auto right = load(fourier_with_wrist(dir / "right", "right"));
  ts::LrSpec s;
  s.state_dims = 58;
  s.action_dims = 12;
  s.state = [](int64_t, int f, int i) { return gr1_state(f, i); };
  s.action = [](int64_t, int f, int i) { return gr1_state(f + 1, i < 6 ? 7 + i : 29 + i - 6); };
  s.episodes = {{0, 5, "pick up the pear and place it in the basket", 0}};
  s.modality = kGr1Modality;
  const fs::path root = ts::write_lerobot(dir / "gr1_demo", s);
  const LeRobotDataset ds = value_or_throw(load_lerobot_dataset(root));
  ASSERT_TRUE(ds.modality.has_value());

  LeRobotOptions o;
  o.episode.embodiments = {right, left};  // any order
  const shard::Episode ep = value_or_throw(read_lerobot_episode(ds, 0, o));
  EXPECT_EQ(ep.language, "pick up the pear and place it in the basket");
  EXPECT_EQ(ep.embodiment, "fourier_hand_left+fourier_hand_right");
  ASSERT_EQ(ep.state_names.size(), 58u);
  EXPECT_EQ(ep.state_names[0], "left_arm.0");
  EXPECT_EQ(ep.state_names[29], "right_hand.0");
  EXPECT_EQ(ep.state_names[57], "right_wrist.6");
  EXPECT_THAT(std::vector<std::string>(ep.action_names.begin(), ep.action_names.begin() + 2),
              ElementsAre("action.left_hand.0", "action.left_hand.1"));
  EXPECT_EQ(ep.attributes["wrist_pose"]["left"]["from"], "columns");

  // the log's names and one row of values, as the slices name them
  std::vector<std::string> by_index(58);
  for (const auto& sl : ds.modality->state)
    for (int i = sl.start; i < sl.end; ++i) by_index[size_t(i)] = sl.key + "." + std::to_string(i - sl.start);
  for (int f = 0; f < 5; ++f) {
    std::vector<double> row;
    for (int i = 0; i < 58; ++i) row.push_back(double(float(gr1_state(f, i))));
    for (int side = 0; side < 2; ++side) {
      const Side sd = side ? Side::kRight : Side::kLeft;
      const auto& e = side ? *right : *left;
      ASSERT_TRUE(ep.is_valid(f, sd));
      EXPECT_LT(max_diff(ep.points_at(f, sd), expected_cloud(e, sd, by_index, row)), 1e-6) << f << " " << side;
      // of: root_link with the frame's origin at the root: the stored position is the logged one
      const Eigen::Isometry3d got = geometry::load_pose(ep.pose_at(f, sd));
      const int at = side ? 51 : 44;
      EXPECT_LT((got.translation() - Eigen::Vector3d(row[size_t(at)], row[size_t(at + 1)], row[size_t(at + 2)])).norm(),
                1e-9);
      // and the rotation moves with the logged one (float32 quaternions: 1e-6)
      const Eigen::Isometry3d got0 = geometry::load_pose(ep.pose_at(0, sd));
      const Eigen::Matrix3d want_rel = gr1_wrist(side, f).linear() * gr1_wrist(side, 0).linear().transpose();
      EXPECT_LT(ts::rotation_angle_between(got.linear() * got0.linear().transpose(), want_rel), 1e-5);
    }
  }
  // the left hand's cloud closes as the slice values grow
  EXPECT_GT(max_diff(ep.points_at(4, Side::kLeft),
                     std::vector<float>(ep.points_at(0, Side::kLeft).begin(), ep.points_at(0, Side::kLeft).end())),
            1e-3);
}

// ---------------------------------------------------------------------------------------
// damaged datasets

TEST(LeRobotTest, DamagedDatasetsAreNamedWithFileAndColumn) {
  const fs::path dir = scratch("damaged");
  const auto e = load(ts::write_arm_hand(dir / "spec", ""));
  LeRobotOptions o;
  o.episode.embodiments = {e};

  // no info.json
  fs::create_directories(dir / "empty" / "meta");
  EXPECT_EQ(load_lerobot_dataset(dir / "empty").status().to_string(),
            "not a LeRobot dataset: meta/info.json not found, " + (dir / "empty" / "meta" / "info.json").string());

  // an unknown version
  const fs::path old = ts::write_lerobot(dir / "old", arm_spec("v2.1"));
  {
    auto info = nlohmann::json::parse(std::ifstream(old / "meta" / "info.json"));
    info["codebase_version"] = "v1.6";
    std::ofstream(old / "meta" / "info.json") << info.dump();
  }
  EXPECT_EQ(load_lerobot_dataset(old).status().to_string(),
            "codebase_version 'v1.6' is not v2.0, v2.1 or v3.0, " + (old / "meta" / "info.json").string() +
                ", field /codebase_version");

  const fs::path root = ts::write_lerobot(dir / "bad", arm_spec("v2.1"));
  // a truncated data file: the footer is gone
  const fs::path f1 = ts::lr_v21_data_file(root, 1);
  fs::resize_file(f1, fs::file_size(f1) / 2);
  // a data file without the state column
  {
    ts::LrSpec s = arm_spec("v2.1");
    auto cols = ts::lr_detail::data_columns(s, {s.episodes[0]}, 0);
    cols.erase(cols.begin());  // observation.state
    ts::lr_detail::write_parquet(ts::lr_v21_data_file(root, 0), cols, 4);
  }
  const LeRobotDataset ds = value_or_throw(load_lerobot_dataset(root));
  const auto trunc = read_lerobot_episode(ds, 1, o);
  ASSERT_FALSE(trunc.is_ok());
  EXPECT_THAT(trunc.status().to_string(), HasSubstr("cannot read Parquet: "));
  EXPECT_THAT(trunc.status().to_string(), HasSubstr(f1.string() + ", episode bad_episode_000001"));
  const auto missing = read_lerobot_episode(ds, 0, o);
  ASSERT_FALSE(missing.is_ok());
  EXPECT_EQ(missing.status().to_string(), "missing column 'observation.state' (a feature of meta/info.json), " +
                                              ts::lr_v21_data_file(root, 0).string() +
                                              ", episode bad_episode_000000, field observation.state");
  // a joint the embodiment needs and the dataset lacks
  const fs::path other = ts::write_lerobot(dir / "other", [] {
    ts::LrSpec s = arm_spec("v2.1");
    s.state_names = {"a1", "a2", "a3", "g1", "f2"};
    return s;
  }());
  const auto unbound = read_lerobot_episode(value_or_throw(load_lerobot_dataset(other)), 0, o);
  ASSERT_FALSE(unbound.is_ok());
  EXPECT_THAT(unbound.status().to_string(), HasSubstr("log lacks 1 joint columns of embodiment 'toy_arm_hand': f1"));
  EXPECT_THAT(unbound.status().to_string(), HasSubstr("episode other_episode_000000"));
}

/// Rewrites meta/info.json through `edit`.
void edit_info(const fs::path& root, const std::function<void(nlohmann::json&)>& edit) {
  auto info = nlohmann::json::parse(std::ifstream(root / "meta" / "info.json"));
  edit(info);
  std::ofstream(root / "meta" / "info.json") << info.dump();
}

TEST(LeRobotTest, MetadataAndRowMessages) {
  const fs::path dir = scratch("messages");
  const auto e = load(ts::write_arm_hand(dir / "spec", ""));
  LeRobotOptions o;
  o.episode.embodiments = {e};
  const std::string info = "/meta/info.json";

  const fs::path nofps = ts::write_lerobot(dir / "nofps", arm_spec("v2.1"));
  edit_info(nofps, [](nlohmann::json& j) { j.erase("fps"); });
  EXPECT_EQ(load_lerobot_dataset(nofps).status().to_string(),
            "missing or non-positive 'fps', " + nofps.string() + info + ", field /fps");

  const fs::path badline = ts::write_lerobot(dir / "badline", arm_spec("v2.1"));
  std::ofstream(badline / "meta" / "episodes.jsonl", std::ios::app) << "{\"episode_index\": 2,\n";
  EXPECT_THAT(load_lerobot_dataset(badline).status().to_string(), HasSubstr("line 3 is not valid JSON: "));

  const fs::path noeps = ts::write_lerobot(dir / "noeps", arm_spec("v3.0"));
  fs::remove_all(noeps / "meta" / "episodes");
  EXPECT_EQ(load_lerobot_dataset(noeps).status().to_string(),
            "no episode metadata (meta/episodes/chunk-*/file-*.parquet), " + (noeps / "meta" / "episodes").string());

  // rows: no timestamp, a list of the wrong length, fewer rows than the metadata says
  const fs::path rows = ts::write_lerobot(dir / "rows", arm_spec("v2.1"));
  {
    ts::LrSpec s = arm_spec("v2.1");
    auto cols = ts::lr_detail::data_columns(s, {s.episodes[0]}, 0);
    cols.erase(cols.begin() + 2);  // timestamp
    ts::lr_detail::write_parquet(ts::lr_v21_data_file(rows, 0), cols, 4);
  }
  const fs::path d0 = ts::lr_v21_data_file(rows, 0), d1 = ts::lr_v21_data_file(rows, 1);
  {
    const LeRobotDataset ds = value_or_throw(load_lerobot_dataset(rows));
    EXPECT_EQ(read_lerobot_episode(ds, 0, o).status().to_string(),
              "missing column 'timestamp', " + d0.string() + ", episode rows_episode_000000, field timestamp");
  }
  edit_info(rows, [](nlohmann::json& j) { j["features"]["action"]["shape"] = {6}; });
  {
    const LeRobotDataset ds = value_or_throw(load_lerobot_dataset(rows));
    EXPECT_EQ(read_lerobot_episode(ds, 1, o).status().to_string(),
              "column 'action' has 5 values per row, meta/info.json's shape says 6, " + d1.string() +
                  ", episode rows_episode_000001, field action");
  }
  edit_info(rows, [](nlohmann::json& j) { j["features"]["action"]["shape"] = {5}; });
  std::ofstream(rows / "meta" / "episodes.jsonl")
      << R"({"episode_index": 0, "tasks": ["a"], "length": 6})" << "\n"
      << R"({"episode_index": 1, "tasks": ["b"], "length": 9})" << "\n";
  {
    const LeRobotDataset ds = value_or_throw(load_lerobot_dataset(rows));
    EXPECT_EQ(read_lerobot_episode(ds, 1, o).status().to_string(),
              "episode 1 has 8 rows in the data file, its metadata says 9 frames, " + d1.string() +
                  ", episode rows_episode_000001");
  }

  // v3.0: an episode's rows split by another's; a camera that is not a video feature
  ts::LrSpec s3 = arm_spec("v3.0");
  const fs::path split = ts::write_lerobot(dir / "split", s3);
  const fs::path file = split / "data" / "chunk-000" / "file-000.parquet";
  ts::lr_detail::write_parquet(file, ts::lr_detail::data_columns(s3, {s3.episodes[0], s3.episodes[1], s3.episodes[0]}, 0),
                               4);
  const LeRobotDataset ds3 = value_or_throw(load_lerobot_dataset(split));
  EXPECT_EQ(read_lerobot_episode(ds3, 0, o).status().to_string(),
            "the rows of episode 0 are not contiguous (rows 0 … 5, then 14), " + file.string() +
                ", episode split_episode_000000, field episode_index");
  LeRobotOptions cam = o;
  cam.images = true;
  cam.cameras = {"wrist"};
  const fs::path good = ts::write_lerobot(dir / "good", arm_spec("v2.1"));
  EXPECT_EQ(read_lerobot_episode(value_or_throw(load_lerobot_dataset(good)), 0, cam).status().to_string(),
            "camera 'wrist' is not a video feature of the dataset, " + good.string() + ", episode good_episode_000000");
}

TEST(LeRobotTest, ParquetRowRangesAndListLengths) {
  const fs::path dir = scratch("parquet");
  ts::LrSpec s = arm_spec("v2.1");
  s.episodes = {{0, 11, "t", 0}};
  s.row_group = 3;
  ts::write_lerobot(dir / "ds", s);
  const fs::path file = ts::lr_v21_data_file(dir / "ds", 0);
  const ParquetSchema schema = value_or_throw(read_parquet_schema(file));
  EXPECT_EQ(schema.rows, 11);
  EXPECT_TRUE(schema.has("observation.state"));
  // rows 4 … 8 cross row groups 1 and 2
  const ParquetTable t = value_or_throw(read_parquet(file, {.columns = {"frame_index", "action"}, .first_row = 4,
                                                            .num_rows = 5}));
  ASSERT_EQ(t.rows, 5);
  EXPECT_EQ(t.columns[0].numbers, (std::vector<double>{4, 5, 6, 7, 8}));
  EXPECT_EQ(t.columns[1].kind, ParquetColumn::Kind::kNumberList);
  EXPECT_EQ(t.columns[1].width, 5);
  EXPECT_EQ(t.columns[1].numbers[5 + 2], float(arm_value(0, 6, 2)));
  EXPECT_EQ(read_parquet(file, {.columns = {"nope"}}).status().to_string(),
            "missing column 'nope', " + file.string() + ", field nope");
  // a ragged list column
  ts::lr_detail::write_parquet(dir / "ragged.parquet",
                               {{"v", ts::lr_detail::float_lists({{1, 2}, {3, 4}, {5}}, false, 0)}}, 10);
  EXPECT_EQ(read_parquet(dir / "ragged.parquet").status().to_string(),
            "column 'v' has 1 values in row 2, 2 in row 0, " + (dir / "ragged.parquet").string() + ", field v");
}

}  // namespace
}  // namespace gala::io
