// Shard format on-disk structures (docs/formats/shard.md): the file header, block
// headers, index and trailer, with encoders and decoders that check every field.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/hash.h"
#include "core/status.h"

namespace gala::shard {

inline constexpr char kFileMagic[8] = {'G', 'A', 'L', 'A', 'S', 'H', 'R', 'D'};
inline constexpr char kTrailerMagic[8] = {'G', 'A', 'L', 'A', 'E', 'N', 'D', '\0'};
inline constexpr char kBlockMagic[4] = {'G', 'B', 'L', 'K'};
/// Version this build writes (2: clouds, part ids and poses stored per side, only for the
/// sides an episode has).
inline constexpr uint16_t kFormatVersion = 2;
/// Lowest file version this build reads.
inline constexpr uint16_t kLowestReadableVersion = 1;
inline constexpr uint32_t kAlignment = 64;
inline constexpr uint32_t kFileHeaderSize = 64;
inline constexpr uint32_t kBlockHeaderSize = 64;
inline constexpr uint32_t kTrailerSize = 64;
inline constexpr uint32_t kIndexHeaderSize = 16;
inline constexpr uint32_t kIndexEntrySize = 64;
inline constexpr uint32_t kEndianTag = 0x01020304u;
inline constexpr uint32_t kNoEpisode = 0xffffffffu;

/// Rounds up to the block alignment.
constexpr uint64_t align_up(uint64_t n) { return (n + kAlignment - 1) / kAlignment * kAlignment; }

enum class BlockKind : uint16_t { kArray = 1, kEpisodeHeader = 2, kIndex = 3 };
enum class Codec : uint8_t { kNone = 0, kZstd = 1 };

struct FileHeader {
  uint16_t format_version = kFormatVersion;
  /// v2 files need a v2 reader (their required arrays changed), so a writer sets 2
  uint16_t min_reader_version = kFormatVersion;
  uint32_t flags = 0;  ///< bit 0: some block is zstd-compressed
};

struct BlockHeader {
  BlockKind kind = BlockKind::kArray;
  Codec codec = Codec::kNone;
  uint64_t stored_size = 0;       ///< payload bytes in the file
  uint64_t raw_size = 0;          ///< payload bytes after decompression
  uint64_t payload_xxh64 = 0;     ///< XXH64 (seed 0) of the stored payload bytes
  uint32_t episode = kNoEpisode;  ///< episode ordinal in the shard; kNoEpisode for the index
  /// Offset of the next block: this block's offset + 64 + stored size rounded up to 64.
  uint64_t next_offset(uint64_t offset) const { return offset + kBlockHeaderSize + align_up(stored_size); }
};

struct Trailer {
  uint64_t index_offset = 0;  ///< offset of the index block header
  uint64_t file_size = 0;     ///< total file size, trailer included
  uint32_t episode_count = 0;
  uint64_t total_frames = 0;
};

struct IndexEntry {
  uint64_t header_offset = 0;  ///< offset of the episode header block
  uint64_t first_offset = 0;   ///< offset of the episode's first block
  uint64_t end_offset = 0;     ///< one past the episode's last block (= header block end)
  uint32_t num_frames = 0;
  uint64_t fingerprint = 0;  ///< XXH64 of the raw payloads of the episode's array blocks, in order
  std::string episode_id;
};

/// One problem found while decoding: which structure and field, at which file offset.
struct FormatIssue {
  uint64_t offset = 0;
  std::string field;    ///< e.g. "file_header.format_version"
  std::string message;  ///< e.g. "unsupported format version 7 (this build reads 1 to 1)"
};

std::string encode_file_header(const FileHeader& h);
std::string encode_block_header(const BlockHeader& h);
std::string encode_trailer(const Trailer& t);
std::string encode_index(const std::vector<IndexEntry>& entries);

/// Each decoder checks every field and appends one FormatIssue per bad field (so a damaged
/// header yields all its problems at once); it returns false if any issue was added.
/// `offset` is where the bytes sit in the file, for messages.
bool decode_file_header(const unsigned char* p, size_t n, FileHeader* out, std::vector<FormatIssue>* issues);
bool decode_block_header(const unsigned char* p, size_t n, uint64_t offset, BlockHeader* out,
                         std::vector<FormatIssue>* issues);
bool decode_trailer(const unsigned char* p, size_t n, uint64_t offset, Trailer* out, std::vector<FormatIssue>* issues);
/// Decodes an index payload (already checksum-verified by the caller).
bool decode_index(const unsigned char* p, size_t n, uint64_t offset, std::vector<IndexEntry>* out,
                  std::vector<FormatIssue>* issues);

/// The content fingerprint of an episode (docs/formats/shard.md), fed one array's raw
/// (decompressed) payload at a time in header order. Version 1: the XXH64 of the payloads
/// concatenated. Version 2: the XXH64 of the concatenated little-endian XXH64s of each
/// payload; an uncompressed block's payload checksum is that hash already, so the
/// fingerprint adds no pass over the bytes.
class Fingerprint {
 public:
  explicit Fingerprint(int version);
  /// Adds one array's `n` raw bytes; when `known`, `raw_xxh64` is their XXH64 (used by
  /// v2 instead of hashing them again).
  void add(const void* raw, size_t n, uint64_t raw_xxh64, bool known);
  uint64_t digest() const { return stream_.digest(); }

 private:
  int version_;
  Xxh64Stream stream_{0};
};

/// Folds issues into one data_loss Status naming the first issue and the shard path.
Status issues_to_status(const std::vector<FormatIssue>& issues, const std::string& path);

/// Element types of episode arrays.
enum class DType : uint8_t { kU8, kU64, kF16, kF32, kF64 };
std::string_view dtype_name(DType t);
bool parse_dtype(std::string_view name, DType* out);
size_t dtype_size(DType t);

/// IEEE 754 binary16 ↔ binary32 (round to nearest even).
uint16_t float_to_half(float f);
float half_to_float(uint16_t h);
/// The same over arrays: bit for bit what the scalar functions give, with the CPU's F16C
/// conversions where it has them (runs holding a NaN take the scalar path, whose NaN
/// encoding is canonical).
void floats_to_halves(const float* in, size_t n, uint16_t* out);
void halves_to_floats(const uint16_t* in, size_t n, float* out);

}  // namespace gala::shard
