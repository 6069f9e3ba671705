// Pair-set files: round trip (with and without images), version 1 unchanged, and a
// distinct data_loss per damaged field.
#include "temp_dir.h"
#include "pairs/pair_file.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/bytes.h"
#include "core/file.h"
#include "core/hash.h"
#include "pairs/image.h"
#include "test_data.h"

namespace gala::pairs {
namespace {

std::string temp_path(const std::string& name) {
  static const auto dir = gala::test_support::scratch_dir("pairfile");
  return (dir / name).string();
}

TEST(PairFileTest, RoundTripKeepsEverything) {
  const PairSampler s = value_or_throw(PairSampler::create(testing::example_dataset(), {.num_points = 32}));
  const PairSet set = value_or_throw(sample_pair_set(s, 10, 6));
  const std::string path = temp_path("a.gpairs");
  ASSERT_TRUE(write_pair_file(path, set).is_ok());
  const PairSet back = value_or_throw(read_pair_file(path));
  EXPECT_EQ(back.episode_ids, set.episode_ids);
  EXPECT_EQ(back.description, set.description);
  EXPECT_EQ(back.pairs.size, 6);
  EXPECT_EQ(back.pairs.num_points, 32);
  EXPECT_EQ(back.pairs.start, set.pairs.start);
  EXPECT_EQ(back.pairs.goal, set.pairs.goal);
  for (int i = 0; i < 6; ++i) {
    const auto &a = set.pairs.info[size_t(i)], &b = back.pairs.info[size_t(i)];
    EXPECT_EQ(a.spec.episode, b.spec.episode);
    EXPECT_EQ(a.spec.start_frame, b.spec.start_frame);
    EXPECT_EQ(a.spec.goal_frame, b.spec.goal_frame);
    EXPECT_EQ(a.valid[1], b.valid[1]);
    EXPECT_EQ(a.duplicated[0], b.duplicated[0]);
    EXPECT_EQ(a.language_hash, b.language_hash);
    EXPECT_EQ(a.total(Side::kRight).matrix(), b.total(Side::kRight).matrix());
  }
  std::filesystem::remove(path);
}

TEST(PairFileTest, DamageIsReportedWithTheField) {
  const PairSampler s = value_or_throw(PairSampler::create(testing::example_dataset(), {.num_points = 16}));
  const std::string path = temp_path("b.gpairs");
  ASSERT_TRUE(write_pair_file(path, value_or_throw(sample_pair_set(s, 0, 3))).is_ok());
  const std::string good = *read_file(path);
  const auto damaged = [&](size_t at) {
    std::string b = good;
    b[at] ^= 0x10;
    EXPECT_TRUE(write_file_atomic(path, b).is_ok());
    auto r = read_pair_file(path);
    EXPECT_FALSE(r.is_ok());
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
    return r.status().where().field;
  };
  EXPECT_EQ(damaged(0), "header.magic");
  EXPECT_EQ(damaged(20), "header.checksum");
  EXPECT_EQ(damaged(good.size() - 5), "payload_checksum");
  ASSERT_TRUE(write_file_atomic(path, good.substr(0, good.size() - 64)).is_ok());
  EXPECT_EQ(read_pair_file(path).status().where().field, "header.num_pairs");
  std::filesystem::remove(path);
}

// two gripper episodes of 12 frames: "g0" has camera "rgb" (16×12 PNG frames whose
// pixels differ per frame, row, column and channel; frame 5 has no image), "g1" none
const shard::Dataset& camera_dataset() {
  static const shard::Dataset ds = testing::camera_dataset(
      {.name = "pairfile_camera",
       .camera = "rgb",
       .frames = 12,
       .width = 16,
       .height = 12,
       .pixel = [](int f, int x,
                   int y) { return cv::Vec3b(uchar(10 * f + x), uchar(7 * y + 3 * f), uchar(200 - 9 * f)); },
       .missing_frame = 5,
       .second_without_camera = true});
  return ds;
}

// the records start after the header and the padded description
size_t records_at(const std::string& file) {
  const auto* p = reinterpret_cast<const unsigned char*>(file.data());
  return size_t(kPairHeaderSize + (get_le<uint64_t>(p, 32) + 63) / 64 * 64);
}

// recomputes both checksums after an edit
void reseal(std::string* file) {
  put_le<uint64_t>(file, 40, xxh64(file->data() + kPairHeaderSize, file->size() - kPairHeaderSize));
  put_le<uint64_t>(file, 56, xxh64(file->data(), 56));
}

TEST(PairFileImagesTest, RoundTripKeepsEveryImage) {
  SamplerOptions o{.num_points = 16, .reverse_probability = 0.5, .camera = "rgb", .image_size = 8};
  const PairSampler s = value_or_throw(PairSampler::create(camera_dataset(), o));
  // epoch 0 visits every candidate start once: frame 5 of g0 and all of g1 give image_valid 0
  const int count = int(s.num_candidates());
  const PairSet set = value_or_throw(sample_pair_set(s, 0, count));
  ASSERT_EQ(set.pairs.image_size, 8);
  EXPECT_EQ(set.description["sampler"]["camera"], "rgb");
  EXPECT_EQ(set.description["sampler"]["image_size"], 8);
  const std::string path = temp_path("img.gpairs");
  ASSERT_TRUE(write_pair_file(path, set).is_ok());

  const std::string file = *read_file(path);
  const auto* h = reinterpret_cast<const unsigned char*>(file.data());
  EXPECT_EQ(get_le<uint16_t>(h, 8), 2);
  EXPECT_EQ(get_le<uint32_t>(h, 48), 8u);
  EXPECT_EQ(get_le<uint32_t>(h, 52), 0u);
  EXPECT_EQ(get_le<uint32_t>(h, 20), 448u + 48 * 16 + 6 * 8 * 8);
  EXPECT_EQ(file.size(), records_at(file) + size_t(count) * (448 + 48 * 16 + 6 * 8 * 8));

  const PairSet back = value_or_throw(read_pair_file(path));
  EXPECT_EQ(back.description, set.description);
  EXPECT_EQ(back.pairs.image_size, 8);
  EXPECT_EQ(back.pairs.start, set.pairs.start);
  EXPECT_EQ(back.pairs.goal, set.pairs.goal);
  EXPECT_EQ(back.pairs.start_image, set.pairs.start_image);
  EXPECT_EQ(back.pairs.goal_image, set.pairs.goal_image);
  const size_t n = back.pairs.image_bytes();
  ASSERT_EQ(n, 8u * 8 * 3);
  const auto ep = value_or_throw(camera_dataset().episode(0));
  int with = 0, without = 0;
  std::vector<uint8_t> want(n);
  for (int i = 0; i < count; ++i) {
    const PairInfo &a = set.pairs.info[size_t(i)], &b = back.pairs.info[size_t(i)];
    EXPECT_EQ(b.image_valid, a.image_valid) << "pair " << i;
    EXPECT_EQ(b.spec.reversed, a.spec.reversed);
    const uint8_t* img[2] = {back.pairs.start_image_at(i), back.pairs.goal_image_at(i)};
    if (b.image_valid) {
      ++with;
      // the stored bytes are the camera's frames at the emitted start and goal
      const int frames[2] = {b.spec.reversed ? b.spec.goal_frame : b.spec.start_frame,
                             b.spec.reversed ? b.spec.start_frame : b.spec.goal_frame};
      ASSERT_EQ(b.spec.episode, 0);
      for (int k = 0; k < 2; ++k) {
        ASSERT_TRUE(decode_square_rgb(value_or_throw(ep.image("rgb", frames[k])), 8, want.data()).is_ok());
        EXPECT_TRUE(std::equal(want.begin(), want.end(), img[k])) << "pair " << i << " image " << k;
      }
    } else {
      ++without;
      EXPECT_TRUE(b.spec.episode == 1 || b.spec.start_frame == 5 || b.spec.goal_frame == 5) << "pair " << i;
      EXPECT_TRUE(std::all_of(img[0], img[0] + n, [](uint8_t v) { return v == 0; })) << "pair " << i;
      EXPECT_TRUE(std::all_of(img[1], img[1] + n, [](uint8_t v) { return v == 0; })) << "pair " << i;
      // the clouds travel regardless
      EXPECT_EQ(b.valid[1], 1);
    }
  }
  EXPECT_GT(with, 0);
  EXPECT_GE(without, 12);  // every start of g1, and g0's start 5
  std::filesystem::remove(path);
}

TEST(PairFileImagesTest, WithoutImagesTheFileIsVersionOne) {
  // the same dataset without a camera: version 1, the version-1 sizes, no image fields
  const PairSampler s = value_or_throw(PairSampler::create(camera_dataset(), {.num_points = 16}));
  const PairSet set = value_or_throw(sample_pair_set(s, 0, 5));
  EXPECT_FALSE(set.description["sampler"].contains("camera"));
  EXPECT_FALSE(set.description["sampler"].contains("image_size"));
  const std::string path = temp_path("plain.gpairs");
  ASSERT_TRUE(write_pair_file(path, set).is_ok());
  const std::string file = *read_file(path);
  const auto* h = reinterpret_cast<const unsigned char*>(file.data());
  EXPECT_EQ(get_le<uint16_t>(h, 8), 1);
  EXPECT_EQ(get_le<uint64_t>(h, 48), 0u);
  EXPECT_EQ(get_le<uint32_t>(h, 20), 448u + 48 * 16);
  EXPECT_EQ(file.size(), records_at(file) + 5 * (448 + 48 * 16));
  for (int i = 0; i < 5; ++i) EXPECT_EQ(file[records_at(file) + size_t(i) * (448 + 48 * 16) + 17], 0);
  EXPECT_NE(file.find("\"version\":1"), std::string::npos);
  const PairSet back = value_or_throw(read_pair_file(path));
  EXPECT_EQ(back.pairs.image_size, 0);
  EXPECT_TRUE(back.pairs.start_image.empty());
  EXPECT_TRUE(back.pairs.goal_image.empty());
  std::filesystem::remove(path);
}

TEST(PairFileImagesTest, VersionOneBytesAreUnchanged) {
  // a hand-made set written by this build hashes to what the writer before version 2 wrote
  PairSet set;
  set.episode_ids = {"a", "b"};
  set.description["created_by"] = "test";
  set.pairs.resize(2, 3);
  for (size_t k = 0; k < set.pairs.start.size(); ++k) {
    set.pairs.start[k] = 0.25f * float(k);
    set.pairs.goal[k] = -0.5f * float(k);
  }
  set.pairs.info[1] = PairInfo{.spec = {.episode = 1, .start_frame = 4, .goal_frame = 9, .reversed = true},
                               .valid = {1, 1},
                               .duplicated = {0, 1},
                               .language_hash = 0x1234567890abcdefULL};
  set.pairs.info[1].normalization[0].scale = 2.5;
  set.pairs.info[1].augmentation[1].translation = Eigen::Vector3d(1, 2, 3);
  const std::string path = temp_path("golden.gpairs");
  ASSERT_TRUE(write_pair_file(path, set).is_ok());
  const std::string file = *read_file(path);
  EXPECT_EQ(file.size(), 64u + 128 + 2 * (448 + 48 * 3));
  EXPECT_EQ(hex64(xxh64(file)), "be0012b323e83e46");  // the version-1 writer of commit b174d96
  std::filesystem::remove(path);
}

TEST(PairFileImagesTest, FlippedImageByteFailsThePayloadChecksum) {
  SamplerOptions o{.num_points = 16, .camera = "rgb", .image_size = 8};
  const PairSampler s = value_or_throw(PairSampler::create(camera_dataset(), o));
  const std::string path = temp_path("flip.gpairs");
  ASSERT_TRUE(write_pair_file(path, value_or_throw(sample_pair_set(s, 0, 3))).is_ok());
  std::string b = *read_file(path);
  const size_t rec = 448 + 48 * 16 + 6 * 64;
  // pixel 10 of pair 1's goal image, green channel
  b[records_at(b) + rec + 448 + 48 * 16 + 3 * 64 + 10 * 3 + 1] ^= 0x01;
  ASSERT_TRUE(write_file_atomic(path, b).is_ok());
  const auto r = read_pair_file(path);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(r.status().where().field, "payload_checksum");
  std::filesystem::remove(path);
}

TEST(PairFileImagesTest, ImageHeaderFieldsAreCheckedByName) {
  SamplerOptions o{.num_points = 16, .camera = "rgb", .image_size = 8};
  const PairSampler with = value_or_throw(PairSampler::create(camera_dataset(), o));
  const PairSampler without = value_or_throw(PairSampler::create(camera_dataset(), {.num_points = 16}));
  const std::string path = temp_path("fields.gpairs");
  ASSERT_TRUE(write_pair_file(path, value_or_throw(sample_pair_set(with, 0, 2))).is_ok());
  const std::string v2 = *read_file(path);
  ASSERT_TRUE(write_pair_file(path, value_or_throw(sample_pair_set(without, 0, 2))).is_ok());
  const std::string v1 = *read_file(path);
  // edits `good` (then re-seals it so that only the edited field is wrong) and reads it
  const auto edited = [&](const std::string& good, const auto& edit) {
    std::string b = good;
    edit(&b);
    reseal(&b);
    EXPECT_TRUE(write_file_atomic(path, b).is_ok());
    return read_pair_file(path);
  };
  const auto expect = [](const Result<PairSet>& r, const std::string& field, const std::string& words) {
    ASSERT_FALSE(r.is_ok()) << field;
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
    EXPECT_EQ(r.status().where().field, field);
    EXPECT_NE(r.status().message().find(words), std::string::npos) << r.status().message();
  };
  // version 2 with image size 0, and version 1 with an image size
  expect(edited(v2, [](std::string* b) { put_le<uint32_t>(b, 48, 0); }), "header.image_size",
         "version 2 holds images but the image size is 0");
  expect(edited(v1, [](std::string* b) { put_le<uint32_t>(b, 48, 8); }), "header.image_size",
         "version 1 holds no images but the image size is 8");
  expect(edited(v2, [](std::string* b) { put_le<uint16_t>(b, 8, 1); }), "header.image_size", "version 1");
  expect(edited(v1, [](std::string* b) { put_le<uint16_t>(b, 8, 2); }), "header.image_size", "version 2");
  expect(edited(v2, [](std::string* b) { put_le<uint32_t>(b, 48, 1u << 20); }), "header.image_size", "exceeds");
  expect(edited(v2, [](std::string* b) { put_le<uint32_t>(b, 52, 1); }), "header.reserved", "52-55");
  expect(edited(v2, [](std::string* b) { put_le<uint16_t>(b, 8, 3); }), "header.version", "version 3");
  // an image size or a record size that disagrees with the other
  expect(edited(v2, [](std::string* b) { put_le<uint32_t>(b, 48, 9); }), "header.record_size",
         "record size 1600 does not match 16 points per cloud and image size 9");
  expect(edited(v2, [](std::string* b) { put_le<uint32_t>(b, 20, 448 + 48 * 16); }), "header.record_size",
         "image size 8");
  expect(edited(v1, [](std::string* b) { put_le<uint32_t>(b, 20, 448 + 48 * 16 + 6 * 64); }), "header.record_size",
         "image size 0");
  // a record's image_valid is 0 or 1
  expect(edited(v2, [&](std::string* b) { (*b)[records_at(v2) + 17] = 2; }), "record.image_valid", "pair 0");
  std::filesystem::remove(path);
}

TEST(PairFileImagesTest, WriterRefusesABatchWithoutItsImages) {
  PairSet set;
  set.episode_ids = {"a"};
  set.pairs.resize(2, 4, 8);
  set.pairs.goal_image.clear();
  const Status st = write_pair_file(temp_path("bad.gpairs"), set);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("arrays do not match"), std::string::npos) << st.message();
  set.pairs.resize(1, 4);
  set.pairs.image_size = kPairFileMaxImageSize + 1;  // refused before any array is looked at
  EXPECT_NE(write_pair_file(temp_path("bad.gpairs"), set).message().find("exceeds"), std::string::npos);
}

}  // namespace
}  // namespace gala::pairs
