// Small example datasets for the pair tests, written once per process into a temp folder.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/status.h"
#include "shard/reader.h"
#include "shard/synthetic.h"

namespace gala::pairs::testing {

/// 2 gripper + 2 hand episodes of 20 frames, 256 points, at 15 Hz.
inline const shard::Dataset& example_dataset() {
  static const shard::Dataset ds = [] {
    const auto dir = std::filesystem::temp_directory_path() / ("gala_pairs_test_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    shard::ExampleDatasetOptions o;
    o.gripper_episodes = 2;
    o.hand_episodes = 2;
    o.episode.num_frames = 20;
    o.episode.num_points = 256;
    value_or_throw(shard::write_example_dataset(dir.string(), o));
    return value_or_throw(shard::Dataset::open(dir.string()));
  }();
  return ds;
}

}  // namespace gala::pairs::testing
