// Tests of the MANO sequence file and the `mano` converter: files written in code with the
// synthetic model, values checked against an independent skinning (tests/human/test_util.h).
#include "temp_dir.h"
#include "tool_run.h"
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <hdf5.h>
#include <opencv2/videoio.hpp>

#include <nlohmann/json.hpp>

#include "../human/test_util.h"
#include "core/file.h"
#include "core/json_schema.h"
#include "human/hand_frame.h"
#include "io/hdf5_util.h"
#include "io/human_convert.h"
#include "io/mano_sequence.h"
#include "shard/reader.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;
using human::testing::example_params;

// cleaned up when the test process exits
fs::path temp_dir(const std::string& name) { return gala::test_support::scratch_dir("manoseq_" + name); }

// small HDF5 C API writers for damaging files
void put_doubles(hid_t f, const char* name, std::vector<hsize_t> dims, const double* data) {
  hid_t sp = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
  hid_t ds = H5Dcreate2(f, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(ds);
  H5Sclose(sp);
}
void put_u8(hid_t f, const char* name, hsize_t n, const uint8_t* data) {
  hid_t sp = H5Screate_simple(1, &n, nullptr);
  hid_t ds = H5Dcreate2(f, name, H5T_STD_U8LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(ds, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(ds);
  H5Sclose(sp);
}
void put_str_attr(hid_t obj, const char* name, const std::string& value) {
  if (H5Aexists(obj, name) > 0) H5Adelete(obj, name);
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, value.size() + 1);
  hid_t sp = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(obj, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, t, value.c_str());
  H5Aclose(a);
  H5Sclose(sp);
  H5Tclose(t);
}

const HumanModels& models() {
  static const HumanModels m = value_or_throw(HumanModels::synthetic());
  return m;
}

// a T-frame axis-angle sequence; the left hand is missing in `left_missing`
ManoSequence make_sequence(int T, int left_missing = 2, uint64_t salt = 0) {
  ManoSequence s;
  s.num_frames = T;
  s.fps = 15;
  s.language = "pick up the mug";
  s.dataset = "hoi4d";
  s.pose_format = ManoPoseFormat::kAxisAngle;
  s.hand_mean = human::HandMean::kFlat;
  s.intrinsics = shard::CameraIntrinsics{600, 610, 320, 240};
  s.image_width = 640;
  s.image_height = 480;
  for (const Side side : kSides) {
    auto& h = s.sides[size_t(index_of(side))];
    h.present = true;
    for (int f = 0; f < T; ++f) {
      const bool ok = !(side == Side::kLeft && f == left_missing);
      human::ManoParams p = example_params(models().get(side), 0.3 * f + index_of(side) + 0.1 * double(salt));
      if (side == Side::kLeft) p.trans.x() -= 0.15;
      const auto aa = p.pose.to_axis_angle();
      h.valid.push_back(ok);
      h.pose.insert(h.pose.end(), aa.begin(), aa.end());
      h.betas.insert(h.betas.end(), p.betas.data(), p.betas.data() + 10);
      h.trans.insert(h.trans.end(), p.trans.data(), p.trans.data() + 3);
    }
  }
  return s;
}

std::string write_seq(const ManoSequence& s, const fs::path& path) {
  const Status st = write_mano_sequence(s, path.string());
  EXPECT_TRUE(st.is_ok()) << st.to_string();
  return path.string();
}

TEST(ManoSequence, WriteReadRoundTripAllPoseForms) {
  const fs::path d = temp_dir("roundtrip");
  ManoSequence s = make_sequence(4);
  s.timestamps_s = {0.0, 0.1, 0.2, 0.3};
  s.sides[0].keypoints.assign(4 * 63, 0.25f);
  const ManoSequence r = value_or_throw(read_mano_sequence(write_seq(s, d / "a.h5")));
  EXPECT_EQ(r.num_frames, 4);
  EXPECT_EQ(r.language, "pick up the mug");
  EXPECT_EQ(r.sides[0].valid, s.sides[0].valid);
  EXPECT_EQ(r.sides[1].pose, s.sides[1].pose);
  EXPECT_EQ(r.sides[0].keypoints.size(), 4u * 63);
  EXPECT_EQ(r.timestamps_s, s.timestamps_s);
  ASSERT_TRUE(r.intrinsics.has_value());
  EXPECT_EQ(r.intrinsics->fy, 610);

  // rotation matrices and PCA give the same parameters as axis-angle
  const human::ManoModel& m = models().get(Side::kRight);
  const human::ManoParams ref = value_or_throw(mano_params_at(s, Side::kRight, 3, m));
  ManoSequence rm = s;
  rm.pose_format = ManoPoseFormat::kRotmat;
  for (const Side side : kSides) {
    rm.sides[size_t(side)].pose.clear();
    for (int f = 0; f < 4; ++f) {
      const human::ManoParams p = value_or_throw(mano_params_at(s, side, f, models().get(side)));
      for (const auto& R : p.pose.rotations)
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) rm.sides[size_t(side)].pose.push_back(R(i, j));
    }
  }
  const ManoSequence rr = value_or_throw(read_mano_sequence(write_seq(rm, d / "rotmat.h5")));
  const human::ManoParams pr = value_or_throw(mano_params_at(rr, Side::kRight, 3, m));
  for (int j = 0; j < 16; ++j) EXPECT_LT((pr.pose.rotations[size_t(j)] - ref.pose.rotations[size_t(j)]).norm(), 1e-9);

  ManoSequence pca = s;
  pca.pose_format = ManoPoseFormat::kPca;
  pca.pca_components = 45;
  const Eigen::MatrixXd& C = m.arrays().hands_components;
  for (const Side side : kSides) {
    auto& pose = pca.sides[size_t(side)].pose;
    for (int f = 0; f < 4; ++f) {
      Eigen::Map<Eigen::Matrix<double, 45, 1>> art(pose.data() + f * 48 + 3);
      art = C.transpose().colPivHouseholderQr().solve(Eigen::VectorXd(art));  // coeffs · C = articulation
    }
  }
  const ManoSequence rp = value_or_throw(read_mano_sequence(write_seq(pca, d / "pca.h5")));
  const human::ManoParams pp = value_or_throw(mano_params_at(rp, Side::kRight, 3, m));
  for (int j = 0; j < 16; ++j) EXPECT_LT((pp.pose.rotations[size_t(j)] - ref.pose.rotations[size_t(j)]).norm(), 1e-6);
  fs::remove_all(d);
}

// the file as the schema sees it: root attributes and every dataset's shape
nlohmann::json describe(const std::string& path) {
  const H5Reader r = value_or_throw(H5Reader::open(path));
  nlohmann::json d = {{"attributes", r.attributes("")}, {"datasets", nlohmann::json::object()}};
  std::function<void(const std::string&)> walk = [&](const std::string& g) {
    for (const auto& c : value_or_throw(r.children(g))) {
      const std::string p = g.empty() ? c : g + "/" + c;
      if (r.has_group(p))
        walk(p);
      else
        d["datasets"][p] = {{"shape", value_or_throw(r.shape(p))}};
    }
  };
  walk("");
  return d;
}

TEST(ManoSequence, WrittenFilesFollowTheSchema) {
  const fs::path d = temp_dir("schema");
  ManoSequence s = make_sequence(3);
  s.timestamps_s = {0, 0.1, 0.2};
  s.sides[1].keypoints.assign(3 * 63, 0.f);
  nlohmann::json doc = describe(write_seq(s, d / "a.h5"));
  auto violations = [](const nlohmann::json& j) {
    return value_or_throw(validate_json(j, "mano_sequence.schema.json"));
  };
  const auto ok = violations(doc);
  EXPECT_TRUE(ok.empty()) << (ok.empty() ? "" : ok[0].json_path + ": " + ok[0].message) << "\n" << doc.dump(1);
  nlohmann::json bad = doc;
  bad["attributes"]["pose_format"] = "quaternion";
  EXPECT_FALSE(violations(bad).empty());
  bad = doc;
  bad["attributes"].erase("hand_mean");
  EXPECT_FALSE(violations(bad).empty());
  bad = doc;
  bad["datasets"]["right/trans"]["shape"] = {3, 4};
  EXPECT_FALSE(violations(bad).empty());
  bad = doc;
  bad["datasets"]["right/extra"] = {{"shape", {3}}};
  EXPECT_FALSE(violations(bad).empty());
  fs::remove_all(d);
}

TEST(ManoSequence, MillimetreUnitsAndSharedBetasAreRead) {
  // a file written by hand: units mm, one betas row shared by every frame
  const fs::path d = temp_dir("mm");
  ManoSequence s = make_sequence(3);
  s.sides[0].present = false;
  write_seq(s, d / "m.h5");
  {
    // rewrite trans in mm and betas as (10) with the HDF5 C API
    const std::string p = (d / "m.h5").string();
    hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    H5Ldelete(f, "right/trans", H5P_DEFAULT);
    H5Ldelete(f, "right/betas", H5P_DEFAULT);
    std::vector<double> t = s.sides[1].trans;
    for (double& x : t) x *= 1000;
    hsize_t td[2] = {3, 3}, bd[1] = {10};
    put_doubles(f, "right/trans", {td[0], td[1]}, t.data());
    put_doubles(f, "right/betas", {bd[0]}, s.sides[1].betas.data());
    put_str_attr(f, "units", "mm");
    H5Fclose(f);
  }
  const ManoSequence r = value_or_throw(read_mano_sequence((d / "m.h5").string()));
  EXPECT_FALSE(r.sides[0].present);
  ASSERT_EQ(r.sides[1].betas.size(), 30u);
  for (size_t i = 0; i < 9; ++i) EXPECT_NEAR(r.sides[1].trans[i], s.sides[1].trans[i], 1e-12);
  for (size_t i = 0; i < 10; ++i) EXPECT_EQ(r.sides[1].betas[20 + i], s.sides[1].betas[i]);
  fs::remove_all(d);
}

TEST(ManoConvert, PointsPosesActionsMatchAnIndependentSkinning) {
  const fs::path d = temp_dir("convert");
  const ManoSequence s = make_sequence(5, 2);
  const std::string path = write_seq(s, d / "seq_007.h5");
  HumanConvertOptions o;
  o.seed = 11;
  const shard::Episode e = value_or_throw(convert_mano_sequence(path, models(), o));
  ASSERT_TRUE(e.check_shapes().is_ok());
  EXPECT_EQ(e.id, "seq_007");
  EXPECT_EQ(e.dataset, "hoi4d");
  EXPECT_EQ(e.embodiment_kind, "human_hand");
  EXPECT_EQ(e.pose_frame, "camera");
  EXPECT_EQ(e.language, "pick up the mug");
  EXPECT_DOUBLE_EQ(e.timestamps_s[3], 3.0 / 15);
  ASSERT_EQ(e.action_names.size(), 132u);
  EXPECT_EQ(e.action_names[0], "left_wrist_x");
  EXPECT_EQ(e.action_names[66], "right_wrist_x");
  EXPECT_EQ(e.action_names[6], "left_thumb_cmc_x");
  EXPECT_EQ(e.state_names, e.action_names);

  for (int f = 0; f < 5; ++f)
    for (const Side side : kSides) {
      SCOPED_TRACE(testing::Message() << "frame " << f << " side " << side);
      const bool expect_valid = !(side == Side::kLeft && f == 2);
      ASSERT_EQ(e.is_valid(f, side), expect_valid);
      if (!expect_valid) {
        for (int i = 0; i < 16; ++i) EXPECT_EQ(e.pose_at(f, side)[i], 0.0);
        for (int i = 0; i < 66; ++i) EXPECT_EQ(e.action[size_t(f) * 132 + size_t(i)], 0.f);
        continue;
      }
      const human::ManoModel& m = models().get(side);
      const human::ManoParams p = value_or_throw(mano_params_at(s, side, f, m));
      // independent skinning and keypoints
      human::Joints16 J;
      const geometry::Points3d V = human::testing::reference_lbs(m.arrays(), p, true, &J);
      human::Keypoints21 kp_mano;
      kp_mano.topRows<16>() = J;
      for (int t = 0; t < 5; ++t) kp_mano.row(16 + t) = V.row(m.tip_vertices()[size_t(t)]);
      const human::Keypoints21 kp = human::mano_to_openpose(kp_mano);
      bool ok = false;
      const Eigen::Isometry3d T = human::hand_frame_from_keypoints(kp, side, &ok);
      ASSERT_TRUE(ok);
      const double* pose = e.pose_at(f, side).data();
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) EXPECT_NEAR(pose[4 * r + c], T.matrix()(r, c), 1e-5);
      // the same fixed samples, interpolated on the reference mesh and moved to the wrist frame
      const human::HandCloudSampler sampler =
          value_or_throw(human::HandCloudSampler::create(m, 11, "seq_007", o.cloud));
      const auto& smp = sampler.samples();
      const float* pts = e.points_at(f, side).data();
      double worst = 0;
      for (int i = 0; i < 1024; ++i) {
        const auto& F = m.arrays().faces.row(smp.face[size_t(i)]);
        Eigen::Vector3d q = Eigen::Vector3d::Zero();
        for (int k = 0; k < 3; ++k) q += double(smp.barycentric(i, k)) * V.row(F[k]).transpose();
        const Eigen::Vector3d w = T.inverse() * q;
        for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(w[c] - double(pts[3 * i + c])));
      }
      EXPECT_LT(worst, 2e-5) << "metres";
      // native action: wrist position and rotation in the camera frame, keypoints in the wrist frame
      const float* act = e.action.data() + size_t(f) * 132 + size_t(side) * 66;
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(act[c], T.translation()[c], 1e-5);
      const Eigen::Vector3d rv = human::axis_angle_from_rotation(T.rotation());
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(act[3 + c], rv[c], 1e-4);
      const Eigen::Vector3d tip = T.inverse() * Eigen::Vector3d(kp.row(20).transpose());
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(act[6 + 19 * 3 + c], tip[c], 2e-5);
      EXPECT_EQ(e.state[size_t(f) * 132 + size_t(side) * 66], act[0]);
    }
  // part ids are finger segments, fixed per episode
  const auto first = e.part_ids_at(0, Side::kRight), later = e.part_ids_at(4, Side::kRight);
  EXPECT_EQ(std::vector<uint8_t>(first.begin(), first.end()), std::vector<uint8_t>(later.begin(), later.end()));
  fs::remove_all(d);
}

TEST(ManoConvert, MirrorLeftIsExplicit) {
  const fs::path d = temp_dir("mirror");
  const std::string path = write_seq(make_sequence(2, -1), d / "s.h5");
  HumanConvertOptions o;
  const shard::Episode plain = value_or_throw(convert_mano_sequence(path, models(), o));
  o.cloud.mirror_left_to_right = true;
  const shard::Episode mir = value_or_throw(convert_mano_sequence(path, models(), o));
  EXPECT_EQ(mir.attributes["mirrored_left"], true);
  EXPECT_EQ(plain.attributes["mirrored_left"], false);
  for (int i = 0; i < 1024; ++i) {
    EXPECT_FLOAT_EQ(mir.points_at(1, Side::kLeft)[3 * i + 1], -plain.points_at(1, Side::kLeft)[3 * i + 1]);
    EXPECT_FLOAT_EQ(mir.points_at(1, Side::kRight)[3 * i + 1],
                    plain.points_at(1, Side::kRight)[3 * i + 1]);  // right untouched
  }
  fs::remove_all(d);
}

TEST(ManoConvert, CameraFramesFromThePairedVideo) {
  const fs::path d = temp_dir("video");
  {
    cv::VideoWriter w((d / "image.mp4").string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 15, cv::Size(640, 480));
    ASSERT_TRUE(w.isOpened());
    for (int f = 0; f < 3; ++f) w.write(cv::Mat(480, 640, CV_8UC3, cv::Scalar(40 * f, 100, 200)));
  }
  ManoSequence s = make_sequence(4, -1);
  s.video = "image.mp4";
  const std::string path = write_seq(s, d / "s.h5");
  HumanConvertOptions o;
  o.images = true;
  o.image_width = 160;
  const shard::Episode e = value_or_throw(convert_mano_sequence(path, models(), o));
  ASSERT_EQ(e.cameras.size(), 1u);
  const auto& cam = e.cameras[0];
  EXPECT_EQ(cam.width, 160);
  EXPECT_EQ(cam.height, 120);
  ASSERT_EQ(cam.jpeg.size(), 4u);
  EXPECT_FALSE(cam.jpeg[2].empty());
  EXPECT_TRUE(cam.jpeg[3].empty()) << "the video has 3 frames";
  EXPECT_EQ(uint8_t(cam.jpeg[0][0]), 0xFF);
  EXPECT_NEAR(cam.intrinsics.fx, 150, 1e-9);
  EXPECT_NEAR(cam.intrinsics.fy, 152.5, 1e-9);
  EXPECT_NEAR(cam.intrinsics.cx, (320 + 0.5) / 4 - 0.5, 1e-9);
  // no intrinsics: a clear error
  s.intrinsics.reset();
  const std::string p2 = write_seq(s, d / "noK.h5");
  const auto bad = convert_mano_sequence(p2, models(), o);
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().to_string().find("no camera intrinsics"), std::string::npos) << bad.status().to_string();
  fs::remove_all(d);
}

// rewrites one dataset or attribute of a valid file to make it bad
std::string error_of(const std::function<void(hid_t)>& damage, const std::string& name) {
  const fs::path d = temp_dir("bad_" + name);
  const std::string p = write_seq(make_sequence(3), d / (name + ".h5"));
  hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  damage(f);
  H5Fclose(f);
  const auto r = convert_mano_sequence(p, models(), {});
  fs::remove_all(d);
  return r.is_ok() ? std::string("ok") : r.status().to_string();
}

TEST(ManoConvert, BadInputsHaveClearMessages) {
  auto has = [](const std::string& msg, const std::string& want) {
    EXPECT_NE(msg.find(want), std::string::npos) << msg << "\n  expected: " << want;
  };
  has(error_of(
          [](hid_t f) {
            H5Ldelete(f, "right/pose", H5P_DEFAULT);
            std::vector<double> z(135, 0.0);
            put_doubles(f, "right/pose", {3, 45}, z.data());
          },
          "shape"),
      "dataset 'right/pose' has shape 3×45, expected 3×48");
  const std::string nan_error = error_of(
      [](hid_t f) {
        std::vector<double> t(9, 0.4);
        t[4] = std::nan("");
        hid_t ds = H5Dopen2(f, "left/trans", H5P_DEFAULT);
        H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, t.data());
        H5Dclose(ds);
      },
      "nan");
  has(nan_error, "non-finite value at index 1 in a valid frame, ");
  has(nan_error, "frame 1, side left, field left/trans");
  has(error_of(
          [](hid_t f) {
            H5Ldelete(f, "left", H5P_DEFAULT);
            H5Ldelete(f, "right", H5P_DEFAULT);
          },
          "nohand"),
      "no hand in the sequence: neither group 'left' nor group 'right' exists");
  has(error_of([](hid_t f) { put_str_attr(f, "format", "something-else"); }, "format"),
      "not a gala MANO sequence: format is 'something-else', expected 'gala-mano-sequence'");
  has(error_of([](hid_t f) { put_str_attr(f, "pose_format", "quaternion"); }, "pf"),
      "pose_format is 'quaternion', expected 'axis_angle', 'pca' or 'rotmat'");
  has(error_of([](hid_t f) { H5Adelete(f, "hand_mean"); }, "hm"), "hand_mean is '', expected 'flat' or 'add_mean'");
  has(error_of(
          [](hid_t f) {
            H5Ldelete(f, "right/valid", H5P_DEFAULT);
            const uint8_t v[4] = {1, 1, 1, 1};
            put_u8(f, "right/valid", 4, v);
          },
          "frames"),
      "hands disagree on the frame count: 3 vs 4");
  // not HDF5 at all
  const fs::path d = temp_dir("nothdf5");
  ASSERT_TRUE(write_file_atomic((d / "x.h5").string(), "hello").is_ok());
  const auto r = read_mano_sequence((d / "x.h5").string());
  ASSERT_FALSE(r.is_ok());
  has(r.status().to_string(), "not a MANO sequence: not an HDF5 file");
  // a sequence file given as the MANO model
  const std::string seq = write_seq(make_sequence(2), d / "seq.h5");
  const auto m = HumanModels::load(seq, seq);
  ASSERT_FALSE(m.is_ok());
  has(m.status().to_string(), "not a gala MANO model file");
  fs::remove_all(d);
}

// a variable-length string attribute stored as a null pointer, which HDF5 allows (h5py
// writes one for None) and which H5Cpp's std::string read passes to strlen
void put_null_vlen_str_attr(hid_t obj, const char* name) {
  if (H5Aexists(obj, name) > 0) H5Adelete(obj, name);
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  hid_t sp = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(obj, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
  const char* value = nullptr;
  H5Awrite(a, t, &value);
  H5Aclose(a);
  H5Sclose(sp);
  H5Tclose(t);
}

TEST(ManoSequence, NullVariableLengthStringAttributeIsAnErrorNotACrash) {
  // before: SIGSEGV in strlen inside H5::Attribute::read (a fuzz finding, fuzz/README.md)
  const fs::path d = temp_dir("nullvlen");
  const std::string p = write_seq(make_sequence(2), d / "a.h5");
  hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  put_null_vlen_str_attr(f, "format");
  H5Fclose(f);
  const auto r = read_mano_sequence(p);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().to_string().find("not a gala MANO sequence: format is '', expected 'gala-mano-sequence'"),
            std::string::npos)
      << r.status().to_string();
  fs::remove_all(d);
}

TEST(ManoSequence, GlobalHeapWithAnEmptyFreeSpaceObjectIsAnErrorNotAHang) {
#if !GALA_HDF5_PATCHED
  GTEST_SKIP() << "built against an HDF5 without gala's patches (scripts/build-hdf5.sh): "
                  "its global-heap reader loops for ever on this file";
#endif
  // the writer stores its string attributes as variable-length strings, in one global heap
  // collection ("GCOL"): version, 3 reserved bytes, the collection size, then objects of
  // index (2 bytes), reference count (2), reserved (4), size (8) and data padded to 8
  // bytes; index 0 is the free space. Its size set to 0 made HDF5 1.14.5 loop for ever
  // (1.10.8 as well), found by the fuzz harness `human`.
  const fs::path d = temp_dir("heap");
  const std::string p = write_seq(make_sequence(2), d / "a.h5");
  std::string bytes = *read_file(p);
  const size_t gcol = bytes.find("GCOL");
  ASSERT_NE(gcol, std::string::npos);
  uint64_t collection = 0;
  std::memcpy(&collection, bytes.data() + gcol + 8, 8);
  ASSERT_LE(gcol + collection, bytes.size());
  size_t at = gcol + 16;
  bool damaged = false;
  while (at + 16 <= gcol + collection) {
    uint16_t index = 0;
    uint64_t size = 0;
    std::memcpy(&index, bytes.data() + at, 2);
    std::memcpy(&size, bytes.data() + at + 8, 8);
    if (index == 0) {
      std::memset(bytes.data() + at + 8, 0, 8);
      damaged = true;
      break;
    }
    at += 16 + (size + 7) / 8 * 8;
  }
  ASSERT_TRUE(damaged) << "no free-space object in the global heap";
  ASSERT_TRUE(write_file_atomic(p, bytes).is_ok());
  const auto r = read_mano_sequence(p);
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().to_string().find("string attribute 'format' cannot be read (damaged file?)"),
            std::string::npos)
      << r.status().to_string();
  EXPECT_NE(r.status().to_string().find(p), std::string::npos) << r.status().to_string();
  fs::remove_all(d);
}

using gala::test_support::run_tool;
using gala::test_support::ToolRun;

TEST(ManoConvertTool, PartsGiveTheBytesOfOneJobAndPassGalaCheck) {
  const fs::path d = temp_dir("tool");
  fs::create_directories(d / "raw");
  for (int i = 0; i < 3; ++i)
    write_seq(make_sequence(4, i, uint64_t(i)), d / "raw" / ("ep" + std::to_string(i) + ".h5"));
  const std::string in = "'" + (d / "raw").string() + "/*.h5'";
  const std::string common = " --synthetic-mano --group-size 1 -q --seed 5";
  ToolRun r = run_tool("gala-convert mano " + in + " -o " + (d / "one").string() + common);
  ASSERT_EQ(r.code, 0) << r.out;
  for (int part = 0; part < 2; ++part) {
    r = run_tool("gala-convert mano " + in + " -o " + (d / "two").string() + common + " --part " +
                 std::to_string(part) + "/2");
    ASSERT_EQ(r.code, 0) << r.out;
  }
  r = run_tool("gala-convert merge " + (d / "two").string());
  ASSERT_EQ(r.code, 0) << r.out;
  int shards = 0;
  for (const auto& f : fs::directory_iterator(d / "one")) {
    if (f.path().extension() != ".gshard") continue;
    ++shards;
    EXPECT_EQ(*read_file(f.path().string()), *read_file((d / "two" / f.path().filename()).string())) << f.path();
  }
  EXPECT_EQ(shards, 3);
  r = run_tool("gala-check " + (d / "one").string());
  EXPECT_EQ(r.code, 0) << r.out;
  // usage and input errors
  r = run_tool("gala-convert mano " + in + " -o " + (d / "x").string() + " -q");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("a MANO model is required"), std::string::npos) << r.out;
  r = run_tool("gala-convert mano " + in + " -o " + (d / "y").string() + " -q --mano-model " + (d / "raw").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("cannot read the MANO model file"), std::string::npos) << r.out;
  ASSERT_TRUE(write_file_atomic((d / "raw" / "zz_bad.h5").string(), "not hdf5").is_ok());
  r = run_tool("gala-convert mano " + in + " -o " + (d / "z").string() + common);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("zz_bad.h5"), std::string::npos) << r.out;
  fs::remove_all(d);
}

TEST(ManoConvertTool, IsolateKeepsABatchGoingPastAFileThatCrashesHdf5) {
  // a fuzz-found sequence file whose damaged global heap makes Debian's HDF5 1.10 crash
  // while reading a string attribute (the patched 1.14.5 refuses it with an error): with
  // --isolate only that input fails, whichever HDF5 the build uses
  const fs::path d = temp_dir("isolate");
  fs::create_directories(d / "raw");
  fs::copy_file(fs::path(GALA_SOURCE_DIR) / "tests" / "fixtures" / "damaged-hdf5" / "mano-sequence-heap.h5",
                d / "raw" / "a_damaged.h5");
  write_seq(make_sequence(4), d / "raw" / "b_good.h5");
  const std::string cmd = "gala-convert mano '" + (d / "raw").string() + "/*.h5' --synthetic-mano --group-size 1 -q";
  ToolRun r = run_tool(cmd + " --isolate --input-timeout 60 -o " + (d / "out").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("failed input: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find((d / "raw" / "a_damaged.h5").string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2 inputs, 1 converted, 0 already done, 1 failed"), std::string::npos) << r.out;
  EXPECT_EQ(shard::Dataset::open((d / "out").string())->num_episodes(), 1);
  // the converted episode is the one a run without the damaged file writes, bit for bit
  fs::remove(d / "raw" / "a_damaged.h5");
  r = run_tool(cmd + " -o " + (d / "plain").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(*read_file((d / "out" / "shard-00001-00000.gshard").string()),
            *read_file((d / "plain" / "shard-00000-00000.gshard").string()));
  // --input-timeout needs --isolate
  r = run_tool(cmd + " --input-timeout 5 -o " + (d / "x").string());
  EXPECT_EQ(r.code, 2) << r.out;
  fs::remove_all(d);
}

}  // namespace
}  // namespace gala::io
