// The conversion job's rules in the library: the config hash (pinned: changing it would
// refuse every batch folder written before), the seed rules, content hashes and the
// intrinsics file with its errors.
#include "temp_dir.h"
#include "io/conversion_setup.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/file.h"
#include "core/hash.h"

namespace gala::io {
namespace {

namespace fs = std::filesystem;

TEST(ConversionSetup, ConfigHashIsTheXxh64OfTheCanonicalJson) {
  const ConversionConfig c{.format = "droid",
                           .seed = 7,
                           .codec = "zstd",
                           .points_dtype = "f16",
                           .group_size = 16,
                           .converter = {{"fps", 15}, {"images", false}}};
  const std::string canonical =
      R"({"codec":"zstd","converter":{"fps":15,"images":false},"format":"droid","group_size":16,"points_dtype":"f16","seed":7})";
  EXPECT_EQ(conversion_config_hash(c), hex64(xxh64(canonical)));
  ConversionConfig other = c;
  other.points_dtype = "f32";
  EXPECT_NE(conversion_config_hash(other), conversion_config_hash(c));
}

TEST(ConversionSetup, SeedRules) {
  EXPECT_EQ(spec_seed_under(42, 0), 42u);  // no global seed: the spec's own samples
  EXPECT_EQ(spec_seed_under(42, 5), 42u * 1000003u + 5u);
  EXPECT_EQ(input_seed(3, 11), 3u * 1000003u + 11u);
  EXPECT_NE(input_seed(3, 11), input_seed(3, 12));
}

TEST(ConversionSetup, IntrinsicsFileAndContentHash) {
  const fs::path d = gala::test_support::scratch_dir("conv_setup");
  const std::string good = (d / "k.json").string(), bad = (d / "bad.json").string(), text = (d / "t.json").string();
  std::ofstream(good) << R"({"13062452": [600, 610, 320, 240], "*": [500, 500, 160, 120]})";
  std::ofstream(bad) << R"({"wrist": [600, 610, 320]})";
  std::ofstream(text) << "not json";
  const auto k = value_or_throw(load_camera_intrinsics(good));
  ASSERT_EQ(k.size(), 2u);
  EXPECT_DOUBLE_EQ(k.at("13062452").fy, 610);
  EXPECT_DOUBLE_EQ(k.at("*").cx, 160);
  EXPECT_TRUE(value_or_throw(load_camera_intrinsics("")).empty());
  const auto b = load_camera_intrinsics(bad);
  ASSERT_FALSE(b.is_ok());
  EXPECT_EQ(b.status().to_string(), "intrinsics of 'wrist': expected [fx, fy, cx, cy], " + bad + ", field wrist");
  const auto t = load_camera_intrinsics(text);
  ASSERT_FALSE(t.is_ok());
  EXPECT_NE(t.status().message().find("intrinsics file is not valid JSON"), std::string::npos);
  EXPECT_EQ(value_or_throw(file_content_hash(good)), hex64(xxh64(value_or_throw(read_file(good)))));
  EXPECT_FALSE(file_content_hash((d / "missing").string()).is_ok());
  fs::remove_all(d);
}

}  // namespace
}  // namespace gala::io
