// LeRobot datasets → episodes: meta/ (info.json, episodes, tasks, modality.json), an
// episode's Parquet rows as a JointLog for the joint-log binding, camera frames from the
// MP4s at the rows' timestamps.
#include "io/lerobot.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <mutex>
#include <set>
#include <unordered_map>

#include "core/file.h"
#include "core/log.h"
#include "io/lerobot_parquet.h"

namespace gala::io {

namespace fs = std::filesystem;
using nlohmann::json;

const LeRobotFeature* LeRobotDataset::feature(std::string_view key) const {
  for (const auto& f : features)
    if (f.key == key) return &f;
  return nullptr;
}

const LeRobotEpisodeMeta* LeRobotDataset::episode(int64_t index) const {
  const auto it = std::lower_bound(episodes.begin(), episodes.end(), index,
                                   [](const LeRobotEpisodeMeta& e, int64_t i) { return e.index < i; });
  return it != episodes.end() && it->index == index ? &*it : nullptr;
}

namespace {

// ---------------------------------------------------------------------------------------
// meta/

/// A value for a path template field: a number (with its format spec) or a string.
struct TemplateValue {
  std::string name;
  int64_t number = 0;
  std::string text;
  bool is_text = false;
};

/// Python's str.format for the fields LeRobot's path templates use: {name} and
/// {name:0Nd}. Errors: an unknown field or spec, naming the template's key.
Result<std::string> format_template(const std::string& tmpl, const std::vector<TemplateValue>& values,
                                    const std::string& key, const std::string& path) {
  std::string out;
  for (size_t i = 0; i < tmpl.size(); ++i) {
    if (tmpl[i] != '{') {
      out += tmpl[i];
      continue;
    }
    const size_t end = tmpl.find('}', i);
    if (end == std::string::npos)
      return invalid_argument("unclosed '{' in path template '" + tmpl + "'", {.path = path, .field = key});
    const std::string field = tmpl.substr(i + 1, end - i - 1);
    const size_t colon = field.find(':');
    const std::string name = field.substr(0, colon);
    const std::string spec = colon == std::string::npos ? "" : field.substr(colon + 1);
    const auto v = std::find_if(values.begin(), values.end(), [&](const TemplateValue& x) { return x.name == name; });
    if (v == values.end())
      return invalid_argument("unknown field '{" + name + "}' in path template '" + tmpl + "'",
                              {.path = path, .field = key});
    if (v->is_text) {
      if (!spec.empty())
        return invalid_argument("format '" + spec + "' of a text field in '" + tmpl + "'", {.path = path, .field = key});
      out += v->text;
    } else {
      int width = 0;
      if (!spec.empty()) {
        // [0]<width>d
        std::string_view s(spec);
        if (s.back() != 'd')
          return invalid_argument("format '" + spec + "' in '" + tmpl + "' is not [0]<width>d",
                                  {.path = path, .field = key});
        s.remove_suffix(1);
        if (!s.empty() && s.front() == '0') s.remove_prefix(1);
        if (!s.empty() && std::from_chars(s.data(), s.data() + s.size(), width).ptr != s.data() + s.size())
          return invalid_argument("format '" + spec + "' in '" + tmpl + "' is not [0]<width>d",
                                  {.path = path, .field = key});
      }
      out += fmt::format("{:0{}d}", v->number, width);
    }
    i = end;
  }
  return out;
}

Status meta_error(const std::string& what, const std::string& path, const std::string& key) {
  return invalid_argument(what, {.path = path, .field = key});
}

Result<json> read_json(const fs::path& file) {
  const std::string p = file.string();
  auto text = read_file(p);
  if (!text.is_ok()) return not_found("file not found", {.path = p});
  try {
    return json::parse(*text);
  } catch (const json::exception& e) {
    return invalid_argument(std::string("not valid JSON: ") + e.what(), {.path = p});
  }
}

/// info.json's `key` as a string (required) or empty when absent and optional.
Result<std::string> info_string(const json& j, const std::string& key, const std::string& path, bool required) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) {
    if (required) return meta_error("missing key '" + key + "'", path, "/" + key);
    return std::string();
  }
  if (!it->is_string()) return meta_error("expected a string", path, "/" + key);
  return it->get<std::string>();
}

/// A feature's element names: a flat list of strings, or a mapping whose one value is one.
std::vector<std::string> feature_names(const json& names) {
  std::vector<std::string> out;
  const json* list = &names;
  if (names.is_object() && names.size() == 1) list = &names.begin().value();
  if (!list->is_array()) return out;
  for (const auto& n : *list) {
    if (!n.is_string()) return {};
    out.push_back(n.get<std::string>());
  }
  return out;
}

Status parse_features(const json& info, const std::string& path, LeRobotDataset& ds) {
  const auto it = info.find("features");
  if (it == info.end() || !it->is_object()) return meta_error("missing object 'features'", path, "/features");
  for (const auto& [key, f] : it->items()) {
    const std::string at = "/features/" + key;
    if (!f.is_object() || !f.contains("dtype") || !f["dtype"].is_string())
      return meta_error("expected an object with a string 'dtype'", path, at);
    LeRobotFeature feat;
    feat.key = key;
    feat.dtype = f["dtype"].get<std::string>();
    if (f.contains("shape")) {
      if (!f["shape"].is_array()) return meta_error("expected a list of integers", path, at + "/shape");
      for (const auto& d : f["shape"]) {
        if (!d.is_number_integer()) return meta_error("expected a list of integers", path, at + "/shape");
        feat.shape.push_back(d.get<int64_t>());
      }
    }
    if (f.contains("names") && !f["names"].is_null()) feat.names = feature_names(f["names"]);
    if (feat.dtype == "video") ds.video_keys.push_back(key);
    ds.features.push_back(std::move(feat));
  }
  return Status::ok();
}

/// Calls `fn(object, line number)` for each non-blank line of JSON-lines `text` read from
/// `path`; a line that is not JSON is an error naming its number.
Status for_each_json_line(const std::string& text, const std::string& path,
                          const std::function<Status(const json&, int64_t)>& fn) {
  int64_t line_no = 0;
  for (size_t at = 0; at < text.size();) {
    size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    json j;
    try {
      j = json::parse(line);
    } catch (const json::exception& e) {
      return invalid_argument(fmt::format("line {} is not valid JSON: {}", line_no, e.what()), {.path = path});
    }
    GALA_RETURN_IF_ERROR(fn(j, line_no));
  }
  return Status::ok();
}

/// meta/tasks.jsonl (v2) into ds.tasks.
Status read_tasks_jsonl(const fs::path& file, LeRobotDataset& ds) {
  const std::string p = file.string();
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return Status::ok();  // v2.0 keeps the tasks in episodes.jsonl only
  GALA_ASSIGN_OR_RETURN(const std::string text, read_file(p));
  return for_each_json_line(text, p, [&](const json& j, int64_t line_no) -> Status {
    if (!j.is_object() || !j.contains("task_index") || !j["task_index"].is_number_integer() || !j.contains("task") ||
        !j["task"].is_string())
      return invalid_argument(fmt::format("line {}: expected {{\"task_index\": <int>, \"task\": <string>}}", line_no),
                              {.path = p});
    ds.tasks[j["task_index"].get<int64_t>()] = j["task"].get<std::string>();
    return Status::ok();
  });
}

/// meta/episodes.jsonl (v2): one line per episode.
Status read_episodes_jsonl(const fs::path& file, const json& info, const std::string& info_path, LeRobotDataset& ds) {
  const std::string p = file.string();
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return not_found("episodes file not found", {.path = p});
  GALA_ASSIGN_OR_RETURN(const std::string data_path, info_string(info, "data_path", info_path, true));
  GALA_ASSIGN_OR_RETURN(const std::string video_path, info_string(info, "video_path", info_path, false));
  if (!ds.video_keys.empty() && video_path.empty())
    return meta_error("missing key 'video_path' (the dataset has video features)", info_path, "/video_path");
  const int64_t chunks_size = info.value("chunks_size", int64_t(1000));
  if (chunks_size <= 0) return meta_error("expected a positive integer", info_path, "/chunks_size");
  GALA_ASSIGN_OR_RETURN(const std::string text, read_file(p));
  return for_each_json_line(text, p, [&](const json& j, int64_t line_no) -> Status {
    if (!j.is_object() || !j.contains("episode_index") || !j["episode_index"].is_number_integer() ||
        !j.contains("length") || !j["length"].is_number_integer())
      return invalid_argument(
          fmt::format("line {}: expected {{\"episode_index\": <int>, \"length\": <int>, \"tasks\": [...]}}", line_no),
          {.path = p});
    LeRobotEpisodeMeta e;
    e.index = j["episode_index"].get<int64_t>();
    e.length = j["length"].get<int64_t>();
    if (j.contains("tasks") && j["tasks"].is_array())
      for (const auto& t : j["tasks"])
        if (t.is_string()) e.tasks.push_back(t.get<std::string>());
    const int64_t chunk = e.index / chunks_size;
    GALA_ASSIGN_OR_RETURN(
        const std::string data,
        format_template(data_path, {{"episode_chunk", chunk}, {"episode_index", e.index}, {"chunk_index", chunk}},
                        "/data_path", info_path));
    e.data_file = ds.root / data;
    for (const auto& key : ds.video_keys) {
      GALA_ASSIGN_OR_RETURN(const std::string video,
                            format_template(video_path,
                                            {{"episode_chunk", chunk},
                                             {"episode_index", e.index},
                                             {"chunk_index", chunk},
                                             {.name = "video_key", .text = key, .is_text = true}},
                                            "/video_path", info_path));
      e.videos.push_back({key, ds.root / video, 0.0, -1.0});
    }
    ds.episodes.push_back(std::move(e));
    return Status::ok();
  });
}

/// The integer in `column` at `row`, or an error naming the file and column.
Result<int64_t> int_at(const ParquetTable& t, const std::string& column, int64_t row) {
  const ParquetColumn* c = t.find(column);
  if (!c || c->kind != ParquetColumn::Kind::kNumber)
    return invalid_argument("column '" + column + "' is not a number column", {.path = t.path, .field = column});
  const double v = c->numbers[size_t(row)];
  if (!std::isfinite(v) || v != std::floor(v))
    return invalid_argument(fmt::format("row {}: '{}' is not an integer ({})", row, column, v),
                            {.path = t.path, .field = column});
  return int64_t(v);
}

/// meta/episodes/*/*.parquet (v3): one row per episode, many files.
Status read_episodes_parquet(const json& info, const std::string& info_path, LeRobotDataset& ds) {
  const fs::path dir = ds.root / "meta" / "episodes";
  std::error_code ec;
  std::vector<fs::path> files;
  if (fs::is_directory(dir, ec))
    for (const auto& entry : fs::recursive_directory_iterator(dir, ec))
      if (entry.is_regular_file() && entry.path().extension() == ".parquet") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) return not_found("no episode metadata (meta/episodes/chunk-*/file-*.parquet)", {.path = dir});
  GALA_ASSIGN_OR_RETURN(const std::string data_path, info_string(info, "data_path", info_path, true));
  GALA_ASSIGN_OR_RETURN(const std::string video_path, info_string(info, "video_path", info_path, false));
  if (!ds.video_keys.empty() && video_path.empty())
    return meta_error("missing key 'video_path' (the dataset has video features)", info_path, "/video_path");
  for (const auto& file : files) {
    GALA_ASSIGN_OR_RETURN(const ParquetSchema schema, read_parquet_schema(file));
    std::vector<std::string> want = {"episode_index", "length", "data/chunk_index", "data/file_index"};
    for (const char* optional : {"tasks", "dataset_from_index", "dataset_to_index"})
      if (schema.has(optional)) want.push_back(optional);
    for (const auto& key : ds.video_keys)
      for (const char* part : {"chunk_index", "file_index", "from_timestamp", "to_timestamp"})
        want.push_back("videos/" + key + "/" + part);
    GALA_ASSIGN_OR_RETURN(const ParquetTable t, read_parquet(file, {.columns = want}));
    const ParquetColumn* tasks = t.find("tasks");
    for (int64_t r = 0; r < t.rows; ++r) {
      LeRobotEpisodeMeta e;
      GALA_ASSIGN_OR_RETURN(e.index, int_at(t, "episode_index", r));
      GALA_ASSIGN_OR_RETURN(e.length, int_at(t, "length", r));
      GALA_ASSIGN_OR_RETURN(const int64_t chunk, int_at(t, "data/chunk_index", r));
      GALA_ASSIGN_OR_RETURN(const int64_t fidx, int_at(t, "data/file_index", r));
      if (t.find("dataset_from_index")) {
        GALA_ASSIGN_OR_RETURN(e.dataset_from, int_at(t, "dataset_from_index", r));
      }
      if (t.find("dataset_to_index")) {
        GALA_ASSIGN_OR_RETURN(e.dataset_to, int_at(t, "dataset_to_index", r));
      }
      if (tasks && tasks->kind == ParquetColumn::Kind::kStringList) e.tasks = tasks->string_lists[size_t(r)];
      if (tasks && tasks->kind == ParquetColumn::Kind::kString) e.tasks = {tasks->strings[size_t(r)]};
      GALA_ASSIGN_OR_RETURN(
          const std::string data,
          format_template(data_path, {{"chunk_index", chunk}, {"file_index", fidx}}, "/data_path", info_path));
      e.data_file = ds.root / data;
      for (const auto& key : ds.video_keys) {
        const std::string pre = "videos/" + key + "/";
        GALA_ASSIGN_OR_RETURN(const int64_t vc, int_at(t, pre + "chunk_index", r));
        GALA_ASSIGN_OR_RETURN(const int64_t vf, int_at(t, pre + "file_index", r));
        GALA_ASSIGN_OR_RETURN(const std::string video,
                              format_template(video_path,
                                              {{"chunk_index", vc},
                                               {"file_index", vf},
                                               {.name = "video_key", .text = key, .is_text = true}},
                                              "/video_path", info_path));
        const double from = t.find(pre + "from_timestamp")->numbers[size_t(r)];
        const double to = t.find(pre + "to_timestamp")->numbers[size_t(r)];
        if (!std::isfinite(from) || from < 0)
          return invalid_argument(fmt::format("row {}: from_timestamp is {}", r, from),
                                  {.path = t.path, .field = pre + "from_timestamp"});
        e.videos.push_back({key, ds.root / video, from, std::isfinite(to) ? to : -1.0});
      }
      ds.episodes.push_back(std::move(e));
    }
  }
  return Status::ok();
}

/// meta/tasks.parquet (v3): task_index and the task text (column "task", or the pandas
/// index LeRobot writes it as).
Status read_tasks_parquet(const fs::path& file, LeRobotDataset& ds) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return not_found("tasks file not found", {.path = file.string()});
  GALA_ASSIGN_OR_RETURN(const ParquetSchema schema, read_parquet_schema(file));
  std::string text_column;
  for (const char* c : {"task", "__index_level_0__"})
    if (schema.has(c)) {
      text_column = c;
      break;
    }
  if (text_column.empty())
    return not_found("missing column 'task' (the task text)", {.path = file.string(), .field = "task"});
  GALA_ASSIGN_OR_RETURN(const ParquetTable t, read_parquet(file, {.columns = {"task_index", text_column}}));
  const ParquetColumn* text = t.find(text_column);
  if (text->kind != ParquetColumn::Kind::kString)
    return invalid_argument("column '" + text_column + "' is not text (" + text->type + ")",
                            {.path = t.path, .field = text_column});
  for (int64_t r = 0; r < t.rows; ++r) {
    GALA_ASSIGN_OR_RETURN(const int64_t i, int_at(t, "task_index", r));
    ds.tasks[i] = text->strings[size_t(r)];
  }
  return Status::ok();
}

// ---------------------------------------------------------------------------------------
// episode rows

/// Columns that are bookkeeping, not data.
bool bookkeeping(const std::string& key, const LeRobotColumns& c) {
  static const std::set<std::string> kKeys = {"timestamp", "frame_index", "episode_index", "index", "task_index"};
  return kKeys.count(key) || key == c.task_column || key.rfind("next.", 0) == 0;
}

bool numeric_dtype(const std::string& dtype) {
  static const std::set<std::string> kTypes = {"float16", "float32", "float64", "int8",   "int16", "int32",
                                               "int64",   "uint8",   "uint16",  "uint32", "uint64", "bool"};
  return kTypes.count(dtype) > 0;
}

/// The slices for the dataset, if any.
const Modality* slices_for(const LeRobotDataset& ds, const LeRobotColumns& c) {
  if (c.modality) return &*c.modality;
  if (c.dataset_modality && ds.modality) return &*ds.modality;
  return nullptr;
}

/// Names of a column's `width` values.
Result<std::vector<std::string>> value_names(const LeRobotDataset& ds, const LeRobotFeature& f, int64_t width,
                                             bool is_list, const LeRobotColumns& c) {
  const bool state = f.key == c.state_vector, action = f.key == c.action_vector;
  if (!is_list) return std::vector<std::string>{action ? "action." + f.key : f.key};
  if (const Modality* m = slices_for(ds, c); m && (state || action)) {
    auto names = state ? slice_names(m->state, width, "", f.key) : slice_names(m->action, width, "action.", f.key);
    if (!names.is_ok()) return Status(names.status()).with_field(f.key);
    return names;
  }
  std::vector<std::string> out;
  const bool named = c.feature_names && int64_t(f.names.size()) == width;
  for (int64_t i = 0; i < width; ++i) {
    const std::string elem = named ? f.names[size_t(i)] : std::to_string(i);
    if (state && named)
      out.push_back(elem);
    else if (action)
      out.push_back((f.key == "action" ? std::string("action.") : "action." + f.key + ".") + elem);
    else
      out.push_back(f.key + "." + elem);
  }
  return out;
}

/// The row range [first, end) of `episode` in its data file: v2 the whole file, v3 the
/// run of rows whose episode_index is the episode's (contiguous).
Result<std::pair<int64_t, int64_t>> episode_rows(const LeRobotDataset& ds, const LeRobotEpisodeMeta& e,
                                                 const ParquetSchema& schema) {
  if (!ds.v3()) return std::pair<int64_t, int64_t>{0, schema.rows};
  if (!schema.has("episode_index"))
    return not_found("missing column 'episode_index'", {.path = schema.path, .field = "episode_index"});
  GALA_ASSIGN_OR_RETURN(const ParquetTable t, read_parquet(e.data_file, {.columns = {"episode_index"}}));
  const auto& idx = t.columns.front().numbers;
  int64_t first = -1, end = -1;
  for (int64_t r = 0; r < t.rows; ++r) {
    if (idx[size_t(r)] != double(e.index)) continue;
    if (first < 0) {
      first = r;
    } else if (end != r) {
      return invalid_argument(
          fmt::format("the rows of episode {} are not contiguous (rows {} … {}, then {})", e.index, first, end - 1, r),
          {.path = t.path, .field = "episode_index"});
    }
    end = r + 1;
  }
  if (first < 0)
    return not_found(fmt::format("no rows of episode {}", e.index), {.path = t.path, .field = "episode_index"});
  return std::pair<int64_t, int64_t>{first, end};
}

/// The language of the rows: the tasks of their task indices in order of appearance.
std::string rows_language(const LeRobotDataset& ds, const LeRobotEpisodeMeta& e, const ParquetColumn* tasks,
                          const std::string& path) {
  std::vector<std::string> seen;
  if (tasks && tasks->kind == ParquetColumn::Kind::kNumber) {
    std::set<int64_t> done;
    for (double v : tasks->numbers) {
      if (!std::isfinite(v) || !done.insert(int64_t(v)).second) continue;
      const auto it = ds.tasks.find(int64_t(v));
      if (it == ds.tasks.end()) {
        log::warn("{}, episode {}: task index {} is not in the dataset's tasks", path, e.index, int64_t(v));
        continue;
      }
      seen.push_back(it->second);
    }
  }
  if (seen.empty()) seen = e.tasks;
  std::string out;
  for (const auto& s : seen) out += (out.empty() ? "" : "; ") + s;
  return out;
}

std::mutex g_cache_mu;
std::unordered_map<std::string, std::shared_ptr<const LeRobotDataset>> g_cache;

/// "ego_view" for "observation.images.ego_view".
std::string stream_name(const std::string& key) {
  static const std::string kPrefix = "observation.images.";
  return key.rfind(kPrefix, 0) == 0 ? key.substr(kPrefix.size()) : key;
}

}  // namespace

Result<LeRobotDataset> load_lerobot_dataset(const fs::path& root_in) {
  fs::path root = root_in.lexically_normal();
  if (root.filename().empty()) root = root.parent_path();  // "data/ds/" → "data/ds"
  const fs::path info_file = root / "meta" / "info.json";
  const std::string ip = info_file.string();
  std::error_code ec;
  if (!fs::is_regular_file(info_file, ec))
    return not_found("not a LeRobot dataset: meta/info.json not found", {.path = ip});
  GALA_ASSIGN_OR_RETURN(const json info, read_json(info_file));
  if (!info.is_object()) return meta_error("expected a JSON object", ip, "/");
  LeRobotDataset ds;
  ds.root = root;
  ds.name = root.filename().string();
  GALA_ASSIGN_OR_RETURN(ds.version, info_string(info, "codebase_version", ip, true));
  if (ds.version != "v2.0" && ds.version != "v2.1" && ds.version != "v3.0")
    return unsupported("codebase_version '" + ds.version + "' is not v2.0, v2.1 or v3.0",
                       {.path = ip, .field = "/codebase_version"});
  if (!info.contains("fps") || !info["fps"].is_number() || !(info["fps"].get<double>() > 0))
    return meta_error("missing or non-positive 'fps'", ip, "/fps");
  ds.fps = info["fps"].get<double>();
  GALA_ASSIGN_OR_RETURN(ds.robot_type, info_string(info, "robot_type", ip, false));
  GALA_RETURN_IF_ERROR(parse_features(info, ip, ds));
  if (ds.v3()) {
    GALA_RETURN_IF_ERROR(read_episodes_parquet(info, ip, ds));
    GALA_RETURN_IF_ERROR(read_tasks_parquet(root / "meta" / "tasks.parquet", ds));
  } else {
    GALA_RETURN_IF_ERROR(read_episodes_jsonl(root / "meta" / "episodes.jsonl", info, ip, ds));
    GALA_RETURN_IF_ERROR(read_tasks_jsonl(root / "meta" / "tasks.jsonl", ds));
  }
  std::sort(ds.episodes.begin(), ds.episodes.end(),
            [](const LeRobotEpisodeMeta& a, const LeRobotEpisodeMeta& b) { return a.index < b.index; });
  for (size_t i = 1; i < ds.episodes.size(); ++i)
    if (ds.episodes[i].index == ds.episodes[i - 1].index)
      return invalid_argument(fmt::format("episode {} is listed twice", ds.episodes[i].index),
                              {.path = (root / "meta").string(), .field = "episode_index"});
  const fs::path modality = root / "meta" / "modality.json";
  if (fs::is_regular_file(modality, ec)) {
    GALA_ASSIGN_OR_RETURN(ds.modality, load_modality(modality));
  }
  return ds;
}

Result<std::shared_ptr<const LeRobotDataset>> lerobot_dataset_cached(const fs::path& root) {
  const std::string key = fs::absolute(root).lexically_normal().string();
  {
    std::lock_guard<std::mutex> lock(g_cache_mu);
    if (const auto it = g_cache.find(key); it != g_cache.end()) return it->second;
  }
  GALA_ASSIGN_OR_RETURN(LeRobotDataset ds, load_lerobot_dataset(root));
  auto shared = std::make_shared<const LeRobotDataset>(std::move(ds));
  std::lock_guard<std::mutex> lock(g_cache_mu);
  return g_cache.emplace(key, std::move(shared)).first->second;
}

Result<JointLog> read_lerobot_joint_log(const LeRobotDataset& ds, int64_t index, const LeRobotColumns& c) {
  const LeRobotEpisodeMeta* e = ds.episode(index);
  if (!e)
    return not_found(fmt::format("no episode {} in the dataset ({} episodes)", index, ds.episodes.size()),
                     {.path = ds.root.string()});
  const std::string p = e->data_file.string();
  GALA_ASSIGN_OR_RETURN(const ParquetSchema schema, read_parquet_schema(e->data_file));
  GALA_ASSIGN_OR_RETURN(const auto rows, episode_rows(ds, *e, schema));
  // the columns: timestamp, the task indices, every numeric feature
  std::vector<std::string> want = {"timestamp"};
  if (!schema.has("timestamp")) return not_found("missing column 'timestamp'", {.path = p, .field = "timestamp"});
  if (schema.has(c.task_column)) want.push_back(c.task_column);
  std::vector<const LeRobotFeature*> features;
  for (const auto& f : ds.features) {
    if (!numeric_dtype(f.dtype) || bookkeeping(f.key, c)) continue;
    if (!schema.has(f.key))
      return not_found("missing column '" + f.key + "' (a feature of meta/info.json)", {.path = p, .field = f.key});
    features.push_back(&f);
    want.push_back(f.key);
  }
  GALA_ASSIGN_OR_RETURN(const ParquetTable t, read_parquet(e->data_file, {.columns = want,
                                                                          .first_row = rows.first,
                                                                          .num_rows = rows.second - rows.first}));
  if (t.rows != e->length)
    return invalid_argument(
        fmt::format("episode {} has {} rows in the data file, its metadata says {} frames", index, t.rows, e->length),
        {.path = p});
  JointLog log;
  log.path = p;
  log.format = "lerobot";
  log.time_name = "timestamp";
  const ParquetColumn* ts = t.find("timestamp");
  if (ts->kind != ParquetColumn::Kind::kNumber)
    return invalid_argument("column 'timestamp' is not a number column (" + ts->type + ")",
                            {.path = p, .field = "timestamp"});
  log.time_s = ts->numbers;
  // per feature: its values' names and where they are
  struct Block {
    const ParquetColumn* col;
    size_t first;
  };
  std::vector<Block> blocks;
  for (const LeRobotFeature* f : features) {
    const ParquetColumn* col = t.find(f->key);
    const bool is_list = col->kind == ParquetColumn::Kind::kNumberList;
    if (!is_list && col->kind != ParquetColumn::Kind::kNumber)
      return invalid_argument("column '" + f->key + "' is not numeric (" + col->type + ")",
                              {.path = p, .field = f->key});
    int64_t expected = 1;
    for (int64_t d : f->shape) expected *= d;
    if (is_list && !f->shape.empty() && col->width != expected)
      return invalid_argument(fmt::format("column '{}' has {} values per row, meta/info.json's shape says {}", f->key,
                                          col->width, expected),
                              {.path = p, .field = f->key});
    GALA_ASSIGN_OR_RETURN(auto names, value_names(ds, *f, col->width, is_list, c));
    if (!names.empty()) {
      if (f->key == c.state_vector) log.native_state = names;
      if (f->key == c.action_vector) log.native_action = names;
    }
    blocks.push_back({col, log.names.size()});
    log.names.insert(log.names.end(), names.begin(), names.end());
  }
  std::set<std::string> seen;
  for (const auto& n : log.names)
    if (!seen.insert(n).second)
      return invalid_argument("two values are both named '" + n + "'", {.path = p, .field = n});
  const size_t C = log.names.size();
  log.values.resize(size_t(t.rows) * C);
  for (const auto& b : blocks) {
    const size_t w = size_t(b.col->width);
    for (int64_t r = 0; r < t.rows; ++r)
      std::copy_n(b.col->numbers.data() + size_t(r) * w, w, log.values.data() + size_t(r) * C + b.first);
  }
  log.language = rows_language(ds, *e, t.find(c.task_column), p);
  log.attributes = {{"root", ds.root.string()},
                    {"codebase_version", ds.version},
                    {"episode_index", index},
                    {"data_file", e->data_file.lexically_relative(ds.root).string()},
                    {"rows", {rows.first, rows.second}},
                    {"fps", ds.fps},
                    {"tasks", e->tasks}};
  if (!ds.robot_type.empty()) log.attributes["robot_type"] = ds.robot_type;
  if (slices_for(ds, c)) log.attributes["modality"] = c.modality ? "given" : "meta/modality.json";
  return log;
}

namespace {

bool wants_camera(const LeRobotOptions& o, const std::string& key) {
  if (o.cameras.empty()) return true;
  return std::any_of(o.cameras.begin(), o.cameras.end(),
                     [&](const std::string& w) { return w == key || w == stream_name(key); });
}

/// Every wanted camera's stream, at the episode's timestamps (seconds as logged).
Result<json> add_cameras(const LeRobotDataset& ds, const LeRobotEpisodeMeta& e, const LeRobotOptions& o,
                         const std::vector<double>& times, shard::Episode& ep) {
  json attrs = json::object();
  for (const auto& want : o.cameras)
    if (std::none_of(ds.video_keys.begin(), ds.video_keys.end(),
                     [&](const std::string& k) { return want == k || want == stream_name(k); }))
      return not_found("camera '" + want + "' is not a video feature of the dataset", {.path = ds.root.string()});
  for (const auto& v : e.videos) {
    if (!wants_camera(o, v.key)) continue;
    std::error_code ec;
    if (!fs::is_regular_file(v.file, ec)) {
      if (!o.cameras.empty()) return not_found("video of camera '" + v.key + "' not found", {.path = v.file.string()});
      log::warn("{}, episode {}: video of camera '{}' not found ({}); camera skipped", e.data_file.string(), ep.id,
                v.key, v.file.string());
      continue;
    }
    std::vector<double> at(times.size());
    for (size_t f = 0; f < times.size(); ++f) at[f] = v.from_s + times[f];
    auto video = read_video_jpeg_at(v.file, at, o.video_tolerance_s, o.video);
    if (!video.is_ok()) return Status(video.status()).with_field(v.key);
    double worst = 0;
    for (size_t f = 0; f < at.size(); ++f) worst = std::max(worst, std::abs(video->frame_time_s[f] - at[f]));
    shard::CameraStream s;
    s.name = stream_name(v.key);
    s.width = video->width;
    s.height = video->height;
    s.jpeg = std::move(video->jpeg);
    attrs[s.name] = {{"video_key", v.key},
                     {"video", v.file.lexically_relative(ds.root).string()},
                     {"from_timestamp", v.from_s},
                     {"source_width", video->source_width},
                     {"source_height", video->source_height},
                     {"max_time_error_s", worst},
                     {"intrinsics", "unknown (zeros)"},
                     {"pose", "unknown"}};
    ep.cameras.push_back(std::move(s));
  }
  return attrs;
}

}  // namespace

Result<shard::Episode> read_lerobot_episode(const LeRobotDataset& ds, int64_t index, const LeRobotOptions& o) {
  const std::string id = fmt::format("{}_episode_{:06d}", o.id_prefix.empty() ? ds.name : o.id_prefix, index);
  auto log = read_lerobot_joint_log(ds, index, o.columns);
  if (!log.is_ok()) return Status(log.status()).with_episode(id);
  JointEpisodeOptions eo = o.episode;
  eo.episode_id = id;
  if (!(eo.fps > 0)) eo.fps = ds.fps;
  if (eo.dataset.empty()) eo.dataset = ds.name;
  GALA_ASSIGN_OR_RETURN(shard::Episode ep, joint_log_episode(*log, eo));
  const LeRobotEpisodeMeta& e = *ds.episode(index);
  ep.source_path = e.data_file.string();
  ep.attributes["source_format"] = "lerobot";
  ep.attributes["lerobot"] = std::move(ep.attributes["log_attributes"]);
  ep.attributes.erase("log_attributes");
  if (o.images) {
    auto cams = add_cameras(ds, e, o, log->time_s, ep);
    if (!cams.is_ok()) return Status(cams.status()).with(ErrorContext{.path = ep.source_path, .episode = id});
    if (!cams->empty()) ep.attributes["cameras"] = *cams;
    if (Status st = ep.check_shapes(); !st) return st.with_episode(id);
  }
  return ep;
}

Result<shard::Episode> read_lerobot_input(const std::string& input, const LeRobotOptions& o) {
  GALA_ASSIGN_OR_RETURN(const LeRobotEpisodeRef ref, parse_lerobot_episode_input(input));
  GALA_ASSIGN_OR_RETURN(const auto ds, lerobot_dataset_cached(ref.root));
  if (ref.episode < 0)
    return invalid_argument("the dataset's metadata could not be read when the batch was listed; run it again",
                            {.path = input});
  return read_lerobot_episode(*ds, ref.episode, o);
}

std::string lerobot_episode_input(const fs::path& root, int64_t episode) {
  return fmt::format("{}#episode_{:06d}", root.string(), episode);
}

Result<LeRobotEpisodeRef> parse_lerobot_episode_input(std::string_view input) {
  const size_t at = input.rfind("#episode_");
  if (at == std::string_view::npos) return LeRobotEpisodeRef{fs::path(std::string(input)), -1};
  int64_t index = -1;
  const std::string_view digits = input.substr(at + 9);
  const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), index);
  if (r.ec != std::errc() || r.ptr != digits.data() + digits.size() || digits.empty() || index < 0)
    return invalid_argument("not a LeRobot episode input (expected <dataset folder>#episode_<index>)",
                            {.path = std::string(input)});
  return LeRobotEpisodeRef{fs::path(std::string(input.substr(0, at))), index};
}

Result<std::vector<std::string>> lerobot_episode_inputs(const std::vector<std::string>& roots,
                                                        const std::vector<int64_t>& only) {
  std::vector<std::string> out;
  std::set<int64_t> found;
  for (const auto& r : roots) {
    fs::path root = fs::path(r).lexically_normal();
    if (root.filename().empty()) root = root.parent_path();
    if (root.filename() == "info.json" && root.parent_path().filename() == "meta") root = root.parent_path().parent_path();
    auto ds = lerobot_dataset_cached(root);
    if (!ds.is_ok()) {
      // the folder itself becomes the input: converting it reports the error as a
      // failed input, and the other datasets go on
      log::warn("{}", ds.status().to_string());
      out.push_back(root.string());
      continue;
    }
    for (const auto& e : (*ds)->episodes) {
      if (!only.empty() && std::find(only.begin(), only.end(), e.index) == only.end()) continue;
      found.insert(e.index);
      out.push_back(lerobot_episode_input((*ds)->root, e.index));
    }
  }
  for (int64_t i : only)
    if (!found.count(i)) return not_found(fmt::format("no dataset has episode {}", i));
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace gala::io
