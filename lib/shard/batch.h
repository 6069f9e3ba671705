// Partitioned, resumable batch conversion into shards. Inputs are sorted and cut into
// fixed groups; group j becomes shards "<prefix>-<j>-NNNNN.gshard" plus a fragment
// manifest, whichever job converts it. `--part i/N` takes the groups j ≡ i (mod N), so
// one job and N jobs write the same files byte for byte; finalize_batch() merges the
// fragments into manifest.json. A bad input is reported and skipped (or stops the run).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/progress.h"
#include "core/status.h"
#include "shard/episode.h"
#include "shard/manifest.h"
#include "shard/writer.h"

namespace gala::shard {

struct BatchOptions {
  int part_index = 0;          ///< this job's part, 0-based (--part i/N)
  int part_count = 1;          ///< number of parts
  int inputs_per_group = 64;   ///< inputs per group (the unit of partitioning and resume)
  bool stop_on_error = false;  ///< a failed input stops the run instead of being skipped
  bool resume = true;          ///< skip groups whose fragment manifest and shards exist
  int threads = 0;             ///< inputs of a group converted in parallel (<= 0: all cores)
  /// Converts each input in a child process (fork), so that a reader that crashes or
  /// hangs on a damaged file (HDF5 1.10 does on some) fails that input only; the
  /// episodes come back through a scratch shard in the output folder, bit for bit.
  bool isolate = false;
  double input_timeout_s = 0;  ///< with isolate: a child running longer is killed (0: no limit)
  DatasetWriteOptions writer;  ///< codec, dtype, size cap; writer.shard_prefix is the base name
  ProgressOptions progress;
};

/// Converts one input (a raw episode file or folder) into zero or more episodes.
/// Must be thread-safe and depend only on its arguments (determinism).
using ConvertFn = std::function<Result<std::vector<Episode>>(const std::string& input, int64_t input_index)>;

struct BatchFailure {
  std::string input;
  Status status;
};

/// Frames a converter masked (stored invalid) in one episode, per side and reason, as
/// the episode's `masked` attribute states them ({"right": {"non-finite": 120}, …}).
struct MaskedFrames {
  std::string input;
  std::string episode;
  int frames = 0;          ///< frames of the episode
  nlohmann::json by_side;  ///< side name -> {reason: frame count}
  /// "right hand masked on 120 of 120 frames (non-finite 120)"; sides joined by "; ".
  std::string to_string() const;
  /// Whether some side is masked on every frame (it holds no cloud at all).
  bool side_empty() const;
};

struct BatchReport {
  int64_t inputs = 0;     ///< inputs in this part
  int64_t converted = 0;  ///< inputs converted now
  int64_t resumed = 0;    ///< inputs in groups skipped because they were done
  int64_t episodes = 0, frames = 0;
  int groups_written = 0, groups_resumed = 0;
  int groups_retried = 0;  ///< groups converted again because an input had failed
  std::vector<BatchFailure> failures;
  std::vector<MaskedFrames> masked;  ///< episodes of converted inputs with masked frames
  double seconds = 0;
};

/// Runs this job's part. Errors: the output folder cannot be written, or (with
/// stop_on_error) the first failed input, named with its path.
Result<BatchReport> run_batch(const std::vector<std::string>& inputs, const std::string& out_dir,
                              const ConvertFn& convert, const BatchOptions& options);

/// Merges every group's fragment manifest in `out_dir` into manifest.json, in group
/// order. Errors name the missing groups unless `allow_missing`.
Result<Manifest> finalize_batch(const std::string& out_dir, const std::string& prefix = "shard",
                                bool allow_missing = false);

/// Finds episode ids that a later group repeats from an earlier one (groups of
/// different --part jobs never see each other); each such later group is sent back: its
/// fragment manifest is removed and its duplicate inputs are recorded as failed, so that
/// its part, run again, converts it without them. `groups` are (group, fragment path) in
/// group order beside their manifests. Errors: some group was sent back (message names
/// every duplicate with both inputs).
Status send_back_duplicates(const std::string& out_dir, const std::string& prefix,
                            const std::vector<std::pair<int64_t, std::string>>& groups,
                            const std::vector<Manifest>& parts);

/// Expands arguments into a sorted, de-duplicated list of inputs: plain paths, glob
/// patterns (`*`, `?`, `[...]`), and `@file` list files (one path or pattern per line,
/// `#` comments). Errors: a pattern that matches nothing, an unreadable list file.
Result<std::vector<std::string>> expand_inputs(const std::vector<std::string>& args);

/// Parses "i/N" (0 <= i < N) into (i, N); usage error otherwise.
Result<std::pair<int, int>> parse_part(std::string_view text);

/// Name of the batch description every job writes: "<prefix>.batch.json".
std::string batch_file_name(const std::string& prefix);

/// Name of group j's fragment manifest: "<prefix>-<j:05>.manifest.json".
std::string group_manifest_name(const std::string& prefix, int64_t group);

/// Name of group j's record of failed inputs: "<prefix>-<j:05>.failed.json". It exists
/// only while some input of the group failed; resume converts such a group again.
std::string group_failures_name(const std::string& prefix, int64_t group);

/// The failed inputs recorded by every group in `out_dir` (the error as text), in group order.
Result<std::vector<BatchFailure>> recorded_failures(const std::string& out_dir, const std::string& prefix = "shard");

}  // namespace gala::shard
