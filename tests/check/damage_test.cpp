// Randomised damage: single flipped bytes anywhere in a shard and truncations at random
// offsets are all reported, naming the damaged shard (and a damaged payload its episode
// and array); undamaged shards stay clean.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "check/check.h"
#include "core/file.h"
#include "core/rng.h"
#include "shard/format.h"
#include "shard/reader.h"
#include "shard/synthetic.h"
#include "shard/writer.h"

namespace gala::check {
namespace {

namespace fs = std::filesystem;

class DamageTest : public ::testing::TestWithParam<shard::Codec> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("gala_damage_" + std::to_string(::getpid()) + "_" + std::to_string(int(GetParam())));
    fs::remove_all(dir_);
    // three small shards (64-point clouds keep each trial fast) with images in one
    shard::DatasetWriteOptions o;
    o.shard.codec = GetParam();
    o.shard.max_shard_bytes = 1;  // every episode gets a shard of its own
    auto w = shard::DatasetWriter::create(dir_.string(), o);
    ASSERT_TRUE(w.is_ok());
    for (int i = 0; i < 3; ++i) {
      shard::SyntheticOptions s{.seed = uint64_t(i + 1), .num_frames = 12, .num_points = 64, .with_images = i == 1};
      ASSERT_TRUE(w->add(i == 2 ? shard::synthetic_hand_episode("e" + std::to_string(i), s)
                                : shard::synthetic_gripper_episode("e" + std::to_string(i), s))
                      .is_ok());
    }
    auto m = w->finish();
    ASSERT_TRUE(m.is_ok());
    ASSERT_EQ(m->shards.size(), 3u) << "one episode per shard expected";
    for (const auto& s : m->shards) {
      paths_.push_back((dir_ / s.path).string());
      originals_.push_back(*read_file(paths_.back()));
    }
    options_.expected_points = 64;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // checks the dataset; expects findings that name `damaged` and none naming the others
  void expect_reported(size_t damaged, const std::string& what) {
    const CheckReport r = check_path(dir_.string(), options_);
    bool named = false;
    for (const auto& f : r.findings) {
      if (f.severity != Severity::kError) continue;
      if (f.where.path == paths_[damaged]) named = true;
      for (size_t k = 0; k < paths_.size(); ++k) {
        if (k != damaged) {
          ASSERT_NE(f.where.path, paths_[k]) << what << ": undamaged shard reported: " << f.to_string();
        }
      }
    }
    ASSERT_TRUE(named) << what << " not reported:\n" << r.to_text();
  }

  // plain rewrite (no fsync): these files are scratch
  static void put(const std::string& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
  }

  fs::path dir_;
  std::vector<std::string> paths_;
  std::vector<std::string> originals_;
  CheckOptions options_;
};

TEST_P(DamageTest, EveryFlippedByteIsReported) {
  ASSERT_TRUE(check_path(dir_.string(), options_).findings.empty());
  Rng rng(2024, "damage", -1, -1, Purpose::kUser);
  const int trials = 150;
  for (int t = 0; t < trials; ++t) {
    const size_t s = size_t(rng.below(paths_.size()));
    std::string bytes = originals_[s];
    const size_t at = size_t(rng.below(bytes.size()));
    bytes[at] = char(uint8_t(bytes[at]) ^ uint8_t(1 + rng.below(255)));
    put(paths_[s], bytes);
    expect_reported(s, "flip of byte " + std::to_string(at) + " of " + paths_[s]);
    put(paths_[s], originals_[s]);
  }
  EXPECT_TRUE(check_path(dir_.string(), options_).findings.empty());
}

// a damaged payload names its episode and, through the episode header, its array
TEST_P(DamageTest, DamagedPayloadNamesEpisodeAndArray) {
  shard::IndexEntry entry;
  nlohmann::json header;
  {  // unmapped before the file is rewritten
    auto reader = shard::ShardReader::open(paths_[1]);
    ASSERT_TRUE(reader.is_ok()) << reader.status().to_string();
    entry = reader->entry(0);
    shard::BlockHeader bh;
    std::vector<unsigned char> storage;
    auto header_payload = reader->read_block(entry.header_offset, &bh, &storage);
    ASSERT_TRUE(header_payload.is_ok());
    header = nlohmann::json::parse(header_payload->begin(), header_payload->end());
  }
  for (const std::string array : {"points/right", "valid", "images/synthetic_cam"}) {
    uint64_t offset = 0;
    for (const auto& a : header.at("arrays"))
      if (a.at("name") == array) offset = a.at("offset");
    ASSERT_GT(offset, 0u) << array << " not in " << header.at("arrays").dump();
    std::string bytes = originals_[1];
    bytes[offset + shard::kBlockHeaderSize + 1] ^= 0x20;
    put(paths_[1], bytes);
    const CheckReport r = check_path(dir_.string(), options_);
    bool named = false;
    for (const auto& f : r.findings)
      named |= f.check == "checksum" && f.offset == offset && f.where.episode == "e1" && f.where.field == "arrays/" + array;
    EXPECT_TRUE(named) << array << ":\n" << r.to_text();
  }
  std::string bytes = originals_[1];
  bytes[entry.header_offset + shard::kBlockHeaderSize + 3] ^= 0x01;
  put(paths_[1], bytes);
  const CheckReport r = check_path(dir_.string(), options_);
  bool named = false;
  for (const auto& f : r.findings)
    named |= f.check == "checksum" && f.where.episode == "e1" && f.where.field == "episode_header";
  EXPECT_TRUE(named) << r.to_text();
  put(paths_[1], originals_[1]);
}

TEST_P(DamageTest, EveryTruncationIsReported) {
  Rng rng(7, "truncate", -1, -1, Purpose::kUser);
  const int trials = 60;
  for (int t = 0; t < trials; ++t) {
    const size_t s = size_t(rng.below(paths_.size()));
    // every third cut on a 64-byte boundary, where only the missing trailer tells
    size_t cut = size_t(rng.below(originals_[s].size()));
    if (t % 3 == 0) cut -= cut % 64;
    put(paths_[s], originals_[s].substr(0, cut));
    expect_reported(s, "truncation at " + std::to_string(cut) + " of " + paths_[s]);
    put(paths_[s], originals_[s]);
  }
}

INSTANTIATE_TEST_SUITE_P(Codecs, DamageTest, ::testing::Values(shard::Codec::kNone, shard::Codec::kZstd),
                         [](const auto& info) { return info.param == shard::Codec::kNone ? "raw" : "zstd"; });

}  // namespace
}  // namespace gala::check
