// Summaries of datasets, shards and episodes for gala-inspect: JSON for machines and
// a short text rendering for people.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

#include "shard/reader.h"

namespace gala::shard {

/// Counts per embodiment and dataset, shard sizes, statistics (from the manifest when
/// there is one, else from the shard indexes alone).
nlohmann::json describe_dataset(const Dataset& dataset);
/// Metadata, validity per side, array table, vector names and cloud extents of one episode.
nlohmann::json describe_episode(const EpisodeView& episode);

std::string format_dataset_summary(const nlohmann::json& description);
std::string format_episode_summary(const nlohmann::json& description);

}  // namespace gala::shard
