// The annotation file reader (docs/formats/annotations.md).
#include "pairs/annotations.h"

#include <fmt/format.h>

#include <cstdint>

#include "core/file.h"

namespace gala::pairs {

Status for_each_json_line(const std::string& text, const std::function<Status(int64_t, const std::string&)>& row) {
  size_t at = 0;
  int64_t line = 0;
  while (at < text.size()) {
    size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    ++line;
    const std::string r = text.substr(at, end - at);
    at = end + 1;
    if (r.find_first_not_of(" \t\r") == std::string::npos) continue;
    GALA_RETURN_IF_ERROR(row(line, r));
  }
  return Status::ok();
}

bool read_frame_number(const nlohmann::json& v, int* out) {
  if (!v.is_number_integer()) return false;
  const int64_t f = v.get<int64_t>();
  if (f < INT32_MIN || f > INT32_MAX) return false;
  *out = int(f);
  return true;
}

Result<std::vector<Annotation>> read_annotations(const std::string& path, bool require_label) {
  GALA_ASSIGN_OR_RETURN(std::string text, read_file(path));
  std::vector<Annotation> out;
  GALA_RETURN_IF_ERROR(for_each_json_line(text, [&](int64_t line, const std::string& row) -> Status {
    const auto bad = [&](const std::string& what, const std::string& field) {
      return invalid_argument(fmt::format("line {}: {}", line, what), {.path = path, .field = field});
    };
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(row);
    } catch (const std::exception& e) {
      return bad(e.what(), "");
    }
    if (!j.is_object()) return bad("an annotation is a JSON object", "");
    Annotation a;
    a.line = line;
    if (!j.contains("episode") || !j["episode"].is_string() || j["episode"].get<std::string>().empty())
      return bad("\"episode\" (an episode id) is missing or not a non-empty string", "episode");
    a.episode = j["episode"].get<std::string>();
    if (!j.contains("start") || !read_frame_number(j["start"], &a.start))
      return bad("\"start\" (the start frame) is missing or not an integer", "start");
    if (j.contains("label") || require_label) {
      if (!j.contains("label") || !j["label"].is_string() || j["label"].get<std::string>().empty())
        return bad("\"label\" is missing or not a non-empty string", "label");
      a.label = j["label"].get<std::string>();
    }
    if (j.contains("goal")) {
      int g = 0;
      if (!read_frame_number(j["goal"], &g)) return bad("\"goal\" is not an integer frame", "goal");
      a.goal = g;
    }
    if (j.contains("embodiment")) {
      if (!j["embodiment"].is_string() || j["embodiment"].get<std::string>().empty())
        return bad("\"embodiment\" is not a non-empty string", "embodiment");
      a.embodiment = j["embodiment"].get<std::string>();
    }
    if (j.contains("side")) {
      if (!j["side"].is_string() || (j["side"] != "left" && j["side"] != "right"))
        return bad("\"side\" is not \"left\" or \"right\"", "side");
      a.side = j["side"].get<std::string>();
    }
    out.push_back(std::move(a));
    return Status::ok();
  }));
  return out;
}

}  // namespace gala::pairs
