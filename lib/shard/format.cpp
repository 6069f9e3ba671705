// Encoding and field-by-field decoding of the shard structures; binary16 conversion.
#include "core/bytes.h"
#include "shard/format.h"

#include <bit>
#include <cstring>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <cpuid.h>
#include <immintrin.h>
#define GALA_HAVE_F16C_PATH 1
#endif

#include <fmt/format.h>

#include "core/hash.h"

namespace gala::shard {

namespace {

void seal(std::string* s) {  // xxh64 of bytes [0, 56) into [56, 64)
  put_le<uint64_t>(s, 56, xxh64(s->data(), 56));
}
bool sealed(const unsigned char* p) { return get_le<uint64_t>(p, 56) == xxh64(p, 56); }

void add(std::vector<FormatIssue>* issues, uint64_t offset, std::string field, std::string message) {
  issues->push_back({offset, std::move(field), std::move(message)});
}

bool zero_bytes(const unsigned char* p, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (p[i] != 0) return false;
  return true;
}

}  // namespace

std::string encode_file_header(const FileHeader& h) {
  std::string s(kFileHeaderSize, '\0');
  std::memcpy(s.data(), kFileMagic, 8);
  put_le<uint16_t>(&s, 8, h.format_version);
  put_le<uint16_t>(&s, 10, h.min_reader_version);
  put_le<uint32_t>(&s, 12, kFileHeaderSize);
  put_le<uint32_t>(&s, 16, kAlignment);
  put_le<uint32_t>(&s, 20, kEndianTag);
  put_le<uint32_t>(&s, 24, h.flags);
  seal(&s);
  return s;
}

std::string encode_block_header(const BlockHeader& h) {
  std::string s(kBlockHeaderSize, '\0');
  std::memcpy(s.data(), kBlockMagic, 4);
  put_le<uint16_t>(&s, 4, uint16_t(h.kind));
  put_le<uint8_t>(&s, 6, uint8_t(h.codec));
  put_le<uint64_t>(&s, 8, h.stored_size);
  put_le<uint64_t>(&s, 16, h.raw_size);
  put_le<uint64_t>(&s, 24, h.payload_xxh64);
  put_le<uint32_t>(&s, 32, h.episode);
  seal(&s);
  return s;
}

std::string encode_trailer(const Trailer& t) {
  std::string s(kTrailerSize, '\0');
  std::memcpy(s.data(), kTrailerMagic, 8);
  put_le<uint64_t>(&s, 8, t.index_offset);
  put_le<uint64_t>(&s, 16, t.file_size);
  put_le<uint32_t>(&s, 24, t.episode_count);
  put_le<uint64_t>(&s, 32, t.total_frames);
  seal(&s);
  return s;
}

std::string encode_index(const std::vector<IndexEntry>& entries) {
  std::string ids;
  for (const auto& e : entries) ids += e.episode_id;
  std::string s(kIndexHeaderSize + entries.size() * kIndexEntrySize, '\0');
  put_le<uint32_t>(&s, 0, uint32_t(entries.size()));
  put_le<uint32_t>(&s, 4, kIndexEntrySize);
  put_le<uint64_t>(&s, 8, uint64_t(ids.size()));
  uint32_t id_offset = 0;
  for (size_t i = 0; i < entries.size(); ++i) {
    const auto& e = entries[i];
    const size_t at = kIndexHeaderSize + i * kIndexEntrySize;
    put_le<uint64_t>(&s, at + 0, e.header_offset);
    put_le<uint64_t>(&s, at + 8, e.first_offset);
    put_le<uint64_t>(&s, at + 16, e.end_offset);
    put_le<uint32_t>(&s, at + 24, e.num_frames);
    put_le<uint32_t>(&s, at + 28, id_offset);
    put_le<uint32_t>(&s, at + 32, uint32_t(e.episode_id.size()));
    put_le<uint64_t>(&s, at + 40, e.fingerprint);
    id_offset += uint32_t(e.episode_id.size());
  }
  return s + ids;
}

bool decode_file_header(const unsigned char* p, size_t n, FileHeader* out, std::vector<FormatIssue>* issues) {
  const size_t before = issues->size();
  if (n < kFileHeaderSize) {
    add(issues, 0, "file_header", fmt::format("file is {} bytes, shorter than the 64-byte file header", n));
    return false;
  }
  if (std::memcmp(p, kFileMagic, 8) != 0)
    add(issues, 0, "file_header.magic", "bad magic: not a gala shard (expected \"GALASHRD\")");
  if (!sealed(p)) add(issues, 56, "file_header.checksum", "file header checksum mismatch");
  out->format_version = get_le<uint16_t>(p, 8);
  out->min_reader_version = get_le<uint16_t>(p, 10);
  out->flags = get_le<uint32_t>(p, 24);
  if (out->format_version < kLowestReadableVersion)
    add(issues, 8, "file_header.format_version",
        fmt::format("format version {} is older than the oldest this build reads ({})", out->format_version,
                    kLowestReadableVersion));
  if (out->min_reader_version > kFormatVersion)
    add(issues, 10, "file_header.min_reader_version",
        fmt::format("file needs a reader of version {} or newer; this build reads up to {}", out->min_reader_version,
                    kFormatVersion));
  if (out->min_reader_version > out->format_version)
    add(issues, 10, "file_header.min_reader_version",
        fmt::format("min_reader_version {} exceeds format_version {}", out->min_reader_version, out->format_version));
  if (get_le<uint32_t>(p, 12) != kFileHeaderSize)
    add(issues, 12, "file_header.header_size", fmt::format("header size {} (expected 64)", get_le<uint32_t>(p, 12)));
  if (get_le<uint32_t>(p, 16) != kAlignment)
    add(issues, 16, "file_header.alignment", fmt::format("alignment {} (expected 64)", get_le<uint32_t>(p, 16)));
  if (get_le<uint32_t>(p, 20) != kEndianTag)
    add(issues, 20, "file_header.endian_tag",
        fmt::format("endian tag 0x{:08x} (expected 0x01020304, little-endian)", get_le<uint32_t>(p, 20)));
  if ((out->flags & ~1u) != 0)
    add(issues, 24, "file_header.flags", fmt::format("unknown flag bits 0x{:08x}", out->flags));
  if (!zero_bytes(p + 28, 28)) add(issues, 28, "file_header.reserved", "reserved bytes are not zero");
  return issues->size() == before;
}

bool decode_block_header(const unsigned char* p, size_t n, uint64_t offset, BlockHeader* out,
                         std::vector<FormatIssue>* issues) {
  const size_t before = issues->size();
  if (n < kBlockHeaderSize) {
    add(issues, offset, "block_header", fmt::format("truncated block header ({} of 64 bytes)", n));
    return false;
  }
  if (std::memcmp(p, kBlockMagic, 4) != 0)
    add(issues, offset, "block_header.magic", "bad block magic (expected \"GBLK\")");
  if (!sealed(p)) add(issues, offset + 56, "block_header.checksum", "block header checksum mismatch");
  const uint16_t kind = get_le<uint16_t>(p, 4);
  const uint8_t codec = get_le<uint8_t>(p, 6);
  out->kind = BlockKind(kind);
  out->codec = Codec(codec);
  out->stored_size = get_le<uint64_t>(p, 8);
  out->raw_size = get_le<uint64_t>(p, 16);
  out->payload_xxh64 = get_le<uint64_t>(p, 24);
  out->episode = get_le<uint32_t>(p, 32);
  if (kind < 1 || kind > 3) add(issues, offset + 4, "block_header.kind", fmt::format("unknown block kind {}", kind));
  if (codec > 1) add(issues, offset + 6, "block_header.codec", fmt::format("unknown codec {}", codec));
  if (codec == 0 && out->raw_size != out->stored_size)
    add(issues, offset + 16, "block_header.raw_size",
        fmt::format("uncompressed block with raw size {} != stored size {}", out->raw_size, out->stored_size));
  if (p[7] != 0 || !zero_bytes(p + 36, 20))
    add(issues, offset + 36, "block_header.reserved", "reserved bytes are not zero");
  return issues->size() == before;
}

bool decode_trailer(const unsigned char* p, size_t n, uint64_t offset, Trailer* out, std::vector<FormatIssue>* issues) {
  const size_t before = issues->size();
  if (n < kTrailerSize) {
    add(issues, offset, "trailer", "truncated trailer");
    return false;
  }
  if (std::memcmp(p, kTrailerMagic, 8) != 0)
    add(issues, offset, "trailer.magic",
        "bad trailer magic (expected \"GALAEND\"): the shard is truncated or was not finished");
  if (!sealed(p)) add(issues, offset + 56, "trailer.checksum", "trailer checksum mismatch");
  out->index_offset = get_le<uint64_t>(p, 8);
  out->file_size = get_le<uint64_t>(p, 16);
  out->episode_count = get_le<uint32_t>(p, 24);
  out->total_frames = get_le<uint64_t>(p, 32);
  if (!zero_bytes(p + 28, 4) || !zero_bytes(p + 40, 16))
    add(issues, offset + 40, "trailer.reserved", "reserved bytes are not zero");
  if (out->file_size != offset + kTrailerSize)
    add(issues, offset + 16, "trailer.file_size",
        fmt::format("trailer says the file is {} bytes but it is {} bytes", out->file_size, offset + kTrailerSize));
  if (out->index_offset % kAlignment != 0 || out->index_offset < kFileHeaderSize || out->index_offset >= offset)
    add(issues, offset + 8, "trailer.index_offset", fmt::format("index offset {} is out of range", out->index_offset));
  return issues->size() == before;
}

bool decode_index(const unsigned char* p, size_t n, uint64_t offset, std::vector<IndexEntry>* out,
                  std::vector<FormatIssue>* issues) {
  const size_t before = issues->size();
  if (n < kIndexHeaderSize) {
    add(issues, offset, "index", "index payload shorter than its 16-byte header");
    return false;
  }
  const uint32_t count = get_le<uint32_t>(p, 0);
  const uint32_t entry_size = get_le<uint32_t>(p, 4);
  const uint64_t ids_size = get_le<uint64_t>(p, 8);
  if (entry_size != kIndexEntrySize) {
    add(issues, offset + 4, "index.entry_size", fmt::format("index entry size {} (expected 64)", entry_size));
    return false;
  }
  const uint64_t need = kIndexHeaderSize + uint64_t(count) * kIndexEntrySize + ids_size;
  if (need != n) {
    add(issues, offset, "index.size",
        fmt::format("index of {} entries and {} id bytes needs {} bytes, payload has {}", count, ids_size, need, n));
    return false;
  }
  const unsigned char* ids = p + kIndexHeaderSize + uint64_t(count) * kIndexEntrySize;
  out->clear();
  out->reserve(count);
  for (uint32_t i = 0; i < count; ++i) {
    const unsigned char* e = p + kIndexHeaderSize + uint64_t(i) * kIndexEntrySize;
    IndexEntry entry;
    entry.header_offset = get_le<uint64_t>(e, 0);
    entry.first_offset = get_le<uint64_t>(e, 8);
    entry.end_offset = get_le<uint64_t>(e, 16);
    entry.num_frames = get_le<uint32_t>(e, 24);
    const uint32_t id_off = get_le<uint32_t>(e, 28), id_len = get_le<uint32_t>(e, 32);
    entry.fingerprint = get_le<uint64_t>(e, 40);
    if (uint64_t(id_off) + id_len > ids_size) {
      add(issues, offset, fmt::format("index.entries[{}].episode_id", i), "episode id lies outside the id area");
      continue;
    }
    entry.episode_id.assign(reinterpret_cast<const char*>(ids + id_off), id_len);
    if (!zero_bytes(e + 36, 4) || !zero_bytes(e + 48, 16))
      add(issues, offset, fmt::format("index.entries[{}].reserved", i), "reserved bytes are not zero");
    out->push_back(std::move(entry));
  }
  return issues->size() == before;
}

Fingerprint::Fingerprint(int version) : version_(version) {}

void Fingerprint::add(const void* raw, size_t n, uint64_t raw_xxh64, bool known) {
  if (version_ == 1) {
    stream_.update(raw, n);
    return;
  }
  const uint64_t h = known ? raw_xxh64 : xxh64(raw, n);  // little-endian host (core/bytes.h)
  stream_.update(&h, 8);
}

Status issues_to_status(const std::vector<FormatIssue>& issues, const std::string& path) {
  if (issues.empty()) return Status::ok();
  const auto& first = issues.front();
  std::string message = fmt::format("{} at byte {}", first.message, first.offset);
  if (issues.size() > 1) message += fmt::format(" (and {} more problems)", issues.size() - 1);
  return data_loss(message, {.path = path, .field = first.field});
}

std::string_view dtype_name(DType t) {
  switch (t) {
    case DType::kU8:
      return "u8";
    case DType::kU64:
      return "u64";
    case DType::kF16:
      return "f16";
    case DType::kF32:
      return "f32";
    case DType::kF64:
      return "f64";
  }
  return "?";
}

bool parse_dtype(std::string_view name, DType* out) {
  for (DType t : {DType::kU8, DType::kU64, DType::kF16, DType::kF32, DType::kF64}) {
    if (dtype_name(t) == name) {
      *out = t;
      return true;
    }
  }
  return false;
}

size_t dtype_size(DType t) {
  switch (t) {
    case DType::kU8:
      return 1;
    case DType::kF16:
      return 2;
    case DType::kF32:
      return 4;
    case DType::kU64:
    case DType::kF64:
      return 8;
  }
  return 0;
}

uint16_t float_to_half(float f) {
  const uint32_t x = std::bit_cast<uint32_t>(f);
  const uint32_t sign = (x >> 16) & 0x8000u;
  const uint32_t exp = (x >> 23) & 0xffu;
  uint32_t mant = x & 0x7fffffu;
  if (exp == 0xff) return uint16_t(sign | 0x7c00u | (mant ? 0x200u : 0u));  // inf / nan
  int e = int(exp) - 127 + 15;
  if (e >= 0x1f) return uint16_t(sign | 0x7c00u);  // overflow → inf
  if (e <= 0) {                                    // subnormal or zero
    if (e < -10) return uint16_t(sign);
    mant |= 0x800000u;
    const int shift = 14 - e;
    uint32_t half = mant >> shift;
    const uint32_t rem = mant & ((1u << shift) - 1);
    const uint32_t mid = 1u << (shift - 1);
    if (rem > mid || (rem == mid && (half & 1u))) ++half;
    return uint16_t(sign | half);
  }
  uint32_t half = (uint32_t(e) << 10) | (mant >> 13);
  const uint32_t rem = mant & 0x1fffu;
  if (rem > 0x1000u || (rem == 0x1000u && (half & 1u))) ++half;  // may carry into the exponent: correct
  return uint16_t(sign | half);
}

float half_to_float(uint16_t h) {
  const uint32_t sign = uint32_t(h & 0x8000u) << 16;
  const uint32_t exp = (h >> 10) & 0x1fu;
  uint32_t mant = h & 0x3ffu;
  uint32_t x;
  if (exp == 0) {
    if (mant == 0) {
      x = sign;
    } else {  // subnormal: normalise
      int e = -1;
      do {
        ++e;
        mant <<= 1;
      } while ((mant & 0x400u) == 0);
      x = sign | (uint32_t(127 - 15 - e) << 23) | ((mant & 0x3ffu) << 13);
    }
  } else if (exp == 0x1f) {
    x = sign | 0x7f800000u | (mant << 13);
  } else {
    x = sign | ((exp + 127 - 15) << 23) | (mant << 13);
  }
  return std::bit_cast<float>(x);
}

namespace {

#ifdef GALA_HAVE_F16C_PATH
// CPUID leaf 1: ECX bit 27 OSXSAVE, 28 AVX, 29 F16C; and the OS saves the YMM state
// (XCR0 bits 1 and 2). (clang's __builtin_cpu_supports does not know "f16c".)
bool cpu_has_f16c() {
  static const bool has = [] {
    unsigned a = 0, b = 0, c = 0, d = 0;
    if (!__get_cpuid(1, &a, &b, &c, &d)) return false;
    const unsigned need = (1u << 27) | (1u << 28) | (1u << 29);
    if ((c & need) != need) return false;
    unsigned lo = 0, hi = 0;
    __asm__("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    return (lo & 6u) == 6u;
  }();
  return has;
}

// 8 lanes at a time; a run holding a NaN goes through the scalar conversion
__attribute__((target("avx,f16c"))) size_t floats_to_halves_f16c(const float* in, size_t n, uint16_t* out) {
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 x = _mm256_loadu_ps(in + i);
    if (_mm256_movemask_ps(_mm256_cmp_ps(x, x, _CMP_UNORD_Q)) != 0) {
      for (size_t k = i; k < i + 8; ++k) out[k] = float_to_half(in[k]);
      continue;
    }
    const __m128i h = _mm256_cvtps_ph(x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), h);
  }
  return i;
}

__attribute__((target("avx,f16c"))) size_t halves_to_floats_f16c(const uint16_t* in, size_t n, float* out) {
  size_t i = 0;
  const __m128i exp_mask = _mm_set1_epi16(0x7c00);
  for (; i + 8 <= n; i += 8) {
    const __m128i h = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + i));
    // exponent all ones: Inf or NaN; the scalar path keeps a NaN's payload as it is
    const __m128i special = _mm_cmpeq_epi16(_mm_and_si128(h, exp_mask), exp_mask);
    if (_mm_movemask_epi8(special) != 0) {
      for (size_t k = i; k < i + 8; ++k) out[k] = half_to_float(in[k]);
      continue;
    }
    _mm256_storeu_ps(out + i, _mm256_cvtph_ps(h));
  }
  return i;
}
#endif

}  // namespace

void floats_to_halves(const float* in, size_t n, uint16_t* out) {
  size_t i = 0;
#ifdef GALA_HAVE_F16C_PATH
  if (cpu_has_f16c()) i = floats_to_halves_f16c(in, n, out);
#endif
  for (; i < n; ++i) out[i] = float_to_half(in[i]);
}

void halves_to_floats(const uint16_t* in, size_t n, float* out) {
  size_t i = 0;
#ifdef GALA_HAVE_F16C_PATH
  if (cpu_has_f16c()) i = halves_to_floats_f16c(in, n, out);
#endif
  for (; i < n; ++i) out[i] = half_to_float(in[i]);
}

}  // namespace gala::shard
