// A DROID raw episode folder (trajectory.h5 without images + metadata_<uuid>.json) in the
// dataset's layout, for benchmarks: a smooth reach with one grasp, `steps` frames at 15 Hz.
#pragma once

#include <filesystem>
#include <string>

namespace gala::io::bench {

/// Writes `dir`/trajectory.h5 and `dir`/metadata_<uuid>.json; `variant` shifts the motion
/// so that episodes differ (and get different fingerprints).
void write_droid_raw_episode(const std::filesystem::path& dir, int steps, int variant, const std::string& uuid);

}  // namespace gala::io::bench
