// The native-kinematics baseline (robot-only track of the paper's Table II): each
// transition's feature is the embodiment's own joint-state change q(goal) − q(start),
// laid out over the union of the dataset's state names. Written as a feature sidecar
// (docs/formats/features.md) by `gala-features native`.
#pragma once

#include <string>
#include <vector>

#include "core/status.h"
#include "eval/retrieval.h"
#include "pairs/features.h"
#include "shard/reader.h"

namespace gala::eval {

struct NativeFeatureOptions {
  /// Frames from start to goal. Dense (no annotations): every pair (s, s + H) of every
  /// episode with some side valid at both ends. With annotations: the goal of a line that
  /// gives none (0: every line must give its goal).
  int horizon = 0;
  /// z-score each column over the rows whose episode has that state entry (mean and
  /// population standard deviation; a constant column is only centred); absent entries
  /// stay 0.
  bool standardise = false;
};

/// The state names of the dataset's episodes, merged in first-seen order (episode order,
/// then state order): the columns of a native feature.
Result<std::vector<std::string>> native_state_names(const shard::Dataset& dataset);

/// Dense native features: one row per (episode, s, s + H) with some side valid at both
/// ends, in episode then start order; `episodes` lists every dataset episode.
/// Description: method "native", horizon, state_names, standardised (and mean, std).
/// Errors: horizon < 1; a dataset whose episodes have no state entries.
Result<pairs::FeatureTable> native_features(const shard::Dataset& dataset, const NativeFeatureOptions& options);

/// Native features of annotated transitions (episode, start, goal), one row per distinct
/// transition, in episode then start then goal order, whatever the validity of the sides
/// (the joint state exists at every frame). Errors (invalid_argument, naming
/// `annotations_path` and the line): an episode not in the dataset, a start or goal
/// outside the episode, a goal not after the start, no goal and no horizon.
Result<pairs::FeatureTable> native_features(const shard::Dataset& dataset,
                                            const std::vector<RetrievalAnnotation>& annotations,
                                            const NativeFeatureOptions& options,
                                            const std::string& annotations_path = {});

}  // namespace gala::eval
