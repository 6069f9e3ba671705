// Internal to lib/embodiment: the start-up cache of loaded embodiments. What a load
// derives from its files (the model with its repaired link meshes, the MuJoCo model of
// an MJCF, each side's link samples) is kept in one file per (spec, options) under the
// cache folder and read back by the next job with the same inputs (docs/embodiments.md,
// "Start-up cache").
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "embodiment/cloud.h"
#include "embodiment/embodiment.h"
#include "embodiment/kinematics.h"
#include "embodiment/model_builder.h"

namespace gala::embodiment {

/// Bump when the entry's layout changes: entries of another format version are never
/// read. (Changes to what a load computes are covered by the program's build id, which
/// is part of every key.)
inline constexpr uint32_t kStartupCacheFormat = 1;

/// The cache folder: $GALA_CACHE_DIR, else $XDG_CACHE_HOME/gala, else $HOME/.cache/gala;
/// empty when GALA_CACHE_DIR is "off" (or none of them is set).
std::filesystem::path startup_cache_folder();

/// Counts of this process's cache lookups and writes (tests, debugging).
struct StartupCacheCounts {
  int hits = 0;      ///< loads served from an entry
  int misses = 0;    ///< no entry, or one whose files changed
  int rejected = 0;  ///< damaged entries ignored
  int writes = 0;    ///< entries written
};
StartupCacheCounts startup_cache_counts();

/// What an entry restores: the model as its loader left it (spec couplings not applied)
/// and the cloud of each side the spec has (by side index).
struct CachedEmbodiment {
  std::shared_ptr<KinematicModel> model;
  std::array<std::shared_ptr<const EndEffectorCloud>, 2> clouds;
};

/// The entry of one load. The key is XXH64 (under two seeds) of the cache format and
/// library version, the spec file's bytes, the model file's bytes and every spec field
/// and option the derived state depends on (which links get surfaces among them); the
/// entry also records the mesh (and MJCF include) files the load read, with their sizes
/// and hashes, and the paths tried before them, and is current only while those are
/// unchanged.
class StartupCache {
 public:
  /// Disabled (lookup misses, store does nothing) when the cache is off, the folder is
  /// unusable or the spec or model file cannot be read.
  StartupCache(const EmbodimentSpec& spec, const LoadOptions& options, int num_points);

  bool enabled() const { return !entry_.empty(); }
  /// <folder>/embodiment/<name>-<key>.gemb
  const std::filesystem::path& entry_path() const { return entry_; }

  /// The entry when it exists, is intact and current; its load messages are logged
  /// again. A damaged entry is ignored with a warning (and rewritten by store()).
  std::optional<CachedEmbodiment> lookup() const;

  /// Records the model right after its load (before couplings change it), the files the
  /// load read and its messages; no-op when disabled or `inputs` is incomplete.
  void begin_store(const KinematicModel& model, const LoadInputs& inputs, const std::vector<LoadMessage>& messages);
  /// Adds the clouds and writes the entry atomically; a failure to write is one warning
  /// per process and leaves the load unaffected.
  void finish_store(const std::array<std::shared_ptr<const EndEffectorCloud>, 2>& clouds);

 private:
  std::filesystem::path entry_;
  std::filesystem::path spec_path_, model_path_;
  uint64_t spec_hash_ = 0, model_hash_ = 0;  // of the files when the key was made
  uint64_t key_[2] = {0, 0};
  LoadOptions options_;
  std::string pending_;  // payload begun by begin_store
};

}  // namespace gala::embodiment
