// Shard structures: encode/decode round trips, one message per bad header field, float16.
#include "shard/format.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <vector>

#include "core/hash.h"

namespace gala::shard {
namespace {

// Re-seals a 64-byte structure after a deliberate edit, so only the edited field is wrong.
void reseal(std::string* s) {
  const uint64_t h = xxh64(s->data(), 56);
  std::memcpy(s->data() + 56, &h, 8);
}

std::vector<FormatIssue> header_issues(const std::string& bytes) {
  FileHeader h;
  std::vector<FormatIssue> issues;
  decode_file_header(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), &h, &issues);
  return issues;
}

TEST(FormatTest, FileHeaderRoundTrip) {
  FileHeader in;
  in.flags = 1;
  const std::string bytes = encode_file_header(in);
  ASSERT_EQ(bytes.size(), 64u);
  EXPECT_EQ(bytes.substr(0, 8), "GALASHRD");
  EXPECT_TRUE(header_issues(bytes).empty());
}

struct FieldCase {
  size_t offset;
  std::string value;  // bytes written at offset
  std::string field;
  std::string message_part;
};

TEST(FormatTest, EachBadHeaderFieldHasItsOwnMessage) {
  const std::vector<FieldCase> cases = {
      {0, "XALASHRD", "file_header.magic", "not a gala shard"},
      {8, std::string("\x00\x00", 2), "file_header.format_version", "older than the oldest"},
      {10, std::string("\x09\x00", 2), "file_header.min_reader_version", "needs a reader of version 9"},
      {12, std::string("\x20\x00\x00\x00", 4), "file_header.header_size", "header size 32"},
      {16, std::string("\x10\x00\x00\x00", 4), "file_header.alignment", "alignment 16"},
      {20, std::string("\x01\x02\x03\x04", 4), "file_header.endian_tag", "little-endian"},
      {24, std::string("\x04\x00\x00\x00", 4), "file_header.flags", "unknown flag bits"},
      {40, std::string("\x01", 1), "file_header.reserved", "reserved bytes"},
  };
  for (const auto& c : cases) {
    std::string bytes = encode_file_header({});
    bytes.replace(c.offset, c.value.size(), c.value);
    reseal(&bytes);
    const auto issues = header_issues(bytes);
    ASSERT_FALSE(issues.empty()) << c.field;
    bool found = false;
    for (const auto& i : issues) found |= i.field == c.field && i.message.find(c.message_part) != std::string::npos;
    EXPECT_TRUE(found) << c.field << ": " << issues.front().field << " " << issues.front().message;
  }
}

TEST(FormatTest, HeaderChecksumCatchesAnyByte) {
  const std::string good = encode_file_header({});
  for (size_t i = 0; i < 64; ++i) {
    std::string bad = good;
    bad[i] ^= 0x10;
    EXPECT_FALSE(header_issues(bad).empty()) << "byte " << i;
  }
}

TEST(FormatTest, BlockHeaderRoundTripAndNextOffset) {
  BlockHeader in;
  in.kind = BlockKind::kEpisodeHeader;
  in.codec = Codec::kZstd;
  in.stored_size = 100;
  in.raw_size = 300;
  in.payload_xxh64 = 0x1234;
  in.episode = 7;
  const std::string bytes = encode_block_header(in);
  BlockHeader out;
  std::vector<FormatIssue> issues;
  ASSERT_TRUE(decode_block_header(reinterpret_cast<const unsigned char*>(bytes.data()), 64, 128, &out, &issues));
  EXPECT_EQ(out.kind, BlockKind::kEpisodeHeader);
  EXPECT_EQ(out.codec, Codec::kZstd);
  EXPECT_EQ(out.stored_size, 100u);
  EXPECT_EQ(out.raw_size, 300u);
  EXPECT_EQ(out.payload_xxh64, 0x1234u);
  EXPECT_EQ(out.episode, 7u);
  EXPECT_EQ(out.next_offset(128), 128u + 64u + 128u);
}

TEST(FormatTest, UncompressedBlockMustHaveEqualSizes) {
  BlockHeader in;
  in.stored_size = 10;
  in.raw_size = 11;
  const std::string bytes = encode_block_header(in);
  BlockHeader out;
  std::vector<FormatIssue> issues;
  EXPECT_FALSE(decode_block_header(reinterpret_cast<const unsigned char*>(bytes.data()), 64, 64, &out, &issues));
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues[0].field, "block_header.raw_size");
}

TEST(FormatTest, TrailerFileSizeMismatchNamed) {
  Trailer t;
  t.index_offset = 128;
  t.file_size = 1000;
  const std::string bytes = encode_trailer(t);
  Trailer out;
  std::vector<FormatIssue> issues;
  EXPECT_FALSE(decode_trailer(reinterpret_cast<const unsigned char*>(bytes.data()), 64, 512, &out, &issues));
  ASSERT_FALSE(issues.empty());
  EXPECT_EQ(issues[0].field, "trailer.file_size");
  EXPECT_NE(issues[0].message.find("1000"), std::string::npos);
}

TEST(FormatTest, IndexRoundTrip) {
  std::vector<IndexEntry> in(3);
  for (int i = 0; i < 3; ++i) {
    in[size_t(i)].header_offset = 64u * (10 + i);
    in[size_t(i)].first_offset = 64u * (1 + i);
    in[size_t(i)].end_offset = 64u * (20 + i);
    in[size_t(i)].num_frames = uint32_t(5 + i);
    in[size_t(i)].fingerprint = 0xabcdefull + uint64_t(i);
    in[size_t(i)].episode_id = "episode-" + std::string(size_t(i + 1), 'x');
  }
  const std::string bytes = encode_index(in);
  std::vector<IndexEntry> out;
  std::vector<FormatIssue> issues;
  ASSERT_TRUE(decode_index(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), 0, &out, &issues));
  ASSERT_EQ(out.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(out[i].episode_id, in[i].episode_id);
    EXPECT_EQ(out[i].header_offset, in[i].header_offset);
    EXPECT_EQ(out[i].num_frames, in[i].num_frames);
    EXPECT_EQ(out[i].fingerprint, in[i].fingerprint);
  }
}

TEST(FormatTest, HalfFloatRoundTripsEveryHalf) {
  for (uint32_t h = 0; h < 0x10000; ++h) {
    const bool nan = ((h >> 10) & 0x1f) == 0x1f && (h & 0x3ff) != 0;
    const float f = half_to_float(uint16_t(h));
    if (nan) {
      EXPECT_TRUE(std::isnan(f));
      continue;
    }
    ASSERT_EQ(float_to_half(f), h) << "half 0x" << std::hex << h;
  }
}

TEST(FormatTest, HalfFloatKnownValuesAndRounding) {
  EXPECT_EQ(float_to_half(1.0f), 0x3c00);
  EXPECT_EQ(float_to_half(-2.0f), 0xc000);
  EXPECT_EQ(float_to_half(65504.0f), 0x7bff);
  EXPECT_EQ(float_to_half(1e6f), 0x7c00);                   // overflow to +inf
  EXPECT_EQ(half_to_float(0x0001), std::ldexp(1.0f, -24));  // smallest subnormal
  // 1 + 2^-11 is halfway between 1 and the next half: ties to even → 1
  EXPECT_EQ(float_to_half(1.0f + std::ldexp(1.0f, -11)), 0x3c00);
  EXPECT_EQ(float_to_half(1.0f + 3 * std::ldexp(1.0f, -11)), 0x3c02);
  // metre-scale points keep ~0.1 mm resolution below 0.25 m
  EXPECT_NEAR(half_to_float(float_to_half(0.1234f)), 0.1234f, 3e-5f);
}

// The array conversions (F16C where the CPU has it) give the scalar functions' bits:
// every half, and floats around every rounding boundary of every half (the 13 dropped
// mantissa bits at, just below and just above one half-ulp), NaNs and lengths that leave
// a tail of fewer than 8.
TEST(FormatTest, ArrayHalfConversionsMatchTheScalarOnesBitForBit) {
  std::vector<uint16_t> halves(65536 + 5);
  for (size_t i = 0; i < halves.size(); ++i) halves[i] = uint16_t(i);
  std::vector<float> decoded(halves.size());
  halves_to_floats(halves.data(), halves.size(), decoded.data());
  for (size_t i = 0; i < halves.size(); ++i)
    ASSERT_EQ(std::bit_cast<uint32_t>(decoded[i]), std::bit_cast<uint32_t>(half_to_float(halves[i]))) << i;
  std::vector<float> floats;
  for (uint32_t hi = 0; hi < 65536; ++hi)
    for (uint32_t lo : {0x0u, 0x1u, 0xfffu, 0x1000u, 0x1001u, 0x1fffu, 0x2000u, 0x3000u, 0x7fffu, 0x8000u, 0xffffu})
      floats.push_back(std::bit_cast<float>((hi << 16) | lo));
  floats.push_back(1.0f);
  std::vector<uint16_t> encoded(floats.size());
  floats_to_halves(floats.data(), floats.size(), encoded.data());
  for (size_t i = 0; i < floats.size(); ++i)
    ASSERT_EQ(encoded[i], float_to_half(floats[i])) << std::hex << std::bit_cast<uint32_t>(floats[i]);
}

TEST(FormatTest, DtypeNames) {
  DType t;
  ASSERT_TRUE(parse_dtype("f16", &t));
  EXPECT_EQ(t, DType::kF16);
  EXPECT_EQ(dtype_size(t), 2u);
  EXPECT_FALSE(parse_dtype("f128", &t));
}

}  // namespace
}  // namespace gala::shard
