// 64-bit content hashes (XXH64) used for block checksums, fingerprints and RNG keys.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace gala {

/// XXH64 of `size` bytes with `seed`.
uint64_t xxh64(const void* data, size_t size, uint64_t seed = 0);
inline uint64_t xxh64(std::string_view s, uint64_t seed = 0) { return xxh64(s.data(), s.size(), seed); }

/// Streaming XXH64 for data that arrives in pieces.
class Xxh64Stream {
 public:
  explicit Xxh64Stream(uint64_t seed = 0);
  ~Xxh64Stream();
  Xxh64Stream(const Xxh64Stream&) = delete;
  Xxh64Stream& operator=(const Xxh64Stream&) = delete;
  void update(const void* data, size_t size);
  void update(std::string_view s) { update(s.data(), s.size()); }
  uint64_t digest() const;

 private:
  void* state_;
};

/// 16 lowercase hex digits, as hashes appear in manifests.
std::string hex64(uint64_t v);
/// Parses 16 hex digits; false when `text` is not one.
bool parse_hex64(std::string_view text, uint64_t* out);

}  // namespace gala
