// Little-endian fixed-size fields in byte buffers, for gala's binary file headers
// (shards, pair files, latent-code files). gala only builds on little-endian hosts.
#pragma once

#include <bit>
#include <cstddef>
#include <cstring>
#include <string>

namespace gala {

static_assert(std::endian::native == std::endian::little, "gala's binary formats are little-endian; port bytes.h");

/// Writes `v` at byte `at` of `buffer` (which must be large enough).
template <typename T>
void put_le(std::string* buffer, size_t at, T v) {
  std::memcpy(buffer->data() + at, &v, sizeof v);
}

/// Reads a `T` from byte `at` of `p`.
template <typename T>
T get_le(const unsigned char* p, size_t at) {
  T v;
  std::memcpy(&v, p + at, sizeof v);
  return v;
}

}  // namespace gala
