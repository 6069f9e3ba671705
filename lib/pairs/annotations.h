// Annotated transitions (docs/formats/annotations.md): JSON Lines naming an episode, a
// start frame, optionally a goal frame, a label, an embodiment and a side. One reader for
// every consumer: gala-encode --annotations, gala-features, gala-probe, gala-retrieval.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"

namespace gala::pairs {

/// One annotated transition (start, goal) of an episode.
struct Annotation {
  std::string episode;      ///< episode id, as in the dataset (and sidecars)
  int start = 0;            ///< start frame s
  std::string label;        ///< motion class, e.g. "grasp", "hold", "release" ("" when not required and absent)
  std::optional<int> goal;  ///< goal frame when annotated (free span); else the consumer's horizon
  std::string embodiment;   ///< empty: the dataset episode's embodiment
  std::string side;         ///< "left", "right" or empty
  int64_t line = 0;         ///< 1-based line of the annotation file (0: made in code)
};

/// Reads an annotation file: one JSON object per line, {"episode": "xhand-007", "start":
/// 120, "label": "grasp"}, optionally "goal" (frame), "embodiment" and "side" ("left" or
/// "right"); blank lines are skipped, other keys ignored. `require_label`: a line without a
/// non-empty "label" is an error (the metrics group by it; gala-encode does not need it).
/// Values are checked for type only: whether the episode and frames exist is the
/// consumer's check. Errors: io_error / not_found for the file; invalid_argument
/// "line N: …" naming the file and the key (ErrorContext::field).
Result<std::vector<Annotation>> read_annotations(const std::string& path, bool require_label = true);

/// Calls `row(line, text)` for every non-blank line of JSON Lines `text` (1-based line
/// numbers, blank lines counted); stops at the first error it returns.
Status for_each_json_line(const std::string& text, const std::function<Status(int64_t, const std::string&)>& row);

/// A frame number from a JSON value: an integer that fits an int; false otherwise.
bool read_frame_number(const nlohmann::json& v, int* out);

}  // namespace gala::pairs
