// Philox4x32-10 (Salmon et al., SC'11) and the stream-key derivation.
#include "core/rng.h"

#include <cmath>
#include <cstring>
#include <numbers>

#include "core/hash.h"

namespace gala {

void philox4x32(const uint32_t counter[4], const uint32_t key[2], uint32_t out[4]) {
  constexpr uint32_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;
  constexpr uint32_t kW0 = 0x9E3779B9u, kW1 = 0xBB67AE85u;
  uint32_t c0 = counter[0], c1 = counter[1], c2 = counter[2], c3 = counter[3];
  uint32_t k0 = key[0], k1 = key[1];
  for (int round = 0; round < 10; ++round) {
    const uint64_t p0 = uint64_t(kM0) * c0;
    const uint64_t p1 = uint64_t(kM1) * c2;
    const uint32_t n0 = uint32_t(p1 >> 32) ^ c1 ^ k0;
    const uint32_t n1 = uint32_t(p1);
    const uint32_t n2 = uint32_t(p0 >> 32) ^ c3 ^ k1;
    const uint32_t n3 = uint32_t(p0);
    c0 = n0;
    c1 = n1;
    c2 = n2;
    c3 = n3;
    k0 += kW0;
    k1 += kW1;
  }
  out[0] = c0;
  out[1] = c1;
  out[2] = c2;
  out[3] = c3;
}

uint64_t rng_key(uint64_t seed, std::string_view episode, int64_t frame, int side, Purpose purpose) {
  // fixed little-endian packing: seed, frame, side, purpose, then the episode id bytes
  unsigned char head[24];
  const int64_t side64 = side;
  const uint64_t purpose64 = uint64_t(purpose);
  std::memcpy(head, &seed, 8);
  std::memcpy(head + 8, &frame, 8);
  const uint64_t tail = (uint64_t(uint32_t(side64)) << 32) | (purpose64 & 0xffffffffu);
  std::memcpy(head + 16, &tail, 8);
  Xxh64Stream h(0x67616c61u);  // "gala"
  h.update(head, sizeof head);
  h.update(episode);
  return h.digest();
}

Rng::Rng(uint64_t seed, std::string_view episode, int64_t frame, int side, Purpose purpose)
    : key_(rng_key(seed, episode, frame, side, purpose)) {}

Rng::Rng(uint64_t key) : key_(key) {}

uint32_t Rng::next_u32() {
  if (used_ == 4) {
    const uint32_t counter[4] = {uint32_t(block_), uint32_t(block_ >> 32), 0x243F6A88u, 0x85A308D3u};
    const uint32_t key[2] = {uint32_t(key_), uint32_t(key_ >> 32)};
    philox4x32(counter, key, buf_);
    ++block_;
    used_ = 0;
  }
  return buf_[used_++];
}

uint64_t Rng::next_u64() {
  const uint64_t lo = next_u32();
  const uint64_t hi = next_u32();
  return (hi << 32) | lo;
}

double Rng::uniform() { return double(next_u64() >> 11) * 0x1.0p-53; }

uint64_t Rng::below(uint64_t n) {
  // Lemire's nearly-divisionless method on 64 bits
  uint64_t x = next_u64();
  __uint128_t m = __uint128_t(x) * n;
  uint64_t low = uint64_t(m);
  if (low < n) {
    const uint64_t threshold = (0 - n) % n;
    while (low < threshold) {
      x = next_u64();
      m = __uint128_t(x) * n;
      low = uint64_t(m);
    }
  }
  return uint64_t(m >> 64);
}

double Rng::normal() {
  double u1 = uniform();
  while (u1 <= 0.0) u1 = uniform();
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace gala
