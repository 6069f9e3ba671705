// Manifest JSON encoding, schema-checked parsing, and merging of part manifests.
#include "shard/manifest.h"

#include <fmt/format.h>

#include <map>
#include <filesystem>
#include <set>

#include "core/file.h"
#include "core/hash.h"
#include "core/json_schema.h"
#include "shard/writer.h"

namespace gala::shard {

uint64_t Manifest::total_frames() const {
  uint64_t n = 0;
  for (const auto& s : shards) n += s.frames;
  return n;
}

nlohmann::json Manifest::to_json() const {
  nlohmann::json j;
  j["format"] = "gala-manifest";
  j["version"] = kManifestVersion;
  j["tool_version"] = tool_version;
  j["created_by"] = created_by;
  j["config_hash"] = config_hash;
  auto& sj = j["shards"] = nlohmann::json::array();
  for (const auto& s : shards)
    sj.push_back({{"path", s.path},
                  {"size_bytes", s.size_bytes},
                  {"xxh64", hex64(s.xxh64)},
                  {"episodes", s.episodes},
                  {"frames", s.frames}});
  auto& ej = j["episodes"] = nlohmann::json::array();
  std::map<std::string, std::pair<uint64_t, uint64_t>> by_embodiment, by_dataset;
  for (const auto& e : episodes) {
    ej.push_back({{"id", e.id},
                  {"dataset", e.dataset},
                  {"embodiment", e.embodiment},
                  {"shard", e.shard},
                  {"index", e.index},
                  {"frames", e.frames},
                  {"fingerprint", hex64(e.fingerprint)}});
    auto& a = by_embodiment[e.embodiment];
    ++a.first;
    a.second += e.frames;
    auto& b = by_dataset[e.dataset];
    ++b.first;
    b.second += e.frames;
  }
  auto counts_of = [](const auto& m) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [k, v] : m) out[k] = {{"episodes", v.first}, {"frames", v.second}};
    return out;
  };
  j["counts"] = {{"shards", shards.size()},
                 {"episodes", episodes.size()},
                 {"frames", total_frames()},
                 {"by_embodiment", counts_of(by_embodiment)},
                 {"by_dataset", counts_of(by_dataset)}};
  j["statistics"] = statistics.to_json();
  return j;
}

Result<Manifest> Manifest::from_json(const nlohmann::json& j, const std::string& path) {
  GALA_RETURN_IF_ERROR(check_json_schema(j, "manifest.schema.json", {.path = path}));
  Manifest m;
  m.tool_version = j.at("tool_version").get<std::string>();
  m.created_by = j.at("created_by").get<std::string>();
  m.config_hash = j.at("config_hash").get<std::string>();
  m.declared_counts = j.at("counts");
  for (const auto& s : j.at("shards")) {
    ShardRecord r;
    r.path = s.at("path").get<std::string>();
    r.size_bytes = s.at("size_bytes").get<uint64_t>();
    if (!parse_hex64(s.at("xxh64").get<std::string>(), &r.xxh64))
      return invalid_argument("xxh64 is not 16 hex digits", {.path = path, .field = "shards/" + r.path});
    r.episodes = s.at("episodes").get<uint32_t>();
    r.frames = s.at("frames").get<uint64_t>();
    m.shards.push_back(std::move(r));
  }
  for (const auto& e : j.at("episodes")) {
    EpisodeRecord r;
    r.id = e.at("id").get<std::string>();
    r.dataset = e.at("dataset").get<std::string>();
    r.embodiment = e.at("embodiment").get<std::string>();
    r.shard = e.at("shard").get<uint32_t>();
    r.index = e.at("index").get<uint32_t>();
    r.frames = e.at("frames").get<uint32_t>();
    if (!parse_hex64(e.at("fingerprint").get<std::string>(), &r.fingerprint))
      return invalid_argument("fingerprint is not 16 hex digits",
                              {.path = path, .episode = r.id, .field = "fingerprint"});
    if (r.shard >= m.shards.size())
      return invalid_argument(fmt::format("episode refers to shard {} of {}", r.shard, m.shards.size()),
                              {.path = path, .episode = r.id, .field = "shard"});
    m.episodes.push_back(std::move(r));
  }
  auto stats = DatasetStats::from_json(j.at("statistics"));
  if (!stats.is_ok()) return Status(stats.status()).with_path(path);
  m.statistics = std::move(stats).value();
  return m;
}

Result<Manifest> Manifest::load(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(std::string text, read_file(path));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    return invalid_argument(std::string("manifest is not valid JSON: ") + e.what(), {.path = path});
  }
  return from_json(j, path);
}

Status Manifest::save(const std::string& path) const { return write_file_atomic(path, to_json().dump(1) + "\n"); }

Result<Manifest> merge_manifests(const std::vector<Manifest>& parts) {
  Manifest out;
  if (parts.empty()) return invalid_argument("no manifests to merge");
  out.tool_version = parts.front().tool_version;
  out.created_by = parts.front().created_by;
  out.config_hash = parts.front().config_hash;
  std::set<std::string> ids, paths;
  for (const auto& p : parts) {
    if (p.config_hash != out.config_hash)
      return invalid_argument("parts were converted with different configs (config_hash " + p.config_hash + " vs " +
                              out.config_hash + ")");
    const uint32_t base = uint32_t(out.shards.size());
    for (const auto& s : p.shards) {
      if (!paths.insert(s.path).second) return invalid_argument("shard " + s.path + " appears in two parts");
      out.shards.push_back(s);
    }
    for (auto e : p.episodes) {
      if (!ids.insert(e.id).second) return invalid_argument("episode appears in two parts", {.episode = e.id});
      e.shard += base;
      out.episodes.push_back(std::move(e));
    }
    GALA_RETURN_IF_ERROR(out.statistics.merge(p.statistics));
  }
  return out;
}

namespace {

// a dataset argument → its manifest file
std::filesystem::path manifest_file_of(const std::string& input) {
  namespace fs = std::filesystem;
  const fs::path p(input);
  return fs::is_directory(p) ? p / kManifestFileName : p;
}

}  // namespace

Result<Manifest> combine_datasets(const std::vector<std::string>& inputs, const std::string& out_dir) {
  namespace fs = std::filesystem;
  if (inputs.empty()) return invalid_argument("no datasets to combine");
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return io_error("cannot create the output folder: " + ec.message(), {.path = out_dir});
  const fs::path out = fs::weakly_canonical(fs::path(out_dir));
  for (const auto& entry : fs::directory_iterator(out, ec))
    if (entry.path().extension() == ".gshard")
      return invalid_argument("the output folder holds shards of its own; combine into an empty folder",
                              {.path = entry.path().string()});
  Manifest combined;
  combined.tool_version = version_string();
  combined.created_by = "gala-convert combine";
  std::string hashes;
  std::map<std::string, std::string> owner;  // episode id → input that has it
  std::set<std::string> shard_paths;
  for (const auto& input : inputs) {
    const fs::path file = manifest_file_of(input);
    const fs::path base = fs::weakly_canonical(file.parent_path().empty() ? fs::path(".") : file.parent_path());
    if (base == out) return invalid_argument("the output folder is one of the inputs", {.path = input});
    auto m = Manifest::load(file.string());
    if (!m.is_ok()) return Status(m.status()).with_path(file.string());
    hashes += m->config_hash + ",";
    const uint32_t first_shard = uint32_t(combined.shards.size());
    for (auto s : m->shards) {
      const fs::path absolute = fs::weakly_canonical(base / s.path);
      if (!shard_paths.insert(absolute.string()).second)
        return invalid_argument("shard appears in two inputs", {.path = absolute.string()});
      s.path = absolute.lexically_relative(out).generic_string();
      combined.shards.push_back(std::move(s));
    }
    for (auto e : m->episodes) {
      const auto [it, fresh] = owner.emplace(e.id, input);
      if (!fresh)
        return invalid_argument("episode is in two inputs, " + it->second + " and " + input,
                                {.path = input, .episode = e.id});
      e.shard += first_shard;
      combined.episodes.push_back(std::move(e));
    }
    GALA_RETURN_IF_ERROR(combined.statistics.merge(m->statistics));
  }
  combined.config_hash = hex64(xxh64(hashes));
  GALA_RETURN_IF_ERROR(combined.save((out / kManifestFileName).string()));
  return combined;
}

}  // namespace gala::shard
