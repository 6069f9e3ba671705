// The one YAML reader of the configuration files (embodiment specs, training configs):
// YAML text → JSON with typed scalars, the line of every key for messages, and UTF-8
// checked, so that the JSON Schema checks and every later message see valid text.
#pragma once

#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <string_view>

#include "core/status.h"

namespace gala {

/// A YAML document as JSON, with the YAML line of each JSON pointer.
struct YamlJson {
  nlohmann::json doc;
  std::map<std::string, int> lines;  ///< JSON pointer ("/" for the root) → 1-based line

  /// Line of `pointer` or of its nearest enclosing key that has one (0 when none).
  int line_of(std::string pointer) const;
};

/// Parses YAML text. Scalars: quoted ones stay strings; true/True/TRUE, false/False/FALSE,
/// null/Null/NULL/~ and empty, integers and floats become JSON values; the rest strings.
/// `what` names the document in messages ("embodiment spec", "configuration").
/// Errors (invalid_argument, `where` attached): "<what> is not valid YAML: line L,
/// column C: <reason>"; "<what> is not valid UTF-8 text: line L, column C".
Result<YamlJson> parse_yaml(std::string_view text, std::string_view what, const ErrorContext& where);

}  // namespace gala
