// Content and dataset checks: each planted defect is reported at its location, and a
// clean dataset has no findings.
#include "check/check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/file.h"
#include "shard/synthetic.h"
#include "shard/writer.h"

namespace gala::check {
namespace {

namespace fs = std::filesystem;
using shard::Episode;

class CheckTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("gala_check_" + std::to_string(::getpid()) + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::vector<Episode>& eps, const std::string& name = "ds") {
    auto w = shard::DatasetWriter::create((dir_ / name).string());
    EXPECT_TRUE(w.is_ok());
    for (const auto& e : eps) EXPECT_TRUE(w->add(e).is_ok()) << e.id;
    auto m = w->finish();
    EXPECT_TRUE(m.is_ok()) << m.status().to_string();
    return (dir_ / name).string();
  }

  static std::vector<Finding> with_check(const CheckReport& r, const std::string& check) {
    std::vector<Finding> out;
    for (const auto& f : r.findings)
      if (f.check == check) out.push_back(f);
    return out;
  }
  fs::path dir_;
};

TEST_F(CheckTest, CleanDatasetHasNoFindings) {
  const auto r = check_path(write({shard::synthetic_gripper_episode("g0"), shard::synthetic_hand_episode("h0", {.with_images = true})}));
  EXPECT_TRUE(r.findings.empty()) << r.to_text();
  EXPECT_EQ(r.episodes, 2);
  EXPECT_EQ(r.shards, 1);
  EXPECT_EQ(r.frames, 60u);
  EXPECT_NE(r.to_text().find("no findings"), std::string::npos);
}

TEST_F(CheckTest, NaNIsReportedAtItsFrameAndSide) {
  Episode e = shard::synthetic_hand_episode("h0");
  e.points_at(7, shard::kRight)[5] = std::nanf("");
  const auto r = check_path(write({e}));
  const auto nan = with_check(r, "nan");
  ASSERT_EQ(nan.size(), 1u) << r.to_text();
  EXPECT_EQ(nan[0].episode, "h0");
  EXPECT_EQ(nan[0].frame, 7);
  EXPECT_EQ(nan[0].side, shard::kRight);
  EXPECT_EQ(nan[0].field, "points");
}

TEST_F(CheckTest, NonFiniteStateNamesTheDimension) {
  Episode e = shard::synthetic_gripper_episode("g0");
  e.state[3 * 8 + 7] = INFINITY;
  const auto r = check_path(write({e}));
  const auto nan = with_check(r, "nan");
  ASSERT_EQ(nan.size(), 1u) << r.to_text();
  EXPECT_EQ(nan[0].frame, 3);
  EXPECT_NE(nan[0].message.find("gripper_position"), std::string::npos);
}

TEST_F(CheckTest, InvalidFrameMustBeZeroFilled) {
  Episode e = shard::synthetic_gripper_episode("g0");
  e.points_at(2, shard::kLeft)[0] = 0.01f;  // the left side is invalid throughout
  const auto r = check_path(write({e}));
  const auto z = with_check(r, "zero_fill");
  ASSERT_EQ(z.size(), 1u) << r.to_text();
  EXPECT_EQ(z[0].frame, 2);
  EXPECT_EQ(z[0].side, shard::kLeft);
}

TEST_F(CheckTest, CloudOutsideTheWristFrameIsCaught) {
  Episode e = shard::synthetic_gripper_episode("g0");
  float* p = e.points_at(4, shard::kRight);
  for (int i = 0; i < e.num_points; ++i) p[3 * i + 2] += 0.5f;  // left in camera coordinates, say
  const auto r = check_path(write({e}));
  EXPECT_EQ(with_check(r, "bounds").size(), 1u) << r.to_text();
  const auto c = with_check(r, "centred");
  ASSERT_EQ(c.size(), 1u) << r.to_text();
  EXPECT_EQ(c[0].frame, 4);
}

TEST_F(CheckTest, TimestampsMustIncrease) {
  Episode e = shard::synthetic_gripper_episode("g0");
  e.timestamps_s[10] = e.timestamps_s[9];
  const auto r = check_path(write({e}));
  const auto t = with_check(r, "timestamps");
  ASSERT_EQ(t.size(), 1u) << r.to_text();
  EXPECT_EQ(t[0].frame, 10);
}

TEST_F(CheckTest, NonRigidPoseAndBadPartIds) {
  Episode e = shard::synthetic_gripper_episode("g0");
  e.pose_at(6, shard::kRight)[0] *= 1.5;  // a scaled rotation
  e.part_ids_at(8, shard::kRight)[0] = 9;  // only three parts
  const auto r = check_path(write({e}));
  const auto pose = with_check(r, "pose");
  ASSERT_EQ(pose.size(), 1u) << r.to_text();
  EXPECT_EQ(pose[0].frame, 6);
  const auto parts = with_check(r, "part_ids");
  ASSERT_EQ(parts.size(), 1u);
  EXPECT_EQ(parts[0].frame, 8);
}

TEST_F(CheckTest, DuplicateContentAndIdsAcrossShards) {
  Episode a = shard::synthetic_gripper_episode("g0");
  Episode b = a;
  b.id = "g0-copy";  // same content, new id
  const std::string d1 = write({a, b}, "one");
  const auto r = check_path(d1);
  const auto dup = with_check(r, "duplicate");
  ASSERT_EQ(dup.size(), 1u) << r.to_text();
  EXPECT_EQ(dup[0].episode, "g0-copy");
  EXPECT_NE(dup[0].message.find("g0"), std::string::npos);

  const std::string d2 = write({a}, "two");
  const auto r2 = check_shards({d1 + "/shard-00000.gshard", d2 + "/shard-00000.gshard"}, nullptr, "", {});
  bool id_dup = false;
  for (const auto& f : with_check(r2, "duplicate")) id_dup |= f.message.find("episode id also used") != std::string::npos;
  EXPECT_TRUE(id_dup) << r2.to_text();
}

TEST_F(CheckTest, ZeroVarianceDimensionIsAWarning) {
  Episode a = shard::synthetic_gripper_episode("g0");
  for (int f = 0; f < a.num_frames(); ++f) a.state[size_t(f) * 8 + 2] = 0.25f;
  const auto r = check_path(write({a}));
  const auto z = with_check(r, "zero_variance");
  ASSERT_EQ(z.size(), 1u) << r.to_text();
  EXPECT_EQ(z[0].severity, Severity::kWarning);
  EXPECT_NE(z[0].message.find("joint_3"), std::string::npos);
  EXPECT_EQ(r.errors(), 0);
}

TEST_F(CheckTest, ManifestMustAgreeWithShards) {
  const std::string d = write({shard::synthetic_gripper_episode("g0"), shard::synthetic_gripper_episode("g1", {.seed = 3})});
  auto m = shard::Manifest::load(d + "/manifest.json");
  ASSERT_TRUE(m.is_ok());
  m->episodes[1].frames = 29;
  m->shards[0].xxh64 ^= 1;
  ASSERT_TRUE(m->save(d + "/manifest.json").is_ok());
  const auto r = check_path(d);
  const auto mf = with_check(r, "manifest");
  bool frames = false, hash = false;
  for (const auto& f : mf) {
    frames |= f.episode == "g1" && f.field == "episodes/frames";
    hash |= f.field == "shards/xxh64";
  }
  EXPECT_TRUE(frames) << r.to_text();
  EXPECT_TRUE(hash) << r.to_text();
}

TEST_F(CheckTest, StatisticsInTheManifestAreRecomputed) {
  const std::string d = write({shard::synthetic_gripper_episode("g0")});
  auto text = read_file(d + "/manifest.json");
  ASSERT_TRUE(text.is_ok());
  auto j = nlohmann::json::parse(*text);
  j["statistics"]["synthetic_gripper"]["state"]["dims"][0]["min"] = -99.0;
  ASSERT_TRUE(write_file_atomic(d + "/manifest.json", j.dump()).is_ok());
  const auto r = check_path(d);
  bool stats = false;
  for (const auto& f : with_check(r, "manifest")) stats |= f.field == "statistics";
  EXPECT_TRUE(stats) << r.to_text();
}

TEST_F(CheckTest, MissingShardAndStrayShard) {
  const std::string d = write({shard::synthetic_gripper_episode("g0")});
  fs::copy_file(d + "/shard-00000.gshard", d + "/stray.gshard");
  fs::remove(d + "/shard-00000.gshard");
  const auto r = check_path(d);
  bool missing = false, stray = false;
  for (const auto& f : r.findings) {
    missing |= f.message.find("listed but missing") != std::string::npos;
    stray |= f.message.find("stray.gshard is in the folder but not in the manifest") != std::string::npos;
  }
  EXPECT_TRUE(missing) << r.to_text();
  EXPECT_TRUE(stray) << r.to_text();
}

TEST_F(CheckTest, JsonReportCarriesLocations) {
  Episode e = shard::synthetic_hand_episode("h0");
  e.timestamps_s[3] = e.timestamps_s[2];
  const auto j = check_path(write({e})).to_json();
  EXPECT_FALSE(j["ok"]);
  ASSERT_EQ(j["findings"].size(), 1u);
  EXPECT_EQ(j["findings"][0]["check"], "timestamps");
  EXPECT_EQ(j["findings"][0]["frame"], 3);
  EXPECT_EQ(j["findings"][0]["episode"], "h0");
}

}  // namespace
}  // namespace gala::check
