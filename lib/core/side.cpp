#include "core/side.h"

#include <ostream>
#include <string>

#include "core/status.h"

namespace gala {

std::ostream& operator<<(std::ostream& out, Side side) { return out << to_string(side); }

Result<Side> parse_side(std::string_view text) {
  for (const Side side : kSides) {
    if (text == to_string(side)) return side;
  }
  return invalid_argument("unknown side '" + std::string(text) + "' (expected left or right)");
}

}  // namespace gala
