// Which hand or arm: the one Side type every module uses (shards, embodiments, MANO,
// error contexts, random streams). Its values are the per-side array index of the shard
// format (docs/formats/shard.md): 0 left, 1 right.
#pragma once

#include <array>
#include <cstdint>
#include <iosfwd>
#include <string_view>

namespace gala {

template <typename T>
class Result;  // core/status.h

enum class Side : uint8_t { kLeft = 0, kRight = 1 };

inline constexpr int kNumSides = 2;
/// Both sides in array order, for `for (const Side side : kSides)`.
inline constexpr std::array<Side, kNumSides> kSides = {Side::kLeft, Side::kRight};

/// The per-side array index: 0 left, 1 right.
constexpr int index_of(Side side) { return static_cast<int>(side); }
/// The side of an array index (0 or 1; anything else is a caller bug).
constexpr Side side_at(int index) { return index == 0 ? Side::kLeft : Side::kRight; }
constexpr Side opposite(Side side) { return side == Side::kLeft ? Side::kRight : Side::kLeft; }

/// "left" or "right", as in specs, headers, file names and messages.
constexpr const char* to_string(Side side) { return side == Side::kLeft ? "left" : "right"; }

std::ostream& operator<<(std::ostream& out, Side side);  ///< writes to_string(side)

/// "left" or "right" → Side; anything else is an invalid-argument error naming the text
/// (include core/status.h to call it).
Result<Side> parse_side(std::string_view text);

}  // namespace gala
