// YAML → JSON for the configuration files (core/yaml.h).
#include "core/yaml.h"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cstdint>

namespace gala {

namespace {

using nlohmann::json;

/// Whether `s` is well-formed UTF-8 (no overlong forms, surrogates or code points past U+10FFFF).
bool valid_utf8(std::string_view s) {
  size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    int extra = 0;
    uint32_t cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      extra = 1;
      cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      extra = 2;
      cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      extra = 3;
      cp = c & 0x07;
    } else {
      return false;
    }
    if (i + size_t(extra) >= s.size()) return false;  // truncated sequence
    for (int k = 1; k <= extra; ++k) {
      const auto d = static_cast<unsigned char>(s[i + size_t(k)]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3F);
    }
    static constexpr uint32_t kMin[] = {0, 0x80, 0x800, 0x10000};
    if (cp < kMin[extra] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += size_t(extra) + 1;
  }
  return true;
}

json scalar(const YAML::Node& node) {
  const std::string& t = node.Scalar();
  if (node.Tag() == "!") return t;  // quoted: always a string
  if (t == "true" || t == "True" || t == "TRUE") return true;
  if (t == "false" || t == "False" || t == "FALSE") return false;
  if (t == "~" || t == "null" || t == "Null" || t == "NULL" || t.empty()) return nullptr;
  int64_t i = 0;
  if (auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), i); ec == std::errc() && p == t.data() + t.size())
    return i;
  double d = 0;
  if (auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), d); ec == std::errc() && p == t.data() + t.size())
    return d;
  return t;
}

struct Converter {
  std::string_view what;
  const ErrorContext& where;
  YamlJson* out;

  Status not_utf8(const YAML::Mark& m) const {
    return invalid_argument(std::string(what) + " is not valid UTF-8 text: line " + std::to_string(m.line + 1) +
                                ", column " + std::to_string(m.column + 1),
                            where);
  }

  // `key_line`: where the key of a mapping value sits (a nested mapping's own mark is its
  // first key, one line further down)
  Result<json> convert(const YAML::Node& node, const std::string& pointer, int key_line) const {
    out->lines[pointer.empty() ? "/" : pointer] = key_line >= 0 ? key_line : node.Mark().line + 1;
    switch (node.Type()) {
      case YAML::NodeType::Scalar:
        if (!valid_utf8(node.Scalar())) return not_utf8(node.Mark());
        return scalar(node);
      case YAML::NodeType::Sequence: {
        json a = json::array();
        for (size_t i = 0; i < node.size(); ++i) {
          GALA_ASSIGN_OR_RETURN(json v, convert(node[i], pointer + "/" + std::to_string(i), -1));
          a.push_back(std::move(v));
        }
        return a;
      }
      case YAML::NodeType::Map: {
        json o = json::object();
        for (const auto& kv : node) {
          const std::string key = kv.first.Scalar();
          if (!valid_utf8(key)) return not_utf8(kv.first.Mark());
          GALA_ASSIGN_OR_RETURN(json v, convert(kv.second, pointer + "/" + key, kv.first.Mark().line + 1));
          o[key] = std::move(v);
        }
        return o;
      }
      default:
        return json(nullptr);
    }
  }
};

}  // namespace

int YamlJson::line_of(std::string pointer) const {
  while (true) {
    if (auto it = lines.find(pointer.empty() ? "/" : pointer); it != lines.end()) return it->second;
    const auto slash = pointer.rfind('/');
    if (slash == std::string::npos || pointer.empty()) return 0;
    pointer = pointer.substr(0, slash);
  }
}

Result<YamlJson> parse_yaml(std::string_view text, std::string_view what, const ErrorContext& where) {
  YamlJson out;
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    return invalid_argument(std::string(what) + " is not valid YAML: line " + std::to_string(e.mark.line + 1) +
                                ", column " + std::to_string(e.mark.column + 1) + ": " + e.msg,
                            where);
  }
  try {
    const Converter c{what, where, &out};
    GALA_ASSIGN_OR_RETURN(out.doc, c.convert(root, "", -1));
  } catch (const YAML::Exception& e) {
    return invalid_argument(std::string(what) + " is not valid YAML: line " + std::to_string(e.mark.line + 1) +
                                ", column " + std::to_string(e.mark.column + 1) + ": " + e.msg,
                            where);
  }
  return out;
}

}  // namespace gala
