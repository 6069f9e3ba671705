// Batch conversion: fixed input groups, part selection, parallel conversion within a
// group, ordered writing, fragment manifests and their merge.
#include "shard/batch.h"

#include <glob.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "core/file.h"
#include "core/hash.h"
#include "core/log.h"
#include "core/parallel.h"
#include "shard/reader.h"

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

/// Group `group`'s fragment manifest when the group is done: it loads, every shard it
/// lists exists with the recorded size (fragments are written after their shards,
/// atomically) and no input of the group failed (a failure record makes resume retry it).
std::optional<Manifest> done_group(const std::string& out_dir, const std::string& prefix, int64_t group) {
  const fs::path m = fs::path(out_dir) / group_manifest_name(prefix, group);
  std::error_code ec;
  if (!fs::exists(m, ec) || fs::exists(fs::path(out_dir) / group_failures_name(prefix, group), ec)) return std::nullopt;
  auto manifest = Manifest::load(m.string());
  if (!manifest.is_ok()) return std::nullopt;
  for (const auto& s : manifest->shards) {
    const auto size = fs::file_size(fs::path(out_dir) / s.path, ec);
    if (ec || size != s.size_bytes) return std::nullopt;
  }
  return std::move(manifest).value();
}

/// The raw input an episode of a fragment came from (its header's source_path), for messages.
std::string episode_source(const std::string& out_dir, const Manifest& m, const EpisodeRecord& e) {
  auto reader = ShardReader::open((fs::path(out_dir) / m.shards.at(e.shard).path).string());
  if (!reader.is_ok()) return "?";
  auto view = reader->episode(int(e.index));
  return view.is_ok() ? view->info().source_path : std::string("?");
}

/// Which group and input gave each episode id. An input whose id an earlier group, or
/// an earlier input of its own group, already gave fails, naming the first: one job, and
/// N jobs once their merge has sent a group with a duplicate back (finalize_batch), keep
/// the same episodes. Ids of later groups (other parts, done first) are the later
/// group's duplicates, not this one's.
class EpisodeIds {
 public:
  explicit EpisodeIds(std::string out_dir) : out_dir_(std::move(out_dir)) {}
  /// The ids of a finished group (its inputs are looked up only on a collision).
  void claim_group(std::shared_ptr<const Manifest> m, int64_t group) {
    for (size_t k = 0; k < m->episodes.size(); ++k) owner_.emplace(m->episodes[k].id, Owner{group, {}, m, k});
  }
  /// Ok when none of `episodes` repeats an id given before.
  Status check(const std::vector<Episode>& episodes, const std::string& input, int64_t group) const {
    std::set<std::string> own;
    for (const auto& e : episodes) {
      if (auto it = owner_.find(e.id); it != owner_.end() && it->second.group <= group) {
        const Owner& o = it->second;
        const std::string first =
            o.fragment ? episode_source(out_dir_, *o.fragment, o.fragment->episodes[o.index]) : o.input;
        return invalid_argument(
            fmt::format("duplicate episode id '{}': input {} (group {}) already gave it", e.id, first, o.group),
            {.path = input, .episode = e.id, .field = "id"});
      }
      if (!own.insert(e.id).second)
        return invalid_argument("duplicate episode id '" + e.id + "' twice in one input",
                                {.path = input, .episode = e.id, .field = "id"});
    }
    return Status::ok();
  }
  void claim(const std::vector<Episode>& episodes, const std::string& input, int64_t group) {
    for (const auto& e : episodes) owner_[e.id] = Owner{group, input, nullptr, 0};
  }

 private:
  struct Owner {
    int64_t group;
    std::string input;                         ///< set when this job converted it
    std::shared_ptr<const Manifest> fragment;  ///< else the finished group's manifest
    size_t index;
  };
  std::string out_dir_;
  std::map<std::string, Owner> owner_;
};

// ---- isolation: one child process per input ---------------------------------------------

nlohmann::json status_json(const Status& st) {
  const ErrorContext& w = st.where();
  nlohmann::json j = {{"code", int(st.code())},
                      {"message", st.message()},
                      {"path", w.path},
                      {"episode", w.episode},
                      {"field", w.field}};
  if (w.frame) j["frame"] = *w.frame;
  if (w.side) j["side"] = to_string(*w.side);
  return j;
}

Status status_from_json(const nlohmann::json& j) {
  ErrorContext w{.path = j.value("path", ""), .episode = j.value("episode", ""), .field = j.value("field", "")};
  if (j.contains("frame")) w.frame = j["frame"].get<int64_t>();
  if (j.contains("side")) {
    if (Result<Side> side = parse_side(j["side"].get<std::string>()); side.is_ok()) w.side = *side;
  }
  return Status(StatusCode(j.value("code", int(StatusCode::kInternal))), j.value("message", ""), w);
}

/// Runs convert(input, index) in a forked child. The child writes the episodes into
/// `<scratch>/<index>.gshard` (f32, uncompressed: an exact copy) or its error into
/// `<index>.status.json`, and leaves with _Exit (no destructors of the parent's state).
Result<std::vector<Episode>> convert_in_child(const ConvertFn& convert, const std::string& input, int64_t index,
                                              const fs::path& scratch, double timeout_s) {
  const std::string shard = (scratch / (std::to_string(index) + ".gshard")).string();
  const std::string status = (scratch / (std::to_string(index) + ".status.json")).string();
  const pid_t pid = ::fork();
  if (pid < 0) return io_error(std::string("cannot start a process for the input: ") + std::strerror(errno));
  if (pid == 0) {
    // the child has no TBB workers (fork copies only this thread): run single-threaded
    ::setenv("GALA_THREADS", "1", 1);
    int code = 0;
    try {
      Result<std::vector<Episode>> r = convert(input, index);
      Status st = r.status();
      if (st.is_ok()) {
        Result<ShardWriter> w = ShardWriter::create(shard, WriteOptions{});
        st = w.status();
        for (size_t k = 0; st.is_ok() && k < r->size(); ++k) st = w->add((*r)[k]);
        if (st.is_ok()) st = w->finish().status();
      }
      if (!st.is_ok()) {
        code = 3;
        (void)write_file_atomic(status, status_json(st).dump());
      }
    } catch (const std::exception& e) {
      code = 3;
      (void)write_file_atomic(status, status_json(internal_error(std::string("converter threw: ") + e.what())).dump());
    }
    std::_Exit(code);
  }
  int wstatus = 0;
  const auto start = std::chrono::steady_clock::now();
  while (true) {
    const pid_t done = ::waitpid(pid, &wstatus, WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) return io_error(std::string("lost the input's process: ") + std::strerror(errno));
    if (timeout_s > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > timeout_s) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &wstatus, 0);
      return internal_error(fmt::format("the converter did not finish within {} s on this input (killed)", timeout_s));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::error_code ec;
  if (WIFSIGNALED(wstatus))
    return internal_error(fmt::format("the converter crashed on this input (signal {}: {})", WTERMSIG(wstatus),
                                      ::strsignal(WTERMSIG(wstatus))));
  if (WEXITSTATUS(wstatus) == 3) {
    auto text = read_file(status);
    fs::remove(status, ec);
    if (!text.is_ok()) return internal_error("the converter failed without a report");
    try {
      return status_from_json(nlohmann::json::parse(*text));
    } catch (const std::exception&) {
      return internal_error("the converter failed with an unreadable report");
    }
  }
  if (WEXITSTATUS(wstatus) != 0)
    return internal_error(fmt::format("the converter's process exited with code {}", WEXITSTATUS(wstatus)));
  std::vector<Episode> out;
  {
    GALA_ASSIGN_OR_RETURN(ShardReader reader, ShardReader::open(shard));
    for (int k = 0; k < reader.num_episodes(); ++k) {
      GALA_ASSIGN_OR_RETURN(EpisodeView view, reader.episode(k));
      GALA_ASSIGN_OR_RETURN(Episode e, view.to_episode());
      out.push_back(std::move(e));
    }
  }
  fs::remove(shard, ec);
  return out;
}

/// Converts inputs [w0, w1) in parallel, each into its own slot (in a child process with
/// `isolate`); a failure carries the input's path.
std::vector<Result<std::vector<Episode>>> convert_window(const std::vector<std::string>& inputs, int64_t w0, int64_t w1,
                                                         const ConvertFn& convert, const BatchOptions& o,
                                                         const fs::path& scratch, Progress* progress) {
  std::vector<Result<std::vector<Episode>>> results(size_t(w1 - w0),
                                                    Result<std::vector<Episode>>(std::vector<Episode>{}));
  parallel_for(
      w1 - w0,
      [&](int64_t b, int64_t e) {
        for (int64_t k = b; k < e; ++k) {
          const std::string& input = inputs[size_t(w0 + k)];
          auto& r = results[size_t(k)];
          try {
            r = o.isolate ? convert_in_child(convert, input, w0 + k, scratch, o.input_timeout_s)
                          : convert(input, w0 + k);
          } catch (const StatusError& err) {
            r = err.status();
          } catch (const std::exception& err) {
            r = internal_error(std::string("converter threw: ") + err.what());
          }
          if (!r.is_ok()) r = Status(r.status()).with_path(input);
          progress->add();
        }
      },
      o.threads);
  return results;
}

/// Writes one input's episodes and counts them (and the frames they mask) in `report`.
Status write_episodes(const std::vector<Episode>& episodes, const std::string& input, DatasetWriter* writer,
                      BatchReport* report) {
  for (const auto& e : episodes) {
    Status st = writer->add(e);
    if (!st.is_ok()) return st.with_path(input);
    ++report->episodes;
    report->frames += e.num_frames();
    if (auto m = e.attributes.find("masked"); m != e.attributes.end() && m->is_object() && !m->empty())
      report->masked.push_back({input, e.id, e.num_frames(), *m});
  }
  return Status::ok();
}

nlohmann::json failures_json(const std::vector<BatchFailure>& failures) {
  nlohmann::json out = {{"format", "gala-batch-failures"}, {"version", 1}, {"failed", nlohmann::json::array()}};
  for (const auto& f : failures) out["failed"].push_back({{"input", f.input}, {"error", f.status.to_string()}});
  return out;
}

// ---- the steps of run_batch -------------------------------------------------------------

Status check_batch_options(const BatchOptions& o) {
  if (o.part_count < 1 || o.part_index < 0 || o.part_index >= o.part_count)
    return usage_error(fmt::format("part {}/{} is out of range", o.part_index, o.part_count));
  if (o.inputs_per_group < 1) return usage_error("inputs per group must be at least 1");
  return Status::ok();
}

// every job of the batch writes the same batch description; a different one means the
// folder holds another batch (other inputs, grouping or config)
nlohmann::json batch_description(const std::vector<std::string>& inputs, const BatchOptions& o, int64_t groups) {
  Xxh64Stream list_hash(0);
  for (const auto& in : inputs) list_hash.update(in.data(), in.size() + 1);  // with the NUL
  return {{"format", "gala-batch"},
          {"version", 1},
          {"prefix", o.writer.shard_prefix},
          {"inputs", int64_t(inputs.size())},
          {"inputs_per_group", o.inputs_per_group},
          {"groups", groups},
          {"input_list_xxh64", hex64(list_hash.digest())},
          {"config_hash", o.writer.config_hash}};
}

// writes the batch description, or checks that the folder's is the same
Status claim_batch_folder(const std::string& batch_path, const nlohmann::json& batch) {
  std::error_code ec;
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
    return Status::ok();
  }
  return write_file_atomic(batch_path, batch.dump(1) + "\n");
}

/// Removes the scratch folder of isolated conversions when the run ends.
struct RemoveScratch {
  fs::path dir;
  bool on;
  ~RemoveScratch() {
    std::error_code e;
    if (on) fs::remove_all(dir, e);
  }
};

// ids of the groups other parts have finished: an input here may repeat one of them
EpisodeIds ids_of_other_parts(const std::string& out_dir, int64_t groups, const BatchOptions& o) {
  EpisodeIds ids(out_dir);
  for (int64_t g = 0; g < groups; ++g)
    if (g % o.part_count != o.part_index)
      if (std::optional<Manifest> done = done_group(out_dir, o.writer.shard_prefix, g))
        ids.claim_group(std::make_shared<const Manifest>(std::move(*done)), g);
  return ids;
}

/// What the steps of one job share while it converts its groups.
struct BatchJob {
  const std::vector<std::string>& inputs;
  const std::string& out_dir;
  const ConvertFn& convert;
  const BatchOptions& o;
  const fs::path& scratch;
  EpisodeIds& ids;
  BatchReport& report;
  Progress& progress;

  const std::string& prefix() const { return o.writer.shard_prefix; }
  /// Inputs [begin, end) of group g.
  std::pair<int64_t, int64_t> range(int64_t g) const {
    const int64_t begin = g * o.inputs_per_group;
    return {begin, std::min<int64_t>(int64_t(inputs.size()), begin + o.inputs_per_group)};
  }
};

// with resume, whether group g is done (its episodes claimed and its inputs counted);
// a group whose inputs failed last time is converted again
bool resume_done_group(BatchJob& job, int64_t g) {
  const auto [begin, end] = job.range(g);
  if (std::optional<Manifest> done = done_group(job.out_dir, job.prefix(), g)) {
    job.ids.claim_group(std::make_shared<const Manifest>(std::move(*done)), g);
    job.report.resumed += end - begin;
    ++job.report.groups_resumed;
    job.progress.add(end - begin);
    return true;
  }
  std::error_code ec;
  if (fs::exists(fs::path(job.out_dir) / group_failures_name(job.prefix(), g), ec)) {
    log::info("group {}: some inputs failed last time; converting the group again", g);
    ++job.report.groups_retried;
  }
  return false;
}

// checks and writes one converted input of group g, then frees its episodes; the
// status is the input's (a failure skips it or stops the run)
Status store_input(BatchJob& job, int64_t g, const std::string& input, Result<std::vector<Episode>>& r,
                   DatasetWriter& writer) {
  Status st = r.status();
  if (st.is_ok()) st = job.ids.check(*r, input, g);
  if (st.is_ok()) {
    job.ids.claim(*r, input, g);
    st = write_episodes(*r, input, &writer, &job.report);
  }
  r = std::vector<Episode>{};  // free the episodes now
  return st;
}

// convert a window of inputs in parallel (each into its own slot), then write the
// window in input order and free it: memory stays at a few episodes per thread
Status convert_group_inputs(BatchJob& job, int64_t g, DatasetWriter& writer) {
  const BatchOptions& o = job.o;
  const auto [begin, end] = job.range(g);
  const int64_t window = 2 * int64_t(o.threads > 0 ? o.threads : default_threads());
  for (int64_t w0 = begin; w0 < end; w0 += window) {
    const int64_t w1 = std::min(end, w0 + window);
    std::vector<Result<std::vector<Episode>>> results =
        convert_window(job.inputs, w0, w1, job.convert, o, job.scratch, &job.progress);
    for (int64_t k = 0; k < w1 - w0; ++k) {
      const std::string& input = job.inputs[size_t(w0 + k)];
      const Status st = store_input(job, g, input, results[size_t(k)], writer);
      if (!st.is_ok()) {
        if (o.stop_on_error) return st;
        log::warn("skipped input: {}", st.to_string());
        job.report.failures.push_back({input, st});
        continue;
      }
      ++job.report.converted;
    }
  }
  return Status::ok();
}

// failures are recorded before the fragment manifest, so a group with failed inputs
// is never taken as done (resume retries it); a clean group drops an old record
Status record_group_failures(const BatchJob& job, int64_t g, size_t failures_before) {
  const std::vector<BatchFailure>& failures = job.report.failures;
  const fs::path failed = fs::path(job.out_dir) / group_failures_name(job.prefix(), g);
  std::error_code ec;
  if (failures.size() > failures_before) {
    const std::vector<BatchFailure> mine_failed(failures.begin() + long(failures_before), failures.end());
    return write_file_atomic(failed.string(), failures_json(mine_failed).dump(1) + "\n");
  }
  if (fs::exists(failed, ec) && !fs::remove(failed, ec))
    return io_error("cannot remove the old failure record: " + ec.message(), {.path = failed.string()});
  return Status::ok();
}

// converts group g into its shards and fragment manifest
Status convert_group(BatchJob& job, int64_t g) {
  const std::string& prefix = job.prefix();
  // the fragment manifest marks the group done: it goes first and comes back last;
  // temporaries of this group's names are a killed job's (this job is their only
  // writer now); other parts' jobs may be writing theirs in the same folder
  const fs::path fragment = fs::path(job.out_dir) / group_manifest_name(prefix, g);
  std::error_code ec;
  fs::remove(fragment, ec);
  remove_stale_temporaries(job.out_dir, fmt::format("{}-{:05}", prefix, g) + "-");
  remove_stale_temporaries(job.out_dir, fmt::format("{}-{:05}", prefix, g) + ".");
  const size_t failures_before = job.report.failures.size();
  DatasetWriteOptions w = job.o.writer;
  w.shard_prefix = fmt::format("{}-{:05}", prefix, g);
  w.manifest_name = group_manifest_name(prefix, g);
  GALA_ASSIGN_OR_RETURN(DatasetWriter writer, DatasetWriter::create(job.out_dir, w));
  GALA_RETURN_IF_ERROR(convert_group_inputs(job, g, writer));
  GALA_RETURN_IF_ERROR(record_group_failures(job, g, failures_before));
  GALA_RETURN_IF_ERROR(writer.finish().status());
  ++job.report.groups_written;
  return Status::ok();
}

}  // namespace

std::string MaskedFrames::to_string() const {
  std::string out;
  for (const auto& [side, reasons] : by_side.items()) {
    int total = 0;
    std::string why;
    for (const auto& [reason, count] : reasons.items()) {
      const int c = count.is_number_integer() ? count.get<int>() : 0;
      total += c;
      why += fmt::format("{}{} {}", why.empty() ? "" : ", ", reason, c);
    }
    out += fmt::format("{}{} hand masked on {} of {} frames ({})", out.empty() ? "" : "; ", side, total, frames, why);
  }
  return out;
}

bool MaskedFrames::side_empty() const {
  for (const auto& [side, reasons] : by_side.items()) {
    int total = 0;
    for (const auto& [reason, count] : reasons.items()) total += count.is_number_integer() ? count.get<int>() : 0;
    if (total >= frames) return true;
  }
  return false;
}

std::string group_failures_name(const std::string& prefix, int64_t group) {
  return fmt::format("{}-{:05}.failed.json", prefix, group);
}

Result<std::vector<BatchFailure>> recorded_failures(const std::string& out_dir, const std::string& prefix) {
  std::vector<std::pair<std::string, std::string>> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out_dir, ec)) {
    const std::string name = e.path().filename().string();
    const std::string tail = ".failed.json";
    if (name.rfind(prefix + "-", 0) == 0 && name.size() > tail.size() &&
        name.compare(name.size() - tail.size(), tail.size(), tail) == 0)
      files.emplace_back(name, e.path().string());
  }
  if (ec) return io_error("cannot list output folder: " + ec.message(), {.path = out_dir});
  std::sort(files.begin(), files.end());
  std::vector<BatchFailure> out;
  for (const auto& [name, path] : files) {
    GALA_ASSIGN_OR_RETURN(std::string text, read_file(path));
    try {
      const nlohmann::json record = nlohmann::json::parse(text);  // kept alive for the loop
      for (const auto& f : record.at("failed"))
        out.push_back({f.at("input").get<std::string>(), invalid_argument(f.at("error").get<std::string>())});
    } catch (const std::exception& e) {
      return invalid_argument(std::string("unreadable failure record: ") + e.what(), {.path = path});
    }
  }
  return out;
}

Result<BatchReport> run_batch(const std::vector<std::string>& inputs, const std::string& out_dir,
                              const ConvertFn& convert, const BatchOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  GALA_RETURN_IF_ERROR(check_batch_options(o));
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return io_error("cannot create output folder: " + ec.message(), {.path = out_dir});

  const std::string prefix = o.writer.shard_prefix;
  const int64_t n = int64_t(inputs.size());
  const int64_t groups = (n + o.inputs_per_group - 1) / o.inputs_per_group;
  const std::string batch_path = (fs::path(out_dir) / batch_file_name(prefix)).string();
  GALA_RETURN_IF_ERROR(claim_batch_folder(batch_path, batch_description(inputs, o, groups)));
  BatchReport report;
  std::vector<int64_t> mine;
  for (int64_t g = o.part_index; g < groups; g += o.part_count) {
    mine.push_back(g);
    report.inputs += std::min<int64_t>(o.inputs_per_group, n - g * o.inputs_per_group);
  }
  Progress progress("convert", report.inputs, "inputs", o.progress);
  // with isolation, episodes come back from the children through this folder
  const fs::path scratch = fs::path(out_dir) / fmt::format(".gala-isolate-{}", ::getpid());
  if (o.isolate) {
    fs::create_directories(scratch, ec);
    if (ec) return io_error("cannot create a scratch folder: " + ec.message(), {.path = scratch.string()});
  }
  const RemoveScratch remove_scratch{scratch, o.isolate};
  EpisodeIds ids = ids_of_other_parts(out_dir, groups, o);
  BatchJob job{inputs, out_dir, convert, o, scratch, ids, report, progress};
  for (const int64_t g : mine) {
    if (o.resume && resume_done_group(job, g)) continue;
    GALA_RETURN_IF_ERROR(convert_group(job, g));
  }
  progress.finish();
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

std::string batch_file_name(const std::string& prefix) { return prefix + ".batch.json"; }

Status send_back_duplicates(const std::string& out_dir, const std::string& prefix,
                            const std::vector<std::pair<int64_t, std::string>>& groups,
                            const std::vector<Manifest>& parts) {
  // groups of different parts were converted without seeing each other: an episode id
  // that an earlier group already has makes the later group a duplicate. That group is
  // sent back (its fragment manifest removed, the input recorded as failed) so that its
  // part, run again, converts it without the duplicate while every other group stays.
  std::map<std::string, size_t> first;
  std::map<size_t, std::vector<BatchFailure>> back;
  for (size_t k = 0; k < parts.size(); ++k)
    for (const auto& e : parts[k].episodes) {
      auto [it, fresh] = first.emplace(e.id, k);
      if (fresh) continue;
      const Manifest& a = parts[it->second];
      const auto ea = std::find_if(a.episodes.begin(), a.episodes.end(), [&](const auto& x) { return x.id == e.id; });
      const std::string input_a = episode_source(out_dir, a, *ea), input_b = episode_source(out_dir, parts[k], e);
      const std::string message = fmt::format("duplicate episode id '{}': input {} (group {}) already gave it", e.id,
                                              input_a, groups[it->second].first);
      back[k].push_back({input_b, invalid_argument(message, {.path = input_b, .episode = e.id, .field = "id"})});
    }
  if (back.empty()) return Status::ok();
  std::string list;
  for (const auto& [k, failures] : back) {
    const int64_t g = groups[k].first;
    GALA_RETURN_IF_ERROR(write_file_atomic((fs::path(out_dir) / group_failures_name(prefix, g)).string(),
                                           failures_json(failures).dump(1) + "\n"));
    std::error_code ec;
    fs::remove(groups[k].second, ec);
    for (const auto& f : failures)
      list += fmt::format("{}group {}: {}, {}", list.empty() ? "" : "; ", g, f.input, f.status.message());
  }
  return invalid_argument(fmt::format("{} group(s) repeat episode ids of earlier groups and were sent back for "
                                      "conversion again; run their --part jobs again, then merge: {}",
                                      back.size(), list),
                          {.path = out_dir});
}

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
    if (k < int64_t(found.size()) && found[size_t(k)].first == g)
      ++k;
    else
      missing.push_back(g);
  }
  if (!missing.empty() && !allow_missing) {
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 10; ++i) list += (i ? ", " : "") + std::to_string(missing[i]);
    if (missing.size() > 10) list += ", …";
    return not_found(
        fmt::format("{} groups not converted yet (groups {}): run the remaining --part jobs", missing.size(), list),
        {.path = out_dir});
  }
  std::vector<Manifest> parts;
  for (const auto& [g, path] : found) {
    GALA_ASSIGN_OR_RETURN(Manifest m, Manifest::load(path));
    parts.push_back(std::move(m));
  }
  GALA_RETURN_IF_ERROR(send_back_duplicates(out_dir, prefix, found, parts));
  GALA_ASSIGN_OR_RETURN(Manifest merged, merge_manifests(parts));
  // every group is done, so no job writes here any more: a killed one's leftovers go
  remove_stale_temporaries(out_dir, missing.empty() ? std::string() : std::string(kManifestFileName));
  if (merged.episodes.empty())
    return invalid_argument("no episode was converted (every input failed?): manifest.json not written",
                            {.path = out_dir});
  GALA_RETURN_IF_ERROR(merged.save((fs::path(out_dir) / kManifestFileName).string()));
  return merged;
}

}  // namespace gala::shard
