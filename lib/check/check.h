// Dataset validation for gala-check and the writers: every problem is collected as a
// Finding with its location (shard, byte offset, episode, frame, side, field) instead
// of stopping at the first. The list of checks is in docs/tools/gala-check.md.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/file.h"
#include "core/progress.h"
#include "shard/manifest.h"
#include "shard/reader.h"

namespace gala::check {

enum class Severity { kError, kWarning };

struct Finding {
  Severity severity = Severity::kError;
  std::string check;  ///< short id of the check, e.g. "checksum", "nan", "timestamps"
  /// Where: `path` is the shard file (or manifest); episode, frame, side, field as set.
  ErrorContext where;
  std::optional<uint64_t> offset;  ///< byte offset in the shard, for structural findings
  std::string message;

  /// "error: <message>, <shard>, byte <offset>, episode <e>, frame <f>, side <s>, field <x> [check]"
  std::string to_string() const;
  nlohmann::json to_json() const;
};

/// Per embodiment kind, how far (m) points may lie from the wrist/root origin.
struct SizeBounds {
  double human_hand_m = 0.30;
  double dexterous_hand_m = 0.35;
  double gripper_m = 0.30;
  /// The cloud centroid must lie within this fraction of the bound from the origin.
  double centroid_fraction = 0.6;
  double for_kind(const std::string& kind) const;
};

struct CheckOptions {
  /// Header and payload XXH64 of every block. With a manifest, a shard whose whole-file
  /// hash matches the manifest skips the per-block payload hashes (one pass instead of
  /// two); a mismatch triggers them to locate the damage.
  bool verify_checksums = true;
  bool content = true;         ///< NaN/Inf, zero fill, poses, bounds, timestamps, part ids
  int expected_points = 1024;  ///< points per cloud; 0 accepts any count
  SizeBounds bounds;
  double rotation_tolerance = 1e-4;      ///< max |RᵀR − I| entry of a stored pose
  int threads = 0;                       ///< shards checked in parallel (<= 0: default)
  size_t max_findings_per_episode = 20;  ///< further findings of one episode are counted, not listed
  ProgressOptions progress{.quiet = true};
};

struct CheckReport {
  std::vector<Finding> findings;
  int shards = 0;
  int64_t episodes = 0;
  uint64_t frames = 0;
  uint64_t bytes = 0;
  uint64_t suppressed = 0;  ///< findings counted but not listed (max_findings_per_episode)
  double seconds = 0;

  int errors() const;
  int warnings() const;
  /// Human summary: one line per finding, then totals.
  std::string to_text() const;
  nlohmann::json to_json() const;
};

/// Checks a dataset given as a manifest file, a folder with manifest.json, or a single
/// .gshard; with a manifest, also checks that manifest and shards agree.
CheckReport check_path(const std::string& path, const CheckOptions& options = {});
/// Checks a list of shards (and, when given, their manifest).
CheckReport check_shards(const std::vector<std::string>& shard_paths, const shard::Manifest* manifest,
                         const std::string& manifest_path, const CheckOptions& options = {});

/// Structural checks of one mapped shard (header, every block, padding, index, trailer),
/// verifying payload checksums when `verify_payloads`. Appends findings; returns true
/// when the shard can be opened for content checks.
bool check_shard_structure(const MappedFile& file, bool verify_payloads, std::vector<Finding>* findings);

/// Content checks of one decoded episode.
void check_episode_content(const shard::EpisodeView& episode, const std::string& shard_path,
                           const CheckOptions& options, std::vector<Finding>* findings, uint64_t* suppressed);

}  // namespace gala::check
