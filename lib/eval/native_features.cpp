// Native-kinematics features: joint-state changes over the union of state names.
#include "eval/native_features.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <tuple>
#include <unordered_map>

namespace gala::eval {
namespace {

// the columns: the union of state names, and per episode the column of each entry
struct Columns {
  std::vector<std::string> names;
  std::vector<std::vector<int>> of_episode;  // dataset ordinal → column per state entry
  std::vector<std::string> ids;              // dataset ordinal → episode id
};

Result<Columns> columns_of(const shard::Dataset& dataset) {
  Columns c;
  std::unordered_map<std::string, int> at;
  c.of_episode.resize(size_t(dataset.num_episodes()));
  for (int64_t i = 0; i < dataset.num_episodes(); ++i) {
    GALA_ASSIGN_OR_RETURN(const shard::EpisodeView v, dataset.episode(i));
    c.ids.push_back(v.id());
    for (const auto& n : v.info().state_names) {
      const auto [it, fresh] = at.emplace(n, int(c.names.size()));
      if (fresh) c.names.push_back(n);
      c.of_episode[size_t(i)].push_back(it->second);
    }
  }
  if (c.names.empty())
    return invalid_argument("no episode of the dataset has state entries (episode.state_names): no native feature",
                            {.field = "state_names"});
  return c;
}

// rows under construction, with which columns each row's episode has
struct Builder {
  pairs::FeatureTable table;
  std::vector<uint8_t> present;  // rows × dim

  // the row q(g) − q(s) of episode ordinal `e` (view `v`, columns `cols`)
  void add(int32_t e, const shard::EpisodeView& v, const std::vector<int>& cols, int s, int g) {
    const size_t dim = size_t(table.dim);
    table.keys.push_back({e, s, g});
    table.values.resize(table.values.size() + dim, 0.f);
    present.resize(present.size() + dim, 0);
    float* out = table.values.data() + table.values.size() - dim;
    uint8_t* has = present.data() + present.size() - dim;
    const auto qs = v.state(s), qg = v.state(g);
    for (size_t k = 0; k < cols.size(); ++k) {
      out[cols[k]] = float(double(qg[k]) - double(qs[k]));
      has[cols[k]] = 1;
    }
  }

  // z-scores every column over the rows that have it; absent entries stay 0
  void standardise() {
    const size_t dim = size_t(table.dim), rows = table.keys.size();
    std::vector<double> mean(dim, 0), sd(dim, 0), n(dim, 0), rms(dim, 0);
    for (size_t r = 0; r < rows; ++r)
      for (size_t k = 0; k < dim; ++k)
        if (present[r * dim + k]) {
          mean[k] += table.values[r * dim + k];
          n[k] += 1;
        }
    for (size_t k = 0; k < dim; ++k) mean[k] = n[k] > 0 ? mean[k] / n[k] : 0;
    for (size_t r = 0; r < rows; ++r)
      for (size_t k = 0; k < dim; ++k)
        if (present[r * dim + k]) {
          sd[k] += std::pow(table.values[r * dim + k] - mean[k], 2);
          rms[k] += std::pow(table.values[r * dim + k], 2);
        }
    for (size_t k = 0; k < dim; ++k) {
      sd[k] = n[k] > 0 ? std::sqrt(sd[k] / n[k]) : 0;
      rms[k] = n[k] > 0 ? std::sqrt(rms[k] / n[k]) : 0;
    }
    for (size_t r = 0; r < rows; ++r)
      for (size_t k = 0; k < dim; ++k) {
        float& x = table.values[r * dim + k];
        // a spread below float rounding of the column's size is no spread: constant
        const bool spread = sd[k] > 1e-6 * rms[k] && sd[k] > 0;
        x = !present[r * dim + k] || !spread ? 0.f : float((x - mean[k]) / sd[k]);
      }
    table.description["mean"] = mean;
    table.description["std"] = sd;
  }
};

Builder start_table(const Columns& c, const NativeFeatureOptions& o) {
  Builder b;
  b.table.dim = int32_t(c.names.size());
  b.table.episodes = c.ids;
  b.table.description = {{"method", "native"},
                         {"created_by", "gala-features"},
                         {"feature", "q(goal) - q(start) over the union of the episodes' state names"},
                         {"state_names", c.names},
                         {"standardised", o.standardise}};
  return b;
}

}  // namespace

Result<std::vector<std::string>> native_state_names(const shard::Dataset& dataset) {
  GALA_ASSIGN_OR_RETURN(Columns c, columns_of(dataset));
  return c.names;
}

Result<pairs::FeatureTable> native_features(const shard::Dataset& dataset, const NativeFeatureOptions& o) {
  if (o.horizon < 1)
    return invalid_argument(fmt::format("horizon {} is not a positive number of frames", o.horizon),
                            {.field = "horizon"});
  GALA_ASSIGN_OR_RETURN(const Columns c, columns_of(dataset));
  Builder b = start_table(c, o);
  b.table.description["horizon"] = o.horizon;
  for (int64_t i = 0; i < dataset.num_episodes(); ++i) {
    GALA_ASSIGN_OR_RETURN(const shard::EpisodeView v, dataset.episode(i));
    for (int s = 0; s + o.horizon < v.num_frames(); ++s) {
      const int g = s + o.horizon;
      bool both = false;
      for (const Side side : kSides) both = both || (v.valid(s, side) && v.valid(g, side));
      if (both) b.add(int32_t(i), v, c.of_episode[size_t(i)], s, g);
    }
  }
  if (o.standardise) b.standardise();
  return std::move(b.table);
}

Result<pairs::FeatureTable> native_features(const shard::Dataset& dataset,
                                            const std::vector<RetrievalAnnotation>& annotations,
                                            const NativeFeatureOptions& o, const std::string& annotations_path) {
  if (annotations.empty()) return invalid_argument("no annotations", {.path = annotations_path});
  GALA_ASSIGN_OR_RETURN(const Columns c, columns_of(dataset));
  // the distinct transitions, by (episode ordinal, start, goal); frames are checked
  // against each episode as it is opened
  std::map<std::tuple<int64_t, int, int>, size_t> transitions;  // → first annotation
  for (size_t n = 0; n < annotations.size(); ++n) {
    const RetrievalAnnotation& a = annotations[n];
    const std::string at = a.line > 0 ? fmt::format("line {}", a.line) : fmt::format("annotation {}", n + 1);
    const ErrorContext where{.path = annotations_path, .episode = a.episode, .frame = a.start};
    const int64_t e = dataset.find(a.episode);
    if (e < 0) return not_found(fmt::format("{}: episode '{}' is not in the dataset", at, a.episode), where);
    int goal = 0;
    if (a.goal) {
      goal = *a.goal;
    } else if (o.horizon > 0) {
      goal = a.start + o.horizon;
    } else {
      return invalid_argument(fmt::format("{}: no goal: the line gives no \"goal\" and no horizon is given", at),
                              where);
    }
    if (goal <= a.start)
      return invalid_argument(fmt::format("{}: goal {} is not after start {}", at, goal, a.start), where);
    transitions.emplace(std::make_tuple(e, a.start, goal), n);
  }
  Builder b = start_table(c, o);
  if (o.horizon > 0) b.table.description["default_horizon"] = o.horizon;
  int64_t open = -1;
  std::optional<shard::EpisodeView> v;
  for (const auto& [key, n] : transitions) {
    const auto [e, s, g] = key;
    if (e != open) {
      GALA_ASSIGN_OR_RETURN(v, dataset.episode(e));
      open = e;
    }
    const RetrievalAnnotation& a = annotations[n];
    if (s < 0 || g >= v->num_frames()) {
      const std::string at = a.line > 0 ? fmt::format("line {}", a.line) : fmt::format("annotation {}", n + 1);
      return invalid_argument(fmt::format("{}: transition {} -> {} is outside episode '{}' (frames 0 to {})", at, s, g,
                                          a.episode, v->num_frames() - 1),
                              {.path = annotations_path, .episode = a.episode, .frame = s});
    }
    b.add(int32_t(e), *v, c.of_episode[size_t(e)], s, g);
  }
  if (o.standardise) b.standardise();
  return std::move(b.table);
}

}  // namespace gala::eval
