// Feature sidecars as evaluation inputs.
#include "eval/feature_source.h"

#include <fmt/format.h>

#include <filesystem>

namespace gala::eval {

std::string FeatureSource::detail() const {
  std::string d = fmt::format("{}-d features", dim());
  if (!method.empty()) d += ", method " + method;
  if (horizon > 0) d += fmt::format(", dense horizon {}", horizon);
  return d;
}

Result<FeatureSource> make_feature_source(pairs::FeatureTable table, std::string name) {
  FeatureSource s;
  s.name = std::move(name);
  const auto bad = [&](const std::string& field, const std::string& what) {
    return invalid_argument(what, {.path = s.name, .field = field});
  };
  const nlohmann::json& d = table.description;
  if (!d.is_object()) return bad("description", "the feature file's description is not a JSON object");
  for (const char* key : {"branch", "method"}) {
    if (!d.contains(key)) continue;
    if (!d[key].is_string() || d[key].get<std::string>().empty())
      return bad(std::string("description.") + key, fmt::format("\"{}\" is not a non-empty string", key));
  }
  s.branch = d.value("branch", std::string());
  s.method = d.value("method", std::string());
  if (d.contains("horizon")) {
    if (!d["horizon"].is_number_integer() || d["horizon"].get<int64_t>() <= 0 || d["horizon"].get<int64_t>() > INT32_MAX)
      return bad("description.horizon", "\"horizon\" is not a positive integer");
    s.horizon = d["horizon"].get<int>();
  }
  s.label = !s.branch.empty()   ? s.branch
            : !s.method.empty() ? s.method
                                : std::filesystem::path(s.name).filename().string();
  auto t = std::make_shared<const pairs::FeatureTable>(std::move(table));
  s.index = std::make_shared<const pairs::FeatureIndex>(*t);
  s.table = std::move(t);
  return s;
}

Result<FeatureSource> load_feature_source(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(pairs::FeatureTable t, pairs::read_features(path));
  return make_feature_source(std::move(t), path);
}

}  // namespace gala::eval
