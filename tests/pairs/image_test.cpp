// Camera frames for the visual branch: centre-square decoding and the images the sampler
// attaches to pairs (frames, reversal, missing frames), on lossless PNG frames so that
// pixel values are exact.
#include "pairs/image.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pairs/sampler.h"
#include "shard/reader.h"
#include "shard/synthetic.h"
#include "test_data.h"

namespace gala::pairs {
namespace {

using testing::png;

// three vertical bands (wide image) or horizontal bands (tall image): red | green | blue
cv::Mat bands(int width, int height) {
  cv::Mat m(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const int u = width >= height ? x : y, n = std::max(width, height), side = std::min(width, height);
      const int lo = (n - side) / 2;
      const cv::Vec3b red(0, 0, 255), green(0, 255, 0), blue(255, 0, 0);
      m.at<cv::Vec3b>(y, x) = u < lo ? red : u < lo + side ? green : blue;
    }
  }
  return m;
}

TEST(DecodeSquareTest, KeepsTheCentredSquareAsRgb) {
  for (const auto& [w, h] : {std::pair{40, 20}, std::pair{20, 40}, std::pair{21, 20}}) {
    for (int size : {20, 10, 5}) {
      std::vector<uint8_t> out(size_t(size) * size * 3, 7);
      ASSERT_TRUE(decode_square_rgb(png(bands(w, h)), size, out.data()).is_ok()) << w << "x" << h;
      for (size_t i = 0; i < out.size(); i += 3) {
        // all green, in RGB order: neither band at the sides leaks in
        ASSERT_EQ(out[i], 0) << w << "x" << h << " size " << size << " pixel " << i / 3;
        ASSERT_EQ(out[i + 1], 255);
        ASSERT_EQ(out[i + 2], 0);
      }
    }
  }
}

TEST(DecodeSquareTest, AveragesWhenShrinking) {
  // a 2×2 checker of 0 and 200 shrinks to one pixel of 100
  cv::Mat m(2, 2, CV_8UC3, cv::Scalar(0, 0, 0));
  m.at<cv::Vec3b>(0, 0) = m.at<cv::Vec3b>(1, 1) = cv::Vec3b(200, 200, 200);
  uint8_t out[3];
  ASSERT_TRUE(decode_square_rgb(png(m), 1, out).is_ok());
  EXPECT_EQ(out[0], 100);
  EXPECT_EQ(out[2], 100);
}

std::string jpeg(const cv::Mat& bgr) {
  std::vector<uchar> buf;
  EXPECT_TRUE(cv::imencode(".jpg", bgr, buf, {cv::IMWRITE_JPEG_QUALITY, 95}));
  return std::string(buf.begin(), buf.end());
}

// a smooth 640 × 360 test picture (as a converter stores a camera frame)
cv::Mat smooth_picture() {
  cv::Mat m(360, 640, CV_8UC3);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(uchar(128 + 100 * std::sin(x * 0.02)), uchar(y * 255 / 359),
                                        uchar(128 + 100 * std::cos((x + y) * 0.015)));
  return m;
}

TEST(DecodeSquareTest, ReadsTheJpegFrameSize) {
  int w = 0, h = 0;
  ASSERT_TRUE(jpeg_size(jpeg(smooth_picture()), &w, &h));
  EXPECT_EQ(w, 640);
  EXPECT_EQ(h, 360);
  EXPECT_FALSE(jpeg_size(png(smooth_picture()), &w, &h));
  EXPECT_FALSE(jpeg_size("\xff\xd8\xff", &w, &h));
}

TEST(DecodeSquareTest, ReducedJpegDecodeMatchesTheFullDecode) {
  // 360-pixel square side → 32: decoded at 1/8 scale (45 px), then area-resized; the
  // reference decodes everything and area-resizes the 360-px square
  const std::string bytes = jpeg(smooth_picture());
  const cv::Mat full =
      cv::imdecode(cv::Mat(1, int(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data())), cv::IMREAD_COLOR);
  cv::Mat ref;
  cv::resize(full(cv::Rect(140, 0, 360, 360)), ref, cv::Size(32, 32), 0, 0, cv::INTER_AREA);
  std::vector<uint8_t> out(32 * 32 * 3);
  ASSERT_TRUE(decode_square_rgb(bytes, 32, out.data()).is_ok());
  double sum = 0;
  int worst = 0;
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 32; ++x) {
      for (int c = 0; c < 3; ++c) {
        const int d = std::abs(int(out[size_t(y * 32 + x) * 3 + size_t(c)]) - int(ref.at<cv::Vec3b>(y, x)[2 - c]));
        sum += d;
        worst = std::max(worst, d);
      }
    }
  }
  // the reduced crop starts on a multiple of 8 source pixels (here 4 px, 0.36 output px,
  // from the exact centre): small differences on the gradients, never a different picture
  EXPECT_LT(sum / (32 * 32 * 3), 4.0);  // mean absolute difference, 8-bit levels
  EXPECT_LE(worst, 24);
}

TEST(DecodeSquareTest, UndecodableBytesAreDataLoss) {
  uint8_t out[12];
  EXPECT_EQ(decode_square_rgb("\xff\xd8 not a jpeg \xff\xd9", 2, out).code(), StatusCode::kDataLoss);
  EXPECT_EQ(decode_square_rgb("", 2, out).code(), StatusCode::kDataLoss);
  EXPECT_EQ(decode_square_rgb("x", 0, out).code(), StatusCode::kInvalidArgument);
}

// one gripper episode of 12 frames whose frame f is uniformly grey 10·f, frame 5 missing
const shard::Dataset& camera_dataset() {
  static const shard::Dataset ds = testing::camera_dataset(
      {.name = "image_camera",
       .camera = "grey",
       .frames = 12,
       .width = 16,
       .height = 12,
       .pixel = [](int f, int, int) { return cv::Vec3b(uchar(10 * f), uchar(10 * f), uchar(10 * f)); },
       .missing_frame = 5});
  return ds;
}

bool uniform(const uint8_t* px, size_t n, int value) {
  for (size_t i = 0; i < n; ++i)
    if (px[i] != value) return false;
  return true;
}

TEST(SamplerImagesTest, PairsCarryTheFramesOfTheirEnds) {
  SamplerOptions o;
  o.camera = "grey";
  o.image_size = 8;
  o.augment = false;
  const auto s = value_or_throw(PairSampler::create(camera_dataset(), o));
  EXPECT_EQ(s.image_size(), 8);
  PairBatch b;
  s.prepare_batch(3, &b);
  ASSERT_EQ(b.start_image.size(), 3u * 8 * 8 * 3);
  ASSERT_TRUE(s.fill_spec({.episode = 0, .start_frame = 2, .goal_frame = 6}, false, 0, 0, &b, 0).is_ok());
  ASSERT_TRUE(
      s.fill_spec({.episode = 0, .start_frame = 2, .goal_frame = 6, .reversed = true}, false, 0, 0, &b, 1).is_ok());
  ASSERT_TRUE(s.fill_spec({.episode = 0, .start_frame = 3, .goal_frame = 5}, false, 0, 0, &b, 2).is_ok());
  const size_t n = b.image_bytes();
  EXPECT_EQ(b.info[0].image_valid, 1);
  EXPECT_TRUE(uniform(b.start_image_at(0), n, 20));
  EXPECT_TRUE(uniform(b.goal_image_at(0), n, 60));
  // reversal swaps the images with the clouds
  EXPECT_EQ(b.info[1].image_valid, 1);
  EXPECT_TRUE(uniform(b.start_image_at(1), n, 60));
  EXPECT_TRUE(uniform(b.goal_image_at(1), n, 20));
  // frame 5 has no image: the pair keeps its clouds, its images are zero and marked
  EXPECT_EQ(b.info[2].image_valid, 0);
  EXPECT_EQ(b.info[2].valid[1], 1);
  EXPECT_TRUE(uniform(b.start_image_at(2), n, 0));
  EXPECT_TRUE(uniform(b.goal_image_at(2), n, 0));
  // batches from the stream carry images too
  PairBatch stream;
  ASSERT_TRUE(s.make_batch(0, 4, &stream).is_ok());
  EXPECT_EQ(stream.image_size, 8);
  for (int i = 0; i < 4; ++i) {
    const auto& sp = stream.info[size_t(i)].spec;
    if (stream.info[size_t(i)].image_valid) {
      EXPECT_TRUE(uniform(stream.start_image_at(i), n, 10 * (sp.reversed ? sp.goal_frame : sp.start_frame)));
    }
  }
}

TEST(SamplerImagesTest, UnknownCameraIsRefusedNamingTheOption) {
  SamplerOptions o;
  o.camera = "exterior";
  const auto r = PairSampler::create(camera_dataset(), o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "camera");
  EXPECT_NE(r.status().message().find("exterior"), std::string::npos);
  // without a camera no image is decoded or allocated
  const auto plain = value_or_throw(PairSampler::create(camera_dataset(), {}));
  PairBatch b;
  plain.prepare_batch(2, &b);
  EXPECT_EQ(b.image_size, 0);
  EXPECT_TRUE(b.start_image.empty());
}

}  // namespace
}  // namespace gala::pairs
