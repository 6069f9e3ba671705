// Old versions stay readable: shards written by format v1 (committed under
// tests/fixtures/shard-v1/, made with gala-make-example --seed 11 --frames 4 --points 64)
// must open and decode to the same content with every later reader.
#include <gtest/gtest.h>

#include "core/file.h"
#include "core/hash.h"
#include "shard/reader.h"

namespace gala::shard {
namespace {

const std::string kDir = std::string(GALA_SOURCE_DIR) + "/tests/fixtures/shard-v1/";

TEST(FixtureTest, V1UncompressedFloat32WithImages) {
  const std::string path = kDir + "raw-f32-images.gshard";
  EXPECT_EQ(hex64(xxh64(*read_file(path))), "11e30d215d5ee9c4") << "the fixture file itself changed";
  auto r = ShardReader::open(path);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->file_header().format_version, 1);
  ASSERT_EQ(r->num_episodes(), 2);
  EXPECT_EQ(r->entry(0).episode_id, "gripper-000");
  EXPECT_EQ(hex64(r->entry(0).fingerprint), "972fa496c7641b07");
  EXPECT_EQ(r->entry(1).episode_id, "hand-000");
  EXPECT_EQ(hex64(r->entry(1).fingerprint), "fbeaf5c80ae06ed1");
  auto g = r->episode(0);
  ASSERT_TRUE(g.is_ok()) << g.status().to_string();
  EXPECT_EQ(g->num_frames(), 4);
  EXPECT_EQ(g->num_points(), 64);
  EXPECT_EQ(g->state(3)[7], 1.0f);  // the gripper has closed by the last frame
  EXPECT_EQ(g->state(0)[7], 0.0f);
  EXPECT_FALSE(g->valid(0, Side::kLeft));
  EXPECT_TRUE(g->valid(0, Side::kRight));
  auto img = g->image("synthetic_cam", 2);
  ASSERT_TRUE(img.is_ok());
  EXPECT_EQ(img->substr(0, 2), "\xff\xd8");
  EXPECT_EQ(g->timestamps_s()[3], 3.0 / 15.0);
}

TEST(FixtureTest, V1ZstdFloat16MatchesTheFloat32Fixture) {
  auto half = ShardReader::open(kDir + "zstd-f16.gshard");
  auto full = ShardReader::open(kDir + "raw-f32-images.gshard");
  ASSERT_TRUE(half.is_ok()) << half.status().to_string();
  ASSERT_TRUE(full.is_ok());
  EXPECT_EQ(half->file_header().flags & 1u, 1u);
  EXPECT_EQ(hex64(half->entry(0).fingerprint), "8213a60ffeb61bf6");
  EXPECT_EQ(hex64(half->entry(1).fingerprint), "131b785378cd21f6");
  for (int i = 0; i < 2; ++i) {
    auto h = half->episode(i);
    auto f = full->episode(i);
    ASSERT_TRUE(h.is_ok()) << h.status().to_string();
    ASSERT_TRUE(f.is_ok());
    EXPECT_TRUE(h->points_were_half());
    for (int frame = 0; frame < 4; ++frame) {
      for (const Side side : kSides) {
        ASSERT_EQ(h->valid(frame, side), f->valid(frame, side));
        const auto a = h->points(frame, side), b = f->points(frame, side);
        for (size_t k = 0; k < a.size(); ++k) ASSERT_EQ(a[k], half_to_float(float_to_half(b[k])));
      }
      const auto sa = h->state(frame), sb = f->state(frame);
      for (size_t k = 0; k < sa.size(); ++k) ASSERT_EQ(sa[k], sb[k]);
    }
  }
}

}  // namespace
}  // namespace gala::shard
