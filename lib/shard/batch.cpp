// Batch conversion: fixed input groups, part selection, parallel conversion within a
// group, ordered writing, fragment manifests and their merge.
#include "shard/batch.h"

#include <glob.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <set>

#include <fmt/format.h>

#include "core/file.h"
#include "core/hash.h"
#include "core/log.h"
#include "core/parallel.h"

namespace gala::shard {

namespace fs = std::filesystem;

std::string group_manifest_name(const std::string& prefix, int64_t group) {
  return fmt::format("{}-{:05}.manifest.json", prefix, group);
}

Result<std::pair<int, int>> parse_part(std::string_view text) {
  const size_t slash = text.find('/');
  try {
    if (slash == std::string_view::npos) throw std::invalid_argument("no slash");
    size_t a = 0, b = 0;
    const int i = std::stoi(std::string(text.substr(0, slash)), &a);
    const int n = std::stoi(std::string(text.substr(slash + 1)), &b);
    if (a != slash || b != text.size() - slash - 1 || n < 1 || i < 0 || i >= n) throw std::invalid_argument("range");
    return std::pair{i, n};
  } catch (const std::exception&) {
    return usage_error("--part must be i/N with 0 <= i < N, got '" + std::string(text) + "'");
  }
}

Result<std::vector<std::string>> expand_inputs(const std::vector<std::string>& args) {
  std::set<std::string> out;
  std::vector<std::string> todo;
  for (const auto& a : args) {
    if (!a.empty() && a[0] == '@') {
      auto text = read_file(a.substr(1));
      if (!text.is_ok()) return Status(text.status()).with_field("input list");
      size_t start = 0;
      const std::string& t = *text;
      while (start <= t.size()) {
        size_t end = t.find('\n', start);
        if (end == std::string::npos) end = t.size();
        std::string line = t.substr(start, end - start);
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
        if (!line.empty() && line[0] != '#') {
          // relative entries are relative to the list file's folder
          if (fs::path(line).is_relative()) line = (fs::path(a.substr(1)).parent_path() / line).string();
          todo.push_back(line);
        }
        start = end + 1;
      }
    } else {
      todo.push_back(a);
    }
  }
  for (const auto& pattern : todo) {
    if (pattern.find_first_of("*?[") == std::string::npos) {
      if (!fs::exists(pattern)) return not_found("no such input", {.path = pattern});
      out.insert(pattern);
      continue;
    }
    glob_t g{};
    const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
    if (rc == GLOB_NOMATCH || g.gl_pathc == 0) {
      ::globfree(&g);
      return not_found("pattern matches no input", {.path = pattern});
    }
    for (size_t k = 0; k < g.gl_pathc; ++k) out.insert(g.gl_pathv[k]);
    ::globfree(&g);
  }
  return std::vector<std::string>(out.begin(), out.end());
}

namespace {

/// A group is done when its fragment manifest loads and every shard it lists exists
/// with the recorded size (fragments are written after their shards, atomically).
bool group_done(const std::string& out_dir, const std::string& prefix, int64_t group) {
  const fs::path m = fs::path(out_dir) / group_manifest_name(prefix, group);
  std::error_code ec;
  if (!fs::exists(m, ec)) return false;
  auto manifest = Manifest::load(m.string());
  if (!manifest.is_ok()) return false;
  for (const auto& s : manifest->shards) {
    const auto size = fs::file_size(fs::path(out_dir) / s.path, ec);
    if (ec || size != s.size_bytes) return false;
  }
  return true;
}

}  // namespace

Result<BatchReport> run_batch(const std::vector<std::string>& inputs, const std::string& out_dir,
                              const ConvertFn& convert, const BatchOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  if (o.part_count < 1 || o.part_index < 0 || o.part_index >= o.part_count)
    return usage_error(fmt::format("part {}/{} is out of range", o.part_index, o.part_count));
  if (o.inputs_per_group < 1) return usage_error("inputs per group must be at least 1");
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return io_error("cannot create output folder: " + ec.message(), {.path = out_dir});
  remove_stale_temporaries(out_dir);

  const std::string prefix = o.writer.shard_prefix;
  const int64_t n = int64_t(inputs.size());
  const int64_t groups = (n + o.inputs_per_group - 1) / o.inputs_per_group;
  // every job of the batch writes the same batch description; a different one means the
  // folder holds another batch (other inputs, grouping or config)
  Xxh64Stream list_hash(0);
  for (const auto& in : inputs) list_hash.update(in.data(), in.size() + 1);  // with the NUL
  const nlohmann::json batch = {{"format", "gala-batch"},
                                {"version", 1},
                                {"prefix", prefix},
                                {"inputs", n},
                                {"inputs_per_group", o.inputs_per_group},
                                {"groups", groups},
                                {"input_list_xxh64", hex64(list_hash.digest())},
                                {"config_hash", o.writer.config_hash}};
  const std::string batch_path = (fs::path(out_dir) / batch_file_name(prefix)).string();
  if (fs::exists(batch_path, ec)) {
    auto text = read_file(batch_path);
    nlohmann::json old;
    try {
      if (text.is_ok()) old = nlohmann::json::parse(*text);
    } catch (const std::exception&) {
    }
    if (old != batch)
      return invalid_argument("the output folder holds a batch of other inputs, grouping or config; use another folder",
                              {.path = batch_path});
  } else {
    GALA_RETURN_IF_ERROR(write_file_atomic(batch_path, batch.dump(1) + "\n"));
  }
  BatchReport report;
  std::vector<int64_t> mine;
  for (int64_t g = o.part_index; g < groups; g += o.part_count) {
    mine.push_back(g);
    report.inputs += std::min<int64_t>(o.inputs_per_group, n - g * o.inputs_per_group);
  }
  Progress progress("convert", report.inputs, "inputs", o.progress);
  for (const int64_t g : mine) {
    const int64_t begin = g * o.inputs_per_group, end = std::min<int64_t>(n, begin + o.inputs_per_group);
    if (o.resume && group_done(out_dir, prefix, g)) {
      report.resumed += end - begin;
      ++report.groups_resumed;
      progress.add(end - begin);
      continue;
    }
    DatasetWriteOptions w = o.writer;
    w.shard_prefix = fmt::format("{}-{:05}", prefix, g);
    w.manifest_name = group_manifest_name(prefix, g);
    GALA_ASSIGN_OR_RETURN(DatasetWriter writer, DatasetWriter::create(out_dir, w));
    // convert a window of inputs in parallel (each into its own slot), then write the
    // window in input order and free it: memory stays at a few episodes per thread
    const int64_t window = 2 * int64_t(o.threads > 0 ? o.threads : default_threads());
    for (int64_t w0 = begin; w0 < end; w0 += window) {
      const int64_t w1 = std::min(end, w0 + window);
      std::vector<Result<std::vector<Episode>>> results(size_t(w1 - w0), Result<std::vector<Episode>>(std::vector<Episode>{}));
      parallel_for(w1 - w0, [&](int64_t b, int64_t e) {
        for (int64_t k = b; k < e; ++k) {
          const std::string& input = inputs[size_t(w0 + k)];
          try {
            results[size_t(k)] = convert(input, w0 + k);
          } catch (const StatusError& err) {
            results[size_t(k)] = err.status();
          } catch (const std::exception& err) {
            results[size_t(k)] = internal_error(std::string("converter threw: ") + err.what());
          }
          if (!results[size_t(k)].is_ok()) results[size_t(k)] = Status(results[size_t(k)].status()).with_path(input);
          progress.add();
        }
      }, o.threads);
      for (int64_t k = 0; k < w1 - w0; ++k) {
        const std::string& input = inputs[size_t(w0 + k)];
        auto& r = results[size_t(k)];
        Status st = r.status();
        if (st.is_ok()) {
          for (const auto& e : *r) {
            st = writer.add(e);
            if (!st.is_ok()) {
              st.with_path(input);
              break;
            }
            ++report.episodes;
            report.frames += e.num_frames();
          }
        }
        r = std::vector<Episode>{};  // free the episodes now
        if (!st.is_ok()) {
          if (o.stop_on_error) return st;
          log::warn("skipped input: {}", st.to_string());
          report.failures.push_back({input, st});
          continue;
        }
        ++report.converted;
      }
    }
    GALA_RETURN_IF_ERROR(writer.finish().status());
    ++report.groups_written;
  }
  progress.finish();
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

std::string batch_file_name(const std::string& prefix) { return prefix + ".batch.json"; }

Result<Manifest> finalize_batch(const std::string& out_dir, const std::string& prefix, bool allow_missing) {
  int64_t groups = -1;
  if (auto text = read_file((fs::path(out_dir) / batch_file_name(prefix)).string()); text.is_ok()) {
    try {
      groups = nlohmann::json::parse(*text).at("groups").get<int64_t>();
    } catch (const std::exception& e) {
      return invalid_argument(std::string("unreadable batch description: ") + e.what(),
                              {.path = (fs::path(out_dir) / batch_file_name(prefix)).string()});
    }
  }
  // fragments are numbered 0..G-1; find them all
  std::vector<std::pair<int64_t, std::string>> found;
  std::error_code ec;
  const std::string head = prefix + "-", tail = ".manifest.json";
  for (const auto& e : fs::directory_iterator(out_dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() <= head.size() + tail.size() || name.rfind(head, 0) != 0 ||
        name.compare(name.size() - tail.size(), tail.size(), tail) != 0)
      continue;
    const std::string digits = name.substr(head.size(), name.size() - head.size() - tail.size());
    if (digits.empty() || !std::all_of(digits.begin(), digits.end(), ::isdigit)) continue;
    found.emplace_back(std::stoll(digits), e.path().string());
  }
  if (ec) return io_error("cannot list output folder: " + ec.message(), {.path = out_dir});
  std::sort(found.begin(), found.end());
  if (found.empty()) return not_found("no group manifests (" + head + "NNNNN" + tail + ") to merge", {.path = out_dir});
  std::vector<int64_t> missing;
  const int64_t last = std::max<int64_t>(groups - 1, found.back().first);
  for (int64_t g = 0, k = 0; g <= last; ++g) {
    if (k < int64_t(found.size()) && found[size_t(k)].first == g) ++k;
    else missing.push_back(g);
  }
  if (!missing.empty() && !allow_missing) {
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 10; ++i) list += (i ? ", " : "") + std::to_string(missing[i]);
    if (missing.size() > 10) list += ", …";
    return not_found(fmt::format("{} groups not converted yet (groups {}): run the remaining --part jobs", missing.size(), list),
                     {.path = out_dir});
  }
  std::vector<Manifest> parts;
  for (const auto& [g, path] : found) {
    GALA_ASSIGN_OR_RETURN(Manifest m, Manifest::load(path));
    parts.push_back(std::move(m));
  }
  GALA_ASSIGN_OR_RETURN(Manifest merged, merge_manifests(parts));
  GALA_RETURN_IF_ERROR(merged.save((fs::path(out_dir) / kManifestFileName).string()));
  return merged;
}

}  // namespace gala::shard
