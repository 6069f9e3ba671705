// Content and dataset checks: each planted defect is reported at its location, and a
// clean dataset has no findings.
#include "check/check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>

#include "core/file.h"
#include "core/hash.h"
#include "shard/format.h"
#include "shard/manifest.h"
#include "shard/reader.h"
#include "shard/synthetic.h"
#include "shard/writer.h"

namespace gala::check {
namespace {

namespace fs = std::filesystem;
using shard::Episode;

class CheckTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gala_check_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::vector<Episode>& eps, const std::string& name = "ds",
                    const shard::DatasetWriteOptions& options = {}) {
    auto w = shard::DatasetWriter::create((dir_ / name).string(), options);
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
  const auto r = check_path(
      write({shard::synthetic_gripper_episode("g0"), shard::synthetic_hand_episode("h0", {.with_images = true})}));
  EXPECT_TRUE(r.findings.empty()) << r.to_text();
  EXPECT_EQ(r.episodes, 2);
  EXPECT_EQ(r.shards, 1);
  EXPECT_EQ(r.frames, 60u);
  EXPECT_NE(r.to_text().find("no findings"), std::string::npos);
}

// gala-convert combine: one manifest over two converted datasets, shards referenced in place
TEST_F(CheckTest, CombinedDatasetReadsBothInputsAndPassesTheCheck) {
  const std::string grippers = write({shard::synthetic_gripper_episode("g0"), shard::synthetic_gripper_episode("g1")},
                                     "grippers");
  const std::string hands = write({shard::synthetic_hand_episode("h0")}, "hands");
  const std::string out = (dir_ / "all").string();
  const auto m = shard::combine_datasets({grippers, hands + "/manifest.json"}, out);
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  ASSERT_EQ(m->shards.size(), 2u);
  EXPECT_EQ(m->shards[0].path, "../grippers/shard-00000.gshard");
  EXPECT_EQ(m->shards[1].path, "../hands/shard-00000.gshard");
  ASSERT_EQ(m->episodes.size(), 3u);
  EXPECT_EQ(m->episodes[2].id, "h0");
  EXPECT_EQ(m->episodes[2].shard, 1u);  // rebased onto the combined shard list
  EXPECT_EQ(m->statistics.by_embodiment().size(), 2u);
  const auto r = check_path(out);
  EXPECT_TRUE(r.findings.empty()) << r.to_text();
  EXPECT_EQ(r.episodes, 3);
  auto ds = shard::Dataset::open(out);
  ASSERT_TRUE(ds.is_ok()) << ds.status().to_string();
  auto ep = ds->episode(2);
  ASSERT_TRUE(ep.is_ok()) << ep.status().to_string();
  EXPECT_EQ(ep->id(), "h0");
  // moving an input away is caught, naming the missing shard
  fs::rename(dir_ / "hands", dir_ / "moved");
  const auto moved = check_path(out);
  ASSERT_GT(moved.errors(), 0) << moved.to_text();
  EXPECT_NE(moved.to_text().find("hands/shard-00000.gshard"), std::string::npos) << moved.to_text();
}

TEST_F(CheckTest, CombineRefusesDuplicateEpisodesAndItsOwnInputs) {
  const std::string a = write({shard::synthetic_gripper_episode("g0")}, "a");
  const std::string b = write({shard::synthetic_gripper_episode("g0")}, "b");
  const auto dup = shard::combine_datasets({a, b}, (dir_ / "ab").string());
  ASSERT_FALSE(dup.is_ok());
  EXPECT_EQ(dup.status().where().episode, "g0");
  EXPECT_NE(dup.status().message().find(a), std::string::npos) << dup.status().to_string();
  EXPECT_NE(dup.status().message().find(b), std::string::npos) << dup.status().to_string();
  EXPECT_FALSE(shard::combine_datasets({a}, a).is_ok());  // would overwrite a's manifest
  EXPECT_FALSE(shard::combine_datasets({a, a}, (dir_ / "aa").string()).is_ok());
  EXPECT_FALSE(shard::combine_datasets({(dir_ / "none").string()}, (dir_ / "x").string()).is_ok());
}

TEST_F(CheckTest, NaNIsReportedAtItsFrameAndSide) {
  Episode e = shard::synthetic_hand_episode("h0");
  e.points_at(7, Side::kRight)[5] = std::nanf("");
  const auto r = check_path(write({e}));
  const auto nan = with_check(r, "nan");
  ASSERT_EQ(nan.size(), 1u) << r.to_text();
  EXPECT_EQ(nan[0].where.episode, "h0");
  EXPECT_EQ(nan[0].where.frame, 7);
  EXPECT_EQ(nan[0].where.side, Side::kRight);
  EXPECT_EQ(nan[0].where.field, "points");
}

TEST_F(CheckTest, NonFiniteStateNamesTheDimension) {
  Episode e = shard::synthetic_gripper_episode("g0");
  e.state[3 * 8 + 7] = INFINITY;
  const auto r = check_path(write({e}));
  const auto nan = with_check(r, "nan");
  ASSERT_EQ(nan.size(), 1u) << r.to_text();
  EXPECT_EQ(nan[0].where.frame, 3);
  EXPECT_NE(nan[0].message.find("gripper_position"), std::string::npos);
}

TEST_F(CheckTest, InvalidFrameMustBeZeroFilled) {
  Episode e = shard::synthetic_gripper_episode("g0");
  e.set_valid(2, Side::kRight, false);  // marked invalid, its cloud and pose left in place
  const auto r = check_path(write({e}));
  const auto z = with_check(r, "zero_fill");
  ASSERT_EQ(z.size(), 1u) << r.to_text();
  EXPECT_EQ(z[0].where.frame, 2);
  EXPECT_EQ(z[0].where.side, Side::kRight);
}

TEST_F(CheckTest, CloudOutsideTheWristFrameIsCaught) {
  Episode e = shard::synthetic_gripper_episode("g0");
  float* p = e.points_at(4, Side::kRight).data();
  for (int i = 0; i < e.num_points; ++i) p[3 * i + 2] += 0.5f;  // left in camera coordinates, say
  const auto r = check_path(write({e}));
  EXPECT_EQ(with_check(r, "bounds").size(), 1u) << r.to_text();
  const auto c = with_check(r, "centred");
  ASSERT_EQ(c.size(), 1u) << r.to_text();
  EXPECT_EQ(c[0].where.frame, 4);
}

TEST_F(CheckTest, TimestampsMustIncrease) {
  Episode e = shard::synthetic_gripper_episode("g0");
  e.timestamps_s[10] = e.timestamps_s[9];
  const auto r = check_path(write({e}));
  const auto t = with_check(r, "timestamps");
  ASSERT_EQ(t.size(), 1u) << r.to_text();
  EXPECT_EQ(t[0].where.frame, 10);
}

TEST_F(CheckTest, NonRigidPoseAndBadPartIds) {
  Episode e = shard::synthetic_gripper_episode("g0");
  e.pose_at(6, Side::kRight)[0] *= 1.5;   // a scaled rotation
  e.part_ids_at(8, Side::kRight)[0] = 9;  // only three parts
  const auto r = check_path(write({e}));
  const auto pose = with_check(r, "pose");
  ASSERT_EQ(pose.size(), 1u) << r.to_text();
  EXPECT_EQ(pose[0].where.frame, 6);
  const auto parts = with_check(r, "part_ids");
  ASSERT_EQ(parts.size(), 1u);
  EXPECT_EQ(parts[0].where.frame, 8);
}

TEST_F(CheckTest, DuplicateContentAndIdsAcrossShards) {
  Episode a = shard::synthetic_gripper_episode("g0");
  Episode b = a;
  b.id = "g0-copy";  // same content, new id
  const std::string d1 = write({a, b}, "one");
  const auto r = check_path(d1);
  const auto dup = with_check(r, "duplicate");
  ASSERT_EQ(dup.size(), 1u) << r.to_text();
  EXPECT_EQ(dup[0].where.episode, "g0-copy");
  EXPECT_NE(dup[0].message.find("g0"), std::string::npos);

  const std::string d2 = write({a}, "two");
  const auto r2 = check_shards({d1 + "/shard-00000.gshard", d2 + "/shard-00000.gshard"}, nullptr, "", {});
  bool id_dup = false;
  for (const auto& f : with_check(r2, "duplicate"))
    id_dup |= f.message.find("episode id also used") != std::string::npos;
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
  const std::string d =
      write({shard::synthetic_gripper_episode("g0"), shard::synthetic_gripper_episode("g1", {.seed = 3})});
  auto m = shard::Manifest::load(d + "/manifest.json");
  ASSERT_TRUE(m.is_ok());
  m->episodes[1].frames = 29;
  m->shards[0].xxh64 ^= 1;
  ASSERT_TRUE(m->save(d + "/manifest.json").is_ok());
  const auto r = check_path(d);
  const auto mf = with_check(r, "manifest");
  bool frames = false, hash = false;
  for (const auto& f : mf) {
    frames |= f.where.episode == "g1" && f.where.field == "episodes/frames";
    hash |= f.where.field == "shards/xxh64";
  }
  EXPECT_TRUE(frames) << r.to_text();
  EXPECT_TRUE(hash) << r.to_text();
}

TEST_F(CheckTest, HalfPrecisionDatasetsPassTheirOwnCheck) {
  // the manifest's cloud statistics describe the f16 points as stored, for both codecs
  for (const auto codec : {shard::Codec::kNone, shard::Codec::kZstd}) {
    shard::DatasetWriteOptions o;
    o.shard.points_dtype = shard::DType::kF16;
    o.shard.codec = codec;
    const std::string name = codec == shard::Codec::kNone ? "f16" : "f16zstd";
    const auto r =
        check_path(write({shard::synthetic_gripper_episode("g0"), shard::synthetic_hand_episode("h0")}, name, o));
    EXPECT_TRUE(r.findings.empty()) << name << "\n" << r.to_text();
    EXPECT_EQ(r.episodes, 2);
  }
}

TEST_F(CheckTest, EveryManifestTotalIsCheckedAgainstTheShards) {
  const std::string d = write({shard::synthetic_gripper_episode("g0"), shard::synthetic_hand_episode("h0")});
  const auto original = nlohmann::json::parse(*read_file(d + "/manifest.json"));
  const std::string emb = original["episodes"][0]["embodiment"];
  struct Edit {
    std::string field;
    std::function<void(nlohmann::json&)> apply;
  };
  const std::vector<Edit> edits = {
      {"counts/frames", [](nlohmann::json& j) { j["counts"]["frames"] = 61; }},
      {"counts/episodes", [](nlohmann::json& j) { j["counts"]["episodes"] = 3; }},
      {"counts/shards", [](nlohmann::json& j) { j["counts"]["shards"] = 2; }},
      {"counts/by_embodiment", [&](nlohmann::json& j) { j["counts"]["by_embodiment"][emb]["frames"] = 1; }},
      {"counts/by_dataset",
       [](nlohmann::json& j) {
         j["counts"]["by_dataset"]["elsewhere"] = {{"episodes", 1}, {"frames", 2}};
       }},
      {"shards/frames", [](nlohmann::json& j) { j["shards"][0]["frames"] = 59; }},
  };
  for (const auto& edit : edits) {
    nlohmann::json j = original;
    edit.apply(j);
    ASSERT_TRUE(write_file_atomic(d + "/manifest.json", j.dump(1)).is_ok());
    const auto r = check_path(d);
    bool found = false;
    for (const auto& f : with_check(r, "manifest"))
      found |= f.where.field == edit.field && f.severity == Severity::kError;
    EXPECT_TRUE(found) << edit.field << "\n" << r.to_text();
  }
  ASSERT_TRUE(write_file_atomic(d + "/manifest.json", original.dump(1)).is_ok());
  EXPECT_TRUE(check_path(d).findings.empty());
}

TEST_F(CheckTest, ManifestWithANumberTooLargeIsAFindingNotACrash) {
  // found by fuzzing: the JSON parser's number overflow escaped as an exception
  const std::string d = write({shard::synthetic_gripper_episode("g0")});
  ASSERT_TRUE(write_file_atomic(d + "/manifest.json", R"({"format": "gala-manifest", "version": 1e999999})").is_ok());
  const auto r = check_path(d);
  const auto m = with_check(r, "manifest");
  ASSERT_EQ(m.size(), 1u) << r.to_text();
  EXPECT_NE(m[0].message.find("manifest is not valid JSON"), std::string::npos) << m[0].message;
}

TEST_F(CheckTest, EmptyDatasetIsAnError) {
  const auto r = check_path(write({}));
  const auto empty = with_check(r, "empty");
  ASSERT_EQ(empty.size(), 1u) << r.to_text();
  EXPECT_EQ(empty[0].severity, Severity::kError);
  EXPECT_NE(empty[0].message.find("no episodes"), std::string::npos);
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
  for (const auto& f : with_check(r, "manifest")) stats |= f.where.field == "statistics";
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

// ---- camera poses ---------------------------------------------------------------------

/// Rewrites the single-episode, uncompressed shard at `path` after `edit` changed its
/// episode header and/or its bytes (an array payload in place): block checksums, content
/// fingerprint, index and trailer are recomputed, so only the edited meaning is damaged.
void rewrite_shard(const std::string& path, const std::function<void(nlohmann::json&, std::string&)>& edit) {
  std::string bytes = *read_file(path);
  auto r = shard::ShardReader::open(path);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(r->num_episodes(), 1);
  shard::IndexEntry entry = r->entry(0);
  nlohmann::json header;
  {
    shard::BlockHeader bh;
    std::vector<unsigned char> storage;
    auto payload = r->read_block(entry.header_offset, &bh, &storage);
    ASSERT_TRUE(payload.is_ok());
    header = nlohmann::json::parse(payload->begin(), payload->end());
  }
  edit(header, bytes);
  auto decode = [&](uint64_t offset) {
    shard::BlockHeader bh;
    std::vector<shard::FormatIssue> issues;
    EXPECT_TRUE(shard::decode_block_header(reinterpret_cast<const unsigned char*>(bytes.data()) + offset, 64, offset,
                                           &bh, &issues));
    return bh;
  };
  Xxh64Stream fingerprint(0);
  for (const auto& a : header.at("arrays")) {
    const uint64_t off = a.at("offset");
    shard::BlockHeader bh = decode(off);
    const std::string payload = bytes.substr(off + 64, bh.stored_size);
    bh.payload_xxh64 = xxh64(payload.data(), payload.size());
    bytes.replace(off, 64, shard::encode_block_header(bh));
    fingerprint.update(payload.data(), payload.size());
  }
  entry.fingerprint = fingerprint.digest();
  header["fingerprint"] = hex64(entry.fingerprint);
  const std::string text = header.dump();
  auto block = [](shard::BlockKind kind, const std::string& payload, uint32_t episode) {
    shard::BlockHeader bh;
    bh.kind = kind;
    bh.stored_size = bh.raw_size = payload.size();
    bh.payload_xxh64 = xxh64(payload.data(), payload.size());
    bh.episode = episode;
    return shard::encode_block_header(bh) + payload +
           std::string(shard::align_up(payload.size()) - payload.size(), '\0');
  };
  std::string out = bytes.substr(0, entry.header_offset) + block(shard::BlockKind::kEpisodeHeader, text, 0);
  entry.end_offset = out.size();
  shard::Trailer trailer;
  trailer.index_offset = out.size();
  out += block(shard::BlockKind::kIndex, shard::encode_index({entry}), shard::kNoEpisode);
  trailer.file_size = out.size() + shard::kTrailerSize;
  trailer.episode_count = 1;
  trailer.total_frames = entry.num_frames;
  out += shard::encode_trailer(trailer);
  ASSERT_TRUE(write_file_atomic(path, out).is_ok());
}

/// A gripper episode with 64-point clouds whose camera "synthetic_cam" has rigid poses.
Episode posed_camera_episode() {
  Episode e = shard::synthetic_gripper_episode("g0", {.num_frames = 6, .num_points = 64, .with_images = true});
  EXPECT_EQ(e.cameras.size(), 1u);
  auto& cam = e.cameras[0];
  cam.T_ref_camera.assign(size_t(e.num_frames()) * 16, 0.0);
  for (int f = 0; f < e.num_frames(); ++f) {
    const double a = 0.2 * f, c = std::cos(a), s = std::sin(a);
    const double T[16] = {c, 0, s, 0.5, 0, 1, 0, -0.2 + 0.01 * f, -s, 0, c, 0.8, 0, 0, 0, 1};
    std::copy(T, T + 16, cam.pose_at(f).begin());
  }
  return e;
}

TEST_F(CheckTest, CleanCameraPosesHaveNoFindings) {
  CheckOptions o;
  o.expected_points = 64;
  const auto r = check_path(write({posed_camera_episode()}), o);
  EXPECT_TRUE(r.findings.empty()) << r.to_text();
}

TEST_F(CheckTest, CameraPoseThatIsNotARotationNamesCameraAndFrame) {
  Episode e = posed_camera_episode();
  e.cameras[0].pose_at(2)[0] *= 1.01;  // a stretched rotation block
  e.cameras[0].pose_at(4)[12] = 0.5;   // last row not [0 0 0 1]
  CheckOptions o;
  o.expected_points = 64;
  const auto r = check_path(write({e}), o);
  const auto pose = with_check(r, "pose");
  ASSERT_EQ(pose.size(), 2u) << r.to_text();
  EXPECT_EQ(pose[0].where.frame, 2);
  EXPECT_FALSE(pose[0].where.side.has_value());
  EXPECT_EQ(pose[0].where.field, "camera_poses/synthetic_cam");
  EXPECT_EQ(pose[0].message.rfind("camera 'synthetic_cam' pose is not a rigid transform (|RᵀR − I| = ", 0), 0u)
      << pose[0].message;
  EXPECT_EQ(pose[1].where.frame, 4);
  EXPECT_EQ(pose[1].message, "camera 'synthetic_cam' pose's last row is not [0 0 0 1]");
  EXPECT_EQ(r.errors(), 2) << r.to_text();
  // within the tolerance (1e-4) is still a rotation
  Episode ok = posed_camera_episode();
  ok.cameras[0].pose_at(2)[0] *= 1 + 2e-5;
  EXPECT_TRUE(with_check(check_path(write({ok}, "ok"), o), "pose").empty());
}

TEST_F(CheckTest, NonFiniteCameraPoseNamesCameraAndFrame) {
  // the writer refuses non-finite poses, so the NaN is planted in the stored payload
  const std::string d = write({posed_camera_episode()});
  const std::string shard_path = d + "/shard-00000.gshard";
  rewrite_shard(shard_path, [](nlohmann::json& h, std::string& bytes) {
    for (const auto& a : h.at("arrays"))
      if (a.at("name") == "camera_poses/synthetic_cam") {
        const double nan = std::nan("");
        std::memcpy(&bytes[size_t(a.at("offset").get<uint64_t>()) + 64 + (3 * 16 + 7) * 8], &nan, 8);  // frame 3, t_y
      }
  });
  CheckOptions o;
  o.expected_points = 64;
  const auto r = check_shards({shard_path}, nullptr, "", o);
  ASSERT_EQ(r.errors(), 1) << r.to_text();
  const auto nan = with_check(r, "nan");
  ASSERT_EQ(nan.size(), 1u) << r.to_text();
  EXPECT_EQ(nan[0].where.frame, 3);
  EXPECT_EQ(nan[0].where.field, "camera_poses/synthetic_cam");
  EXPECT_EQ(nan[0].message, "camera 'synthetic_cam' pose holds NaN or Inf");
}

TEST_F(CheckTest, CameraPoseArrayOfTheWrongShapeOrCamera) {
  CheckOptions o;
  o.expected_points = 64;
  auto episode_finding = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& name) {
    const std::string shard_path = write({posed_camera_episode()}, name) + "/shard-00000.gshard";
    rewrite_shard(shard_path, [&](nlohmann::json& h, std::string&) {
      for (auto& a : h["arrays"])
        if (a.at("name") == "camera_poses/synthetic_cam") edit(a);
    });
    const auto r = check_shards({shard_path}, nullptr, "", o);
    const auto f = with_check(r, "episode");
    EXPECT_EQ(r.errors(), 1) << r.to_text();
    return f.empty() ? Finding{} : f[0];
  };
  Finding f = episode_finding([](nlohmann::json& a) { a["shape"] = {6, 16}; }, "shape");
  EXPECT_EQ(f.where.field, "camera_poses/synthetic_cam");
  EXPECT_EQ(f.message, "array camera_poses/synthetic_cam has shape [6,16], expected [6,4,4]");
  f = episode_finding([](nlohmann::json& a) { a["dtype"] = "u64"; }, "dtype");
  EXPECT_EQ(f.message, "array camera_poses/synthetic_cam has dtype u64");
  f = episode_finding([](nlohmann::json& a) { a["name"] = "camera_poses/ghost"; }, "ghost");
  EXPECT_EQ(f.where.field, "camera_poses/ghost");
  EXPECT_EQ(f.message, "camera pose array of camera ghost, which the header does not list");
}

}  // namespace
}  // namespace gala::check
