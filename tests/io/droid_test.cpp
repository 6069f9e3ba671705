// Tests of the DROID reader on raw episodes written in code in DROID's layout
// (trajectory.h5 through the HDF5 C++ API, metadata JSON, an mp4v MP4), and of
// `gala-convert droid` as a program (batch parts byte-identical, gala-check clean).
#include "temp_dir.h"
#include "deadline.h"
#include "tool_run.h"
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <H5Cpp.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/file.h"
#include "io/droid.h"
#include "io/hdf5_util.h"
#include "shard/reader.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;
namespace emb = gala::embodiment;

// cleaned up when the test process exits
fs::path temp_dir(const std::string& name) { return gala::test_support::scratch_dir("droid_" + name); }

std::shared_ptr<const emb::Embodiment> gripper() {
  static const auto e =
      value_or_throw(emb::Embodiment::load(fs::path(GALA_SOURCE_DIR) / "embodiments" / "robotiq_2f85"));
  return e;
}

/// One dataset of the layout: shape and values (written as float64, or int64 when integer).
struct Data {
  std::vector<hsize_t> shape;
  std::vector<double> v;
  bool integer = false;
};
using Layout = std::map<std::string, Data>;

constexpr int64_t kSec0 = 1700000000;
constexpr int kCamW = 64, kCamH = 48;

double gripper_at(int f, int T) { return double(f) / (T - 1); }
std::array<double, 6> cartesian_at(int f) {
  return {0.45 + 0.01 * f, -0.1 + 0.005 * f,        0.30 - 0.004 * f,
          M_PI - 0.02 * f, 0.1 * std::sin(0.3 * f), -0.5 + 0.03 * f};
}

constexpr const char* kWristSerial = "13062452";
constexpr const char* kExt1Serial = "24400334";

/// observation/camera_extrinsics/<serial>_left at step f: x, y, z (m), roll, pitch, yaw
/// (rad). The wrist camera moves with the arm; exterior_1 stands still at (0.3, −0.5,
/// 0.4) looking along the base's +x with image right = base −y and image down = base −z:
/// R = Rz(−π/2) · Rx(−π/2) = [[0, 0, 1], [−1, 0, 0], [0, −1, 0]].
std::array<double, 6> extrinsic_at(const std::string& serial, int f) {
  if (serial == kWristSerial)
    return {0.5 + 0.01 * f, -0.08 + 0.005 * f, 0.35 - 0.004 * f, -2.9 + 0.02 * f, 0.1, -0.4 + 0.03 * f};
  return {0.3, -0.5, 0.4, -M_PI / 2, 0.0, -M_PI / 2};
}

/// A DROID trajectory.h5 layout: the arm moves, the gripper closes from 0 to 1; both
/// cameras have left and right extrinsics (the right lens 6 cm off, never used).
Layout droid_layout(int T) {
  Layout L;
  Data cp{{hsize_t(T), 6}, {}}, gp{{hsize_t(T)}, {}}, jp{{hsize_t(T), 7}, {}};
  Data acp{{hsize_t(T), 6}, {}}, agp{{hsize_t(T)}, {}}, ajv{{hsize_t(T), 7}, {}};
  Data sec{{hsize_t(T)}, {}, true}, ns{{hsize_t(T)}, {}, true};
  for (int f = 0; f < T; ++f) {
    for (double x : cartesian_at(f)) cp.v.push_back(x);
    gp.v.push_back(gripper_at(f, T));
    for (int j = 0; j < 7; ++j) jp.v.push_back(0.1 * j + 0.01 * f);
    for (double x : cartesian_at(f + 1)) acp.v.push_back(x);
    agp.v.push_back(gripper_at(std::min(f + 1, T - 1), T));
    for (int j = 0; j < 7; ++j) ajv.v.push_back(-0.2 * j + 0.001 * f);
    // 15 Hz with a little jitter, across a second boundary
    const int64_t t_ns = int64_t(f) * 66666667 + (f % 3) * 1000 + 900000000;
    sec.v.push_back(double(kSec0 + t_ns / 1000000000));
    ns.v.push_back(double(t_ns % 1000000000));
  }
  L["observation/robot_state/cartesian_position"] = cp;
  L["observation/robot_state/gripper_position"] = gp;
  L["observation/robot_state/joint_positions"] = jp;
  L["action/cartesian_position"] = acp;
  L["action/gripper_position"] = agp;
  L["action/joint_velocity"] = ajv;
  L["observation/timestamp/robot_state/robot_timestamp_seconds"] = sec;
  L["observation/timestamp/robot_state/robot_timestamp_nanos"] = ns;
  for (const std::string serial : {kWristSerial, kExt1Serial}) {
    Data left{{hsize_t(T), 6}, {}}, right{{hsize_t(T), 6}, {}};
    for (int f = 0; f < T; ++f) {
      const auto x = extrinsic_at(serial, f);
      for (int k = 0; k < 6; ++k) {
        left.v.push_back(x[size_t(k)]);
        right.v.push_back(x[size_t(k)] + (k == 1 ? 0.06 : 0.0));
      }
    }
    L["observation/camera_extrinsics/" + serial + "_left"] = left;
    L["observation/camera_extrinsics/" + serial + "_right"] = right;
  }
  return L;
}

H5::Group group_for(H5::H5File& file, const std::string& path) {
  H5::Group g = file.openGroup("/");
  size_t at = 0;
  while (true) {
    const size_t slash = path.find('/', at);
    if (slash == std::string::npos) break;
    const std::string name = path.substr(at, slash - at);
    g = g.nameExists(name) ? g.openGroup(name) : g.createGroup(name);
    at = slash + 1;
  }
  return g;
}

void write_h5(const fs::path& file, const Layout& L, const std::string& task) {
  H5::Exception::dontPrint();
  std::lock_guard lock(hdf5_mutex());
  H5::H5File f(file.string(), H5F_ACC_TRUNC);
  for (const auto& [name, d] : L) {
    H5::Group g = group_for(f, name);
    const std::string leaf = name.substr(name.find_last_of('/') + 1);
    H5::DataSpace sp(int(d.shape.size()), d.shape.data());
    if (d.integer) {
      std::vector<int64_t> iv(d.v.begin(), d.v.end());
      g.createDataSet(leaf, H5::PredType::STD_I64LE, sp).write(iv.data(), H5::PredType::NATIVE_INT64);
    } else {
      g.createDataSet(leaf, H5::PredType::IEEE_F64LE, sp).write(d.v.data(), H5::PredType::NATIVE_DOUBLE);
    }
  }
  const H5::StrType st(H5::PredType::C_S1, H5T_VARIABLE);
  f.openGroup("/").createAttribute("current_task", st, H5::DataSpace(H5S_SCALAR)).write(st, task);
}

/// An MP4 whose frame f is a flat grey of level 20 + 16·f (mp4v).
void write_mp4(const fs::path& file, int frames) {
  cv::VideoWriter w(file.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 15.0,
                    cv::Size(kCamW, kCamH));
  ASSERT_TRUE(w.isOpened());
  for (int f = 0; f < frames; ++f) w.write(cv::Mat(kCamH, kCamW, CV_8UC3, cv::Scalar::all(20 + 16 * f)));
}

/// Writes a whole raw episode folder; returns it.
fs::path write_episode(const fs::path& dir, const std::string& uuid, int T, const Layout* layout = nullptr,
                       int video_frames = -1) {
  fs::create_directories(dir / "recordings" / "MP4");
  write_h5(dir / "trajectory.h5", layout ? *layout : droid_layout(T), "h5 task");
  const nlohmann::json meta = {{"uuid", uuid},
                               {"current_task", "put the marker in the cup"},
                               {"trajectory_length", T},
                               {"wrist_cam_serial", "13062452"},
                               {"ext1_cam_serial", 24400334},
                               {"wrist_mp4_path", "success/2023-07-07/x/recordings/MP4/13062452.mp4"}};
  std::ofstream(dir / ("metadata_" + uuid + ".json")) << meta.dump(2);
  if (video_frames != 0) {
    write_mp4(dir / "recordings" / "MP4" / "13062452.mp4", video_frames < 0 ? T : video_frames);
    write_mp4(dir / "recordings" / "MP4" / "24400334.mp4", video_frames < 0 ? T : video_frames);
  }
  return dir;
}

DroidOptions options() {
  DroidOptions o;
  o.embodiment = gripper();
  return o;
}

int part_of(const shard::Episode& e, const std::string& name) {
  const auto it = std::find(e.part_names.begin(), e.part_names.end(), name);
  return it == e.part_names.end() ? -1 : int(it - e.part_names.begin());
}

Eigen::Vector3d centroid(const shard::Episode& e, int f, int part) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  int n = 0;
  const float* p = e.points_at(f, Side::kRight).data();
  const uint8_t* ids = e.part_ids_at(f, Side::kRight).data();
  for (int i = 0; i < e.num_points; ++i)
    if (ids[i] == part) {
      s += Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
      ++n;
    }
  return n ? Eigen::Vector3d(s / n) : s;
}

class DroidTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = temp_dir("suite");
    write_episode(dir_ / "ep", "AUTOLab+5d05c5aa+2023-07-07-09h-42m-23s", kT);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static constexpr int kT = 12;
  static fs::path dir_;
};
fs::path DroidTest::dir_;

TEST_F(DroidTest, IdsLanguageAndShapes) {
  auto e = read_droid_episode(dir_ / "ep", options());
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  EXPECT_EQ(e->id, "AUTOLab+5d05c5aa+2023-07-07-09h-42m-23s");
  EXPECT_EQ(e->language, "put the marker in the cup");
  EXPECT_EQ(e->dataset, "droid");
  EXPECT_EQ(e->embodiment, "robotiq_2f85");
  EXPECT_EQ(e->embodiment_kind, "gripper");
  EXPECT_EQ(e->pose_frame, "world");
  EXPECT_EQ(e->num_frames(), kT);
  EXPECT_EQ(e->num_points, 1024);
  EXPECT_TRUE(e->cameras.empty());
  EXPECT_TRUE(e->check_shapes().is_ok());
  // the trajectory.h5 path is accepted too
  auto e2 = read_droid_episode(dir_ / "ep" / "trajectory.h5", options());
  ASSERT_TRUE(e2.is_ok()) << e2.status().to_string();
  EXPECT_EQ(e2->points, e->points);
}

TEST_F(DroidTest, GripperClosesAsTheLogSays) {
  auto e = read_droid_episode(dir_ / "ep", options());
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  const int l = part_of(*e, "left_inner_finger_pad"), r = part_of(*e, "right_inner_finger_pad");
  ASSERT_GE(l, 0);
  ASSERT_GE(r, 0);
  double prev = 1e9;
  for (int f = 0; f < kT; ++f) {
    const Eigen::Vector3d a = centroid(*e, f, l), b = centroid(*e, f, r);
    const double d = (a - b).norm();
    EXPECT_LT(d, prev - 1e-4) << "frame " << f << " gripper " << gripper_at(f, kT);
    prev = d;
    // the pads close along the common y axis (docs/frames.md), in front of the base (+x)
    EXPECT_NEAR(std::abs(a.y() - b.y()), d, 2e-3) << f;
    EXPECT_GT(a.x(), 0.1);
  }
  const double open = (centroid(*e, 0, l) - centroid(*e, 0, r)).norm();
  const double closed = (centroid(*e, kT - 1, l) - centroid(*e, kT - 1, r)).norm();
  EXPECT_GT(open, 0.085);  // 85 mm stroke between the pad faces, plus one pad thickness
  EXPECT_LT(open, 0.10);
  EXPECT_LT(closed, 0.012);
}

TEST_F(DroidTest, WristPoseIsTheFlangePoseComposedWithTheSpecOffset) {
  auto e = read_droid_episode(dir_ / "ep", options());
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  // robotiq_2f85/embodiment.yaml: flange_to_root xyz [0, 0, 0.011]; frame x_axis [0, 0, 1],
  // z_axis [1, 0, 0] (so y = z × x = [0, -1, 0])
  Eigen::Matrix4d T_flange_common = Eigen::Matrix4d::Identity();
  T_flange_common.block<3, 1>(0, 0) = Eigen::Vector3d(0, 0, 1);
  T_flange_common.block<3, 1>(0, 1) = Eigen::Vector3d(0, -1, 0);
  T_flange_common.block<3, 1>(0, 2) = Eigen::Vector3d(1, 0, 0);
  T_flange_common.block<3, 1>(0, 3) = Eigen::Vector3d(0, 0, 0.011);
  EXPECT_LT((gripper()->T_flange_common(Side::kRight).matrix() - T_flange_common).norm(), 1e-12);
  for (int f = 0; f < kT; ++f) {
    const auto c = cartesian_at(f);
    // scipy "xyz" (extrinsic): R = Rz(yaw) · Ry(pitch) · Rx(roll)
    Eigen::Matrix4d T_base_flange = Eigen::Matrix4d::Identity();
    T_base_flange.topLeftCorner<3, 3>() =
        (Eigen::AngleAxisd(c[5], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(c[4], Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(c[3], Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    T_base_flange.block<3, 1>(0, 3) = Eigen::Vector3d(c[0], c[1], c[2]);
    const Eigen::Matrix4d want = T_base_flange * T_flange_common;
    const Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> got(e->pose_at(f, Side::kRight).data());
    EXPECT_LT((got - want).norm(), 1e-12) << "frame " << f;
    // the gripper's approach axis (+x of the common frame) is the flange's +z
    EXPECT_LT((got.block<3, 1>(0, 0) - T_base_flange.block<3, 1>(0, 2)).norm(), 1e-12);
  }
}

TEST_F(DroidTest, StateAndActionNamesAndValuesMatchTheLog) {
  auto e = read_droid_episode(dir_ / "ep", options());
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  const std::vector<std::string> state = {"joint_position.0", "joint_position.1", "joint_position.2",
                                          "joint_position.3", "joint_position.4", "joint_position.5",
                                          "joint_position.6", "gripper_position"};
  EXPECT_EQ(e->state_names, state);
  EXPECT_EQ(e->state_names, gripper()->spec().state_names);
  std::vector<std::string> action = {"cartesian_position.x",    "cartesian_position.y",     "cartesian_position.z",
                                     "cartesian_position.roll", "cartesian_position.pitch", "cartesian_position.yaw",
                                     "gripper_position"};
  for (int j = 0; j < 7; ++j) action.push_back("joint_velocity." + std::to_string(j));
  EXPECT_EQ(e->action_names, action);
  const Layout L = droid_layout(kT);
  for (int f = 0; f < kT; ++f) {
    const float* s = e->state.data() + size_t(f) * 8;
    for (int j = 0; j < 7; ++j)
      EXPECT_EQ(s[j], float(L.at("observation/robot_state/joint_positions").v[size_t(f * 7 + j)]));
    EXPECT_EQ(s[7], float(gripper_at(f, kT)));
    const float* a = e->action.data() + size_t(f) * 14;
    for (int k = 0; k < 6; ++k) EXPECT_EQ(a[k], float(L.at("action/cartesian_position").v[size_t(f * 6 + k)]));
    EXPECT_EQ(a[6], float(L.at("action/gripper_position").v[size_t(f)]));
    for (int j = 0; j < 7; ++j) EXPECT_EQ(a[7 + j], float(L.at("action/joint_velocity").v[size_t(f * 7 + j)]));
  }
}

TEST_F(DroidTest, LeftSideInvalidAndZero) {
  auto e = read_droid_episode(dir_ / "ep", options());
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  for (int f = 0; f < kT; ++f) {
    EXPECT_FALSE(e->is_valid(f, Side::kLeft));
    EXPECT_TRUE(e->is_valid(f, Side::kRight));
    const float* p = e->points_at(f, Side::kLeft).data();
    EXPECT_TRUE(std::all_of(p, p + 3 * e->num_points, [](float x) { return x == 0.f; }));
    const uint8_t* ids = e->part_ids_at(f, Side::kLeft).data();
    EXPECT_TRUE(std::all_of(ids, ids + e->num_points, [](uint8_t x) { return x == 0; }));
    const double* T = e->pose_at(f, Side::kLeft).data();
    EXPECT_TRUE(std::all_of(T, T + 16, [](double x) { return x == 0.0; }));
  }
}

TEST_F(DroidTest, TimestampsFromSecondsAndNanos) {
  auto e = read_droid_episode(dir_ / "ep", options());
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  for (int f = 0; f < kT; ++f) {
    const int64_t t_ns = int64_t(f) * 66666667 + (f % 3) * 1000;  // relative to the first step
    EXPECT_NEAR(e->timestamps_s[size_t(f)], double(t_ns) * 1e-9, 1e-12) << f;
  }
  EXPECT_EQ(e->attributes["robot_time_origin"]["robot_timestamp_seconds"].get<double>(), double(kSec0));
  EXPECT_EQ(e->attributes["robot_time_origin"]["robot_timestamp_nanos"].get<double>(), 900000000.0);
  EXPECT_DOUBLE_EQ(e->fps, 15.0);
}

TEST_F(DroidTest, ImagesDecodeToTheRequestedSize) {
  DroidOptions o = options();
  o.images = true;
  o.video.width = 32;
  o.video.jpeg_quality = 95;
  o.intrinsics["13062452"] = {50.0, 50.0, 31.5, 23.5};
  auto e = read_droid_episode(dir_ / "ep", o);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  ASSERT_EQ(e->cameras.size(), 2u);
  EXPECT_EQ(e->cameras[0].name, "exterior_1");
  EXPECT_EQ(e->cameras[1].name, "wrist");
  for (const auto& cam : e->cameras) {
    EXPECT_EQ(cam.width, 32);
    EXPECT_EQ(cam.height, 24);
    ASSERT_EQ(cam.jpeg.size(), size_t(kT));
    for (int f = 0; f < kT; ++f) {
      const std::vector<uchar> bytes(cam.jpeg[size_t(f)].begin(), cam.jpeg[size_t(f)].end());
      const cv::Mat img = cv::imdecode(bytes, cv::IMREAD_COLOR);
      ASSERT_FALSE(img.empty());
      EXPECT_EQ(img.cols, 32);
      EXPECT_EQ(img.rows, 24);
      // frames in order (mp4v and JPEG move flat greys by a few levels)
      EXPECT_NEAR(cv::mean(img)[0], 20 + 16 * f, 7.0) << cam.name << " frame " << f;
    }
  }
  // intrinsics scaled by 1/2 (pixel-centre convention); none for the camera without any
  EXPECT_DOUBLE_EQ(e->cameras[1].intrinsics.fx, 25.0);
  EXPECT_DOUBLE_EQ(e->cameras[1].intrinsics.cx, 15.5);
  EXPECT_DOUBLE_EQ(e->cameras[1].intrinsics.cy, 11.5);
  EXPECT_EQ(e->cameras[0].intrinsics.fx, 0.0);
  EXPECT_EQ(e->attributes["cameras"]["wrist"]["serial"], "13062452");
  // one camera by metadata name
  o.cameras = {"wrist"};
  auto w = read_droid_episode(dir_ / "ep", o);
  ASSERT_TRUE(w.is_ok()) << w.status().to_string();
  ASSERT_EQ(w->cameras.size(), 1u);
  EXPECT_EQ(w->cameras[0].name, "wrist");
  o.cameras = {"ext9"};
  auto bad = read_droid_episode(dir_ / "ep", o);
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().message(), "camera 'ext9' is not in the episode's metadata or recordings/MP4");
}

TEST_F(DroidTest, CameraPosesAreTheLeftExtrinsicsInTheBaseFrame) {
  DroidOptions o = options();
  o.images = true;
  o.video.width = 32;
  auto e = read_droid_episode(dir_ / "ep", o);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  ASSERT_EQ(e->cameras.size(), 2u);
  const shard::CameraStream& ext = e->cameras[0];
  const shard::CameraStream& wrist = e->cameras[1];
  ASSERT_EQ(ext.name, "exterior_1");
  ASSERT_EQ(wrist.name, "wrist");
  ASSERT_EQ(ext.T_ref_camera.size(), size_t(kT) * 16);
  ASSERT_EQ(wrist.T_ref_camera.size(), size_t(kT) * 16);
  EXPECT_EQ(e->pose_frame, "world");  // the same base frame as T_ref_wrist
  EXPECT_EQ(e->attributes["cameras"]["wrist"]["pose"], "observation/camera_extrinsics/13062452_left");
  // exterior_1, worked by hand from (0.3, −0.5, 0.4, −π/2, 0, −π/2)
  const Eigen::Matrix4d T_base_ext = (Eigen::Matrix4d() << 0, 0, 1, 0.3,  //
                                      -1, 0, 0, -0.5,                     //
                                      0, -1, 0, 0.4,                      //
                                      0, 0, 0, 1)
                                         .finished();
  using RowMajor4d = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;
  for (int f = 0; f < kT; ++f) {
    const Eigen::Map<const RowMajor4d> got(ext.pose_at(f).data());
    EXPECT_LT((got - T_base_ext).norm(), 1e-12) << "frame " << f;
  }
  // a point 1 m ahead of the camera, 0.1 m right and 0.2 m down in the image (OpenCV
  // camera axes) lies 1 m along base +x from the camera, 0.1 m toward −y, 0.2 m lower
  const Eigen::Map<const RowMajor4d> T_base_camera(ext.pose_at(5).data());
  const Eigen::Vector4d p_base = T_base_camera * Eigen::Vector4d(0.1, 0.2, 1.0, 1.0);
  EXPECT_LT((p_base.head<3>() - Eigen::Vector3d(1.3, -0.6, 0.2)).norm(), 1e-12) << p_base.transpose();
  // the wrist camera moves: each step is its own extrinsic, R = Rz(yaw) · Ry(pitch) · Rx(roll)
  for (int f = 0; f < kT; ++f) {
    const auto c = extrinsic_at(kWristSerial, f);
    Eigen::Matrix4d want = Eigen::Matrix4d::Identity();
    want.topLeftCorner<3, 3>() =
        (Eigen::AngleAxisd(c[5], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(c[4], Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(c[3], Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    want.block<3, 1>(0, 3) = Eigen::Vector3d(c[0], c[1], c[2]);
    const Eigen::Map<const RowMajor4d> got(wrist.pose_at(f).data());
    EXPECT_LT((got - want).norm(), 1e-12) << "frame " << f;
  }
  EXPECT_TRUE(e->check_shapes().is_ok());
  // without --images nothing is read
  auto plain = read_droid_episode(dir_ / "ep", options());
  ASSERT_TRUE(plain.is_ok());
  EXPECT_TRUE(plain->cameras.empty());
}

TEST(DroidCameraPoseTest, MissingExtrinsicsLeavePosesUnknown) {
  const fs::path d = temp_dir("noextr");
  Layout L = droid_layout(5);
  L.erase("observation/camera_extrinsics/13062452_left");  // the wrist's right lens stays: not used
  write_episode(d / "ep", "noextr", 5, &L);
  DroidOptions o = options();
  o.images = true;
  auto e = read_droid_episode(d / "ep", o);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  ASSERT_EQ(e->cameras.size(), 2u);
  EXPECT_EQ(e->cameras[0].T_ref_camera.size(), 80u);  // exterior_1 still has its poses
  EXPECT_TRUE(e->cameras[1].T_ref_camera.empty());
  EXPECT_EQ(e->attributes["cameras"]["wrist"]["pose"], "unknown (no observation/camera_extrinsics/13062452_left)");
  EXPECT_EQ(e->attributes["cameras"]["exterior_1"]["pose"], "observation/camera_extrinsics/24400334_left");
  fs::remove_all(d);
}

TEST(DroidCameraPoseTest, NonFiniteOrMisshapenExtrinsicFailsTheEpisode) {
  const fs::path d = temp_dir("badextr");
  DroidOptions o = options();
  o.images = true;
  Layout L = droid_layout(5);
  L["observation/camera_extrinsics/13062452_left"].v[2 * 6 + 3] = NAN;
  write_episode(d / "ep", "badextr", 5, &L);
  auto e = read_droid_episode(d / "ep", o);
  ASSERT_FALSE(e.is_ok());
  const std::string h5 = (d / "ep" / "trajectory.h5").string();
  EXPECT_EQ(e.status().to_string(),
            "camera extrinsic [3] is not finite (nan), " + h5 +
                ", episode badextr, frame 2, field observation/camera_extrinsics/13062452_left");
  L = droid_layout(5);
  auto& x = L["observation/camera_extrinsics/24400334_left"];
  x.shape = {5, 3};
  x.v.resize(15);
  write_episode(d / "ep", "badextr", 5, &L);
  e = read_droid_episode(d / "ep", o);
  ASSERT_FALSE(e.is_ok());
  EXPECT_EQ(e.status().to_string(),
            "dataset 'observation/camera_extrinsics/24400334_left' has shape (5, 3), expected (T, 6), " + h5 +
                ", episode badextr, field observation/camera_extrinsics/24400334_left");
  fs::remove_all(d);
}

TEST(DroidVideoTest, ShortVideoLeavesTheLastStepsWithoutImages) {
  const fs::path d = temp_dir("short");
  write_episode(d / "ep", "short", 6, nullptr, 4);
  DroidOptions o = options();
  o.images = true;
  o.cameras = {"wrist"};
  auto e = read_droid_episode(d / "ep", o);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  ASSERT_EQ(e->cameras[0].jpeg.size(), 6u);
  EXPECT_FALSE(e->cameras[0].jpeg[3].empty());
  EXPECT_TRUE(e->cameras[0].jpeg[4].empty());
  EXPECT_TRUE(e->cameras[0].jpeg[5].empty());
  o.allow_short_video = false;
  auto strict = read_droid_episode(d / "ep", o);
  ASSERT_FALSE(strict.is_ok());
  EXPECT_EQ(strict.status().to_string(), "video has 4 frames for 6 steps, " +
                                             (d / "ep" / "recordings" / "MP4" / "13062452.mp4").string() +
                                             ", episode short");
  fs::remove_all(d);
}

// ---- bad input: each with its exact message -------------------------------------------

/// Converts a copy of the standard layout changed by `edit`; returns the error text.
std::string error_for(const std::string& tag, const std::function<void(Layout&)>& edit, DroidOptions o = options(),
                      fs::path* where = nullptr) {
  const fs::path d = temp_dir("bad_" + tag);
  Layout L = droid_layout(8);
  edit(L);
  write_episode(d / "ep", "bad", 8, &L, 0);
  auto e = read_droid_episode(d / "ep", o);
  if (where) *where = d / "ep" / "trajectory.h5";
  std::string out = e.is_ok() ? "ok" : e.status().to_string();
  fs::remove_all(d);
  return out;
}

TEST(DroidBadInputTest, TruncatedTrajectoryFailsNamingTheFileAndDoesNotHang) {
  // a download cut short: HDF5 refuses the file (once this deadlocked on the reader's lock)
  const fs::path d = temp_dir("truncated");
  write_episode(d / "ep", "cut", 8, nullptr, 0);
  const fs::path h5 = d / "ep" / "trajectory.h5";
  const std::string whole = value_or_throw(read_file(h5.string()));
  for (const size_t cut :
       {size_t(1), size_t(8), size_t(100), size_t(800), whole.size() / 3, whole.size() / 2, whole.size() - 1}) {
    ASSERT_TRUE(write_file_atomic(h5.string(), std::string_view(whole).substr(0, cut)).is_ok());
    const Status st = gala::testing::within_deadline(60, "read_droid_episode on a truncated file",
                                                     [&] { return read_droid_episode(d / "ep", options()).status(); });
    ASSERT_FALSE(st.is_ok()) << "cut at " << cut;
    EXPECT_EQ(st.where().path, h5.string()) << st.to_string();
  }
  // and the reader is usable afterwards: the lock was released
  ASSERT_TRUE(write_file_atomic(h5.string(), whole).is_ok());
  EXPECT_TRUE(read_droid_episode(d / "ep", options()).is_ok());
  fs::remove_all(d);
}

TEST(DroidBadInputTest, DatasetClaimingMoreThanTheFileHoldsIsRefusedBeforeAllocating) {
  // found by fuzzing: a damaged header's shape reached the allocation (std::bad_alloc)
  const fs::path d = temp_dir("huge");
  write_episode(d / "ep", "huge", 6, nullptr, 0);
  {
    std::lock_guard lock(hdf5_mutex());
    H5::H5File f((d / "ep" / "trajectory.h5").string(), H5F_ACC_RDWR);
    f.unlink("observation/robot_state/joint_positions");
    const hsize_t dims[2] = {hsize_t(1) << 31, 7};  // 120 GB of float64 that were never written
    f.openGroup("observation/robot_state")
        .createDataSet("joint_positions", H5::PredType::IEEE_F64LE, H5::DataSpace(2, dims));
  }
  const Status st = read_droid_episode(d / "ep", options()).status();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(
      st.message().find("dataset 'observation/robot_state/joint_positions' claims 120259084288 bytes but the file "
                        "stores 0 bytes of it (damaged file?)"),
      std::string::npos)
      << st.to_string();
  EXPECT_EQ(st.where().path, (d / "ep" / "trajectory.h5").string());
  fs::remove_all(d);
}

TEST(DroidBadInputTest, MissingDataset) {
  fs::path p;
  const std::string m = error_for(
      "missing", [](Layout& L) { L.erase("observation/robot_state/gripper_position"); }, options(), &p);
  EXPECT_EQ(m, "missing dataset 'observation/robot_state/gripper_position', " + p.string() +
                   ", episode bad, field observation/robot_state/gripper_position");
}

TEST(DroidBadInputTest, WrongShapes) {
  fs::path p;
  std::string m = error_for(
      "shape",
      [](Layout& L) {
        auto& d = L["observation/robot_state/cartesian_position"];
        d.shape = {4, 12};
      },
      options(), &p);
  EXPECT_EQ(m, "dataset 'observation/robot_state/cartesian_position' has shape (4, 12), expected (T, 6), " +
                   p.string() + ", episode bad, field observation/robot_state/cartesian_position");
  m = error_for(
      "rows",
      [](Layout& L) {
        auto& d = L["observation/robot_state/joint_positions"];
        d.shape = {7, 7};
        d.v.resize(49);
      },
      options(), &p);
  EXPECT_EQ(m,
            "dataset 'observation/robot_state/joint_positions' has shape (7, 7), expected 8 rows like "
            "'observation/robot_state/cartesian_position', " +
                p.string() + ", episode bad, field observation/robot_state/joint_positions");
}

TEST(DroidBadInputTest, NaN) {
  fs::path p;
  std::string m = error_for(
      "nan", [](Layout& L) { L["observation/robot_state/gripper_position"].v[3] = NAN; }, options(), &p);
  EXPECT_EQ(m, "gripper_position is not finite (nan), " + p.string() +
                   ", episode bad, frame 3, field observation/robot_state/gripper_position");
  m = error_for(
      "nan_pose", [](Layout& L) { L["observation/robot_state/cartesian_position"].v[6 * 5 + 4] = INFINITY; }, options(),
      &p);
  EXPECT_EQ(m, "cartesian_position[4] is not finite (inf), " + p.string() +
                   ", episode bad, frame 5, field observation/robot_state/cartesian_position");
  m = error_for(
      "nan_action", [](Layout& L) { L["action/joint_velocity"].v[7 * 2 + 1] = NAN; }, options(), &p);
  EXPECT_EQ(
      m, "action value [1] is not finite (nan), " + p.string() + ", episode bad, frame 2, field action/joint_velocity");
}

TEST(DroidBadInputTest, GripperOutsideLimitsClampedOrRejected) {
  auto edit = [](Layout& L) { L["observation/robot_state/gripper_position"].v[5] = 1.3; };
  DroidOptions o = options();
  o.limits.policy = LimitPolicy::kReject;
  fs::path p;
  const std::string m = error_for("limit", edit, o, &p);
  EXPECT_EQ(m, "joint 'finger_joint' = 1.053 outside [0, 0.81], " + p.string() +
                   ", episode bad, frame 5, side right, field observation/robot_state/gripper_position");
  // clamped: frame 5 is posed like a fully closed gripper
  const fs::path d = temp_dir("clamp");
  Layout L = droid_layout(8);
  edit(L);
  L["observation/robot_state/gripper_position"].v[6] = 1.0;
  write_episode(d / "ep", "clamp", 8, &L, 0);
  auto e = read_droid_episode(d / "ep", options());
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  EXPECT_TRUE(std::ranges::equal(e->points_at(5, Side::kRight), e->points_at(6, Side::kRight)));
  EXPECT_EQ(e->state[5 * 8 + 7], 1.3f);  // the native state keeps the logged value
  fs::remove_all(d);
}

TEST(DroidBadInputTest, TimestampsThatDoNotIncrease) {
  fs::path p;
  const std::string m = error_for(
      "time",
      [](Layout& L) {
        auto& ns = L["observation/timestamp/robot_state/robot_timestamp_nanos"].v;
        ns[4] = ns[3];
        L["observation/timestamp/robot_state/robot_timestamp_seconds"].v[4] =
            L["observation/timestamp/robot_state/robot_timestamp_seconds"].v[3];
      },
      options(), &p);
  EXPECT_EQ(m, "robot timestamp does not increase (0.200000001 s after 0.200000001 s from the first step), " +
                   p.string() +
                   ", episode bad, frame 4, field observation/timestamp/robot_state/robot_timestamp_nanos");
}

TEST(DroidBadInputTest, MissingFilesAndBadMetadata) {
  const fs::path d = temp_dir("files");
  fs::create_directories(d / "empty");
  auto e = read_droid_episode(d / "empty", options());
  EXPECT_EQ(e.status().to_string(), "no trajectory.h5 in the DROID episode folder, " + (d / "empty").string());
  e = read_droid_episode(d / "nothing", options());
  EXPECT_EQ(e.status().to_string(), "DROID episode not found, " + (d / "nothing").string());
  write_episode(d / "ep", "meta", 4, nullptr, 0);
  std::ofstream(d / "ep" / "metadata_meta.json") << "{\"uuid\": ";
  e = read_droid_episode(d / "ep", options());
  ASSERT_FALSE(e.is_ok());
  EXPECT_EQ(e.status().message().rfind("metadata is not valid JSON: ", 0), 0u) << e.status().to_string();
  EXPECT_EQ(e.status().where().path, (d / "ep" / "metadata_meta.json").string());
  // without metadata: the folder names the episode, the h5 attribute gives the task
  fs::remove(d / "ep" / "metadata_meta.json");
  e = read_droid_episode(d / "ep", options());
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  EXPECT_EQ(e->id, "ep");
  EXPECT_EQ(e->language, "h5 task");
  e = read_droid_episode(d / "ep" / "", options());  // a trailing slash names it the same
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  EXPECT_EQ(e->id, "ep");
  // not an HDF5 file
  std::ofstream(d / "ep" / "trajectory.h5") << "not hdf5";
  e = read_droid_episode(d / "ep", options());
  EXPECT_EQ(e.status().to_string(), "not an HDF5 file, " + (d / "ep" / "trajectory.h5").string());
  fs::remove_all(d);
}

TEST(DroidBadInputTest, EmbodimentWithoutGripper) {
  DroidOptions o;
  o.embodiment = value_or_throw(emb::Embodiment::load(fs::path(GALA_SOURCE_DIR) / "embodiments" / "xhand_right"));
  fs::path p;
  const std::string m = error_for(
      "nogripper", [](Layout&) {}, o, &p);
  EXPECT_EQ(m, "embodiment 'xhand_right' has no gripper mapping (DROID logs gripper_position), " + p.string());
}

// ---- the tool ---------------------------------------------------------------------------

using gala::test_support::run_tool;
using gala::test_support::ToolRun;

std::map<std::string, std::string> folder_bytes(const fs::path& d) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::directory_iterator(d)) out[e.path().filename().string()] = *read_file(e.path().string());
  return out;
}

TEST(DroidToolTest, TruncatedDownloadFailsAloneAndResumeConvertsItOnceRepaired) {
  const fs::path d = temp_dir("tool_truncated");
  for (int i = 0; i < 3; ++i)
    write_episode(d / "raw" / ("ep" + std::to_string(i)), "uuid-" + std::to_string(i), 5 + i, nullptr, 0);
  const fs::path h5 = d / "raw" / "ep1" / "trajectory.h5";
  const std::string whole = value_or_throw(read_file(h5.string()));
  ASSERT_TRUE(write_file_atomic(h5.string(), std::string_view(whole).substr(0, whole.size() / 2)).is_ok());
  const std::string emb = (fs::path(GALA_SOURCE_DIR) / "embodiments" / "robotiq_2f85").string();
  // half-precision, compressed points: the stored statistics must pass gala-check
  const std::string cmd = "gala-convert droid -e " + emb + " --group-size 1 --codec zstd --points-dtype f16 -q -o " +
                          (d / "out").string() + " '" + (d / "raw").string() + "/ep*'";
  ToolRun first = run_tool(cmd);
  EXPECT_EQ(first.code, 1) << first.out;
  EXPECT_NE(first.out.find("failed input: cannot open HDF5 file"), std::string::npos) << first.out;
  EXPECT_NE(first.out.find(h5.string()), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("3 inputs, 2 converted, 0 already done, 1 failed"), std::string::npos) << first.out;
  ToolRun check = run_tool("gala-check -q " + (d / "out").string());
  EXPECT_EQ(check.code, 0) << check.out;
  EXPECT_EQ(shard::Dataset::open((d / "out").string())->num_episodes(), 2);
  // the download is repaired: resume converts it (no --no-resume needed), the rest stays
  ASSERT_TRUE(write_file_atomic(h5.string(), whole).is_ok());
  ToolRun again = run_tool(cmd);
  EXPECT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("3 inputs, 1 converted, 2 already done, 0 failed"), std::string::npos) << again.out;
  EXPECT_NE(again.out.find("1 groups with earlier failures converted again"), std::string::npos) << again.out;
  check = run_tool("gala-check -q " + (d / "out").string());
  EXPECT_EQ(check.code, 0) << check.out;
  EXPECT_EQ(shard::Dataset::open((d / "out").string())->num_episodes(), 3);
  // every input fails: exit 1 and no manifest that could pass for a dataset
  ASSERT_TRUE(write_file_atomic(h5.string(), std::string_view(whole).substr(0, 100)).is_ok());
  ToolRun none =
      run_tool("gala-convert droid -e " + emb + " -q -o " + (d / "none").string() + " " + (d / "raw" / "ep1").string());
  EXPECT_EQ(none.code, 1) << none.out;
  EXPECT_NE(none.out.find("no episode was converted"), std::string::npos) << none.out;
  EXPECT_FALSE(fs::exists(d / "none" / "manifest.json"));
  ToolRun check_none = run_tool("gala-check -q " + (d / "none").string());
  EXPECT_EQ(check_none.code, 1) << check_none.out;
  fs::remove_all(d);
}

TEST(DroidToolTest, PartsAreByteIdenticalToOneJobAndCheckClean) {
  const fs::path d = temp_dir("tool");
  for (int i = 0; i < 5; ++i) write_episode(d / "raw" / ("ep" + std::to_string(i)), "uuid-" + std::to_string(i), 6 + i);
  const std::string emb = (fs::path(GALA_SOURCE_DIR) / "embodiments" / "robotiq_2f85").string();
  const std::string common =
      " -e " + emb + " --group-size 2 --images --image-width 32 -q '" + (d / "raw").string() + "/ep*'";
  ToolRun one = run_tool("gala-convert droid -o " + (d / "one").string() + common);
  ASSERT_EQ(one.code, 0) << one.out;
  for (int i = 0; i < 3; ++i) {
    ToolRun part =
        run_tool("gala-convert droid -o " + (d / "parts").string() + " --part " + std::to_string(i) + "/3" + common);
    ASSERT_EQ(part.code, 0) << part.out;
  }
  ToolRun merge = run_tool("gala-convert merge " + (d / "parts").string());
  ASSERT_EQ(merge.code, 0) << merge.out;
  const auto a = folder_bytes(d / "one"), b = folder_bytes(d / "parts");
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_TRUE(bytes == b.at(name)) << name << " differs";
  }
  ToolRun check = run_tool("gala-check -q " + (d / "one").string());
  EXPECT_EQ(check.code, 0) << check.out;
  EXPECT_NE(check.out.find("no findings"), std::string::npos) << check.out;
  auto ds = shard::Dataset::open((d / "one").string());
  ASSERT_TRUE(ds.is_ok()) << ds.status().to_string();
  EXPECT_EQ(ds->num_episodes(), 5);
  auto ep = ds->episode(ds->find("uuid-3"));
  ASSERT_TRUE(ep.is_ok());
  EXPECT_EQ(ep->num_frames(), 9);
  auto img = ep->image("wrist", 2);
  ASSERT_TRUE(img.is_ok());
  EXPECT_FALSE(img->empty());
  // camera poses went through the shard: the stored extrinsic of step 2, bit for bit
  auto direct = read_droid_episode(d / "raw" / "ep3", [] {
    DroidOptions o = options();
    o.images = true;
    o.video.width = 32;
    return o;
  }());
  ASSERT_TRUE(direct.is_ok()) << direct.status().to_string();
  ASSERT_TRUE(ep->has_camera_poses("wrist"));
  ASSERT_TRUE(ep->has_camera_poses("exterior_1"));
  const auto pose = ep->camera_pose("wrist", 2);
  ASSERT_EQ(pose.size(), 16u);
  EXPECT_TRUE(std::ranges::equal(pose, direct->cameras[1].pose_at(2)));

  // a bad episode is named and skipped; the run exits 1
  std::ofstream(d / "raw" / "ep2" / "trajectory.h5") << "broken";
  ToolRun bad = run_tool("gala-convert droid --no-resume -o " + (d / "bad").string() + common);
  EXPECT_EQ(bad.code, 1) << bad.out;
  EXPECT_NE(bad.out.find("not an HDF5 file, " + (d / "raw" / "ep2" / "trajectory.h5").string()), std::string::npos)
      << bad.out;
  // the embodiment is required
  ToolRun usage = run_tool("gala-convert droid -o " + (d / "x").string() + " " + (d / "raw").string() + "/ep0");
  EXPECT_EQ(usage.code, 2) << usage.out;
  EXPECT_NE(usage.out.find("--embodiment is required"), std::string::npos) << usage.out;
  fs::remove_all(d);
}

}  // namespace
}  // namespace gala::io
