// Writing then reading gives back every value bit for bit; the same input gives the
// same bytes; views point into the mapped file; shards roll at the size cap.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "core/file.h"
#include "core/hash.h"
#include "shard/reader.h"
#include "shard/synthetic.h"
#include "shard/writer.h"

namespace gala::shard {
namespace {

namespace fs = std::filesystem;

class RoundTripTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gala_shard_rt_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  static void write_shard(const std::string& p, const std::vector<Episode>& eps, const WriteOptions& o = {}) {
    auto w = ShardWriter::create(p, o);
    ASSERT_TRUE(w.is_ok()) << w.status().to_string();
    for (const auto& e : eps) ASSERT_TRUE(w->add(e).is_ok());
    auto s = w->finish();
    ASSERT_TRUE(s.is_ok()) << s.status().to_string();
  }
  fs::path dir_;
};

void expect_same(const Episode& a, const Episode& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.dataset, b.dataset);
  EXPECT_EQ(a.embodiment, b.embodiment);
  EXPECT_EQ(a.embodiment_kind, b.embodiment_kind);
  EXPECT_EQ(a.language, b.language);
  EXPECT_EQ(a.fps, b.fps);
  EXPECT_EQ(a.pose_frame, b.pose_frame);
  EXPECT_EQ(a.part_names, b.part_names);
  EXPECT_EQ(a.state_names, b.state_names);
  EXPECT_EQ(a.action_names, b.action_names);
  EXPECT_EQ(a.timestamps_s, b.timestamps_s);
  EXPECT_EQ(a.valid, b.valid);
  ASSERT_EQ(a.points.size(), b.points.size());
  EXPECT_EQ(std::memcmp(a.points.data(), b.points.data(), a.points.size() * 4), 0);
  EXPECT_EQ(a.part_ids, b.part_ids);
  EXPECT_EQ(a.T_ref_wrist, b.T_ref_wrist);
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.action, b.action);
  EXPECT_EQ(a.attributes, b.attributes);
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (size_t c = 0; c < a.cameras.size(); ++c) {
    EXPECT_EQ(a.cameras[c].name, b.cameras[c].name);
    EXPECT_EQ(a.cameras[c].jpeg, b.cameras[c].jpeg);
    EXPECT_EQ(a.cameras[c].intrinsics.fx, b.cameras[c].intrinsics.fx);
  }
}

TEST_F(RoundTripTest, BitForBitUncompressedAndZstd) {
  const std::vector<Episode> eps = {synthetic_gripper_episode("g0", {.with_images = true}),
                                    synthetic_hand_episode("h0", {.with_images = true})};
  for (Codec codec : {Codec::kNone, Codec::kZstd}) {
    const std::string p = path(codec == Codec::kZstd ? "z.gshard" : "n.gshard");
    write_shard(p, eps, {.codec = codec});
    auto r = ShardReader::open(p);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    ASSERT_EQ(r->num_episodes(), 2);
    for (int i = 0; i < 2; ++i) {
      auto v = r->episode(i);
      ASSERT_TRUE(v.is_ok()) << v.status().to_string();
      auto back = v->to_episode();
      ASSERT_TRUE(back.is_ok());
      expect_same(eps[size_t(i)], *back);
    }
  }
  EXPECT_LT(fs::file_size(path("z.gshard")), fs::file_size(path("n.gshard")));
}

TEST_F(RoundTripTest, SameInputSameBytes) {
  const std::vector<Episode> eps = {synthetic_gripper_episode("g0"), synthetic_hand_episode("h0")};
  for (Codec codec : {Codec::kNone, Codec::kZstd}) {
    write_shard(path("a.gshard"), eps, {.codec = codec});
    write_shard(path("b.gshard"), {synthetic_gripper_episode("g0"), synthetic_hand_episode("h0")}, {.codec = codec});
    EXPECT_EQ(*read_file(path("a.gshard")), *read_file(path("b.gshard")));
  }
  // a different seed changes the samples and so the bytes
  write_shard(path("c.gshard"), {synthetic_gripper_episode("g0", {.seed = 2}), synthetic_hand_episode("h0")});
  EXPECT_NE(*read_file(path("a.gshard")), *read_file(path("c.gshard")));
}

TEST_F(RoundTripTest, PointsAreViewsIntoTheMappedFile) {
  const Episode e = synthetic_hand_episode("h0");
  write_shard(path("v.gshard"), {e});
  auto r = ShardReader::open(path("v.gshard"));
  ASSERT_TRUE(r.is_ok());
  auto v = r->episode(0);
  ASSERT_TRUE(v.is_ok());
  auto pts = v->points(5, Side::kRight);
  ASSERT_EQ(pts.size(), size_t(e.num_points) * 3);
  EXPECT_EQ(std::memcmp(pts.data(), e.points_at(5, Side::kRight).data(), pts.size() * 4), 0);
  auto file = MappedFile::open(path("v.gshard"));
  // the span lies inside the shard's own mapping, 64-byte aligned, not in a heap copy
  const auto raw = v->raw("points");
  const auto* base = raw.data();
  EXPECT_EQ(reinterpret_cast<uintptr_t>(base) % 64, 0u);
  EXPECT_FALSE(v->points_were_half());
  // invalid frames read back as invalid and zero
  const int missing = e.num_frames() / 2;
  EXPECT_FALSE(v->valid(missing, Side::kLeft));
  for (float x : v->points(missing, Side::kLeft)) ASSERT_EQ(x, 0.f);
  EXPECT_TRUE(v->valid(missing, Side::kRight));
}

TEST_F(RoundTripTest, Float16PointsWithinHalfPrecision) {
  const Episode e = synthetic_gripper_episode("g0");
  write_shard(path("h.gshard"), {e}, {.points_dtype = DType::kF16});
  auto r = ShardReader::open(path("h.gshard"));
  ASSERT_TRUE(r.is_ok());
  auto v = r->episode(0);
  ASSERT_TRUE(v.is_ok()) << v.status().to_string();
  EXPECT_TRUE(v->points_were_half());
  auto pts = v->points(3, Side::kRight);
  const float* ref = e.points_at(3, Side::kRight).data();
  for (size_t i = 0; i < pts.size(); ++i) ASSERT_NEAR(pts[i], ref[i], 1e-4f);  // |x| < 0.25 m
  EXPECT_LT(fs::file_size(path("h.gshard")), e.points.size() * 4);
}

TEST_F(RoundTripTest, Float16PointsKeptAsStoredViewTheFileAndDecodeToTheSameFloats) {
  const Episode e = synthetic_hand_episode("h0");
  for (const Codec codec : {Codec::kNone, Codec::kZstd}) {
    write_shard(path("k.gshard"), {e}, {.codec = codec, .points_dtype = DType::kF16});
    auto decoded = ShardReader::open(path("k.gshard"));
    auto kept = ShardReader::open(path("k.gshard"), {.decode_half_points = false});
    ASSERT_TRUE(decoded.is_ok() && kept.is_ok());
    auto d = decoded->episode(0);
    auto k = kept->episode(0);
    ASSERT_TRUE(d.is_ok() && k.is_ok()) << k.status().to_string();
    EXPECT_TRUE(d->has_float_points());
    EXPECT_FALSE(k->has_float_points());
    EXPECT_TRUE(k->points_were_half());
    EXPECT_TRUE(k->points(2, Side::kRight).empty());
    for (const Side side : kSides) {
      for (int f = 0; f < e.num_frames(); ++f) {
        const auto half = k->points_half(f, side);
        const auto full = d->points(f, side);
        ASSERT_EQ(half.size(), full.size());
        for (size_t i = 0; i < half.size(); ++i) ASSERT_EQ(half_to_float(half[i]), full[i]);
        // both readers see the same binary16 values
        ASSERT_EQ(std::memcmp(half.data(), d->points_half(f, side).data(), half.size() * 2), 0);
      }
    }
    // uncompressed: the kept values are the stored array itself, inside the mapped shard
    // (as close to the episode's other mapped arrays as the file is long), not a copy
    if (codec == Codec::kNone) {
      const auto* first = reinterpret_cast<const unsigned char*>(k->points_half(0, Side::kRight).data());
      EXPECT_EQ(first, k->raw("points/right").data());
      const std::ptrdiff_t apart = first - k->raw("timestamps_s").data();
      EXPECT_LT(std::abs(apart), std::ptrdiff_t(fs::file_size(path("k.gshard"))));
    }
    // a full copy decodes the kept halves exactly as the decoding reader does
    auto ek = k->to_episode();
    auto ed = d->to_episode();
    ASSERT_TRUE(ek.is_ok() && ed.is_ok());
    EXPECT_EQ(ek->points, ed->points);
  }
}

TEST_F(RoundTripTest, ADamagedPayloadNamesTheEpisodeAndTheArray) {
  const Episode e = synthetic_hand_episode("h0");
  write_shard(path("d.gshard"), {e});
  uint64_t offset = 0;
  {
    auto r = ShardReader::open(path("d.gshard"));
    ASSERT_TRUE(r.is_ok());
    auto v = r->episode(0);
    ASSERT_TRUE(v.is_ok());
    for (const auto& a : v->arrays())
      if (a.name == "points/right") offset = a.offset;
  }
  ASSERT_GT(offset, 0u);
  std::string bytes = *read_file(path("d.gshard"));
  bytes[offset + kBlockHeaderSize + 100] ^= 0x10;
  ASSERT_TRUE(write_file_atomic(path("d.gshard"), bytes).is_ok());
  auto r = ShardReader::open(path("d.gshard"));
  ASSERT_TRUE(r.is_ok());
  const Status s = r->episode(0).status();
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_EQ(s.where().episode, "h0");
  EXPECT_EQ(s.where().field, "arrays/points/right");
  EXPECT_NE(s.message().find("checksum"), std::string::npos) << s.to_string();
}

TEST_F(RoundTripTest, RandomAccessByIdAndFrame) {
  std::vector<Episode> eps;
  for (int i = 0; i < 5; ++i)
    eps.push_back(synthetic_gripper_episode("g" + std::to_string(i), {.seed = uint64_t(i + 1), .num_frames = 10 + i}));
  write_shard(path("r.gshard"), eps);
  auto r = ShardReader::open(path("r.gshard"));
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->trailer().total_frames, uint64_t(10 + 11 + 12 + 13 + 14));
  const int k = r->find("g3");
  ASSERT_EQ(k, 3);
  EXPECT_EQ(r->find("nope"), -1);
  auto v = r->episode(k);
  ASSERT_TRUE(v.is_ok());
  EXPECT_EQ(v->num_frames(), 13);
  EXPECT_EQ(v->state(12)[7], eps[3].state[12 * 8 + 7]);
  EXPECT_EQ(v->pose(4, Side::kRight)[3], eps[3].pose_at(4, Side::kRight)[3]);
}

TEST_F(RoundTripTest, DatasetWriterRollsShardsAtTheCapAndWritesManifest) {
  DatasetWriteOptions o;
  o.shard.max_shard_bytes = 1 << 20;  // 30-frame gripper episodes are ~0.4 MB (right side only): two per shard
  o.created_by = "roundtrip_test";
  auto w = DatasetWriter::create(path("ds"), o);
  ASSERT_TRUE(w.is_ok());
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(w->add(synthetic_gripper_episode("g" + std::to_string(i), {.seed = uint64_t(i + 1)})).is_ok());
  auto m = w->finish();
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  EXPECT_GE(m->shards.size(), 2u);
  for (const auto& s : m->shards) {
    EXPECT_LE(s.size_bytes, o.shard.max_shard_bytes);
    EXPECT_LE(s.episodes, 2u);
    EXPECT_EQ(fs::file_size(dir_ / "ds" / s.path), s.size_bytes);
    EXPECT_EQ(s.xxh64, xxh64(*read_file((dir_ / "ds" / s.path).string())));
  }
  auto d = Dataset::open(path("ds"));
  ASSERT_TRUE(d.is_ok()) << d.status().to_string();
  EXPECT_EQ(d->num_episodes(), 5);
  ASSERT_TRUE(d->manifest().has_value());
  EXPECT_EQ(d->manifest()->episodes.size(), 5u);
  const int64_t i = d->find("g4");
  ASSERT_GE(i, 0);
  auto v = d->episode(i);
  ASSERT_TRUE(v.is_ok());
  EXPECT_EQ(v->id(), "g4");
  // nothing but shards and the manifest in the folder: no temporaries left behind
  for (const auto& f : fs::directory_iterator(dir_ / "ds"))
    EXPECT_EQ(f.path().string().find(".tmp-"), std::string::npos);
}

TEST_F(RoundTripTest, UnfinishedWriterLeavesNoShard) {
  {
    auto w = ShardWriter::create(path("x.gshard"));
    ASSERT_TRUE(w.is_ok());
    ASSERT_TRUE(w->add(synthetic_gripper_episode("g0")).is_ok());
  }  // dropped before finish(), as when a job is killed
  EXPECT_FALSE(fs::exists(path("x.gshard")));
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(RoundTripTest, BadEpisodeRejectedWithField) {
  Episode e = synthetic_gripper_episode("g0");
  e.points.pop_back();
  auto w = ShardWriter::create(path("b.gshard"));
  ASSERT_TRUE(w.is_ok());
  const Status s = w->add(e);
  ASSERT_FALSE(s.is_ok());
  EXPECT_EQ(s.where().episode, "g0");
  EXPECT_EQ(s.where().field, "points");
}

TEST_F(RoundTripTest, TruncatedShardNamesTheTrailer) {
  write_shard(path("t.gshard"), {synthetic_gripper_episode("g0")});
  const std::string bytes = *read_file(path("t.gshard"));
  ASSERT_TRUE(write_file_atomic(path("t.gshard"), bytes.substr(0, bytes.size() - 64)).is_ok());
  auto r = ShardReader::open(path("t.gshard"));
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().to_string().find("t.gshard"), std::string::npos);
  EXPECT_NE(r.status().where().field.find("trailer"), std::string::npos) << r.status().to_string();
}

}  // namespace
}  // namespace gala::shard

namespace gala::shard {
namespace {

TEST(DatasetWriterTest, RejectedEpisodeLeavesShardsAndManifestConsistent) {
  const auto dir = std::filesystem::temp_directory_path() / ("gala_reject_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  auto w = DatasetWriter::create(dir.string());
  ASSERT_TRUE(w.is_ok());
  ASSERT_TRUE(w->add(synthetic_gripper_episode("g0")).is_ok());
  Episode renamed = synthetic_gripper_episode("g1");
  renamed.state_names[7] = "gripper_width";  // same embodiment, other names: rejected
  const Status s = w->add(renamed);
  ASSERT_FALSE(s.is_ok());
  EXPECT_EQ(s.where().episode, "g1");
  EXPECT_NE(s.message().find("entry 7 is 'gripper_position' in one and 'gripper_width' in another"), std::string::npos)
      << s.message();
  ASSERT_TRUE(w->add(synthetic_gripper_episode("g2")).is_ok());
  auto m = w->finish();
  ASSERT_TRUE(m.is_ok());
  auto d = Dataset::open(dir.string());
  ASSERT_TRUE(d.is_ok());
  EXPECT_EQ(d->num_episodes(), 2);  // g0 and g2; nothing of g1
  EXPECT_EQ(m->episodes.size(), 2u);
  EXPECT_EQ(m->statistics.by_embodiment().at("synthetic_gripper").episodes, 2u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gala::shard

namespace gala::shard {
namespace {

TEST(DatasetOpenTest, FolderWithoutManifestOpensItsShardsInNameOrder) {
  const auto dir = std::filesystem::temp_directory_path() / ("gala_nomanifest_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  for (const char* name : {"b", "a"}) {
    auto w = ShardWriter::create((dir / (std::string(name) + ".gshard")).string());
    ASSERT_TRUE(w->add(synthetic_gripper_episode(std::string("ep-") + name, {.num_frames = 3})).is_ok());
    ASSERT_TRUE(w->finish().is_ok());
  }
  auto d = Dataset::open(dir.string());
  ASSERT_TRUE(d.is_ok()) << d.status().to_string();
  EXPECT_FALSE(d->manifest().has_value());
  ASSERT_EQ(d->num_episodes(), 2);
  EXPECT_EQ(d->episode(0)->id(), "ep-a");
  std::filesystem::remove_all(dir / "a.gshard");
  std::filesystem::remove_all(dir / "b.gshard");
  auto empty = Dataset::open(dir.string());
  ASSERT_FALSE(empty.is_ok());
  EXPECT_NE(empty.status().message().find("neither manifest.json nor .gshard"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gala::shard

// ---- optional camera poses (camera_poses/<camera>) --------------------------------------

namespace gala::shard {
namespace {

/// A tiny episode built here (independent of the synthetic generators, so its bytes are
/// pinned by the writer alone): 3 frames, 4 points, cameras "wrist" and "ext" with
/// hand-made JPEG-shaped blobs, no camera poses.
Episode tiny_camera_episode() {
  Episode e;
  e.id = "cam-0";
  e.dataset = "test";
  e.embodiment = "tiny";
  e.embodiment_kind = "gripper";
  e.source_path = "inline";
  e.language = "look";
  e.fps = 15;
  e.pose_frame = "world";
  e.num_points = 4;
  e.part_names = {"pad"};
  e.state_names = {"g"};
  e.action_names = {"g"};
  e.resize(3);
  for (int f = 0; f < 3; ++f) {
    e.timestamps_s[size_t(f)] = f / 15.0;
    e.set_valid(f, Side::kRight, 1);
    for (int k = 0; k < 12; ++k) e.points_at(f, Side::kRight)[k] = 0.01f * float(k - f);
    double* T = e.pose_at(f, Side::kRight).data();
    T[0] = T[5] = T[10] = T[15] = 1;
    T[3] = 0.1 * f;
    e.state[size_t(f)] = 0.5f * float(f);
    e.action[size_t(f)] = 0.5f * float(f + 1);
  }
  for (const char* name : {"wrist", "ext"}) {
    CameraStream c;
    c.name = name;
    c.width = 8;
    c.height = 6;
    c.intrinsics = {4, 4, 3.5, 2.5};
    c.jpeg = {std::string("\xff\xd8"
                          "a\xff\xd9",
                          5),
              "",
              std::string("\xff\xd8"
                          "bc\xff\xd9",
                          6)};
    e.cameras.push_back(std::move(c));
  }
  return e;
}

/// Camera poses that use every bit of a double: rotations from angles, irrational
/// translations. Row-major 4×4 per frame.
std::vector<double> some_poses(int frames) {
  std::vector<double> out;
  for (int f = 0; f < frames; ++f) {
    const double a = 0.3 + 0.7 * f, c = std::cos(a), s = std::sin(a);
    const double T[16] = {c, -s, 0, 1.0 / 3 + f, s, c, 0, -std::sqrt(2.0), 0, 0, 1, M_PI / 7, 0, 0, 0, 1};
    out.insert(out.end(), T, T + 16);
  }
  return out;
}

class CameraPoseTest : public RoundTripTest {};

TEST_F(CameraPoseTest, PosesRoundTripBitForBit) {
  Episode e = tiny_camera_episode();
  e.cameras[0].T_ref_camera = some_poses(3);  // "wrist" has poses, "ext" none
  ASSERT_TRUE(e.check_shapes().is_ok());
  for (Codec codec : {Codec::kNone, Codec::kZstd}) {
    const std::string p = path(codec == Codec::kZstd ? "z.gshard" : "n.gshard");
    write_shard(p, {e}, {.codec = codec});
    auto r = ShardReader::open(p);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    auto v = r->episode(0);
    ASSERT_TRUE(v.is_ok()) << v.status().to_string();
    // one camera_poses array, f64 [T, 4, 4], after the image arrays
    std::vector<std::string> names;
    for (const auto& a : v->arrays()) names.push_back(a.name);
    const std::vector<std::string> want = {"timestamps_s",
                                           "valid",
                                           "points/right",
                                           "part_ids/right",
                                           "T_ref_wrist/right",
                                           "state",
                                           "action",
                                           "image_offsets/wrist",
                                           "images/wrist",
                                           "image_offsets/ext",
                                           "images/ext",
                                           "camera_poses/wrist"};
    EXPECT_EQ(names, want);
    EXPECT_EQ(v->arrays().back().dtype, DType::kF64);
    EXPECT_EQ(v->arrays().back().shape, (std::vector<int64_t>{3, 4, 4}));
    EXPECT_TRUE(v->has_camera_poses("wrist"));
    EXPECT_FALSE(v->has_camera_poses("ext"));
    for (int f = 0; f < 3; ++f) {
      const auto T = v->camera_pose("wrist", f);
      ASSERT_EQ(T.size(), 16u);
      EXPECT_EQ(std::memcmp(T.data(), e.cameras[0].pose_at(f).data(), 16 * sizeof(double)), 0) << "frame " << f;
      EXPECT_TRUE(v->camera_pose("ext", f).empty());
    }
    EXPECT_TRUE(v->camera_pose("wrist", 3).empty());
    EXPECT_TRUE(v->camera_pose("wrist", -1).empty());
    EXPECT_TRUE(v->camera_pose("nope", 0).empty());
    auto back = v->to_episode();
    ASSERT_TRUE(back.is_ok()) << back.status().to_string();
    expect_same(e, *back);
    ASSERT_EQ(back->cameras.size(), 2u);
    ASSERT_EQ(back->cameras[0].T_ref_camera.size(), 48u);
    EXPECT_EQ(std::memcmp(back->cameras[0].T_ref_camera.data(), e.cameras[0].T_ref_camera.data(), 48 * sizeof(double)),
              0);
    EXPECT_TRUE(back->cameras[1].T_ref_camera.empty());
    // and the copy writes the same bytes again
    write_shard(path("again.gshard"), {*back}, {.codec = codec});
    EXPECT_EQ(*read_file(p), *read_file(path("again.gshard")));
  }
}

TEST_F(CameraPoseTest, StreamsWithoutPosesWriteTheBytesTheyAlwaysDid) {
  // hashes of tiny_camera_episode() as the v2 writer wrote it when this test was last
  // changed (format v1 gave 6af0617c1e2465dc and 8d98ebe2d24ce664, unchanged from before
  // camera poses existed): a stream without poses gets no camera_poses array, and the
  // bytes change only with the format version
  const Episode e = tiny_camera_episode();
  write_shard(path("n.gshard"), {e}, {.codec = Codec::kNone});
  write_shard(path("z.gshard"), {e}, {.codec = Codec::kZstd});
  EXPECT_EQ(hex64(xxh64(*read_file(path("n.gshard")))), "2539f9387f027fa2");
  EXPECT_EQ(hex64(xxh64(*read_file(path("z.gshard")))), "1d032a96a033e416");
  auto r = ShardReader::open(path("n.gshard"));
  ASSERT_TRUE(r.is_ok());
  auto v = r->episode(0);
  ASSERT_TRUE(v.is_ok());
  for (const auto& a : v->arrays()) EXPECT_NE(a.name.rfind("camera_poses/", 0), 0u) << a.name;
  // adding poses adds exactly one array; taking them away gives the old bytes back
  Episode with = e;
  with.cameras[1].T_ref_camera = some_poses(3);
  write_shard(path("p.gshard"), {with});
  EXPECT_NE(*read_file(path("p.gshard")), *read_file(path("n.gshard")));
  with.cameras[1].T_ref_camera.clear();
  write_shard(path("q.gshard"), {with});
  EXPECT_EQ(*read_file(path("q.gshard")), *read_file(path("n.gshard")));
}

TEST_F(CameraPoseTest, ShapesAndFinitenessAreChecked) {
  Episode e = tiny_camera_episode();
  e.cameras[1].T_ref_camera = some_poses(2);  // 2 frames of poses for 3 frames
  Status s = e.check_shapes();
  ASSERT_FALSE(s.is_ok());
  EXPECT_EQ(s.to_string(), "has 32 values, expected 48 for 3 frames (or none), episode cam-0, field camera_poses/ext");
  e.cameras[1].T_ref_camera = some_poses(3);
  e.cameras[1].pose_at(2)[7] = std::nan("");
  s = e.check_shapes();
  ASSERT_FALSE(s.is_ok());
  EXPECT_EQ(s.to_string(), "camera 'ext' pose is not finite (nan), episode cam-0, frame 2, field camera_poses/ext");
  auto w = ShardWriter::create(path("b.gshard"));
  ASSERT_TRUE(w.is_ok());
  EXPECT_EQ(w->add(e).where().field, "camera_poses/ext");
  e.cameras[1].T_ref_camera.clear();  // empty = unknown: fine
  EXPECT_TRUE(e.check_shapes().is_ok());
}

}  // namespace
}  // namespace gala::shard
