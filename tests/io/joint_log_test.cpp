// Tests of the joint-log readers and converter: CSV and HDF5 logs for xhand_left/right in
// radians and degrees give the same clouds, GR00T-style modality slicing (Fourier hands),
// and every bad input with its exact message.
#include <gtest/gtest.h>

#include <cstring>
#include "temp_dir.h"
#include "deadline.h"
#include <unistd.h>

#include <H5Cpp.h>

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>

#include "core/file.h"
#include "io/hdf5_util.h"
#include "io/joint_log.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;
namespace emb = gala::embodiment;

// cleaned up when the test process exits
fs::path temp_dir(const std::string& name) { return gala::test_support::scratch_dir("joints_" + name); }

std::shared_ptr<const emb::Embodiment> shipped(const std::string& name) {
  static std::map<std::string, std::shared_ptr<const emb::Embodiment>> cache;
  auto& e = cache[name];
  if (!e) e = value_or_throw(emb::Embodiment::load(fs::path(GALA_SOURCE_DIR) / "embodiments" / name));
  return e;
}

constexpr int kT = 8;
const char* kXhandJoints[12] = {"thumb_bend_joint", "thumb_rota_joint1", "thumb_rota_joint2", "index_bend_joint",
                                "index_joint1",     "index_joint2",      "mid_joint1",        "mid_joint2",
                                "ring_joint1",      "ring_joint2",       "pinky_joint1",      "pinky_joint2"};

/// A joint angle inside every XHand range (radians), different per frame, joint and side.
double xhand_q(int f, int j, int side) {
  if (j == 3) return 0.15 * std::sin(0.7 * f + side);  // index_bend ±0.175
  return 0.1 + 0.12 * f + 0.03 * j + 0.05 * side;      // ≤ 1.4
}

std::string xhand_name(int side, int j) { return std::string(side ? "right" : "left") + "_hand_" + kXhandJoints[j]; }

/// CSV for both XHands: time (s), 24 joints, action.<right joint> (the next frame's angles).
std::string xhand_csv(bool degrees) {
  const double k = degrees ? 180.0 / std::numbers::pi : 1.0;
  std::string s = "time";
  for (int side = 0; side < 2; ++side)
    for (int j = 0; j < 12; ++j) s += "," + xhand_name(side, j);
  for (int j = 0; j < 12; ++j) s += ",action." + xhand_name(1, j);
  s += "\n";
  for (int f = 0; f < kT; ++f) {
    s += fmt::format("{:.17g}", 100.0 + 0.05 * f);
    for (int side = 0; side < 2; ++side)
      for (int j = 0; j < 12; ++j) s += fmt::format(",{:.17g}", k * xhand_q(f, j, side));
    for (int j = 0; j < 12; ++j) s += fmt::format(",{:.17g}", k * xhand_q(f + 1, j, 1));
    s += "\n";
  }
  return s;
}

void put(H5::H5File& f, const std::string& name, std::vector<hsize_t> shape, const std::vector<double>& v) {
  H5::DataSpace sp(int(shape.size()), shape.data());
  f.createDataSet(name, H5::PredType::IEEE_F64LE, sp).write(v.data(), H5::PredType::NATIVE_DOUBLE);
}

/// HDF5 log for both XHands: time in ms, one (T, 12) dataset per hand, radians.
void write_xhand_h5(const fs::path& file, int right_cols = 12, int right_rows = kT) {
  std::lock_guard lock(hdf5_mutex());
  H5::Exception::dontPrint();
  H5::H5File f(file.string(), H5F_ACC_TRUNC);
  f.createGroup("obs");
  std::vector<double> t, l, r;
  for (int i = 0; i < kT; ++i) t.push_back(100000.0 + 50.0 * i);
  for (int i = 0; i < kT; ++i)
    for (int j = 0; j < 12; ++j) l.push_back(xhand_q(i, j, 0));
  for (int i = 0; i < right_rows; ++i)
    for (int j = 0; j < right_cols; ++j) r.push_back(xhand_q(i, j, 1));
  put(f, "timestamp", {hsize_t(kT)}, t);
  put(f, "obs/left_joints", {hsize_t(kT), 12}, l);
  put(f, "obs/right_joints", {hsize_t(right_rows), hsize_t(right_cols)}, r);
  const H5::StrType st(H5::PredType::C_S1, H5T_VARIABLE);
  f.openGroup("/").createAttribute("task", st, H5::DataSpace(H5S_SCALAR)).write(st, std::string("wave"));
}

std::string xhand_descriptor() {
  nlohmann::json names[2];
  for (int side = 0; side < 2; ++side)
    for (int j = 0; j < 12; ++j) names[side].push_back(xhand_name(side, j));
  const nlohmann::json d = {
      {"time", {{"dataset", "timestamp"}, {"unit", "ms"}}},
      {"columns",
       {{{"dataset", "obs/left_joints"}, {"names", names[0]}}, {{"dataset", "obs/right_joints"}, {"names", names[1]}}}},
      {"language_attribute", "task"}};
  return d.dump(2);
}

JointEpisodeOptions pair_options() {
  JointEpisodeOptions o;
  o.embodiments = {shipped("xhand_right"), shipped("xhand_left")};  // any order
  return o;
}

float max_diff(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  float m = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

class JointLogTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = temp_dir("suite");
    std::ofstream(dir_ / "rad.csv") << xhand_csv(false);
    std::ofstream(dir_ / "deg.csv") << xhand_csv(true);
    write_xhand_h5(dir_ / "log.h5");
    std::ofstream(dir_ / "log.json") << xhand_descriptor();
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
};
fs::path JointLogTest::dir_;

TEST_F(JointLogTest, TruncatedHdf5LogFailsNamingItAndDoesNotHang) {
  const fs::path cut_file = dir_ / "cut.h5";
  const std::string whole = value_or_throw(read_file((dir_ / "log.h5").string()));
  JointLogReadOptions h5_read;
  h5_read.hdf5 = value_or_throw(load_hdf5_descriptor(dir_ / "log.json"));
  for (const size_t cut : {size_t(1), size_t(700), whole.size() / 2, whole.size() - 1}) {
    ASSERT_TRUE(write_file_atomic(cut_file.string(), std::string_view(whole).substr(0, cut)).is_ok());
    const Status st = gala::testing::within_deadline(60, "read_joint_log_episode on a truncated file", [&] {
      return read_joint_log_episode(cut_file, h5_read, pair_options()).status();
    });
    ASSERT_FALSE(st.is_ok()) << "cut at " << cut;
    EXPECT_EQ(st.where().path, cut_file.string()) << st.to_string();
  }
  fs::remove(cut_file);
}

/// Where the root group's object header continuation message (superblock version 0,
/// object header version 1, 8-byte addresses: what the writer above makes) keeps the
/// length of the chunk it points to; npos if the file is not laid out so.
size_t root_continuation_length_offset(const std::string& h5) {
  auto u = [&](size_t at, size_t n) {
    uint64_t v = 0;
    if (at + n <= h5.size()) std::memcpy(&v, h5.data() + at, n);
    return v;
  };
  if (h5.compare(0, 8, "\x89HDF\r\n\x1a\n") != 0 || u(8, 1) != 0 || u(13, 1) != 8 || u(14, 1) != 8)
    return std::string::npos;
  const size_t header = size_t(u(64, 8));  // the root symbol table entry's object header address
  if (u(header, 1) != 1) return std::string::npos;
  const size_t end = header + 16 + size_t(u(header + 8, 4));
  for (size_t m = header + 16; m + 8 <= end && m + 8 <= h5.size(); m += 8 + size_t(u(m + 2, 2)))
    if (u(m, 2) == 0x10) return m + 8 + 8;  // type, size, flags, 3 reserved; then address, length
  return std::string::npos;
}

/// Peak virtual memory of this process (VmPeak), bytes.
uint64_t peak_virtual_bytes() {
  std::ifstream in("/proc/self/status");
  std::string key;
  uint64_t kib = 0;
  while (in >> key)
    if (key == "VmPeak:" && in >> kib) return kib * 1024;
  return 0;
}

TEST_F(JointLogTest, ContinuationChunkPastTheEndOfTheFileIsAnErrorWithoutAllocatingIt) {
#if !GALA_HDF5_PATCHED
  GTEST_SKIP() << "built against an HDF5 without gala's patches (scripts/build-hdf5.sh): it "
                  "allocates what a damaged continuation message claims before refusing it";
#endif
  // found by the fuzz harness `joint_log`: the root group's continuation message claims a
  // chunk of 4 GiB in a file of a few KiB. HDF5 1.14.5 allocated a buffer of that size
  // before finding the chunk past the end of the file (21 GiB for another input).
  std::string bytes = value_or_throw(read_file((dir_ / "log.h5").string()));
  const size_t at = root_continuation_length_offset(bytes);
  ASSERT_NE(at, std::string::npos) << "the root group of the written log has no continuation message";
  const uint64_t claimed = 0xff000060;  // bytes, as in the fuzz input
  std::memcpy(bytes.data() + at, &claimed, 8);
  const fs::path damaged = dir_ / "long-continuation.h5";
  ASSERT_TRUE(write_file_atomic(damaged.string(), bytes).is_ok());
  JointLogReadOptions h5_read;
  h5_read.hdf5 = value_or_throw(load_hdf5_descriptor(dir_ / "log.json"));
  const uint64_t peak_before = peak_virtual_bytes();
  ASSERT_GT(peak_before, 0u) << "no VmPeak in /proc/self/status";
  const Status st = read_joint_log_episode(damaged, h5_read, pair_options()).status();
  const uint64_t peak_after = peak_virtual_bytes();
  ASSERT_FALSE(st.is_ok());
  EXPECT_EQ(st.where().path, damaged.string()) << st.to_string();
  EXPECT_LT(peak_after - peak_before, uint64_t(1) << 30)
      << "the open reserved " << (peak_after - peak_before) << " bytes for a chunk that is not in the file";
  fs::remove(damaged);
}

TEST_F(JointLogTest, CsvAndHdf5InRadiansAndDegreesGiveTheSameClouds) {
  auto rad = read_joint_log_episode(dir_ / "rad.csv", {}, pair_options());
  ASSERT_TRUE(rad.is_ok()) << rad.status().to_string();
  JointEpisodeOptions deg_o = pair_options();
  deg_o.degrees = true;
  auto deg = read_joint_log_episode(dir_ / "deg.csv", {}, deg_o);
  ASSERT_TRUE(deg.is_ok()) << deg.status().to_string();
  JointLogReadOptions h5_read;
  h5_read.hdf5 = value_or_throw(load_hdf5_descriptor(dir_ / "log.json"));
  auto h5 = read_joint_log_episode(dir_ / "log.h5", h5_read, pair_options());
  ASSERT_TRUE(h5.is_ok()) << h5.status().to_string();

  EXPECT_EQ(rad->points, h5->points);  // the same radians: the same bytes
  EXPECT_LT(max_diff(rad->points, deg->points), 1e-6f);
  EXPECT_EQ(rad->part_ids, deg->part_ids);
  for (const auto* e : {&*rad, &*deg, &*h5}) {
    EXPECT_EQ(e->embodiment, "xhand_left+xhand_right");
    EXPECT_EQ(e->embodiment_kind, "dexterous_hand");
    EXPECT_EQ(e->num_frames(), kT);
    for (int f = 0; f < kT; ++f) {
      EXPECT_TRUE(e->is_valid(f, Side::kLeft));
      EXPECT_TRUE(e->is_valid(f, Side::kRight));
      EXPECT_NEAR(e->timestamps_s[size_t(f)], 0.05 * f, 1e-9);
    }
    EXPECT_NEAR(e->fps, 20.0, 1e-6);
    EXPECT_EQ(e->part_names.front(), "hand_link");  // side tokens dropped: both hands share part names
    EXPECT_EQ(e->part_names.size(), 18u);
  }
  EXPECT_EQ(h5->language, "wave");
  EXPECT_NEAR(rad->attributes["time_origin_s"].get<double>(), 100.0, 1e-12);

  // the right cloud is exactly the embodiment's own cloud for the logged angles
  const auto& right = *shipped("xhand_right");
  std::vector<double> q = right.neutral();
  for (int j = 0; j < 12; ++j) q[size_t(right.model().find_position(xhand_name(1, j)))] = xhand_q(3, j, 1);
  auto ws = right.make_workspace();
  std::vector<float> xyz(3 * 1024);
  ASSERT_TRUE(right.compute_cloud(q, Side::kRight, *ws, xyz, {}).is_ok());
  EXPECT_TRUE(std::ranges::equal(xyz, rad->points_at(3, Side::kRight)));

  // native state: the specs' state_names (left, then right); action: the action.* columns
  ASSERT_EQ(rad->state_names.size(), 24u);
  EXPECT_EQ(rad->state_names[0], "left_hand_thumb_bend_joint");
  EXPECT_EQ(rad->state_names[12], "right_hand_thumb_bend_joint");
  ASSERT_EQ(rad->action_names.size(), 12u);
  EXPECT_EQ(rad->action_names[0], "action.right_hand_thumb_bend_joint");
  EXPECT_EQ(deg->state_names, rad->state_names);
  EXPECT_EQ(deg->action_names, rad->action_names);
  for (int f = 0; f < kT; ++f)
    for (int j = 0; j < 12; ++j) {
      EXPECT_FLOAT_EQ(rad->state[size_t(f) * 24 + 12 + size_t(j)], float(xhand_q(f, j, 1)));
      EXPECT_FLOAT_EQ(rad->action[size_t(f) * 12 + size_t(j)], float(xhand_q(f + 1, j, 1)));
    }
  // degrees are stored converted: state and action in radians
  EXPECT_LT(max_diff(rad->state, deg->state), 1e-6f);
  EXPECT_LT(max_diff(rad->action, deg->action), 1e-6f);
  EXPECT_EQ(deg->attributes["angle_units_in_log"], "deg");
}

TEST_F(JointLogTest, OneHandFillsItsSideOnly) {
  JointEpisodeOptions o;
  o.embodiments = {shipped("xhand_right")};
  auto e = read_joint_log_episode(dir_ / "rad.csv", {}, o);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  auto both = read_joint_log_episode(dir_ / "rad.csv", {}, pair_options());
  ASSERT_TRUE(both.is_ok());
  EXPECT_EQ(e->embodiment, "xhand_right");
  EXPECT_EQ(e->part_names.front(), "right_hand_link");
  EXPECT_EQ(e->state_names.size(), 12u);
  for (int f = 0; f < kT; ++f) {
    EXPECT_FALSE(e->is_valid(f, Side::kLeft));
    const float* p = e->points_at(f, Side::kLeft).data();
    EXPECT_TRUE(std::all_of(p, p + 3072, [](float x) { return x == 0.f; }));
    const double* T = e->pose_at(f, Side::kLeft).data();
    EXPECT_TRUE(std::all_of(T, T + 16, [](double x) { return x == 0.0; }));
    EXPECT_TRUE(std::equal(p + 0, p + 0, p));
    EXPECT_TRUE(std::ranges::equal(e->points_at(f, Side::kRight), both->points_at(f, Side::kRight)));
    // joint logs have no arm pose: the identity in "world"
    const double* R = e->pose_at(f, Side::kRight).data();
    for (int k = 0; k < 16; ++k) EXPECT_EQ(R[k], k % 5 == 0 ? 1.0 : 0.0);
  }
  // the left hand's 12 columns are neither joints, state nor action here
  o.strict_columns = true;
  auto strict = read_joint_log_episode(dir_ / "rad.csv", {}, o);
  EXPECT_EQ(strict.status().to_string(), "unknown column 'left_hand_thumb_bend_joint', " + (dir_ / "rad.csv").string() +
                                             ", episode rad, field left_hand_thumb_bend_joint");
}

// ---- GR00T-style modality slicing -----------------------------------------------------

const char* kModality = R"({
  "state": {"left_arm": {"start": 0, "end": 7}, "left_hand": {"start": 7, "end": 13},
            "right_arm": {"start": 13, "end": 20}, "right_hand": {"start": 20, "end": 26}},
  "action": {"left_hand": {"start": 0, "end": 6}, "right_hand": {"start": 6, "end": 12}},
  "video": {"ego_view": {"original_key": "observation.images.ego_view"}}
})";

double gr1_state(int f, int i) { return 0.05 + 0.01 * i + 0.04 * f; }  // in every Fourier range (0 … 1)

TEST(ModalityTest, SlicesNameTheStateVectorAndDriveTheHands) {
  const fs::path d = temp_dir("modality");
  std::ofstream(d / "modality.json") << kModality;
  // CSV with the vectors as observation.state.<i> and action.<i>
  std::string csv = "time";
  for (int i = 0; i < 26; ++i) csv += ",observation.state." + std::to_string(i);
  for (int i = 0; i < 12; ++i) csv += ",action." + std::to_string(i);
  std::string plain = "time";  // the same hands with named columns
  for (int i = 0; i < 6; ++i) plain += ",left_hand." + std::to_string(i);
  for (int i = 0; i < 6; ++i) plain += ",right_hand." + std::to_string(i);
  csv += "\n";
  plain += "\n";
  for (int f = 0; f < kT; ++f) {
    csv += std::to_string(f * 50);
    plain += std::to_string(f * 50);
    for (int i = 0; i < 26; ++i) csv += fmt::format(",{:.17g}", gr1_state(f, i));
    for (int i = 0; i < 12; ++i) csv += fmt::format(",{:.17g}", gr1_state(f + 1, i < 6 ? 7 + i : 20 + i - 6));
    for (int i = 0; i < 6; ++i) plain += fmt::format(",{:.17g}", gr1_state(f, 7 + i));
    for (int i = 0; i < 6; ++i) plain += fmt::format(",{:.17g}", gr1_state(f, 20 + i));
    csv += "\n";
    plain += "\n";
  }
  std::ofstream(d / "gr1.csv") << csv;
  std::ofstream(d / "plain.csv") << plain;
  JointEpisodeOptions o;
  o.embodiments = {shipped("fourier_hand_left"), shipped("fourier_hand_right")};
  JointLogReadOptions read;
  read.csv.time_unit = TimeUnit::kMilliseconds;
  read.csv.modality = value_or_throw(load_modality(d / "modality.json"));
  auto e = read_joint_log_episode(d / "gr1.csv", read, o);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  JointLogReadOptions plain_read;
  plain_read.csv.time_unit = TimeUnit::kMilliseconds;
  auto p = read_joint_log_episode(d / "plain.csv", plain_read, o);
  ASSERT_TRUE(p.is_ok()) << p.status().to_string();
  EXPECT_EQ(e->points, p->points);
  EXPECT_EQ(e->part_names.front(), "hand_base_link");

  // the native state is the whole sliced vector, named by the slices
  ASSERT_EQ(e->state_names.size(), 26u);
  EXPECT_EQ(e->state_names[0], "left_arm.0");
  EXPECT_EQ(e->state_names[7], "left_hand.0");
  EXPECT_EQ(e->state_names[25], "right_hand.5");
  ASSERT_EQ(e->action_names.size(), 12u);
  EXPECT_EQ(e->action_names[0], "action.left_hand.0");
  EXPECT_EQ(e->action_names[11], "action.right_hand.5");
  for (int i = 0; i < 26; ++i) EXPECT_FLOAT_EQ(e->state[size_t(3) * 26 + size_t(i)], float(gr1_state(3, i)));
  EXPECT_FLOAT_EQ(e->action[size_t(3) * 12 + 6], float(gr1_state(4, 20)));
  // plain log: the specs' state_names
  EXPECT_EQ(p->state_names.size(), 12u);
  EXPECT_EQ(p->state_names[0], "left_hand.0");

  // the same vectors in HDF5, sliced through the descriptor's modality
  {
    std::lock_guard lock(hdf5_mutex());
    H5::H5File f((d / "gr1.h5").string(), H5F_ACC_TRUNC);
    std::vector<double> st, ac, t;
    for (int i = 0; i < kT; ++i) {
      t.push_back(0.05 * i);
      for (int k = 0; k < 26; ++k) st.push_back(gr1_state(i, k));
      for (int k = 0; k < 12; ++k) ac.push_back(gr1_state(i + 1, k < 6 ? 7 + k : 20 + k - 6));
    }
    put(f, "timestamp", {hsize_t(kT)}, t);
    put(f, "observation.state", {hsize_t(kT), 26}, st);
    put(f, "action", {hsize_t(kT), 12}, ac);
  }
  std::ofstream(d / "gr1.json") << R"({"time": "timestamp", "state_vector": "observation.state",
                                       "action_vector": "action", "modality": "modality.json"})";
  JointLogReadOptions h5r;
  h5r.hdf5 = value_or_throw(load_hdf5_descriptor(d / "gr1.json"));
  auto h = read_joint_log_episode(d / "gr1.h5", h5r, o);
  ASSERT_TRUE(h.is_ok()) << h.status().to_string();
  EXPECT_EQ(h->points, e->points);
  EXPECT_EQ(h->state_names, e->state_names);
  EXPECT_EQ(h->action_names, e->action_names);
  EXPECT_EQ(h->state, e->state);
  fs::remove_all(d);
}

TEST(ModalityTest, FlatFormOverlapsAndBounds) {
  auto flat = parse_modality(R"({"right_hand": {"start": 2, "end": 4}})", "m.json");
  ASSERT_TRUE(flat.is_ok()) << flat.status().to_string();
  ASSERT_EQ(flat->state.size(), 1u);
  auto names = slice_names(flat->state, 5, "", "observation.state");
  ASSERT_TRUE(names.is_ok());
  EXPECT_EQ(*names, (std::vector<std::string>{"observation.state.0", "observation.state.1", "right_hand.0",
                                              "right_hand.1", "observation.state.4"}));
  auto over = parse_modality(R"({"state": {"a": {"start": 0, "end": 3}, "b": {"start": 2, "end": 4}}})", "m.json");
  ASSERT_TRUE(over.is_ok());
  EXPECT_EQ(slice_names(over->state, 4, "", "observation.state").status().to_string(),
            "modality slices 'a' and 'b' overlap at value 2 of 'observation.state', field observation.state");
  EXPECT_EQ(slice_names(over->state, 3, "", "observation.state").status().to_string(),
            "modality slice 'b' [2, 4) is beyond the 3 values of 'observation.state', field observation.state");
  EXPECT_EQ(parse_modality(R"({"state": {"a": {"start": 3, "end": 2}}})", "m.json").status().to_string(),
            "/state/a/end: expected an integer > start (3), m.json, field /state/a/end");
  EXPECT_EQ(parse_modality("[1]", "m.json").status().to_string(), "modality file: expected a JSON object, m.json");
}

// ---- bad input --------------------------------------------------------------------------

// The spec's `gripper:` block works in joint logs as in DROID: a one-arm Robotiq log that
// holds only the gripper scalar (0 open … 1 closed) drives the finger joint through it,
// the clouds are those DROID's mapping gives bit for bit, and the jaws close as the log says.
TEST_F(JointLogTest, GripperBlockReadsTheGripperScalar) {
  const auto robotiq = shipped("robotiq_2f85");
  EXPECT_EQ(robotiq->required_sources(), std::vector<std::string>{"gripper_position"});
  std::ofstream(dir_ / "gripper.csv") << "time,gripper_position\n0,0\n0.1,0.5\n0.2,1\n";
  JointEpisodeOptions o;
  o.embodiments = {robotiq};
  auto e = read_joint_log_episode(dir_ / "gripper.csv", {}, o);
  ASSERT_TRUE(e.is_ok()) << e.status().to_string();
  ASSERT_EQ(e->num_frames(), 3);
  auto ws = robotiq->make_workspace();
  std::vector<double> q(size_t(robotiq->model().num_positions()));
  std::vector<float> want(size_t(robotiq->num_points()) * 3);
  std::vector<uint8_t> parts(size_t(robotiq->num_points()));
  double last_width = INFINITY;
  for (int f = 0; f < 3; ++f) {
    ASSERT_TRUE(e->is_valid(f, Side::kRight));
    EXPECT_FALSE(e->is_valid(f, Side::kLeft));
    q = robotiq->neutral();
    ASSERT_TRUE(robotiq->apply_gripper(0.5 * f, q).is_ok());
    robotiq->forward(q, *ws);
    ASSERT_TRUE(robotiq->cloud_points(Side::kRight, *ws, want, parts).is_ok());
    const auto got = e->points_at(f, Side::kRight);
    EXPECT_EQ(std::memcmp(got.data(), want.data(), want.size() * 4), 0) << "frame " << f;
    // the jaws close along the common y axis: the cloud's y extent shrinks frame by frame
    float lo = INFINITY, hi = -INFINITY;
    for (size_t k = 1; k < got.size(); k += 3) lo = std::min(lo, got[k]), hi = std::max(hi, got[k]);
    EXPECT_LT(hi - lo, last_width) << "frame " << f;
    last_width = hi - lo;
  }
  // --units deg converts joint angles, never the 0 … 1 scalar
  JointEpisodeOptions deg = o;
  deg.degrees = true;
  auto in_degrees = read_joint_log_episode(dir_ / "gripper.csv", {}, deg);
  ASSERT_TRUE(in_degrees.is_ok()) << in_degrees.status().to_string();
  EXPECT_EQ(in_degrees->points, e->points);
  // a log without the scalar names it
  std::ofstream(dir_ / "nogripper.csv") << "time,finger_joint\n0,0\n0.1,0.5\n";
  auto bad = read_joint_log_episode(dir_ / "nogripper.csv", {}, o);
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("gripper_position"), std::string::npos) << bad.status().to_string();
}

class JointLogBadInputTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = temp_dir("bad"); }
  void TearDown() override { fs::remove_all(dir_); }
  /// Writes `text` as <name> and converts it for xhand_right; returns the error text.
  std::string error_for(const std::string& name, const std::string& text, JointEpisodeOptions o = {},
                        const JointLogReadOptions& read = {}) {
    std::ofstream(dir_ / name) << text;
    if (o.embodiments.empty()) o.embodiments = {shipped("xhand_right")};
    auto e = read_joint_log_episode(dir_ / name, read, o);
    return e.is_ok() ? "ok" : e.status().to_string();
  }
  std::string at(const std::string& name) const { return (dir_ / name).string(); }
  /// A right-hand CSV with `edit` applied to the cell (row, column) text (-1: no edit).
  static std::string right_csv(int row = -1, const std::string& column = "", const std::string& cell = "",
                               const std::string& drop = "") {
    std::vector<std::string> cols = {"time"};
    for (int j = 0; j < 12; ++j) cols.push_back(xhand_name(1, j));
    std::string s;
    for (size_t c = 0; c < cols.size(); ++c)
      if (cols[c] != drop) s += (s.empty() ? "" : ",") + cols[c];
    s += "\n";
    for (int f = 0; f < 5; ++f) {
      std::string line;
      for (size_t c = 0; c < cols.size(); ++c) {
        if (cols[c] == drop) continue;
        std::string v = c == 0 ? fmt::format("{}", 0.1 * f) : fmt::format("{}", xhand_q(f, int(c) - 1, 1));
        if (f == row && cols[c] == column) v = cell;
        line += (line.empty() ? "" : ",") + v;
      }
      s += line + "\n";
    }
    return s;
  }
  fs::path dir_;
};

TEST_F(JointLogBadInputTest, MissingJointColumns) {
  EXPECT_EQ(error_for("a.csv", right_csv(-1, "", "", "right_hand_mid_joint1")),
            "log lacks 1 joint columns of embodiment 'xhand_right': right_hand_mid_joint1, " + at("a.csv") +
                ", episode a, field right_hand_mid_joint1");
}

TEST_F(JointLogBadInputTest, UnknownColumns) {
  JointEpisodeOptions o;
  o.state_columns = {"right_hand_index_joint1", "nope"};
  EXPECT_EQ(error_for("b.csv", right_csv(), o),
            "unknown state column 'nope', " + at("b.csv") + ", episode b, field nope");
  o = {};
  o.action_columns = {"action.nope"};
  EXPECT_EQ(error_for("b.csv", right_csv(), o),
            "unknown action column 'action.nope', " + at("b.csv") + ", episode b, field action.nope");
  // a misspelt joint column: missing under its real name, unknown under the wrong one
  std::string text = right_csv();
  text.replace(text.find("right_hand_ring_joint2"), 22, "right_hand_ring_joint9");
  EXPECT_EQ(error_for("c.csv", text),
            "log lacks 1 joint columns of embodiment 'xhand_right': right_hand_ring_joint2, " + at("c.csv") +
                ", episode c, field right_hand_ring_joint2");
}

TEST_F(JointLogBadInputTest, NaNAndBadNumbers) {
  EXPECT_EQ(error_for("n.csv", right_csv(2, "right_hand_index_joint1", "nan")),
            "value is not finite (nan), " + at("n.csv") + ", episode n, frame 2, field right_hand_index_joint1");
  EXPECT_EQ(error_for("e.csv", right_csv(3, "right_hand_pinky_joint2", "")),
            "value is not finite (nan), " + at("e.csv") + ", episode e, frame 3, field right_hand_pinky_joint2");
  EXPECT_EQ(error_for("x.csv", right_csv(1, "right_hand_mid_joint2", "abc")),
            "line 3: 'abc' is not a number, " + at("x.csv") + ", frame 1, field right_hand_mid_joint2");
  std::string text = right_csv();
  text.insert(text.find('\n', text.find('\n') + 1), ",7");
  EXPECT_EQ(error_for("w.csv", text), "line 2 has 14 cells, the header has 13, " + at("w.csv") + ", frame 0");
}

TEST_F(JointLogBadInputTest, LimitsClampedOrRejected) {
  JointEpisodeOptions o;
  o.limits.policy = LimitPolicy::kReject;
  EXPECT_EQ(error_for("l.csv", right_csv(1, "right_hand_index_joint1", "2.5"), o),
            "joint 'right_hand_index_joint1' = 2.5 outside [0, 1.92], " + at("l.csv") +
                ", episode l, frame 1, side right, field right_hand_index_joint1");
  // clamped: the same cloud as the upper limit
  EXPECT_EQ(error_for("l.csv", right_csv(1, "right_hand_index_joint1", "2.5")), "ok");
  JointEpisodeOptions c;
  c.embodiments = {shipped("xhand_right")};
  auto clamped = read_joint_log_episode(dir_ / "l.csv", {}, c);
  std::ofstream(dir_ / "u.csv") << right_csv(1, "right_hand_index_joint1", "1.92");
  auto upper = read_joint_log_episode(dir_ / "u.csv", {}, c);
  ASSERT_TRUE(clamped.is_ok() && upper.is_ok());
  EXPECT_EQ(clamped->points, upper->points);
  EXPECT_FLOAT_EQ(clamped->state[12 + 4], 2.5f);  // the native state keeps the logged value
  // degrees outside the limits after conversion
  o.degrees = true;
  EXPECT_EQ(error_for("d.csv", right_csv(4, "right_hand_thumb_rota_joint1", "-90"), o),
            "joint 'right_hand_thumb_rota_joint1' = -1.5708 outside [-1.05, 1.57], " + at("d.csv") +
                ", episode d, frame 4, side right, field right_hand_thumb_rota_joint1");
}

TEST_F(JointLogBadInputTest, TimeColumnProblems) {
  std::string text = right_csv();
  text.replace(0, 4, "t");
  EXPECT_EQ(error_for("t.csv", text), "missing time column 'time' (set the time column, or none and a frame rate), " +
                                          at("t.csv") + ", field time");
  // no time column at all: the frame rate gives the times
  JointLogReadOptions none;
  none.csv.time_column = "";
  EXPECT_EQ(error_for("f.csv", text, {}, none),
            "the log has no time column: give a frame rate (fps), " + at("f.csv") + ", episode f");
  JointEpisodeOptions fps;
  fps.fps = 30;
  EXPECT_EQ(error_for("f.csv", text, fps, none), "ok");  // with a warning that column 't' is unused
  EXPECT_EQ(error_for("s.csv", right_csv(2, "time", "0.05")),
            "time does not increase (0.05 s after 0.1 s), " + at("s.csv") + ", episode s, frame 2, field time");
}

TEST_F(JointLogBadInputTest, Hdf5DatasetsAndShapes) {
  std::ofstream(dir_ / "log.json") << xhand_descriptor();
  JointLogReadOptions read;
  read.hdf5 = value_or_throw(load_hdf5_descriptor(dir_ / "log.json"));
  JointEpisodeOptions o = pair_options();
  write_xhand_h5(dir_ / "cols.h5", 11);
  auto e = read_joint_log_episode(dir_ / "cols.h5", read, o);
  EXPECT_EQ(e.status().to_string(),
            "dataset 'obs/right_joints' has shape (8, 11), expected (T, 12) for the 12 names of /columns/1, " +
                at("cols.h5") + ", field obs/right_joints");
  write_xhand_h5(dir_ / "rows.h5", 12, kT - 1);
  e = read_joint_log_episode(dir_ / "rows.h5", read, o);
  EXPECT_EQ(e.status().to_string(), "dataset 'obs/right_joints' has 7 rows, 'obs/left_joints' has 8, " + at("rows.h5") +
                                        ", field obs/right_joints");
  std::string desc = xhand_descriptor();
  desc.replace(desc.find("obs/right_joints"), 16, "obs/right_jointz");
  std::ofstream(dir_ / "miss.json") << desc;
  read.hdf5 = value_or_throw(load_hdf5_descriptor(dir_ / "miss.json"));
  write_xhand_h5(dir_ / "ok.h5");
  e = read_joint_log_episode(dir_ / "ok.h5", read, o);
  EXPECT_EQ(e.status().to_string(), "missing dataset 'obs/right_jointz', " + at("ok.h5") + ", field obs/right_jointz");
  // an HDF5 log needs a descriptor
  e = read_joint_log_episode(dir_ / "ok.h5", {}, o);
  EXPECT_EQ(e.status().to_string(), "an HDF5 joint log needs a descriptor (--descriptor), " + at("ok.h5"));
  e = read_joint_log_episode(dir_ / "log.parquet", {}, o);
  EXPECT_EQ(e.status().to_string(),
            "joint log extension '.parquet' is not .csv, .txt, .h5 or .hdf5, " + at("log.parquet"));
}

TEST_F(JointLogBadInputTest, MalformedDescriptors) {
  auto check = [&](const std::string& text) {
    std::ofstream(dir_ / "d.json") << text;
    return load_hdf5_descriptor(dir_ / "d.json").status().to_string();
  };
  const std::string p = at("d.json");
  EXPECT_EQ(
      check(R"({"colums": []})"),
      "joint log descriptor: /colums: unknown key (expected time, columns, state_vector, action_vector, modality, "
      "language_attribute), " +
          p + ", field /colums");
  EXPECT_EQ(check(R"({"columns": [{"names": ["a"]}]})"),
            "joint log descriptor: /columns/0: missing required key 'dataset', " + p + ", field /columns/0");
  EXPECT_EQ(
      check(R"({"columns": [{"dataset": "x", "names": ["a", 3]}]})"),
      "joint log descriptor: /columns/0/names/1: expected a non-empty string, " + p + ", field /columns/0/names/1");
  EXPECT_EQ(check(R"({"time": {"dataset": "t", "unit": "min"}, "columns": [{"dataset": "x"}]})"),
            "joint log descriptor: /time/unit: expected one of s, ms, us, ns, " + p + ", field /time/unit");
  EXPECT_EQ(check(R"({"state_vector": "observation.state"})"),
            "joint log descriptor: /modality: state_vector and action_vector need a modality file, " + p +
                ", field /modality");
  EXPECT_EQ(
      check(R"({"time": "t"})"),
      "joint log descriptor: /columns: the descriptor names no columns and no state_vector, " + p + ", field /columns");
  EXPECT_EQ(check("{").rfind("joint log descriptor is not valid JSON: ", 0), 0u);
  // a time object without its dataset (found by the fuzz replay: it read out of bounds)
  EXPECT_EQ(check(R"({"time": {"unit": "s"}, "columns": [{"dataset": "x"}]})"),
            "joint log descriptor: /time/dataset: expected a non-empty string, " + p + ", field /time/dataset");
}

TEST_F(JointLogBadInputTest, EmbodimentSetProblems) {
  JointEpisodeOptions o;
  o.embodiments = {shipped("xhand_right"), shipped("xhand_right")};
  EXPECT_EQ(error_for("p.csv", right_csv(), o),
            "side right is given by both 'xhand_right' and 'xhand_right', " + at("p.csv") + ", episode p");
  o.embodiments = {shipped("xhand_right"), shipped("robotiq_2f85")};
  EXPECT_EQ(error_for("p.csv", right_csv(), o),
            "embodiments 'xhand_right' and 'robotiq_2f85' are of different kinds, " + at("p.csv") + ", episode p");
}

}  // namespace
}  // namespace gala::io
