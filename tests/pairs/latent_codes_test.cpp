// Latent-code sidecars: round trip, and a data_loss naming the field for damage.
#include "temp_dir.h"
#include "pairs/latent_codes.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "core/file.h"

namespace gala::pairs {
namespace {

TEST(LatentCodesTest, RoundTripAndDamage) {
  LatentCodes c;
  c.codes_per_frame = 3;
  c.codebook_size = 16;
  c.horizon = 4;
  const size_t a = c.add_episode("ep-a", 5);
  const size_t b = c.add_episode("ep-b", 2);
  c.at(a, 0)[2] = 7;
  c.at(b, 1)[0] = 15;
  c.description["checkpoint"] = "final.pt";
  const std::string path = (gala::test_support::scratch_dir("codes") / "codes.glc").string();
  ASSERT_TRUE(write_latent_codes(path, c).is_ok());
  const LatentCodes r = value_or_throw(read_latent_codes(path));
  EXPECT_EQ(r.episode_ids, c.episode_ids);
  EXPECT_EQ(r.episode_row, (std::vector<int64_t>{0, 5}));
  EXPECT_EQ(r.codes, c.codes);
  EXPECT_EQ(r.at(1, 1)[0], 15);
  EXPECT_EQ(r.at(0, 1)[0], kNoCode);
  EXPECT_EQ(r.description, c.description);

  const std::string good = *read_file(path);
  std::string bad = good;
  bad[good.size() - 1] ^= 1;
  ASSERT_TRUE(write_file_atomic(path, bad).is_ok());
  EXPECT_EQ(read_latent_codes(path).status().where().field, "payload_checksum");
  bad = good;
  bad[17] ^= 1;
  ASSERT_TRUE(write_file_atomic(path, bad).is_ok());
  EXPECT_EQ(read_latent_codes(path).status().where().field, "header.checksum");
  ASSERT_TRUE(write_file_atomic(path, good.substr(0, good.size() - 4)).is_ok());
  EXPECT_EQ(read_latent_codes(path).status().where().field, "header.rows");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace gala::pairs
