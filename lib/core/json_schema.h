// JSON Schema validation against the schemas in schemas/, which are compiled into the
// library (no file lookups at run time). Every violation is reported, with its JSON path.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace gala {

/// One schema violation: the JSON pointer-like path ("/episodes/3/frames") and what was expected.
struct SchemaViolation {
  std::string json_path;
  std::string message;
};

/// Text of an embedded schema by file name ("shard_episode.schema.json"); empty when unknown.
std::string_view embedded_schema(std::string_view name);
/// Names of all embedded schemas.
std::vector<std::string> embedded_schema_names();

/// Validates `doc` against the embedded schema `schema_name`. Returns every violation
/// (empty = valid). Errors: not_found for an unknown schema, internal for a schema
/// that does not parse.
Result<std::vector<SchemaViolation>> validate_json(const nlohmann::json& doc, std::string_view schema_name);

/// validate_json folded into one Status: ok, or invalid_argument listing the first few
/// violations as "<file>: <json path>: <message>" with `where` attached.
Status check_json_schema(const nlohmann::json& doc, std::string_view schema_name, const ErrorContext& where);

}  // namespace gala
