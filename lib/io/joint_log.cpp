// Joint logs (CSV, HDF5 + descriptor, modality slices) → episodes with per-side clouds,
// and the limit policy shared with the DROID reader.
#include "io/joint_log.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <unordered_map>

#include "core/file.h"
#include "core/log.h"
#include "geometry/transform.h"
#include "io/hdf5_util.h"

namespace gala::io {

namespace emb = gala::embodiment;

// ---------------------------------------------------------------------------------------
// limits, units

Result<LimitPolicy> parse_limit_policy(std::string_view text) {
  if (text == "clamp") return LimitPolicy::kClamp;
  if (text == "reject") return LimitPolicy::kReject;
  return usage_error("limit policy '" + std::string(text) + "' is not clamp or reject");
}

Status enforce_limits(const emb::Embodiment& e, std::span<double> q, const LimitOptions& o, int64_t frame,
                      std::optional<Side> side, const std::function<std::string(const std::string&)>& field_of,
                      LimitTally* tally) {
  const auto v = e.limit_violations(q, o.tolerance);
  if (!v.empty()) {
    const auto& x = v.front();
    const std::string what =
        fmt::format("joint '{}' = {:.6g} outside [{:.6g}, {:.6g}]", x.joint, x.value, x.lower, x.upper);
    if (o.policy == LimitPolicy::kReject) {
      const ErrorContext w{.frame = frame, .side = side, .field = field_of ? field_of(x.joint) : x.joint};
      return invalid_argument(what, w);
    }
    if (tally) {
      tally->values += int64_t(v.size());
      tally->frames += 1;
      if (tally->first.empty())
        tally->first =
            fmt::format("frame {}{}, {}", frame, side ? std::string(", side ") + to_string(*side) : "", what);
    }
  }
  e.clamp_to_limits(q);
  return Status::ok();
}

void warn_clamped(const LimitTally& t, const std::string& path, const std::string& episode) {
  if (t.values == 0) return;
  log::warn("{}, episode {}: clamped {} joint values in {} frames into their limits (first: {})", path, episode,
            t.values, t.frames, t.first);
}

Result<TimeUnit> parse_time_unit(std::string_view text) {
  if (text == "s") return TimeUnit::kSeconds;
  if (text == "ms") return TimeUnit::kMilliseconds;
  if (text == "us") return TimeUnit::kMicroseconds;
  if (text == "ns") return TimeUnit::kNanoseconds;
  return usage_error("time unit '" + std::string(text) + "' is not s, ms, us or ns");
}

double seconds_per(TimeUnit u) {
  switch (u) {
    case TimeUnit::kSeconds:
      return 1.0;
    case TimeUnit::kMilliseconds:
      return 1e-3;
    case TimeUnit::kMicroseconds:
      return 1e-6;
    case TimeUnit::kNanoseconds:
      return 1e-9;
  }
  return 1.0;
}

int JointLog::find(std::string_view name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return int(i);
  return -1;
}

// ---------------------------------------------------------------------------------------
// modality.json

namespace {

Result<std::vector<ModalitySlice>> parse_slices(const nlohmann::json& group, const std::string& pointer,
                                                const std::string& path) {
  std::vector<ModalitySlice> out;
  if (!group.is_object())
    return invalid_argument(pointer + ": expected an object of {start, end} slices", {.path = path, .field = pointer});
  for (const auto& [key, v] : group.items()) {
    const std::string at = pointer + "/" + key;
    if (!v.is_object()) return invalid_argument(at + ": expected an object {start, end}", {.path = path, .field = at});
    if (!v.contains("start") || !v["start"].is_number_integer() || v["start"].get<int64_t>() < 0)
      return invalid_argument(at + "/start: expected an integer >= 0", {.path = path, .field = at + "/start"});
    const int start = v["start"].get<int>();
    if (!v.contains("end") || !v["end"].is_number_integer() || v["end"].get<int64_t>() <= start)
      return invalid_argument(at + "/end: expected an integer > start (" + std::to_string(start) + ")",
                              {.path = path, .field = at + "/end"});
    out.push_back({key, start, v["end"].get<int>()});
  }
  return out;
}

}  // namespace

Result<Modality> parse_modality(const std::string& text, const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    return invalid_argument(std::string("modality file is not valid JSON: ") + e.what(), {.path = path});
  }
  if (!j.is_object()) return invalid_argument("modality file: expected a JSON object", {.path = path});
  Modality m;
  // grouped (GR00T) form when a "state" or "action" group holds slice objects
  auto is_group = [&](const char* k) { return j.contains(k) && j[k].is_object() && !j[k].contains("start"); };
  if (is_group("state") || is_group("action")) {
    if (j.contains("state")) {
      GALA_ASSIGN_OR_RETURN(m.state, parse_slices(j["state"], "/state", path));
    }
    if (j.contains("action")) {
      GALA_ASSIGN_OR_RETURN(m.action, parse_slices(j["action"], "/action", path));
    }
  } else {
    GALA_ASSIGN_OR_RETURN(m.state, parse_slices(j, "", path));
  }
  return m;
}

Result<Modality> load_modality(const std::filesystem::path& path) {
  auto text = read_file(path.string());
  if (!text.is_ok()) return not_found("modality file not found", {.path = path.string()});
  return parse_modality(*text, path.string());
}

Result<std::vector<std::string>> slice_names(const std::vector<ModalitySlice>& slices, int64_t dims,
                                             const std::string& prefix, const std::string& vector) {
  std::vector<std::string> names(size_t(std::max<int64_t>(dims, 0)));
  std::vector<int> owner(names.size(), -1);
  for (size_t s = 0; s < slices.size(); ++s) {
    const ModalitySlice& sl = slices[s];
    if (sl.end > dims)
      return invalid_argument(fmt::format("modality slice '{}' [{}, {}) is beyond the {} values of '{}'", sl.key,
                                          sl.start, sl.end, dims, vector),
                              {.field = vector});
    for (int i = sl.start; i < sl.end; ++i) {
      if (owner[size_t(i)] >= 0)
        return invalid_argument(fmt::format("modality slices '{}' and '{}' overlap at value {} of '{}'",
                                            slices[size_t(owner[size_t(i)])].key, sl.key, i, vector),
                                {.field = vector});
      owner[size_t(i)] = int(s);
      names[size_t(i)] = prefix + sl.key + "." + std::to_string(i - sl.start);
    }
  }
  for (size_t i = 0; i < names.size(); ++i)
    if (owner[i] < 0) names[i] = prefix + vector + "." + std::to_string(i);
  return names;
}

// ---------------------------------------------------------------------------------------
// CSV

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  return s;
}

void split(std::string_view line, char delim, std::vector<std::string_view>* cells) {
  cells->clear();
  size_t at = 0;
  while (true) {
    const size_t next = line.find(delim, at);
    cells->push_back(trim(line.substr(at, next == std::string_view::npos ? std::string_view::npos : next - at)));
    if (next == std::string_view::npos) break;
    at = next + 1;
  }
}

bool parse_number(std::string_view s, double* out) {
  if (s.empty()) {
    *out = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

/// Index i when `name` is "<vector>.<i>" or "<vector>[<i>]", else -1.
int vector_index(std::string_view name, const std::string& vector) {
  if (vector.empty() || name.size() <= vector.size() + 1 || name.substr(0, vector.size()) != vector) return -1;
  std::string_view rest = name.substr(vector.size());
  if (rest.front() == '.') {
    rest.remove_prefix(1);
  } else if (rest.front() == '[' && rest.back() == ']') {
    rest = rest.substr(1, rest.size() - 2);
  } else {
    return -1;
  }
  int i = -1;
  const auto r = std::from_chars(rest.data(), rest.data() + rest.size(), i);
  if (r.ec != std::errc() || r.ptr != rest.data() + rest.size() || i < 0) return -1;
  return i;
}

/// Renames the columns of one vector by its modality slices; returns the renamed names in
/// vector order (empty when the log has no such columns).
Result<std::vector<std::string>> rename_vector(std::vector<std::string>* names, const std::string& vector,
                                               const std::vector<ModalitySlice>& slices, const std::string& prefix,
                                               const std::string& path) {
  std::vector<int> column_of;
  for (size_t c = 0; c < names->size(); ++c) {
    const int i = vector_index((*names)[c], vector);
    if (i < 0) continue;
    if (size_t(i) >= column_of.size()) column_of.resize(size_t(i) + 1, -1);
    column_of[size_t(i)] = int(c);
  }
  if (column_of.empty()) return std::vector<std::string>{};
  for (size_t i = 0; i < column_of.size(); ++i)
    if (column_of[i] < 0)
      return not_found(
          fmt::format("missing column '{}.{}' of the {}-value vector '{}'", vector, i, column_of.size(), vector),
          {.path = path, .field = vector + "." + std::to_string(i)});
  auto sliced = slice_names(slices, int64_t(column_of.size()), prefix, vector);
  if (!sliced.is_ok()) return Status(sliced.status()).with_path(path);
  for (size_t i = 0; i < column_of.size(); ++i) (*names)[size_t(column_of[i])] = (*sliced)[i];
  return std::move(sliced).value();
}

Status check_unique(const std::vector<std::string>& names, const std::string& path) {
  std::set<std::string_view> seen;
  for (const auto& n : names) {
    if (n.empty()) return invalid_argument("empty column name", {.path = path});
    if (!seen.insert(n).second) return invalid_argument("duplicate column '" + n + "'", {.path = path, .field = n});
  }
  return Status::ok();
}

}  // namespace

Result<JointLog> read_joint_csv(const std::filesystem::path& path, const CsvLogOptions& o) {
  const std::string p = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return not_found("joint log not found", {.path = p});
  GALA_ASSIGN_OR_RETURN(std::string text, read_file(p));
  JointLog log;
  log.path = p;
  log.format = "csv";
  std::vector<std::string_view> cells;
  std::vector<std::string> header;
  int time_col = -1;
  size_t at = 0;
  int64_t line_no = 0, row = 0;
  while (at < text.size()) {
    size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + at, end - at);
    at = end + 1;
    ++line_no;
    if (trim(line).empty() || trim(line).front() == '#') continue;
    split(line, o.delimiter, &cells);
    if (header.empty()) {
      for (auto c : cells) header.emplace_back(c);
      GALA_RETURN_IF_ERROR(check_unique(header, p));
      if (!o.time_column.empty()) {
        const auto it = std::find(header.begin(), header.end(), o.time_column);
        if (it == header.end())
          return not_found(
              "missing time column '" + o.time_column + "' (set the time column, or none and a frame rate)",
              {.path = p, .field = o.time_column});
        time_col = int(it - header.begin());
      }
      for (size_t c = 0; c < header.size(); ++c)
        if (int(c) != time_col) log.names.push_back(header[c]);
      continue;
    }
    if (cells.size() != header.size())
      return invalid_argument(
          fmt::format("line {} has {} cells, the header has {}", line_no, cells.size(), header.size()),
          {.path = p, .frame = row});
    for (size_t c = 0; c < cells.size(); ++c) {
      double v;
      if (!parse_number(cells[c], &v))
        return invalid_argument(fmt::format("line {}: '{}' is not a number", line_no, cells[c]),
                                {.path = p, .frame = row, .field = header[c]});
      if (int(c) == time_col) {
        log.time_s.push_back(v * seconds_per(o.time_unit));
      } else {
        log.values.push_back(v);
      }
    }
    ++row;
  }
  if (header.empty()) return invalid_argument("joint log is empty (no header row)", {.path = p});
  if (!o.time_column.empty()) log.time_name = o.time_column;
  if (o.modality) {
    GALA_ASSIGN_OR_RETURN(log.native_state, rename_vector(&log.names, o.state_vector, o.modality->state, "", p));
    GALA_ASSIGN_OR_RETURN(log.native_action,
                          rename_vector(&log.names, o.action_vector, o.modality->action, "action.", p));
    GALA_RETURN_IF_ERROR(check_unique(log.names, p));
  }
  if (log.names.empty()) return invalid_argument("joint log has no value columns", {.path = p});
  return log;
}

// ---------------------------------------------------------------------------------------
// HDF5 descriptor and reader

namespace {

Status descriptor_error(const std::string& path, const std::string& key, const std::string& what) {
  return invalid_argument("joint log descriptor: " + key + ": " + what, {.path = path, .field = key});
}

Result<std::string> get_string(const nlohmann::json& j, const std::string& key, const std::string& pointer,
                               const std::string& path) {
  // find, not operator[]: on a const object a missing key would be read out of bounds
  const auto it = j.find(key);
  if (it == j.end() || !it->is_string() || it->get_ref<const std::string&>().empty())
    return descriptor_error(path, pointer, "expected a non-empty string");
  return it->get<std::string>();
}

/// The descriptor file as a JSON object with only known keys.
Result<nlohmann::json> read_descriptor_json(const std::string& path) {
  auto text = read_file(path);
  if (!text.is_ok()) return not_found("joint log descriptor not found", {.path = path});
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(*text);
  } catch (const nlohmann::json::exception& e) {
    return invalid_argument(std::string("joint log descriptor is not valid JSON: ") + e.what(), {.path = path});
  }
  if (!j.is_object()) return descriptor_error(path, "/", "expected a JSON object");
  static const std::set<std::string> kKeys = {"time",          "columns",  "state_vector",
                                              "action_vector", "modality", "language_attribute"};
  for (const auto& [k, v] : j.items())
    if (!kKeys.count(k))
      return descriptor_error(
          path, "/" + k,
          "unknown key (expected time, columns, state_vector, action_vector, modality, language_attribute)");
  return j;
}

/// "time": a dataset name or {dataset, unit}.
Status parse_descriptor_time(const nlohmann::json& t, const std::string& path, Hdf5LogDescriptor& d) {
  if (t.is_string()) {
    d.time_dataset = t.get<std::string>();
    return Status::ok();
  }
  if (!t.is_object()) return descriptor_error(path, "/time", "expected a dataset name or {dataset, unit}");
  GALA_ASSIGN_OR_RETURN(d.time_dataset, get_string(t, "dataset", "/time/dataset", path));
  if (t.contains("unit")) {
    if (!t["unit"].is_string()) return descriptor_error(path, "/time/unit", "expected one of s, ms, us, ns");
    auto u = parse_time_unit(t["unit"].get<std::string>());
    if (!u.is_ok()) return descriptor_error(path, "/time/unit", "expected one of s, ms, us, ns");
    d.time_unit = *u;
  }
  return Status::ok();
}

/// One entry of "columns": {dataset, names | name, prefix} at pointer `at`.
Result<Hdf5LogDescriptor::Columns> parse_descriptor_columns(const nlohmann::json& c, const std::string& at,
                                                            const std::string& path) {
  if (!c.is_object()) return descriptor_error(path, at, "expected an object {dataset, names, prefix}");
  if (!c.contains("dataset")) return descriptor_error(path, at, "missing required key 'dataset'");
  Hdf5LogDescriptor::Columns col;
  GALA_ASSIGN_OR_RETURN(col.dataset, get_string(c, "dataset", at + "/dataset", path));
  for (const auto& [k, v] : c.items())
    if (k != "dataset" && k != "names" && k != "name" && k != "prefix")
      return descriptor_error(path, at + "/" + k, "unknown key (expected dataset, names, name, prefix)");
  if (c.contains("name")) {
    GALA_ASSIGN_OR_RETURN(std::string n, get_string(c, "name", at + "/name", path));
    col.names = {n};
  }
  if (c.contains("names")) {
    if (!c["names"].is_array()) return descriptor_error(path, at + "/names", "expected a list of strings");
    for (size_t k = 0; k < c["names"].size(); ++k) {
      if (!c["names"][k].is_string() || c["names"][k].get<std::string>().empty())
        return descriptor_error(path, at + "/names/" + std::to_string(k), "expected a non-empty string");
      col.names.push_back(c["names"][k].get<std::string>());
    }
  }
  if (c.contains("prefix")) {
    if (!c["prefix"].is_string()) return descriptor_error(path, at + "/prefix", "expected a string");
    col.prefix = c["prefix"].get<std::string>();
  }
  return col;
}

/// "state_vector", "action_vector", "modality" (relative to the descriptor's folder) and
/// "language_attribute".
Status parse_descriptor_vectors(const nlohmann::json& j, const std::filesystem::path& file, Hdf5LogDescriptor& d) {
  const std::string path = file.string();
  if (j.contains("state_vector")) {
    GALA_ASSIGN_OR_RETURN(d.state_vector, get_string(j, "state_vector", "/state_vector", path));
  }
  if (j.contains("action_vector")) {
    GALA_ASSIGN_OR_RETURN(d.action_vector, get_string(j, "action_vector", "/action_vector", path));
  }
  if (j.contains("modality")) {
    GALA_ASSIGN_OR_RETURN(std::string m, get_string(j, "modality", "/modality", path));
    std::filesystem::path mp(m);
    if (mp.is_relative()) mp = file.parent_path() / mp;
    GALA_ASSIGN_OR_RETURN(d.modality, load_modality(mp));
  }
  if (j.contains("language_attribute")) {
    GALA_ASSIGN_OR_RETURN(d.language_attribute, get_string(j, "language_attribute", "/language_attribute", path));
  }
  return Status::ok();
}

}  // namespace

Result<Hdf5LogDescriptor> load_hdf5_descriptor(const std::filesystem::path& file) {
  const std::string path = file.string();
  GALA_ASSIGN_OR_RETURN(const nlohmann::json j, read_descriptor_json(path));
  Hdf5LogDescriptor d;
  d.path = path;
  if (j.contains("time")) GALA_RETURN_IF_ERROR(parse_descriptor_time(j["time"], path, d));
  if (j.contains("columns")) {
    if (!j["columns"].is_array())
      return descriptor_error(path, "/columns", "expected a list of {dataset, names, prefix}");
    for (size_t i = 0; i < j["columns"].size(); ++i) {
      GALA_ASSIGN_OR_RETURN(auto col, parse_descriptor_columns(j["columns"][i], "/columns/" + std::to_string(i), path));
      d.columns.push_back(std::move(col));
    }
  }
  GALA_RETURN_IF_ERROR(parse_descriptor_vectors(j, file, d));
  if (d.columns.empty() && d.state_vector.empty())
    return descriptor_error(path, "/columns", "the descriptor names no columns and no state_vector");
  if ((!d.state_vector.empty() || !d.action_vector.empty()) && !d.modality)
    return descriptor_error(path, "/modality", "state_vector and action_vector need a modality file");
  return d;
}

namespace {

/// Columns of one dataset: their names and the T × k values.
struct Block {
  std::string dataset;
  std::vector<std::string> names;
  H5Array a;
};

/// Reads the datasets of one log: each (T,) or (T, k), all with the same T.
struct BlockReader {
  const H5Reader& h5;
  std::string path;
  int64_t rows = -1;  // -1 until the first dataset is read
  std::string rows_from;

  Result<H5Array> take(const std::string& dataset) {
    GALA_ASSIGN_OR_RETURN(H5Array a, h5.read(dataset));
    if (a.shape.empty() || a.shape.size() > 3)
      return invalid_argument(
          fmt::format("dataset '{}' has shape {}, expected (T,), (T, k) or (T, r, c)", dataset, shape_string(a.shape)),
          {.path = path, .field = dataset});
    if (rows >= 0 && a.rows() != rows)
      return invalid_argument(fmt::format("dataset '{}' has {} rows, '{}' has {}", dataset, a.rows(), rows_from, rows),
                              {.path = path, .field = dataset});
    rows = a.rows();
    rows_from = dataset;
    return a;
  }
};

std::string dataset_basename(const std::string& ds) {
  const size_t s = ds.find_last_of('/');
  return s == std::string::npos ? ds : ds.substr(s + 1);
}

Status read_time_block(BlockReader& r, const Hdf5LogDescriptor& d, JointLog& log) {
  GALA_ASSIGN_OR_RETURN(H5Array t, r.take(d.time_dataset));
  if (t.cols() != 1)
    return invalid_argument(
        fmt::format("time dataset '{}' has shape {}, expected (T,)", d.time_dataset, shape_string(t.shape)),
        {.path = r.path, .field = d.time_dataset});
  for (double v : t.values) log.time_s.push_back(v * seconds_per(d.time_unit));
  log.time_name = d.time_dataset;
  return Status::ok();
}

/// Entry i of the descriptor's columns.
Result<Block> read_column_block(BlockReader& r, const Hdf5LogDescriptor& d, size_t i) {
  const auto& c = d.columns[i];
  GALA_ASSIGN_OR_RETURN(H5Array a, r.take(c.dataset));
  Block b{c.dataset, {}, std::move(a)};
  const int64_t k = b.a.cols();
  if (!c.names.empty() && int64_t(c.names.size()) != k)
    return invalid_argument(fmt::format("dataset '{}' has shape {}, expected (T, {}) for the {} names of /columns/{}",
                                        c.dataset, shape_string(b.a.shape), c.names.size(), c.names.size(), i),
                            {.path = r.path, .field = c.dataset});
  for (int64_t j = 0; j < k; ++j)
    b.names.push_back(c.prefix + (!c.names.empty()        ? c.names[size_t(j)]
                                  : b.a.shape.size() == 1 ? dataset_basename(c.dataset)
                                                          : dataset_basename(c.dataset) + "." + std::to_string(j)));
  return b;
}

/// The state (v = 0) or action (v = 1) vector named by modality slices; nullopt when the
/// descriptor names none.
Result<std::optional<Block>> read_vector_block(BlockReader& r, const Hdf5LogDescriptor& d, int v, JointLog& log) {
  const std::string& ds = v == 0 ? d.state_vector : d.action_vector;
  if (ds.empty()) return std::optional<Block>();
  GALA_ASSIGN_OR_RETURN(H5Array a, r.take(ds));
  const auto& slices = v == 0 ? d.modality->state : d.modality->action;
  auto names = slice_names(slices, a.cols(), v == 0 ? "" : "action.", dataset_basename(ds));
  if (!names.is_ok()) return Status(names.status()).with_path(r.path).with_field(ds);
  (v == 0 ? log.native_state : log.native_action) = *names;
  return std::optional<Block>(Block{ds, std::move(names).value(), std::move(a)});
}

/// The blocks side by side as the log's rows × names values.
void interleave_blocks(const std::vector<Block>& blocks, int64_t rows, JointLog& log) {
  const size_t width = log.names.size();
  log.values.resize(size_t(std::max<int64_t>(rows, 0)) * width);
  size_t col = 0;
  for (const auto& b : blocks) {
    const int64_t k = b.a.cols();
    for (int64_t r = 0; r < rows; ++r)
      for (int64_t j = 0; j < k; ++j) log.values[size_t(r) * width + col + size_t(j)] = b.a.at(r, j);
    col += size_t(k);
  }
}

}  // namespace

Result<JointLog> read_joint_hdf5(const std::filesystem::path& file, const Hdf5LogDescriptor& d) {
  GALA_ASSIGN_OR_RETURN(H5Reader h5, H5Reader::open(file));
  const std::string p = file.string();
  JointLog log;
  log.path = p;
  log.format = "hdf5";
  BlockReader reader{h5, p};
  if (!d.time_dataset.empty()) GALA_RETURN_IF_ERROR(read_time_block(reader, d, log));
  std::vector<Block> blocks;
  for (size_t i = 0; i < d.columns.size(); ++i) {
    GALA_ASSIGN_OR_RETURN(Block b, read_column_block(reader, d, i));
    blocks.push_back(std::move(b));
  }
  for (int v = 0; v < 2; ++v) {
    GALA_ASSIGN_OR_RETURN(std::optional<Block> b, read_vector_block(reader, d, v, log));
    if (b) blocks.push_back(std::move(*b));
  }
  for (const auto& b : blocks) log.names.insert(log.names.end(), b.names.begin(), b.names.end());
  GALA_RETURN_IF_ERROR(check_unique(log.names, p));
  if (log.names.empty()) return invalid_argument("joint log has no value columns", {.path = p});
  interleave_blocks(blocks, reader.rows, log);
  log.attributes = h5.attributes("");
  if (!d.language_attribute.empty()) {
    auto a = h5.attribute("", d.language_attribute);
    if (!a || !a->is_string())
      return not_found("missing string attribute '" + d.language_attribute + "'",
                       {.path = p, .field = d.language_attribute});
    log.language = a->get<std::string>();
  }
  return log;
}

// ---------------------------------------------------------------------------------------
// episode

namespace {

/// One embodiment's share of the log: binding, sides, the source of each joint and the
/// wrist-pose columns of each side that reads them.
struct Bound {
  const emb::Embodiment* e = nullptr;
  emb::JointBinding binding;
  std::vector<Side> sides;
  std::unordered_map<std::string, std::string> source_of_joint;
  std::vector<int> columns;  // bound log columns
  std::array<std::optional<emb::WristPoseBinding>, 2> wrist;  // by side index
  std::vector<int> pose_columns;                               // every wrist-pose column, in order
};

/// "hand_link" for "left_hand_link" / "right_hand_link" (first side token removed).
std::string without_side(const std::string& name, Side side) {
  static const char* kTokens[2][4] = {{"left_", "_left", "L_", "l_"}, {"right_", "_right", "R_", "r_"}};
  for (const char* t : kTokens[index_of(side)]) {
    const std::string tok(t);
    const size_t at = name.find(tok);
    const bool prefix_only = tok.size() == 2;  // L_, l_: only as a prefix
    if (at == std::string::npos || (prefix_only && at != 0)) continue;
    return name.substr(0, at) + name.substr(at + tok.size());
  }
  return name;
}

/// The first six names, then "and N more".
std::string short_list(const std::vector<std::string>& names) {
  std::string list;
  for (size_t i = 0; i < names.size() && i < 6; ++i) list += (i ? ", " : "") + names[i];
  if (names.size() > 6) list += fmt::format(" and {} more", names.size() - 6);
  return list;
}

/// Every embodiment bound to the log (sorted by first side) and the owner of each side.
struct Bindings {
  std::vector<Bound> bound;
  std::array<const emb::Embodiment*, 2> side_owner = {nullptr, nullptr};
};

/// The sides of `e` for `b`, each side claimed by one embodiment only.
Status claim_sides(const emb::Embodiment& e, Bindings& bs, Bound& b) {
  for (const Side side : kSides) {
    const int s = index_of(side);
    if (!e.has_side(side)) continue;
    if (bs.side_owner[s])
      return invalid_argument(
          fmt::format("side {} is given by both '{}' and '{}'", to_string(side), bs.side_owner[s]->name(), e.name()));
    bs.side_owner[s] = &e;
    b.sides.push_back(side);
  }
  if (b.sides.empty()) return invalid_argument("embodiment '" + e.name() + "' has no sides");
  return Status::ok();
}

Result<Bound> bind_embodiment(const JointLog& log, const emb::Embodiment& e, Bindings& bs) {
  Bound b;
  b.e = &e;
  GALA_RETURN_IF_ERROR(claim_sides(e, bs, b));
  const auto required = e.required_sources();
  std::vector<std::string> missing;
  for (const auto& r : required)
    if (log.find(r) < 0) missing.push_back(r);
  if (!missing.empty())
    return not_found(
        fmt::format("log lacks {} joint columns of embodiment '{}': {}", missing.size(), e.name(), short_list(missing)),
        {.field = missing.front()});
  GALA_ASSIGN_OR_RETURN(b.binding, e.bind(log.names));
  b.columns = b.binding.columns();
  for (const auto& m : e.joint_sources()) b.source_of_joint.emplace(m.joint, m.source);
  for (const Side side : b.sides) {
    const emb::WristPoseSpec* w = e.wrist_pose(side);
    if (!w || w->from != emb::WristPoseSpec::From::kColumns) continue;
    auto wb = e.bind_wrist_pose(side, log.names);
    if (!wb.is_ok()) return Status(wb.status()).with(ErrorContext{.side = side});
    b.pose_columns.insert(b.pose_columns.end(), wb->columns().begin(), wb->columns().end());
    b.wrist[size_t(index_of(side))] = std::move(wb).value();
  }
  return b;
}

Result<Bindings> bind_all(const JointLog& log, const JointEpisodeOptions& o) {
  Bindings bs;
  for (const auto& ep : o.embodiments) {
    if (!ep) return invalid_argument("embodiment not loaded");
    const emb::Embodiment& e = *ep;
    if (!bs.bound.empty() && emb::to_string(e.spec().kind) != emb::to_string(bs.bound.front().e->spec().kind))
      return invalid_argument("embodiments '" + bs.bound.front().e->name() + "' and '" + e.name() +
                              "' are of different kinds");
    GALA_ASSIGN_OR_RETURN(Bound b, bind_embodiment(log, e, bs));
    bs.bound.push_back(std::move(b));
  }
  std::sort(bs.bound.begin(), bs.bound.end(),
            [](const Bound& a, const Bound& b) { return a.sides.front() < b.sides.front(); });
  return bs;
}

/// Per column: 1 for a revolute or continuous joint's column, 2 for its "action." twin,
/// else 0 (the columns that `degrees` converts).
std::vector<char> angle_columns(const JointLog& log, const std::vector<Bound>& bound) {
  std::vector<char> angular(log.names.size(), 0);
  for (const auto& b : bound) {
    const auto& m = b.e->model();
    const std::vector<emb::JointSource> entries = b.e->joint_sources();  // one per bound column
    for (size_t i = 0; i < b.columns.size(); ++i) {
      if (b.e->reads_gripper_scalar(entries[i])) continue;  // a 0 … 1 scalar, not an angle
      const int pos = m.find_position(entries[i].joint);
      if (pos < 0) continue;
      const auto type = m.position_joint(pos).type;
      if (type == emb::JointType::kRevolute || type == emb::JointType::kContinuous) angular[size_t(b.columns[i])] = 1;
    }
  }
  for (size_t c = 0; c < log.names.size(); ++c) {
    const std::string& n = log.names[c];
    if (n.rfind("action.", 0) == 0) {
      const int twin = log.find(std::string_view(n).substr(7));
      if (twin >= 0 && angular[size_t(twin)]) angular[c] = 2;
    }
  }
  return angular;
}

/// Column indices of `names` (state or action, for messages).
Result<std::vector<int>> resolve_columns(const JointLog& log, const std::vector<std::string>& names, const char* what) {
  std::vector<int> out;
  for (const auto& n : names) {
    const int c = log.find(n);
    if (c < 0) return not_found(fmt::format("unknown {} column '{}'", what, n), {.field = n});
    out.push_back(c);
  }
  return out;
}

/// State columns: as given, else the log's native state, else the specs' state names when
/// the log has them all, else every bound joint column.
Result<std::vector<int>> state_columns(const JointLog& log, const JointEpisodeOptions& o,
                                       const std::vector<Bound>& bound) {
  if (!o.state_columns.empty()) return resolve_columns(log, o.state_columns, "state");
  if (!log.native_state.empty()) return resolve_columns(log, log.native_state, "state");
  bool all = true;
  std::vector<std::string> spec_names;
  for (const auto& b : bound)
    for (const auto& n : b.e->spec().state_names) {
      spec_names.push_back(n);
      all &= log.find(n) >= 0;
    }
  if (all && !spec_names.empty()) return resolve_columns(log, spec_names, "state");
  std::vector<int> cols;
  for (const auto& b : bound) {
    for (int c : b.columns)
      if (std::find(cols.begin(), cols.end(), c) == cols.end()) cols.push_back(c);
    for (int c : b.pose_columns)
      if (std::find(cols.begin(), cols.end(), c) == cols.end()) cols.push_back(c);
  }
  return cols;
}

/// Action columns: as given, else the log's native action, else every "action." or
/// "action/" column.
Result<std::vector<int>> action_columns(const JointLog& log, const JointEpisodeOptions& o) {
  if (!o.action_columns.empty()) return resolve_columns(log, o.action_columns, "action");
  if (!log.native_action.empty()) return resolve_columns(log, log.native_action, "action");
  std::vector<int> cols;
  for (size_t c = 0; c < log.names.size(); ++c)
    if (log.names[c].rfind("action.", 0) == 0 || log.names[c].rfind("action/", 0) == 0) cols.push_back(int(c));
  return cols;
}

/// Per column whether it is a joint, state or action column; the others fail with
/// strict_columns, else they are ignored with a warning.
Result<std::vector<char>> used_columns(const JointLog& log, const JointEpisodeOptions& o,
                                       const std::vector<Bound>& bound, const std::vector<int>& state_cols,
                                       const std::vector<int>& action_cols, const std::string& id) {
  const size_t C = log.names.size();
  std::vector<char> used(C, 0);
  for (const auto& b : bound) {
    for (int c : b.columns) used[size_t(c)] = 1;
    for (int c : b.pose_columns) used[size_t(c)] = 1;
  }
  for (int c : state_cols) used[size_t(c)] = 1;
  for (int c : action_cols) used[size_t(c)] = 1;
  std::vector<std::string> unused;
  for (size_t c = 0; c < C; ++c)
    if (!used[c]) unused.push_back(log.names[c]);
  if (!unused.empty()) {
    if (o.strict_columns) return invalid_argument("unknown column '" + unused.front() + "'", {.field = unused.front()});
    log::warn("{}, episode {}: {} log columns are not joints, state or action, ignored: {}", log.path, id,
              unused.size(), short_list(unused));
  }
  return used;
}

/// Per column the factor that brings it to radians or metres: π/180 for angle columns
/// with `degrees`, metres per unit for wrist-pose lengths (and their "action." twins), else 1.
std::vector<double> unit_factors(const JointLog& log, const JointEpisodeOptions& o, const std::vector<Bound>& bound,
                                 const std::vector<char>& angular) {
  std::vector<double> factor(log.names.size(), 1.0);
  for (size_t c = 0; c < factor.size(); ++c)
    if (o.degrees && angular[c]) factor[c] = std::numbers::pi / 180.0;
  for (const auto& b : bound)
    for (const auto& w : b.wrist) {
      if (!w) continue;
      for (int c : w->length_columns()) {
        factor[size_t(c)] = w->length_scale();
        const int twin = log.find("action." + log.names[size_t(c)]);
        if (twin >= 0) factor[size_t(twin)] = w->length_scale();
      }
    }
  return factor;
}

/// The log's values with every used column checked finite and in radians and metres.
Result<std::vector<double>> checked_values(const JointLog& log, const std::vector<char>& used,
                                           const std::vector<double>& factor) {
  const size_t C = log.names.size();
  std::vector<double> vals = log.values;
  for (int64_t f = 0; f < log.rows(); ++f) {
    double* row = vals.data() + size_t(f) * C;
    for (size_t c = 0; c < C; ++c) {
      if (!used[c]) continue;
      if (!std::isfinite(row[c]))
        return invalid_argument(fmt::format("value is not finite ({})", row[c]), {.frame = f, .field = log.names[c]});
      row[c] *= factor[c];
    }
  }
  return vals;
}

/// The episode's metadata and names, sized for the log's rows (no frame filled yet).
Result<shard::Episode> episode_header(const JointLog& log, const JointEpisodeOptions& o,
                                      const std::vector<Bound>& bound, const std::string& id,
                                      const std::vector<int>& state_cols, const std::vector<int>& action_cols) {
  shard::Episode ep;
  ep.id = id;
  ep.dataset = o.dataset;
  ep.embodiment = o.embodiment_name;
  if (ep.embodiment.empty())
    for (size_t i = 0; i < bound.size(); ++i) ep.embodiment += (i ? "+" : "") + bound[i].e->name();
  ep.embodiment_kind = emb::to_string(bound.front().e->spec().kind);
  ep.source_path = log.path;
  ep.language = !o.language.empty() ? o.language : log.language;
  ep.pose_frame = "world";
  ep.num_points = bound.front().e->num_points();
  for (const auto& b : bound)
    if (b.e->num_points() != ep.num_points)
      return invalid_argument(fmt::format("embodiments '{}' and '{}' have different point counts ({} and {})",
                                          bound.front().e->name(), b.e->name(), ep.num_points, b.e->num_points()));
  for (int c : state_cols) ep.state_names.push_back(log.names[size_t(c)]);
  for (int c : action_cols) ep.action_names.push_back(log.names[size_t(c)]);
  ep.resize(int(log.rows()));
  return ep;
}

/// options.fps, else 1 / the median step of the log's times.
Result<double> frame_rate(const JointLog& log, double fps) {
  const int64_t T = log.rows();
  if (fps > 0) return fps;
  if (T < 2) return invalid_argument("a one-frame log needs a frame rate (fps)", {.field = log.time_name});
  std::vector<double> dt(size_t(T - 1));
  for (int64_t f = 1; f < T; ++f) dt[size_t(f - 1)] = log.time_s[size_t(f)] - log.time_s[size_t(f - 1)];
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  return 1.0 / dt[dt.size() / 2];
}

/// Timestamps relative to the first time (finite, increasing) and the frame rate; a log
/// without times needs options.fps. Sets *time_origin to the first time (s).
Status fill_times(const JointLog& log, const JointEpisodeOptions& o, shard::Episode& ep, double* time_origin) {
  const int64_t T = log.rows();
  if (log.time_s.empty()) {
    if (!(o.fps > 0)) return invalid_argument("the log has no time column: give a frame rate (fps)");
    ep.fps = o.fps;
    for (int64_t f = 0; f < T; ++f) ep.timestamps_s[size_t(f)] = double(f) / o.fps;
    return Status::ok();
  }
  if (int64_t(log.time_s.size()) != T) return internal_error("time column and values differ in length");
  *time_origin = log.time_s[0];
  // the first bad frame wins; at one frame, not finite before not increasing
  const int64_t not_increasing = shard::first_non_increasing(log.time_s);
  for (int64_t f = 0; f < T; ++f) {
    const double t = log.time_s[size_t(f)];
    if (!std::isfinite(t))
      return invalid_argument(fmt::format("time is not finite ({})", t), {.frame = f, .field = log.time_name});
    if (f == not_increasing)
      return invalid_argument(
          fmt::format("time does not increase ({:.9g} s after {:.9g} s)", t, log.time_s[size_t(f) - 1]),
          {.frame = f, .field = log.time_name});
    ep.timestamps_s[size_t(f)] = t - *time_origin;
  }
  GALA_ASSIGN_OR_RETURN(ep.fps, frame_rate(log, o.fps));
  return Status::ok();
}

/// Part names: shared when both sides' links agree up to the side token, else
/// concatenated. Returns the offset of the right side's part ids.
Result<int> merge_part_names(const std::array<const emb::Embodiment*, 2>& side_owner, shard::Episode& ep) {
  const std::vector<std::string>* names[2] = {nullptr, nullptr};
  for (int s = 0; s < 2; ++s)
    if (side_owner[s]) names[s] = &side_owner[s]->cloud(side_at(s)).part_names();
  if (!names[0] || !names[1]) {
    ep.part_names = *names[side_owner[0] ? 0 : 1];
    return 0;
  }
  std::vector<std::string> generic[2];
  for (int s = 0; s < 2; ++s)
    for (const auto& n : *names[s]) generic[s].push_back(without_side(n, side_at(s)));
  if (*names[0] == *names[1]) {
    ep.part_names = *names[0];
    return 0;
  }
  if (generic[0] == generic[1]) {
    ep.part_names = generic[0];
    return 0;
  }
  ep.part_names = *names[0];
  ep.part_names.insert(ep.part_names.end(), names[1]->begin(), names[1]->end());
  if (ep.part_names.size() > 255)
    return invalid_argument(
        fmt::format("{} part names for both sides do not fit uint8 part ids", ep.part_names.size()));
  return int(names[0]->size());
}

/// T_ref_wrist of one side for the row `raw` (as logged) and the pose last computed in
/// `ws`: from the wrist-pose columns, by forward kinematics, or the identity.
Result<Eigen::Isometry3d> wrist_pose(const Bound& b, Side side, std::span<const double> raw,
                                     const emb::Embodiment::FrameWorkspace& ws) {
  if (const auto& w = b.wrist[size_t(index_of(side))]) return w->T_ref_wrist(raw);
  const emb::WristPoseSpec* spec = b.e->wrist_pose(side);
  if (spec && spec->from == emb::WristPoseSpec::From::kKinematics) return b.e->T_base_common(side, ws);
  return Eigen::Isometry3d::Identity();
}

/// Every frame of one embodiment's sides: limits, forward kinematics, clouds (part ids
/// offset per side), wrist poses (from `raw`, the values as logged, for pose columns).
Status fill_clouds(const Bound& b, const std::vector<double>& vals, const std::vector<double>& raw, size_t C,
                   const LimitOptions& limits, const std::array<int, 2>& part_offset, shard::Episode& ep,
                   LimitTally* tally) {
  const emb::Embodiment& e = *b.e;
  auto ws = e.make_workspace();
  std::vector<double> q(size_t(e.model().num_positions()));
  const std::optional<Side> limit_side = b.sides.size() == 1 ? std::optional(b.sides.front()) : std::nullopt;
  auto field_of = [&b](const std::string& joint) {
    const auto it = b.source_of_joint.find(joint);
    return it == b.source_of_joint.end() ? joint : it->second;
  };
  for (int64_t f = 0; f < ep.num_frames(); ++f) {
    b.binding.apply(std::span<const double>(vals.data() + size_t(f) * C, C), q);
    GALA_RETURN_IF_ERROR(enforce_limits(e, q, limits, f, limit_side, field_of, tally));
    e.forward(q, *ws);
    for (const Side side : b.sides) {
      const std::span<uint8_t> parts = ep.part_ids_at(int(f), side);
      if (Status st = e.cloud_points(side, *ws, ep.points_at(int(f), side), parts); !st)
        return st.with(ErrorContext{.frame = f, .side = side});
      if (const int offset = part_offset[size_t(index_of(side))])
        for (uint8_t& id : parts) id = uint8_t(id + offset);
      ep.set_valid(int(f), side);
      auto T = wrist_pose(b, side, std::span<const double>(raw.data() + size_t(f) * C, C), *ws);
      if (!T.is_ok()) return Status(T.status()).with(ErrorContext{.frame = f, .side = side});
      geometry::store_pose(*T, ep.pose_at(int(f), side));
    }
  }
  return Status::ok();
}

/// Native state and action of every frame, from the (converted) values.
void fill_state_action(const std::vector<double>& vals, size_t C, const std::vector<int>& state_cols,
                       const std::vector<int>& action_cols, shard::Episode& ep) {
  const size_t ds = state_cols.size(), da = action_cols.size();
  for (int64_t f = 0; f < ep.num_frames(); ++f) {
    const double* row = vals.data() + size_t(f) * C;
    for (size_t k = 0; k < ds; ++k) ep.state[size_t(f) * ds + k] = float(row[state_cols[k]]);
    for (size_t k = 0; k < da; ++k) ep.action[size_t(f) * da + k] = float(row[action_cols[k]]);
  }
}

/// The episode's pose_frame: the frame every side's wrist pose is in ("world" for forward
/// kinematics and without a wrist pose). Errors: two sides in different frames.
Result<std::string> episode_pose_frame(const std::vector<Bound>& bound) {
  std::string frame, first;
  for (const auto& b : bound)
    for (const Side side : b.sides) {
      const emb::WristPoseSpec* w = b.e->wrist_pose(side);
      if (!w) continue;
      const std::string f = w->from == emb::WristPoseSpec::From::kColumns ? w->frame : "world";
      if (frame.empty()) {
        frame = f;
        first = to_string(side);
      } else if (f != frame) {
        return invalid_argument(fmt::format("the wrist poses of side {} ({}) and side {} ({}) are in different frames",
                                            first, frame, to_string(side), f));
      }
    }
  return frame.empty() ? std::string("world") : frame;
}

/// attributes.wrist_pose: where each side's T_ref_wrist came from.
nlohmann::json wrist_pose_attribute(const std::vector<Bound>& bound, const JointLog& log) {
  nlohmann::json out = nlohmann::json::object();
  bool any = false;
  for (const auto& b : bound)
    for (const Side side : b.sides) {
      const emb::WristPoseSpec* w = b.e->wrist_pose(side);
      nlohmann::json j = "identity: no wrist_pose in the spec";
      if (w && w->from == emb::WristPoseSpec::From::kKinematics) {
        const int base = b.e->wrist_base_link(side);
        j = {{"from", "kinematics"}, {"base_link", b.e->model().link(base).name}};
      } else if (w) {
        const auto& wb = *b.wrist[size_t(index_of(side))];
        nlohmann::json cols = nlohmann::json::array();
        for (int c : wb.columns()) cols.push_back(log.names[size_t(c)]);
        static const char* kOf[] = {"flange", "root_link", "common"};
        j = {{"from", "columns"}, {"of", kOf[int(w->of)]}, {"pose_frame", w->frame}, {"columns", cols}};
      }
      any |= w != nullptr;
      out[to_string(side)] = j;
    }
  if (!any) return "identity: joint logs carry no arm pose";
  return out;
}

/// The episode; errors carry no path or episode (joint_log_episode adds them).
Result<shard::Episode> build_episode(const JointLog& log, const JointEpisodeOptions& o, const std::string& id) {
  if (o.embodiments.empty() || o.embodiments.size() > 2)
    return invalid_argument("give one or two embodiments (one per side, or one with both sides)");
  if (log.rows() <= 0) return invalid_argument("joint log has no rows");
  const size_t C = log.names.size();
  GALA_ASSIGN_OR_RETURN(const Bindings bs, bind_all(log, o));
  const std::vector<char> angular = angle_columns(log, bs.bound);
  GALA_ASSIGN_OR_RETURN(const std::vector<int> state_cols, state_columns(log, o, bs.bound));
  GALA_ASSIGN_OR_RETURN(const std::vector<int> action_cols, action_columns(log, o));
  GALA_ASSIGN_OR_RETURN(const std::vector<char> used, used_columns(log, o, bs.bound, state_cols, action_cols, id));
  GALA_ASSIGN_OR_RETURN(const std::vector<double> vals,
                        checked_values(log, used, unit_factors(log, o, bs.bound, angular)));
  GALA_ASSIGN_OR_RETURN(shard::Episode ep, episode_header(log, o, bs.bound, id, state_cols, action_cols));
  GALA_ASSIGN_OR_RETURN(ep.pose_frame, episode_pose_frame(bs.bound));
  double time_origin = 0;
  GALA_RETURN_IF_ERROR(fill_times(log, o, ep, &time_origin));
  GALA_ASSIGN_OR_RETURN(const int right_offset, merge_part_names(bs.side_owner, ep));
  LimitTally tally;
  for (const auto& b : bs.bound)
    GALA_RETURN_IF_ERROR(fill_clouds(b, vals, log.values, C, o.limits, {0, right_offset}, ep, &tally));
  warn_clamped(tally, log.path, id);
  fill_state_action(vals, C, state_cols, action_cols, ep);

  nlohmann::json embodiments = nlohmann::json::array();
  for (const auto& b : bs.bound) embodiments.push_back(b.e->name());
  ep.attributes = {{"source_format", log.format},
                   {"embodiments", embodiments},
                   {"angle_units_in_log", o.degrees ? "deg" : "rad"},
                   {"time_origin_s", time_origin},
                   {"wrist_pose", wrist_pose_attribute(bs.bound, log)}};
  if (right_offset) ep.attributes["right_part_id_offset"] = right_offset;
  if (!log.attributes.empty()) ep.attributes["log_attributes"] = log.attributes;
  GALA_RETURN_IF_ERROR(ep.check_shapes());
  return ep;
}

}  // namespace

Result<shard::Episode> joint_log_episode(const JointLog& log, const JointEpisodeOptions& o) {
  const std::string id = !o.episode_id.empty() ? o.episode_id : std::filesystem::path(log.path).stem().string();
  auto ep = build_episode(log, o, id);
  if (!ep.is_ok()) return Status(ep.status()).with(ErrorContext{.path = log.path, .episode = id});
  return ep;
}

Result<shard::Episode> read_joint_log_episode(const std::filesystem::path& path, const JointLogReadOptions& read,
                                              const JointEpisodeOptions& options) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".csv" || ext == ".txt") {
    GALA_ASSIGN_OR_RETURN(JointLog log, read_joint_csv(path, read.csv));
    return joint_log_episode(log, options);
  }
  if (ext == ".h5" || ext == ".hdf5") {
    if (!read.hdf5)
      return invalid_argument("an HDF5 joint log needs a descriptor (--descriptor)", {.path = path.string()});
    GALA_ASSIGN_OR_RETURN(JointLog log, read_joint_hdf5(path, *read.hdf5));
    return joint_log_episode(log, options);
  }
  return unsupported("joint log extension '" + ext + "' is not .csv, .txt, .h5 or .hdf5", {.path = path.string()});
}

}  // namespace gala::io
