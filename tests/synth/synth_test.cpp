// Tests of gala-synth: the same seed writes the same bytes (MP4s included); every group
// converts with the real gala-convert and passes gala-check; the converted episodes carry
// the ids, embodiments, motions and camera frames that synth.json and annotations.jsonl
// promise. The converted benchmark is written once and shared by the SynthConverted tests.
#include "temp_dir.h"
#include "tool_run.h"
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <tuple>

#include <nlohmann/json.hpp>

#include "core/file.h"
#include "embodiment/embodiment.h"
#include "shard/reader.h"
#include "geometry/transform.h"
#include "render/image.h"
#include "synth/synth.h"
#include "synth/panda.h"
#include "synth/writers.h"
#include "io/droid.h"
#include "io/hdf5_util.h"

namespace gala::synth {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// every regular file under `root`, relative path → bytes
std::map<std::string, std::string> files_under(const fs::path& root) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) out[fs::relative(e.path(), root).string()] = value_or_throw(read_file(e.path().string()));
  return out;
}

SynthOptions tiny(uint64_t seed) {
  SynthOptions o;
  o.seed = seed;
  o.episodes = 2;
  o.frames = 30;
  o.embodiments_dir = fs::path(GALA_SOURCE_DIR) / "embodiments";
  o.progress.quiet = true;
  return o;
}

TEST(SynthScript, SpansCoverTheEpisodeInOrderAndClosureFollowsThem) {
  const EpisodeScript s = make_script(11, "x-000", 60);
  ASSERT_EQ(s.num_frames, 60);
  std::map<std::string, Span> by;
  for (const Span& sp : s.spans) {
    EXPECT_GE(sp.start, 0);
    EXPECT_LT(sp.start, sp.goal) << sp.label;
    EXPECT_LT(sp.goal, 60) << sp.label;
    by[sp.label] = sp;
  }
  ASSERT_TRUE(by.count("grasp") && by.count("release") && by.count("hold") && by.count("reach"));
  EXPECT_EQ(by["reach"].goal, by["grasp"].start);
  EXPECT_EQ(by["hold"].start, by["grasp"].goal);
  EXPECT_EQ(by["hold"].goal, by["release"].start);
  // open while reaching, closed to the amplitude after the grasp, open after the release
  EXPECT_NEAR(s.closure[size_t(by["grasp"].start)], 0.0, 1e-12);
  EXPECT_NEAR(s.closure[size_t(by["grasp"].goal)], s.closure_amplitude, 1e-12);
  EXPECT_NEAR(s.closure[size_t(by["release"].goal)], 0.0, 1e-12);
  EXPECT_NE(instruction(s).find("pick up the " + s.object), std::string::npos);
}

SynthOptions tiny_with_images(uint64_t seed) {
  SynthOptions o = tiny(seed);
  o.images = true;
  return o;
}

TEST(SynthBenchmark, SameSeedSameBytesOtherSeedOtherBytes) {
  const fs::path d = test_support::scratch_dir("synth_determinism");
  const SynthPlan a = value_or_throw(write_benchmark(d / "a", tiny_with_images(3)));
  // HDF5 stamps objects with a time in seconds unless told not to (and a muxer might
  // stamp the MP4s): let the clock move
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  (void)value_or_throw(write_benchmark(d / "b", tiny_with_images(3)));
  (void)value_or_throw(write_benchmark(d / "c", tiny_with_images(4)));
  const auto fa = files_under(d / "a"), fb = files_under(d / "b"), fc = files_under(d / "c");
  ASSERT_EQ(a.episodes.size(), 16u);  // 8 groups × 2
  EXPECT_GT(fa.size(), 14u);
  // one video per DROID, MANO and EgoDex episode, none for the joint logs
  int videos = 0;
  for (const auto& [name, bytes] : fa)
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".mp4") == 0) {
      ++videos;
      EXPECT_GT(bytes.size(), 1000u) << name;
      EXPECT_TRUE(name.rfind("raw/droid/", 0) == 0 || name.rfind("raw/mano/", 0) == 0 ||
                  name.rfind("raw/egodex/", 0) == 0)
          << name;
    }
  EXPECT_EQ(videos, 6);
  ASSERT_EQ(fa.size(), fb.size());
  for (const auto& [name, bytes] : fa) {
    ASSERT_TRUE(fb.count(name)) << name;
    EXPECT_TRUE(bytes == fb.at(name)) << name << " differs between two runs with seed 3";
  }
  // another seed: every trajectory differs (names may differ too: EgoDex task folders)
  int same = 0, compared = 0;
  for (const auto& [name, bytes] : fa)
    if (name.rfind("raw/", 0) == 0 && name.find(".json") == std::string::npos && fc.count(name)) {
      ++compared;
      same += bytes == fc.at(name);
    }
  EXPECT_GT(compared, 8 + 4);  // DROID and MANO videos keep their names across seeds
  EXPECT_EQ(same, 0);
  EXPECT_NE(fa.at("annotations.jsonl"), fc.at("annotations.jsonl"));
}

TEST(SynthBenchmark, BadOptionsNameTheField) {
  const fs::path d = test_support::scratch_dir("synth_bad");
  SynthOptions o = tiny(1);
  o.preset = "huge";
  Status st = write_benchmark(d / "x", o).status();
  EXPECT_EQ(st.message(), "unknown preset 'huge' (small or large)");
  o = tiny(1);
  o.embodiments_dir = d / "nowhere";
  st = write_benchmark(d / "y", o).status();
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_EQ(st.where().path, (d / "nowhere" / "robotiq_2f85").string());
  // a folder of someone else's files is not written into
  fs::create_directories(d / "theirs");
  std::ofstream(d / "theirs" / "notes.txt") << "mine";
  st = write_benchmark(d / "theirs", tiny(1)).status();
  EXPECT_EQ(st.message(), "the output folder is not empty and holds no synth.json");
  EXPECT_EQ(st.where().path, (d / "theirs").string());
  EXPECT_TRUE(fs::exists(d / "theirs" / "notes.txt"));
}

TEST(SynthBenchmark, ARunIntoAnEarlierOutputReplacesItsRawFiles) {
  const fs::path d = test_support::scratch_dir("synth_rerun") / "out";
  (void)value_or_throw(write_benchmark(d, tiny(1)));
  EXPECT_EQ(value_or_throw(read_file((d / "synth.json").string())).find("--images"), std::string::npos);
  const fs::path stale = d / "raw" / "egodex" / "synth" / "stale_task" / "9.hdf5";
  fs::create_directories(stale.parent_path());
  std::ofstream(stale) << "x";
  const SynthPlan again = value_or_throw(write_benchmark(d, tiny(2)));
  EXPECT_FALSE(fs::exists(stale));
  for (const EpisodeRecord& e : again.episodes) EXPECT_TRUE(fs::exists(d / e.raw)) << e.raw;
}

TEST(SynthBenchmark, AnArmPoseFormItCannotLogNamesTheSpecKey) {
  const fs::path d = test_support::scratch_dir("synth_arm_form");
  std::ofstream(d / "embodiment.yaml") << "name: rotvec_arm\nkind: dexterous_hand\nmodel: model.urdf\n"
                                          "sides:\n  right:\n    root_link: right_hand_link\n"
                                          "    links: [right_hand_link]\n    frame: {xyz: [0, 0, 0]}\n"
                                          "    wrist_pose: {from: columns, position: {columns: [x, y, z]},\n"
                                          "                 rotation: {type: rotvec, columns: [r0, r1, r2]}}\n";
  embodiment::LoadOptions load;
  load.model_dir = fs::path(GALA_SOURCE_DIR) / "embodiments" / "xhand_right";
  const auto hand = value_or_throw(embodiment::Embodiment::load(d, load));
  const Status st = write_joint_log_descriptor(d, *hand, JointLogLayout::kNamedColumns);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(st.message(), "gala-synth logs a wrist pose as position + quaternion columns only");
  EXPECT_EQ(st.where().field, "/sides/right/wrist_pose");
  EXPECT_FALSE(fs::exists(d / "descriptor.json"));
}

// ---------------------------------------------------------------------------------------
// the Panda arm under the synthetic DROID gripper

Eigen::Isometry3d rot_z(double rad) { return Eigen::Isometry3d(Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitZ())); }

TEST(PandaKinematics, AtZeroTheFlangeIsWhereTheDhTablePutsItPointingDown) {
  const Eigen::Isometry3d T = panda_forward(PandaJoints{});
  // x: a4 + a5 + a7 = 0.0825 − 0.0825 + 0.088; z: d1 + d3 + d5 − d_flange = 0.333 + 0.316 + 0.384 − 0.107
  EXPECT_NEAR(T.translation().x(), 0.088, 1e-12);
  EXPECT_NEAR(T.translation().y(), 0.0, 1e-12);
  EXPECT_NEAR(T.translation().z(), 0.926, 1e-12);
  // the alphas add up to π about x: flange x along base x, flange z straight down
  EXPECT_TRUE(
      T.linear().isApprox(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix(), 1e-12));
}

TEST(PandaKinematics, JointOneTurnsTheFlangeAboutTheBaseVerticalAndJointSevenAboutTheFlangeAxis) {
  PandaJoints q = kPandaReadyRad;
  const Eigen::Isometry3d ready = panda_forward(q);
  q[0] += 0.7;
  EXPECT_TRUE(panda_forward(q).isApprox(rot_z(0.7) * ready, 1e-12));
  q = kPandaReadyRad;
  q[6] += 0.4;
  EXPECT_TRUE(panda_forward(q).isApprox(ready * rot_z(0.4), 1e-12));
  // Franka's ready posture: the flange 0.307 m in front of the base, 0.590 m up, pointing down
  EXPECT_NEAR(ready.translation().x(), 0.307, 1e-3);
  EXPECT_NEAR(ready.translation().y(), 0.0, 1e-9);
  EXPECT_NEAR(ready.translation().z(), 0.590, 1e-3);
  EXPECT_NEAR(ready.linear().col(2).z(), -1.0, 1e-6);
}

TEST(PandaKinematics, InverseReachesPosesOfRandomPosturesWithinTheLimits) {
  Rng rng(11, "panda-ik-test", 0, Side::kRight, Purpose::kSynthetic);
  for (int trial = 0; trial < 50; ++trial) {
    PandaJoints q;
    for (size_t i = 0; i < 7; ++i) {  // a posture well inside the limits, near the ready one
      const double span = 0.6 * (kPandaUpperRad[i] - kPandaLowerRad[i]) / 2;
      q[i] = std::clamp(kPandaReadyRad[i] + span * (2 * rng.uniform() - 1) * 0.5, kPandaLowerRad[i] + 0.1,
                        kPandaUpperRad[i] - 0.1);
    }
    const Eigen::Isometry3d target = panda_forward(q);
    const auto solved = panda_inverse(target, kPandaReadyRad);
    ASSERT_TRUE(solved.is_ok()) << trial << ": " << solved.status().message();
    const Eigen::Isometry3d reached = panda_forward(*solved);
    EXPECT_LT((reached.translation() - target.translation()).norm(), 1e-9) << trial;
    EXPECT_LT(geometry::rotation_angle_between(reached.linear(), target.linear()), 1e-8) << trial;
    for (size_t i = 0; i < 7; ++i) {
      EXPECT_GE((*solved)[i], kPandaLowerRad[i]) << trial << " joint " << i;
      EXPECT_LE((*solved)[i], kPandaUpperRad[i]) << trial << " joint " << i;
    }
  }
}

TEST(PandaKinematics, APoseOutOfReachIsAnErrorWithTheRemainingDistance) {
  const auto solved = panda_inverse(Eigen::Isometry3d(Eigen::Translation3d(1.5, 0.0, 0.4)), kPandaReadyRad);
  ASSERT_FALSE(solved.is_ok());
  EXPECT_EQ(solved.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(solved.status().message().find("no Panda joint positions within the limits reach the flange pose at "
                                           "(1.5000, 0.0000, 0.4000) m"),
            std::string::npos)
      << solved.status().message();
}

// ---------------------------------------------------------------------------------------
// converted with the real tools

struct Converted {
  json plan;
  std::vector<json> annotations;
  std::map<std::string, std::string> convert_output;  // group → gala-convert's output
};

// "cd OUT && gala-convert <args> -o converted/<name>", each argument single-quoted
test_support::ToolRun convert_group(const fs::path& out, const json& group) {
  std::string cmd = "cd '" + out.string() + "' && " + GALA_TOOLS_DIR + "/gala-convert";
  for (std::string a : group["convert"]) {
    const size_t at = a.find("{embodiments}");
    if (at != std::string::npos) a.replace(at, 13, std::string(GALA_SOURCE_DIR) + "/embodiments");
    cmd += " '" + a + "'";
  }
  cmd += " -o 'converted/" + group["output"].get<std::string>() + "' -q -j 2 2>&1";
  return test_support::run_shell(cmd);
}

// What the converted benchmark depends on besides the test's arguments: the tools' and
// the embodiment specs' sizes and modification times. A rebuilt tool or an edited spec
// makes a new key, so the cache is redone.
std::string cache_key(const std::string& args) {
  std::string key = args + "\n";
  const auto stamp = [&](const fs::path& p) {
    std::error_code ec;
    key += fmt::format("{} {} {}\n", p.string(), fs::file_size(p, ec),
                       fs::last_write_time(p, ec).time_since_epoch().count());
  };
  for (const char* tool : {"gala-synth", "gala-convert"}) stamp(fs::path(GALA_TOOLS_DIR) / tool);
  std::vector<fs::path> specs;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(GALA_SOURCE_DIR) / "embodiments"))
    if (e.is_regular_file()) specs.push_back(e.path());
  std::sort(specs.begin(), specs.end());
  for (const auto& p : specs) stamp(p);
  return key;
}

// The benchmark every SynthConverted test reads, synthesised (with images) and converted
// once: ctest runs each test in its own process, so the first one writes it under the
// build tree's cache folder while holding a lock, and the others (also those running in
// parallel) wait for the lock and reuse it when its key still matches.
class SynthConverted : public ::testing::Test {
 protected:
  static constexpr const char* kArgs = "--episodes 3 --frames 40 --seed 5 --images";

  static void SetUpTestSuite() {
    const fs::path root = GALA_SYNTH_TEST_CACHE;
    fs::create_directories(root);
    const int lock = ::open((root / "lock").c_str(), O_CREAT | O_RDWR, 0644);
    ASSERT_GE(lock, 0) << "cannot open " << (root / "lock");
    ASSERT_EQ(::flock(lock, LOCK_EX), 0);
    out_ = root / "bench";
    const std::string key = cache_key(kArgs);
    const auto cached = read_file((root / "key").string());
    if (!cached.is_ok() || *cached != key) build(root, key);
    ::close(lock);  // releases the lock
    if (HasFatalFailure()) return;
    c_.plan = json::parse(value_or_throw(read_file((out_ / "synth.json").string())));
    std::istringstream lines(value_or_throw(read_file((out_ / "annotations.jsonl").string())));
    for (std::string line; std::getline(lines, line);) c_.annotations.push_back(json::parse(line));
    for (const json& g : c_.plan["groups"])
      c_.convert_output[g["name"]] =
          value_or_throw(read_file((root / ("convert_" + g["name"].get<std::string>() + ".txt")).string()));
  }
  // synthesises and converts into root/bench; writes root/key last
  static void build(const fs::path& root, const std::string& key) {
    std::error_code ec;
    fs::remove(root / "key", ec);
    fs::remove_all(out_, ec);
    const auto r = test_support::run_tool("gala-synth " + out_.string() + " " + kArgs + " -q --embodiments " +
                                          std::string(GALA_SOURCE_DIR) + "/embodiments");
    ASSERT_EQ(r.code, 0) << r.out;
    const json plan = json::parse(value_or_throw(read_file((out_ / "synth.json").string())));
    for (const json& g : plan["groups"]) {
      const auto cr = convert_group(out_, g);
      ASSERT_EQ(cr.code, 0) << g["name"] << "\n" << cr.out;
      ASSERT_TRUE(
          write_file_atomic((root / ("convert_" + g["name"].get<std::string>() + ".txt")).string(), cr.out).is_ok());
    }
    ASSERT_TRUE(write_file_atomic((root / "key").string(), key).is_ok());
  }
  static shard::Dataset dataset(const std::string& group) {
    return value_or_throw(shard::Dataset::open((out_ / "converted" / group).string()));
  }
  // the arm-mounted XHand's spec that gala-synth wrote, its model the shipped one
  static std::shared_ptr<const embodiment::Embodiment> arm_embodiment() {
    embodiment::LoadOptions load;
    load.model_dir = fs::path(GALA_SOURCE_DIR) / "embodiments" / "xhand_right";
    return value_or_throw(embodiment::Embodiment::load(out_ / "embodiments" / "xhand_right_arm", load));
  }
  static fs::path out_;
  static Converted c_;
};
fs::path SynthConverted::out_;
Converted SynthConverted::c_;

TEST_F(SynthConverted, EveryGroupPassesGalaCheckWithThePlannedIdsAndEmbodiments) {
  ASSERT_EQ(c_.plan["groups"].size(), 8u);
  std::map<std::string, json> episodes;
  for (const json& e : c_.plan["episodes"]) episodes[e["id"]] = e;
  for (const json& g : c_.plan["groups"]) {
    const std::string name = g["name"];
    const auto r = test_support::run_tool("gala-check -q " + (out_ / "converted" / name).string());
    EXPECT_EQ(r.code, 0) << name << "\n" << r.out;
    EXPECT_NE(r.out.find("no findings"), std::string::npos) << r.out;
    // joint values stay inside the limits: nothing was clamped
    EXPECT_EQ(c_.convert_output[name].find("clamp"), std::string::npos) << c_.convert_output[name];
    const shard::Dataset ds = dataset(name);
    std::set<std::string> ids;
    for (int64_t i = 0; i < ds.num_episodes(); ++i) {
      const auto ep = value_or_throw(ds.episode(i));
      ids.insert(ep.id());
      ASSERT_TRUE(episodes.count(ep.id())) << ep.id();
      EXPECT_EQ(ep.embodiment(), g["embodiment"].get<std::string>()) << ep.id();
      EXPECT_EQ(ep.embodiment(), episodes[ep.id()]["embodiment"].get<std::string>());
      EXPECT_EQ(ep.num_frames(), 40);
      EXPECT_EQ(ep.info().language, episodes[ep.id()]["language"].get<std::string>()) << ep.id();
    }
    const std::vector<std::string> planned = g["episodes"];
    EXPECT_EQ(ids, std::set<std::string>(planned.begin(), planned.end())) << name;
  }
  // every annotation names a converted episode with its embodiment
  std::map<std::string, std::string> embodiment_of;
  for (const json& g : c_.plan["groups"])
    for (const std::string id : g["episodes"]) embodiment_of[id] = g["embodiment"];
  ASSERT_GT(c_.annotations.size(), 8u * 3 * 5);
  std::set<std::string> labels;
  for (const json& a : c_.annotations) {
    ASSERT_TRUE(embodiment_of.count(a["episode"])) << a.dump();
    EXPECT_EQ(a["embodiment"], embodiment_of[a["episode"]]) << a.dump();
    labels.insert(a["label"]);
  }
  for (const char* l : {"grasp", "hold", "release", "thumb_opposition", "wrist_roll"})
    EXPECT_TRUE(labels.count(l)) << l;
}

// the converted episode of an annotation and its side
struct Annotated {
  shard::EpisodeView ep;
  Side side;
  int start, goal;
};
std::vector<std::pair<json, Annotated>> annotated(const shard::Dataset& ds, const std::vector<json>& annotations,
                                                  const std::string& label) {
  std::vector<std::pair<json, Annotated>> out;
  for (const json& a : annotations) {
    if (a["label"] != label) continue;
    const int64_t i = ds.find(a["episode"].get<std::string>());
    if (i < 0) continue;
    out.push_back({a,
                   {value_or_throw(ds.episode(i)), a["side"] == "left" ? Side::kLeft : Side::kRight,
                    a["start"].get<int>(), a["goal"].get<int>()}});
  }
  return out;
}

TEST_F(SynthConverted, AnnotatedSpansLieInsideTheEpisodeOnValidFrames) {
  int checked = 0;
  for (const json& g : c_.plan["groups"]) {
    const shard::Dataset ds = dataset(g["name"]);
    for (const json& a : c_.annotations) {
      const int64_t i = ds.find(a["episode"].get<std::string>());
      if (i < 0) continue;
      const auto ep = value_or_throw(ds.episode(i));
      const int s = a["start"], gl = a["goal"];
      ASSERT_LE(0, s);
      ASSERT_LT(s, gl);
      ASSERT_LT(gl, ep.num_frames());
      const Side side = a["side"] == "left" ? Side::kLeft : Side::kRight;
      for (int f = s; f <= gl; ++f) EXPECT_TRUE(ep.valid(f, side)) << a.dump() << " frame " << f;
      ++checked;
    }
  }
  EXPECT_EQ(checked, int(c_.annotations.size()));
}

TEST_F(SynthConverted, GripperClosesInsideEveryGraspAndOpensInsideEveryRelease) {
  const shard::Dataset ds = dataset("droid_robotiq_2f85");
  for (const char* label : {"grasp", "release"}) {
    const auto items = annotated(ds, c_.annotations, label);
    ASSERT_EQ(items.size(), 3u) << label;
    for (const auto& [a, x] : items) {
      const auto& names = x.ep.info().state_names;
      const int g = int(std::find(names.begin(), names.end(), "gripper_position") - names.begin());
      ASSERT_LT(g, int(names.size()));
      const double s = x.ep.state(x.start)[size_t(g)], e = x.ep.state(x.goal)[size_t(g)];
      if (std::string(label) == "grasp")
        EXPECT_GT(e - s, 0.35) << a.dump();  // closes (0 open … 1 closed) by at least the smallest amplitude
      else
        EXPECT_LT(e - s, -0.35) << a.dump();
    }
  }
}

// Every DROID step logs the joint positions at which a Panda's flange is at the logged
// cartesian_position, within the joint limits and without a jump between steps (one
// inverse-kinematics branch); the action's joints reach the action's flange pose, and the
// joint velocity is the change from the logged joints over one 15 Hz step.
TEST_F(SynthConverted, DroidJointPositionsAreThePandasForTheLoggedFlangePoses) {
  int files = 0;
  double largest_step_rad = 0;
  for (const auto& entry : fs::directory_iterator(out_ / "raw" / "droid")) {
    if (!entry.is_directory()) continue;  // intrinsics.json beside the episode folders
    const fs::path file = entry.path() / "trajectory.h5";
    const io::H5Reader h5 = value_or_throw(io::H5Reader::open(file));
    const io::H5Array cart = value_or_throw(h5.read("observation/robot_state/cartesian_position"));
    const io::H5Array q = value_or_throw(h5.read("observation/robot_state/joint_positions"));
    const io::H5Array a_cart = value_or_throw(h5.read("action/cartesian_position"));
    const io::H5Array a_q = value_or_throw(h5.read("action/joint_position"));
    const io::H5Array a_qd = value_or_throw(h5.read("action/joint_velocity"));
    ASSERT_EQ(q.cols(), 7);
    ASSERT_EQ(q.rows(), cart.rows());
    const auto joints = [](const io::H5Array& a, int64_t f) {
      PandaJoints j;
      for (int64_t i = 0; i < 7; ++i) j[size_t(i)] = a.at(f, i);
      return j;
    };
    const auto flange = [](const io::H5Array& a, int64_t f) {  // T_base_flange of row f
      return io::droid_pose(std::span<const double, 6>(a.values.data() + 6 * f, 6));
    };
    for (int64_t f = 0; f < q.rows(); ++f) {
      for (const auto& [js, pose, what] : {std::tuple{&q, &cart, "observation"}, std::tuple{&a_q, &a_cart, "action"}}) {
        const Eigen::Isometry3d fk = panda_forward(joints(*js, f)), logged = flange(*pose, f);
        EXPECT_LT((fk.translation() - logged.translation()).norm(), 1e-8) << file << " " << what << " step " << f;
        EXPECT_LT(geometry::rotation_angle_between(fk.linear(), logged.linear()), 1e-8)
            << file << " " << what << " step " << f;
        for (size_t i = 0; i < 7; ++i) {
          EXPECT_GE(js->at(f, int64_t(i)), kPandaLowerRad[i]) << file << " step " << f << " joint " << i;
          EXPECT_LE(js->at(f, int64_t(i)), kPandaUpperRad[i]) << file << " step " << f << " joint " << i;
        }
      }
      double step_rad = 0;
      for (int64_t i = 0; i < 7; ++i) {
        EXPECT_NEAR(a_qd.at(f, i), (a_q.at(f, i) - q.at(f, i)) * kDroidFps, 1e-9) << file << " step " << f;
        if (f > 0) step_rad = std::max(step_rad, std::abs(q.at(f, i) - q.at(f - 1, i)));
      }
      if (f > 0) {
        // one branch: no joint moves by more than twice what the flange's own motion asks
        // of a 0.25 m lever (measured: at most 1.1 times); an elbow or wrist flip would
        // move one by a radian or more in a step of a few centimetres
        const Eigen::Isometry3d a = flange(cart, f - 1), b = flange(cart, f);
        const double flange_rad = (b.translation() - a.translation()).norm() / 0.25 +
                                  geometry::rotation_angle_between(a.linear(), b.linear());
        EXPECT_LE(step_rad, 2 * flange_rad + 0.01) << file << " step " << f;
        largest_step_rad = std::max(largest_step_rad, step_rad);
      }
    }
    ++files;
  }
  EXPECT_EQ(files, 3);
  EXPECT_GT(largest_step_rad, 0.01);  // the arm does move
}

// mean distance (metres) of the points of `parts` to the centroid of the points of part `palm`
double spread_about_palm(const shard::EpisodeView& ep, int frame, Side side, int palm, const std::set<int>& parts) {
  const auto p = ep.points(frame, side);
  const auto ids = ep.part_ids(frame, side);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  int n = 0;
  for (int i = 0; i < ep.num_points(); ++i)
    if (ids[size_t(i)] == palm) {
      c += Eigen::Vector3d(p[3 * size_t(i)], p[3 * size_t(i) + 1], p[3 * size_t(i) + 2]);
      ++n;
    }
  c /= std::max(n, 1);
  double d = 0;
  int m = 0;
  for (int i = 0; i < ep.num_points(); ++i)
    if (parts.count(ids[size_t(i)])) {
      d += (Eigen::Vector3d(p[3 * size_t(i)], p[3 * size_t(i) + 1], p[3 * size_t(i) + 2]) - c).norm();
      ++m;
    }
  return m ? d / m : 0.0;
}

int part_index(const shard::EpisodeView& ep, const std::string& name) {
  const auto& n = ep.info().part_names;
  const auto it = std::find(n.begin(), n.end(), name);
  return it == n.end() ? -1 : int(it - n.begin());
}

TEST_F(SynthConverted, DexterousFingersFlexDuringGraspWithinTheirLimits) {
  for (const char* spec : {"xhand_left", "xhand_right", "xhand_right_arm", "fourier_hand_left", "fourier_hand_right"}) {
    const auto e = std::string(spec) == "xhand_right_arm"
                       ? arm_embodiment()
                       : value_or_throw(embodiment::Embodiment::load(fs::path(GALA_SOURCE_DIR) / "embodiments" / spec));
    const shard::Dataset ds = dataset(std::string("joints_") + spec);
    const auto items = annotated(ds, c_.annotations, "grasp");
    ASSERT_EQ(items.size(), 3u) << spec;
    for (const auto& [a, x] : items) {
      const auto& side = e->spec().side(x.side);
      const int palm = part_index(x.ep, side.root_link);
      std::set<int> tips;
      for (const auto& t : side.tip_links) tips.insert(part_index(x.ep, t));
      ASSERT_GE(palm, 0);
      ASSERT_FALSE(tips.count(-1)) << spec;
      const double open = spread_about_palm(x.ep, x.start, x.side, palm, tips);
      const double closed = spread_about_palm(x.ep, x.goal, x.side, palm, tips);
      EXPECT_LT(closed, 0.85 * open) << spec << " " << a.dump() << ": fingertips " << open << " → " << closed << " m";
    }
  }
}

// ---------------------------------------------------------------------------------------
// the arm-mounted XHand: wrist poses from the logged flange pose

constexpr uint64_t kSuiteSeed = 5;  // SynthConverted::kArgs
constexpr int kSuiteFrames = 40;

Eigen::Isometry3d stored_pose(const shard::EpisodeView& ep, int f) {
  return geometry::load_pose(ep.pose(f, Side::kRight));
}

// the logged noise bounds (uniform per axis / rotation-vector component): the flange's
// position and rotation, and the wrist's position, which the flange's rotation noise also
// moves by its lever arm (the mount, T_flange_common's translation)
const double kMaxPosition_m = std::sqrt(3.0) * kArmPositionNoise_m;
const double kMaxAngle_rad = std::sqrt(3.0) * kArmRotationNoise_rad;
double max_wrist_position_m(const embodiment::Embodiment& arm) {
  return kMaxPosition_m + kMaxAngle_rad * arm.T_flange_common(Side::kRight).translation().norm();
}

TEST_F(SynthConverted, ArmHandStoresTheScriptedWristPosesWithinTheNoiseBound) {
  const shard::Dataset ds = dataset("joints_xhand_right_arm");
  ASSERT_EQ(ds.num_episodes(), 3);
  const auto arm = arm_embodiment();
  const Eigen::Isometry3d T_common_flange = arm->T_flange_common(Side::kRight).inverse();
  double worst_p = 0, worst_r = 0;
  for (int64_t i = 0; i < ds.num_episodes(); ++i) {
    const auto ep = value_or_throw(ds.episode(i));
    SCOPED_TRACE(ep.id());
    EXPECT_EQ(ep.info().pose_frame, "world");
    EXPECT_EQ(ep.info().attributes["wrist_pose"]["right"]["from"], "columns");
    EXPECT_EQ(ep.info().attributes["wrist_pose"]["right"]["of"], "flange");
    const EpisodeScript script = make_script(kSuiteSeed, ep.id(), kSuiteFrames);
    // the native state ends with the flange pose, its position converted from mm to metres
    const auto& names = ep.info().state_names;
    ASSERT_GE(names.size(), 7u);
    EXPECT_EQ(names[names.size() - 7], "flange.x");
    EXPECT_EQ(names.back(), "flange.qw");
    for (int f = 0; f < ep.num_frames(); ++f) {
      ASSERT_TRUE(ep.valid(f, Side::kRight));
      EXPECT_FALSE(ep.valid(f, Side::kLeft));
      const Eigen::Isometry3d got = stored_pose(ep, f), want = arm_hand_wrist_pose(script, f);
      worst_p = std::max(worst_p, (got.translation() - want.translation()).norm());
      worst_r = std::max(worst_r, geometry::rotation_angle_between(got.rotation(), want.rotation()));
      const Eigen::Vector3d flange = (got * T_common_flange).translation();
      const auto state = ep.state(f);
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(state[names.size() - 7 + size_t(c)], flange[c], 1e-5) << "frame " << f << " axis " << c;
    }
  }
  RecordProperty("worst_position_mm", fmt::format("{:.3f}", 1e3 * worst_p));
  RecordProperty("worst_rotation_mrad", fmt::format("{:.3f}", 1e3 * worst_r));
  // every stored pose within the logged noise of the script, and the noise really there
  EXPECT_LE(worst_p, max_wrist_position_m(*arm) + 1e-6);
  EXPECT_LE(worst_r, kMaxAngle_rad + 1e-6);
  EXPECT_GT(worst_p, 0.3 * kMaxPosition_m);
  EXPECT_GT(worst_r, 0.3 * kMaxAngle_rad);
}

TEST_F(SynthConverted, ArmHandWristLiftsRollsAndPlacesAsScripted) {
  const shard::Dataset ds = dataset("joints_xhand_right_arm");
  // a difference of two noisy poses
  const double dp = 2 * max_wrist_position_m(*arm_embodiment()) + 1e-6, dr = 2 * kMaxAngle_rad + 1e-6;
  const auto script_of = [](const Annotated& x) { return make_script(kSuiteSeed, x.ep.id(), kSuiteFrames); };
  const auto grasp_point = [](const Eigen::Isometry3d& T) -> Eigen::Vector3d { return T * kArmGraspPointCommon_m; };
  // lift: straight up by the scripted height, the hand's orientation kept
  const auto lifts = annotated(ds, c_.annotations, "lift");
  ASSERT_EQ(lifts.size(), 3u);
  for (const auto& [a, x] : lifts) {
    const EpisodeScript s = script_of(x);
    const Eigen::Isometry3d A = stored_pose(x.ep, x.start), B = stored_pose(x.ep, x.goal);
    const Eigen::Vector3d d = B.translation() - A.translation();
    EXPECT_NEAR(d.z(), s.lift_m, dp) << a.dump();
    EXPECT_GT(d.z(), 0.06 - dp) << a.dump();
    EXPECT_LT(d.head<2>().norm(), dp) << a.dump();
    EXPECT_LT(geometry::rotation_angle_between(A.rotation(), B.rotation()), dr) << a.dump();
    // the palm faces the table while it holds the object
    EXPECT_LT(A.rotation().col(2).z(), -0.75) << a.dump();
  }
  // wrist roll: a rotation by the scripted angle about the fingers' direction (common +x,
  // fixed in the base while the hand turns) through the grasp point
  const auto rolls = annotated(ds, c_.annotations, "wrist_roll");
  ASSERT_GE(rolls.size(), 1u) << "seed 5 draws no pick_rotate episode of the arm group: choose another seed";
  for (const auto& [a, x] : rolls) {
    const EpisodeScript s = script_of(x);
    ASSERT_EQ(s.task, Task::kPickRotate);
    const Eigen::Isometry3d A = stored_pose(x.ep, x.start), B = stored_pose(x.ep, x.goal);
    const Eigen::AngleAxisd turn(Eigen::Matrix3d(B.rotation() * A.rotation().transpose()));
    EXPECT_NEAR(turn.angle(), std::abs(s.roll_amplitude_rad), dr) << a.dump();
    EXPECT_GT(turn.angle(), 0.5 - dr) << a.dump();
    const Eigen::Vector3d fingers = A.rotation().col(0);
    EXPECT_NEAR(fingers.dot(Eigen::Vector3d(0.8, 0, -0.6)), 1.0, 1e-3) << a.dump();
    const double sign = s.roll_amplitude_rad > 0 ? 1 : -1;
    EXPECT_GT(sign * turn.axis().dot(fingers), 1 - 1e-3) << a.dump() << ": axis " << turn.axis().transpose();
    EXPECT_LT((grasp_point(B) - grasp_point(A)).norm(), dp) << a.dump();
    EXPECT_GT((B.translation() - A.translation()).norm(), 0.01) << a.dump() << ": the wrist itself moves";
  }
  // place: over to the target side and down again, the hand held as it was
  const auto places = annotated(ds, c_.annotations, "place");
  ASSERT_EQ(places.size(), 3u);
  for (const auto& [a, x] : places) {
    const EpisodeScript s = script_of(x);
    const Eigen::Isometry3d A = stored_pose(x.ep, x.start), B = stored_pose(x.ep, x.goal);
    const Eigen::Vector3d d = B.translation() - A.translation();
    EXPECT_NEAR(d.y(), s.location == "left" ? 0.16 : -0.16, dp) << a.dump();
    EXPECT_NEAR(d.z(), -s.lift_m, dp) << a.dump();
    EXPECT_NEAR(d.x(), 0.0, dp) << a.dump();
    EXPECT_LT(geometry::rotation_angle_between(A.rotation(), B.rotation()), dr) << a.dump();
  }
  // the hand's own joint logs (no arm) keep the identity and get no wrist_roll label
  for (const json& an : c_.annotations) {
    if (an["label"] == "wrist_roll") {
      EXPECT_TRUE(an["embodiment"] != "xhand_right" && an["embodiment"] != "xhand_left") << an.dump();
    }
  }
  const auto hand = value_or_throw(dataset("joints_xhand_right").episode(0));
  EXPECT_TRUE(stored_pose(hand, hand.num_frames() - 1).isApprox(Eigen::Isometry3d::Identity()));
}

// the arm group's clouds are wrist-centred: forward kinematics of the logged finger joints
// alone gives the stored cloud, however far the arm has carried the hand
TEST_F(SynthConverted, ArmHandCloudIsTheHandsOwnInTheCommonFrame) {
  const auto arm = arm_embodiment();
  const auto ep = value_or_throw(dataset("joints_xhand_right_arm").episode(0));
  ASSERT_EQ(ep.num_points(), arm->num_points());
  const auto& names = ep.info().state_names;
  auto ws = arm->make_workspace();
  std::vector<float> xyz(size_t(3 * arm->num_points()));
  std::vector<uint8_t> parts(size_t(arm->num_points()));
  for (const int f : {0, ep.num_frames() / 2, ep.num_frames() - 1}) {
    std::vector<double> q = arm->neutral();
    for (const auto& src : arm->joint_sources()) {
      const auto it = std::find(names.begin(), names.end(), src.source);
      ASSERT_NE(it, names.end()) << src.source;
      q[size_t(arm->model().find_position(src.joint))] =
          src.scale * double(ep.state(f)[size_t(it - names.begin())]) + src.offset;
    }
    ASSERT_TRUE(arm->compute_cloud(q, Side::kRight, *ws, xyz, parts).is_ok());
    const auto stored = ep.points(f, Side::kRight);
    double worst = 0;
    for (size_t i = 0; i < xyz.size(); ++i) worst = std::max(worst, double(std::abs(stored[i] - xyz[i])));
    EXPECT_LT(worst, 1e-3) << "frame " << f << ": the stored cloud is the hand's own, in its common frame";
  }
}

TEST_F(SynthConverted, HumanFingertipsComeToThePalmDuringGrasp) {
  for (const char* group : {"mano", "egodex"}) {
    const shard::Dataset ds = dataset(group);
    const auto items = annotated(ds, c_.annotations, "grasp");
    ASSERT_EQ(items.size(), 3u) << group;
    for (const auto& [a, x] : items) {
      const int palm = part_index(x.ep, "palm");
      const std::set<int> fingers = {part_index(x.ep, "index"), part_index(x.ep, "middle"), part_index(x.ep, "ring"),
                                     part_index(x.ep, "pinky")};
      ASSERT_GE(palm, 0);
      ASSERT_FALSE(fingers.count(-1));
      const double open = spread_about_palm(x.ep, x.start, x.side, palm, fingers);
      const double closed = spread_about_palm(x.ep, x.goal, x.side, palm, fingers);
      EXPECT_LT(closed, 0.85 * open) << group << " " << a.dump() << ": fingers " << open << " → " << closed << " m";
    }
  }
}

TEST_F(SynthConverted, HumanDropoutsBecomeInvalidFrames) {
  int dropouts = 0;
  for (const json& e : c_.plan["episodes"]) {
    if (e["dropouts"].empty()) continue;
    const shard::Dataset ds = dataset(e["group"]);
    const auto ep = value_or_throw(ds.episode(ds.find(e["id"].get<std::string>())));
    for (const json& d : e["dropouts"]) {
      const Side side = d["side"] == "left" ? Side::kLeft : Side::kRight;
      for (int f = d["start"]; f <= d["end"].get<int>(); ++f)
        EXPECT_FALSE(ep.valid(f, side)) << e["id"] << " " << d.dump() << " frame " << f;
      EXPECT_TRUE(ep.valid(d["end"].get<int>() + 1, side)) << e["id"] << " after " << d.dump();
      ++dropouts;
    }
  }
  EXPECT_GT(dropouts, 0) << "seed 5 draws no dropout: choose another seed for the suite";
}

// ---------------------------------------------------------------------------------------
// camera videos (--images), as gala-convert --images stores them

struct ImageGroup {
  const char* group;
  const char* camera;  // the stream the converter names
  int width, height;
  shard::CameraIntrinsics intrinsics;
};
std::vector<ImageGroup> image_groups() {
  return {{"droid_robotiq_2f85", "exterior_1", kDroidVideoWidth, kDroidVideoHeight, droid_video_intrinsics()},
          {"mano", "ego", kHumanVideoWidth, kHumanVideoHeight, human_video_intrinsics()},
          {"egodex", "ego", kHumanVideoWidth, kHumanVideoHeight, human_video_intrinsics()}};
}

render::Image frame_image(const shard::EpisodeView& ep, const std::string& camera, int frame) {
  return value_or_throw(render::decode_image(value_or_throw(ep.image(camera, frame))));
}

TEST_F(SynthConverted, ImageGroupsStoreOneDecodableFramePerStepAtTheVideoSize) {
  for (const ImageGroup& ig : image_groups()) {
    SCOPED_TRACE(ig.group);
    const shard::Dataset ds = dataset(ig.group);
    ASSERT_EQ(ds.num_episodes(), 3);
    for (int64_t i = 0; i < ds.num_episodes(); ++i) {
      const auto ep = value_or_throw(ds.episode(i));
      SCOPED_TRACE(ep.id());
      ASSERT_EQ(ep.info().cameras.size(), 1u);
      const shard::CameraInfo& cam = ep.info().cameras[0];
      EXPECT_EQ(cam.name, ig.camera);
      EXPECT_EQ(cam.width, ig.width);
      EXPECT_EQ(cam.height, ig.height);
      // the intrinsics the raw files state, at the stored size
      EXPECT_NEAR(cam.intrinsics.fx, ig.intrinsics.fx, 1e-3);
      EXPECT_NEAR(cam.intrinsics.fy, ig.intrinsics.fy, 1e-3);
      EXPECT_NEAR(cam.intrinsics.cx, ig.intrinsics.cx, 1e-3);
      EXPECT_NEAR(cam.intrinsics.cy, ig.intrinsics.cy, 1e-3);
      EXPECT_EQ(ep.has_camera_poses(ig.camera), std::string(ig.group) == "droid_robotiq_2f85");
      for (int f = 0; f < ep.num_frames(); ++f) {
        const render::Image im = frame_image(ep, ig.camera, f);
        ASSERT_EQ(im.width, ig.width) << "frame " << f;
        ASSERT_EQ(im.height, ig.height) << "frame " << f;
      }
    }
  }
  // the joint logs have no video in their layout
  for (const char* g : {"joints_xhand_left", "joints_fourier_hand_right"})
    EXPECT_TRUE(value_or_throw(dataset(g).episode(0)).info().cameras.empty()) << g;
}

bool lit(const render::Image& im, int x, int y) {
  const auto c = im.pixel(x, y);
  return std::max({c[0], c[1], c[2]}) > 70;  // the background is (24, 24, 24)
}

// The converted clouds projected with the stored camera (T_ref_camera, intrinsics) land
// on drawn pixels: the video shows the geometry where the camera's numbers say it is.
TEST_F(SynthConverted, ImagesShowTheCloudsWhereTheStoredCameraProjectsThem) {
  for (const ImageGroup& ig : image_groups()) {
    SCOPED_TRACE(ig.group);
    const shard::Dataset ds = dataset(ig.group);
    for (int64_t i = 0; i < ds.num_episodes(); ++i) {
      const auto ep = value_or_throw(ds.episode(i));
      const shard::CameraIntrinsics k = ep.info().cameras.at(0).intrinsics;
      int projected_total = 0;
      for (int f = 0; f < ep.num_frames(); f += 3) {
        const render::Image im = frame_image(ep, ig.camera, f);
        Eigen::Matrix4d T_ref_camera = Eigen::Matrix4d::Identity();  // humans: the camera is the reference frame
        if (ep.has_camera_poses(ig.camera)) {
          const auto pose = ep.camera_pose(ig.camera, f);
          T_ref_camera = geometry::load_pose_matrix(std::span<const double, 16>(pose.data(), 16));
        }
        int projected = 0, drawn = 0, background = 0, lit_pixels = 0;
        for (const Side side : {Side::kLeft, Side::kRight}) {
          if (!ep.valid(f, side)) continue;
          const Eigen::Matrix4d T_camera_wrist = T_ref_camera.inverse() * geometry::load_pose_matrix(ep.pose(f, side));
          const auto p = ep.points(f, side);
          for (int n = 0; n < ep.num_points(); ++n) {
            const Eigen::Vector4d q =
                T_camera_wrist * Eigen::Vector4d(p[3 * size_t(n)], p[3 * size_t(n) + 1], p[3 * size_t(n) + 2], 1.0);
            if (q.z() < 0.01) continue;
            const int u = int(std::lround(k.fx * q.x() / q.z() + k.cx)),
                      v = int(std::lround(k.fy * q.y() / q.z() + k.cy));
            if (u < 1 || v < 1 || u >= im.width - 1 || v >= im.height - 1) continue;
            ++projected;
            drawn += lit(im, u, v);
          }
        }
        for (int y = 0; y < im.height; ++y)
          for (int x = 0; x < im.width; ++x) lit_pixels += lit(im, x, y), background += !lit(im, x, y);
        projected_total += projected;
        if (projected == 0) {
          EXPECT_LT(lit_pixels, 10) << ep.id() << " frame " << f << ": nothing in view, yet drawn pixels";
          continue;
        }
        EXPECT_GE(double(drawn), 0.9 * projected)
            << ep.id() << " frame " << f << ": " << drawn << " of " << projected << " points on drawn pixels";
        EXPECT_GT(background, im.width * im.height / 2) << ep.id() << " frame " << f;
      }
      EXPECT_GT(projected_total, 1000) << ep.id() << ": the cloud is in view";
    }
  }
}

TEST_F(SynthConverted, ImagesChangeWhenTheHandCloses) {
  for (const ImageGroup& ig : image_groups()) {
    SCOPED_TRACE(ig.group);
    const shard::Dataset ds = dataset(ig.group);
    const auto items = annotated(ds, c_.annotations, "grasp");
    ASSERT_EQ(items.size(), 3u);
    for (const auto& [a, x] : items) {
      const render::Image open = frame_image(x.ep, ig.camera, x.start), closed = frame_image(x.ep, ig.camera, x.goal);
      int changed = 0;
      for (int y = 0; y < open.height; ++y)
        for (int c = 0; c < open.width; ++c) {
          const auto p = open.pixel(c, y), q = closed.pixel(c, y);
          int d = 0;
          for (int ch = 0; ch < 3; ++ch) d = std::max(d, std::abs(int(p[size_t(ch)]) - int(q[size_t(ch)])));
          changed += d > 40;
        }
      // the hand fills ~1–3 % of the small frames; closing it redraws a good part of that
      EXPECT_GT(changed, 40) << a.dump() << ": " << changed << " pixels changed";
    }
  }
}

}  // namespace
}  // namespace gala::synth
