// Feature sidecars (.glf): round trip and lookup by key, the writer's rules, and damage
// (every truncation, every flipped byte, bad magic) reported as data_loss naming the
// file and the field.
#include "pairs/features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>

#include "core/bytes.h"
#include "core/file.h"
#include "core/hash.h"
#include "temp_dir.h"

namespace gala::pairs {
namespace {

// two episodes, four transitions of free spans, 3 values each (row r = (r, -r, r / 4))
FeatureTable small_table() {
  FeatureTable t;
  t.episodes = {"xhand-000", "hand-001"};
  t.keys = {{0, 0, 5}, {0, 3, 20}, {1, 2, 3}, {1, 2, 9}};
  t.dim = 3;
  for (int r = 0; r < 4; ++r)
    for (const float v : {float(r), -float(r), float(r) / 4}) t.values.push_back(v);
  t.description = {{"method", "native"}, {"free", {1, 2}}};
  return t;
}

TEST(FeaturesTest, RoundTripAndLookup) {
  const std::string path = (test_support::scratch_dir("features_rt") / "f.glf").string();
  const FeatureTable t = small_table();
  ASSERT_TRUE(write_features(path, t).is_ok());
  const std::string bytes = *read_file(path);
  // 64 header + 128 description (padded) + 3 × 64 keys + 48 values
  EXPECT_EQ(bytes.substr(0, 8), "GALAFEAT");
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const uint64_t json_size = get_le<uint64_t>(p, 32);
  const uint64_t keys_at = 64 + (json_size + 63) / 64 * 64;
  EXPECT_EQ(keys_at % 64, 0u);
  EXPECT_EQ(bytes.size(), keys_at + 3 * 64 + 4 * 3 * 4);
  EXPECT_EQ(get_le<int32_t>(p, keys_at + 64 + 4), 3);         // start of row 1
  EXPECT_EQ(get_le<int32_t>(p, keys_at + 128 + 4), 20);       // goal of row 1
  EXPECT_EQ(get_le<float>(p, keys_at + 192 + 4 * 4), -1.0f);  // row 1, value 1

  const FeatureTable r = value_or_throw(read_features(path));
  EXPECT_EQ(r.episodes, t.episodes);
  ASSERT_EQ(r.keys.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r.keys[i].episode, t.keys[i].episode);
    EXPECT_EQ(r.keys[i].start, t.keys[i].start);
    EXPECT_EQ(r.keys[i].goal, t.keys[i].goal);
  }
  EXPECT_EQ(r.dim, 3);
  EXPECT_EQ(r.values, t.values);
  EXPECT_EQ(r.description, t.description);

  const FeatureIndex index(r);
  EXPECT_EQ(index.find("hand-001", 2, 9), 3);
  EXPECT_EQ(index.find("hand-001", 2, 3), 2);
  EXPECT_EQ(index.find("xhand-000", 3, 20), 1);
  EXPECT_EQ(index.find("xhand-000", 3, 8), -1);   // same start, another goal
  EXPECT_EQ(index.find("hand-001", 0, 5), -1);    // another episode's key
  EXPECT_EQ(index.find("nope", 0, 5), -1);
  EXPECT_EQ(index.episode("hand-001"), 1);
  EXPECT_EQ(index.row(3)[0], 3.0f);
  EXPECT_EQ(index.row(3)[2], 0.75f);

  // an empty table (no rows) round-trips too
  FeatureTable empty;
  empty.dim = 7;
  ASSERT_TRUE(write_features(path, empty).is_ok());
  const FeatureTable e = value_or_throw(read_features(path));
  EXPECT_EQ(e.dim, 7);
  EXPECT_TRUE(e.keys.empty());
}

TEST(FeaturesTest, WriterRefusesBadTables) {
  const std::string path = (test_support::scratch_dir("features_bad") / "f.glf").string();
  const auto error_of = [&](const std::function<void(FeatureTable&)>& edit) {
    FeatureTable t = small_table();
    edit(t);
    const Status s = write_features(path, t);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.to_string();
    EXPECT_EQ(s.where().path, path);
    return s;
  };
  EXPECT_EQ(error_of([](FeatureTable& t) { t.dim = 0; }).where().field, "dim");
  EXPECT_EQ(error_of([](FeatureTable& t) { t.values.pop_back(); }).message(), "11 values for 4 rows of 3");
  EXPECT_EQ(error_of([](FeatureTable& t) { t.episodes[1] = "xhand-000"; }).message(),
            "episode id 'xhand-000' is listed twice");
  EXPECT_EQ(error_of([](FeatureTable& t) { t.keys[2].episode = 2; }).message(),
            "row 2 names episode ordinal 2, the file lists 2 episodes");
  EXPECT_EQ(error_of([](FeatureTable& t) { t.keys[0].start = -1; }).where().field, "keys.start");
  EXPECT_EQ(error_of([](FeatureTable& t) { t.keys[1].goal = 3; }).message(),
            "row 1 (episode 'xhand-000') has goal frame 3, not after its start 3");
  EXPECT_EQ(error_of([](FeatureTable& t) { t.keys[3] = t.keys[2]; }).message(),
            "row 3 repeats the key (episode 'hand-001', start 2, goal 3) of row 2");
  EXPECT_EQ(error_of([](FeatureTable& t) { t.values[4] = std::numeric_limits<float>::quiet_NaN(); }).message(),
            "row 1 (episode 'xhand-000', start 3, goal 20) has a non-finite value at 1");
}

TEST(FeaturesTest, EveryTruncationAndFlippedByteIsReported) {
  const std::string path = (test_support::scratch_dir("features_damage") / "f.glf").string();
  ASSERT_TRUE(write_features(path, small_table()).is_ok());
  const std::string good = *read_file(path);
  // plain rewrite (no fsync): the file is scratch and rewritten a thousand times
  const auto put = [&](const std::string& bytes) {
    std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
  };
  const auto field_of = [&](const std::string& bytes) {
    put(bytes);
    const auto r = read_features(path);
    if (r.is_ok()) return std::string("<read fine>");
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << r.status().to_string();
    EXPECT_EQ(r.status().where().path, path);
    return r.status().where().field;
  };
  // truncation anywhere: the header field that names the problem
  for (size_t n = 0; n < good.size(); ++n) {
    const std::string f = field_of(good.substr(0, n));
    EXPECT_EQ(f, n < 64 ? "header" : "header.rows") << "truncated to " << n << " bytes";
  }
  put(good.substr(0, 10));
  EXPECT_NE(read_features(path).status().message().find("file is 10 bytes, shorter than the 64-byte header"),
            std::string::npos);
  // a flipped bit in any byte: magic, header checksum, or payload checksum
  for (size_t i = 0; i < good.size(); ++i) {
    std::string bad = good;
    bad[i] ^= 0x10;
    const std::string f = field_of(bad);
    EXPECT_EQ(f, i < 8 ? "header.magic" : i < 64 ? "header.checksum" : "payload_checksum") << "byte " << i;
  }
  std::string magic = good;
  magic.replace(0, 8, "GALALATC");  // a latent-code file's magic
  put(magic);
  EXPECT_EQ(read_features(path).status().message(), "not a gala feature file (bad magic)");
  // a well-formed header over an unsupported version names the version
  std::string v2 = good;
  put_le<uint16_t>(&v2, 8, 2);
  put_le<uint64_t>(&v2, 56, xxh64(v2.data(), 56));
  put(v2);
  EXPECT_EQ(read_features(path).status().message(), "unsupported feature file version 2 (this build reads 1)");
  // a header that claims absurd sizes is refused before anything is allocated
  std::string huge = good;
  put_le<uint64_t>(&huge, 24, uint64_t(1) << 60);
  put_le<uint64_t>(&huge, 56, xxh64(huge.data(), 56));
  EXPECT_EQ(field_of(huge), "header.rows");
  // a checksummed file with a bad key still fails the key rules
  std::string key = good;
  const auto* p = reinterpret_cast<const unsigned char*>(good.data());
  const uint64_t keys_at = 64 + (get_le<uint64_t>(p, 32) + 63) / 64 * 64;
  put_le<int32_t>(&key, keys_at + 128, 0);  // row 0's goal 5 → 0, before its start
  put_le<uint64_t>(&key, 40, xxh64(key.data() + 64, key.size() - 64));
  put_le<uint64_t>(&key, 56, xxh64(key.data(), 56));
  EXPECT_EQ(field_of(key), "keys.goal");
}

}  // namespace
}  // namespace gala::pairs
