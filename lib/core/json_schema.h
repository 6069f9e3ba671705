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

/// The violations worth showing: valijson also reports one wrapper per enclosing level
/// ("Failed to validate against …", "Failed to validate item …"); those are dropped
/// unless nothing else is left, and the deepest paths come first.
std::vector<SchemaViolation> specific_violations(std::vector<SchemaViolation> violations);

/// A violation message in the tools' style: first letter lowercase, no trailing period.
std::string schema_message(std::string message);

/// validate_json folded into one Status: ok, or invalid_argument listing the first few
/// violations as "<file>: <json path>: <message>" with `where` attached.
Status check_json_schema(const nlohmann::json& doc, std::string_view schema_name, const ErrorContext& where);

}  // namespace gala
