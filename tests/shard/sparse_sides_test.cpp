// Shard format v2 stores clouds, part ids and poses only for the sides an episode has;
// the sides it leaves out read as invalid and zero-filled, v1 files rewrite to v2 with
// the same content, and a v2 file that marks an unstored side valid is refused.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "../support/temp_dir.h"
#include "core/file.h"
#include "shard/reader.h"
#include "shard/rewrite.h"
#include "shard/synthetic.h"
#include "shard/writer.h"

namespace gala::shard {
namespace {

namespace fs = std::filesystem;

const std::string kFixtures = std::string(GALA_SOURCE_DIR) + "/tests/fixtures/shard-v1/";

std::string write_one(const std::string& dir, const Episode& e, const WriteOptions& o = {}) {
  const std::string p = dir + "/" + e.id + ".gshard";
  auto w = ShardWriter::create(p, o);
  EXPECT_TRUE(w.is_ok()) << w.status().to_string();
  EXPECT_TRUE(w->add(e).is_ok());
  EXPECT_TRUE(w->finish().is_ok());
  return p;
}

// Bytes of the per-side arrays (points, part ids, poses) of an episode as stored.
uint64_t side_array_bytes(const EpisodeView& v) {
  uint64_t n = 0;
  for (const auto& a : v.arrays())
    for (const char* kind : {"points", "part_ids", "T_ref_wrist"})
      if (a.name == kind || a.name.starts_with(std::string(kind) + "/")) n += a.count() * dtype_size(a.dtype);
  return n;
}

std::vector<std::string> side_array_names(const EpisodeView& v) {
  std::vector<std::string> names;
  for (const auto& a : v.arrays())
    if (a.name.find('/') != std::string::npos && !a.name.starts_with("image")) names.push_back(a.name);
  return names;
}

// Every accessor of `a` and `b` gives the same values (points after decoding).
void expect_same_content(const EpisodeView& a, const EpisodeView& b) {
  ASSERT_EQ(a.num_frames(), b.num_frames());
  ASSERT_EQ(a.num_points(), b.num_points());
  EXPECT_EQ(a.id(), b.id());
  for (int f = 0; f < a.num_frames(); ++f) {
    EXPECT_EQ(a.timestamps_s()[size_t(f)], b.timestamps_s()[size_t(f)]);
    for (const Side side : kSides) {
      ASSERT_EQ(a.valid(f, side), b.valid(f, side)) << f << " " << side;
      const auto pa = a.points(f, side), pb = b.points(f, side);
      ASSERT_EQ(pa.size(), pb.size());
      EXPECT_EQ(std::memcmp(pa.data(), pb.data(), pa.size() * 4), 0) << "points " << f << " " << side;
      const auto ia = a.part_ids(f, side), ib = b.part_ids(f, side);
      EXPECT_EQ(std::memcmp(ia.data(), ib.data(), ia.size()), 0) << "part ids " << f << " " << side;
      EXPECT_EQ(std::memcmp(a.pose(f, side).data(), b.pose(f, side).data(), 16 * 8), 0) << "pose " << f;
    }
    const auto sa = a.state(f), sb = b.state(f);
    EXPECT_EQ(std::vector<float>(sa.begin(), sa.end()), std::vector<float>(sb.begin(), sb.end()));
  }
}

TEST(SparseSides, SingleArmEpisodeStoresOnlyItsSide) {
  const std::string dir = test_support::scratch_dir("sparse_single");
  const Episode e = synthetic_gripper_episode("g", {.num_frames = 6, .num_points = 32});
  auto r = ShardReader::open(write_one(dir, e));
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->file_header().format_version, 2);
  EXPECT_EQ(r->file_header().min_reader_version, 2);
  auto v = r->episode(0);
  ASSERT_TRUE(v.is_ok()) << v.status().to_string();
  EXPECT_EQ(v->header().at("sides"), nlohmann::json::array({"right"}));
  EXPECT_EQ(v->info().sides, std::vector<Side>{Side::kRight});
  EXPECT_EQ(side_array_names(*v), (std::vector<std::string>{"points/right", "part_ids/right", "T_ref_wrist/right"}));
  EXPECT_TRUE(v->stores_side(Side::kRight));
  EXPECT_FALSE(v->stores_side(Side::kLeft));
  // half of what v1 stored for the two sides: T·2·N·(3·4 + 1) + T·2·16·8 bytes
  EXPECT_EQ(side_array_bytes(*v), (6u * 2 * 32 * 13 + 6u * 2 * 128) / 2);
  for (int f = 0; f < 6; ++f) {
    EXPECT_FALSE(v->valid(f, Side::kLeft));
    const auto p = v->points(f, Side::kLeft);
    ASSERT_EQ(p.size(), 32u * 3);
    for (float x : p) ASSERT_EQ(x, 0.f);
    for (uint8_t id : v->part_ids(f, Side::kLeft)) ASSERT_EQ(id, 0);
    for (double x : v->pose(f, Side::kLeft)) ASSERT_EQ(x, 0.0);
    // the stored side is the episode's, bit for bit, in the mapped file
    EXPECT_EQ(std::memcmp(v->points(f, Side::kRight).data(), e.points_at(f, Side::kRight).data(), 32 * 12), 0);
    EXPECT_EQ(std::memcmp(v->pose(f, Side::kRight).data(), e.pose_at(f, Side::kRight).data(), 128), 0);
  }
  auto back = v->to_episode();
  ASSERT_TRUE(back.is_ok());
  EXPECT_EQ(back->points, e.points);
  EXPECT_EQ(back->part_ids, e.part_ids);
  EXPECT_EQ(back->T_ref_wrist, e.T_ref_wrist);
  EXPECT_EQ(back->valid, e.valid);
}

TEST(SparseSides, EachSubsetOfSidesRoundTrips) {
  const std::string dir = test_support::scratch_dir("sparse_subsets");
  const Episode both = synthetic_hand_episode("both", {.num_frames = 9, .num_points = 16});
  Episode left = both, none = both;
  left.id = "left";
  none.id = "none";
  for (int f = 0; f < 9; ++f) {
    for (Episode* e : {&left, &none}) {
      e->set_valid(f, Side::kRight, false);
      std::ranges::fill(e->points_at(f, Side::kRight), 0.f);
      std::ranges::fill(e->part_ids_at(f, Side::kRight), 0);
      std::ranges::fill(e->pose_at(f, Side::kRight), 0.0);
    }
    none.set_valid(f, Side::kLeft, false);
    std::ranges::fill(none.points_at(f, Side::kLeft), 0.f);
    std::ranges::fill(none.part_ids_at(f, Side::kLeft), 0);
    std::ranges::fill(none.pose_at(f, Side::kLeft), 0.0);
  }
  const std::vector<std::pair<const Episode*, std::vector<std::string>>> cases = {
      {&both, {"left", "right"}}, {&left, {"left"}}, {&none, {}}};
  for (const auto& [e, sides] : cases) {
    for (const DType dtype : {DType::kF32, DType::kF16}) {
      auto r = ShardReader::open(write_one(dir, *e, {.codec = Codec::kZstd, .points_dtype = dtype}));
      ASSERT_TRUE(r.is_ok()) << r.status().to_string();
      auto v = r->episode(0);
      ASSERT_TRUE(v.is_ok()) << e->id << ": " << v.status().to_string();
      EXPECT_EQ(v->header().at("sides"), nlohmann::json(sides)) << e->id;
      EXPECT_EQ(side_array_names(*v).size(), 3 * sides.size()) << e->id;
      auto back = v->to_episode();
      ASSERT_TRUE(back.is_ok());
      EXPECT_EQ(back->valid, e->valid);
      if (dtype == DType::kF32) EXPECT_EQ(back->points, e->points) << e->id;
      EXPECT_EQ(back->part_ids, e->part_ids) << e->id;
      EXPECT_EQ(back->T_ref_wrist, e->T_ref_wrist) << e->id;
    }
  }
}

TEST(SparseSides, V1FixturesRewriteToV2WithTheSameContent) {
  for (const char* name : {"raw-f32-images.gshard", "zstd-f16.gshard"}) {
    const std::string dir = test_support::scratch_dir(std::string("sparse_rewrite_") + name);
    RewriteOptions o;
    o.progress.quiet = true;
    auto m = rewrite_dataset(kFixtures + name, dir + "/v2", o);
    ASSERT_TRUE(m.is_ok()) << m.status().to_string();
    EXPECT_EQ(m->created_by, "gala-convert rewrite");
    auto v1 = ShardReader::open(kFixtures + name);
    auto v2 = Dataset::open(dir + "/v2");
    ASSERT_TRUE(v1.is_ok() && v2.is_ok()) << v2.status().to_string();
    ASSERT_EQ(v2->num_episodes(), v1->num_episodes());
    EXPECT_EQ(v2->shard(0).file_header().format_version, 2);
    EXPECT_EQ(v2->shard(0).file_header().flags, v1->file_header().flags) << "the input's codec is kept";
    for (int i = 0; i < v1->num_episodes(); ++i) {
      auto a = v1->episode(i);
      auto b = v2->episode(i);
      ASSERT_TRUE(a.is_ok() && b.is_ok()) << b.status().to_string();
      EXPECT_EQ(b->points_were_half(), a->points_were_half());
      expect_same_content(*a, *b);
      // the one-arm gripper stores half the cloud bytes; the two-hand episode the same
      const bool one_arm = a->id().starts_with("gripper");
      EXPECT_EQ(side_array_bytes(*b) * (one_arm ? 2 : 1), side_array_bytes(*a)) << a->id();
    }
    // a second rewrite of a v2 dataset changes nothing
    auto again = rewrite_dataset(dir + "/v2", dir + "/again", o);
    ASSERT_TRUE(again.is_ok()) << again.status().to_string();
    EXPECT_EQ(*read_file(dir + "/v2/shard-00000.gshard"), *read_file(dir + "/again/shard-00000.gshard"));
    // and the output must be a new folder
    auto onto = rewrite_dataset(dir + "/v2", dir + "/v2", o);
    EXPECT_EQ(onto.status().code(), StatusCode::kInvalidArgument);
  }
}

TEST(SparseSides, ValidFrameOnAnUnstoredSideIsRefused) {
  const std::string dir = test_support::scratch_dir("sparse_refuse");
  const std::string p = write_one(dir, synthetic_gripper_episode("g", {.num_frames = 5, .num_points = 16}));
  uint64_t valid_offset = 0;
  {
    auto r = ShardReader::open(p);
    ASSERT_TRUE(r.is_ok());
    auto v = r->episode(0);
    ASSERT_TRUE(v.is_ok());
    for (const auto& a : v->arrays())
      if (a.name == "valid") valid_offset = a.offset;
  }
  ASSERT_GT(valid_offset, 0u);
  // frame 3, left side: byte 3·2 + 0 of the valid payload (checksums left stale: the
  // reader is asked not to verify them, so the layout rule is what must refuse it)
  std::string bytes = *read_file(p);
  bytes[size_t(valid_offset) + kBlockHeaderSize + 6] = 1;
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
  auto r = ShardReader::open(p, {.verify_checksums = false});
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  auto v = r->episode(0);
  ASSERT_FALSE(v.is_ok());
  EXPECT_EQ(v.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(v.status().where().frame, 3);
  EXPECT_EQ(v.status().where().side, Side::kLeft);
  EXPECT_EQ(v.status().where().field, "valid");
  // with checksums verified, the flipped byte is caught first
  auto checked = ShardReader::open(p);
  ASSERT_TRUE(checked.is_ok());
  EXPECT_FALSE(checked->episode(0).is_ok());
}

}  // namespace
}  // namespace gala::shard
