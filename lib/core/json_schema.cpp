// valijson over nlohmann::json; parsed schemas are cached per name.
#include "core/json_schema.h"

#include <algorithm>

#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

#include <array>
#include <map>
#include <memory>
#include <mutex>

namespace gala {
namespace schemas {
extern const std::array<std::pair<std::string_view, std::string_view>, GALA_EMBEDDED_SCHEMA_COUNT> kEmbeddedFiles;
}

std::string_view embedded_schema(std::string_view name) {
  for (const auto& [n, text] : schemas::kEmbeddedFiles)
    if (n == name) return text;
  return {};
}

std::vector<std::string> embedded_schema_names() {
  std::vector<std::string> out;
  for (const auto& entry : schemas::kEmbeddedFiles) out.emplace_back(entry.first);
  return out;
}

namespace {
struct ParsedSchema {
  nlohmann::json doc;
  valijson::Schema schema;
};

Result<const ParsedSchema*> parsed_schema(std::string_view name) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<ParsedSchema>, std::less<>> cache;
  std::lock_guard lock(mutex);
  if (auto it = cache.find(name); it != cache.end()) return it->second.get();
  const std::string_view text = embedded_schema(name);
  if (text.empty()) return not_found("unknown schema " + std::string(name));
  auto parsed = std::make_unique<ParsedSchema>();
  try {
    parsed->doc = nlohmann::json::parse(text);
    valijson::SchemaParser parser;
    valijson::adapters::NlohmannJsonAdapter adapter(parsed->doc);
    parser.populateSchema(adapter, parsed->schema);
  } catch (const std::exception& e) {
    return internal_error("schema " + std::string(name) + " does not parse: " + e.what());
  }
  const ParsedSchema* out = parsed.get();
  cache.emplace(std::string(name), std::move(parsed));
  return out;
}

std::string join_context(const std::vector<std::string>& context) {
  // valijson context: "<root>", "[key]", "[3]"
  std::string out;
  for (size_t i = 1; i < context.size(); ++i) {
    std::string part = context[i];
    if (part.size() >= 2 && part.front() == '[' && part.back() == ']') part = part.substr(1, part.size() - 2);
    if (part.size() >= 2 && part.front() == '"' && part.back() == '"') part = part.substr(1, part.size() - 2);
    out += "/" + part;
  }
  return out.empty() ? "/" : out;
}
}  // namespace

Result<std::vector<SchemaViolation>> validate_json(const nlohmann::json& doc, std::string_view schema_name) {
  GALA_ASSIGN_OR_RETURN(const ParsedSchema* parsed, parsed_schema(schema_name));
  valijson::Validator validator;
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter target(doc);
  std::vector<SchemaViolation> out;
  if (!validator.validate(parsed->schema, target, &results)) {
    valijson::ValidationResults::Error error;
    while (results.popError(error)) out.push_back({join_context(error.context), error.description});
  }
  return out;
}

std::vector<SchemaViolation> specific_violations(std::vector<SchemaViolation> violations) {
  std::vector<SchemaViolation> specific;
  for (const auto& v : violations)
    if (v.message.rfind("Failed to validate against", 0) != 0 && v.message.rfind("Failed to validate item", 0) != 0)
      specific.push_back(v);
  if (!specific.empty()) violations = std::move(specific);
  std::stable_sort(violations.begin(), violations.end(), [](const auto& a, const auto& b) {
    return std::count(a.json_path.begin(), a.json_path.end(), '/') >
           std::count(b.json_path.begin(), b.json_path.end(), '/');
  });
  return violations;
}

std::string schema_message(std::string s) {
  if (!s.empty() && s[0] >= 'A' && s[0] <= 'Z') s[0] = char(s[0] - 'A' + 'a');
  while (!s.empty() && (s.back() == '.' || s.back() == ' ')) s.pop_back();
  return s;
}

Status check_json_schema(const nlohmann::json& doc, std::string_view schema_name, const ErrorContext& where) {
  GALA_ASSIGN_OR_RETURN(auto violations, validate_json(doc, schema_name));
  if (violations.empty()) return Status::ok();
  std::string message = "does not match " + std::string(schema_name) + ":";
  const size_t shown = std::min<size_t>(violations.size(), 5);
  for (size_t i = 0; i < shown; ++i) message += " " + violations[i].json_path + ": " + violations[i].message + ";";
  if (violations.size() > shown)
    message += " and " + std::to_string(violations.size() - shown) + " more";
  else
    message.pop_back();
  return invalid_argument(message, where);
}

}  // namespace gala
