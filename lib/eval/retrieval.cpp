// Cross-embodiment retrieval: the metrics, the items files, and items built from
// annotations and latent-code sidecars.
#include "eval/retrieval.h"

#include <fmt/format.h>

#include <fmt/ranges.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <numeric>
#include <set>
#include <unordered_map>

#include "core/file.h"

namespace gala::eval {

double average_precision(const std::vector<uint8_t>& rel) {
  double hits = 0, sum = 0;
  for (size_t i = 0; i < rel.size(); ++i) {
    if (!rel[i]) continue;
    hits += 1;
    sum += hits / double(i + 1);
  }
  return hits > 0 ? sum / hits : 0.0;
}

namespace {

// ℓ2-normalised copies of the features, which all have the first one's length (an
// allowed zero feature stays zero: cosine 0 with everything)
Result<std::vector<std::vector<float>>> unit_features(const std::vector<RetrievalItem>& items, bool allow_zero) {
  const size_t dim = items.front().feature.size();
  std::vector<std::vector<float>> unit(items.size());
  for (size_t i = 0; i < items.size(); ++i) {
    const auto& f = items[i].feature;
    if (f.size() != dim || dim == 0)
      return invalid_argument(fmt::format("item {} has a feature of {} values, expected {}", i, f.size(), dim),
                              {.field = "feature"});
    double n2 = 0;
    for (float v : f) n2 += double(v) * v;
    if (!std::isfinite(n2) || (!(n2 > 0) && !allow_zero))
      return invalid_argument(
          fmt::format("item {} ({}, {}) has a zero or non-finite feature", i, items[i].embodiment, items[i].label),
          {.field = "feature"});
    const double inv = n2 > 0 ? 1.0 / std::sqrt(n2) : 0.0;
    unit[i].resize(dim);
    for (size_t k = 0; k < dim; ++k) unit[i][k] = float(f[k] * inv);
  }
  return unit;
}

// relevance flags of `gallery` to query q, in the order of cosine similarity (ties: the
// earlier gallery item first); `ranked` is scratch of the gallery's size
void rank_gallery(const std::vector<RetrievalItem>& items, const std::vector<std::vector<float>>& unit, size_t q,
                  const std::vector<size_t>& gallery, std::vector<std::pair<float, size_t>>& ranked,
                  std::vector<uint8_t>& rel) {
  const size_t dim = unit[q].size();
  for (size_t j = 0; j < gallery.size(); ++j) {
    double dot = 0;
    const auto& a = unit[q];
    const auto& b = unit[gallery[j]];
    for (size_t k = 0; k < dim; ++k) dot += double(a[k]) * b[k];
    ranked[j] = {float(dot), j};
  }
  std::stable_sort(ranked.begin(), ranked.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
  for (size_t j = 0; j < ranked.size(); ++j) rel[j] = items[gallery[ranked[j].second]].label == items[q].label;
}

// the metrics of one directed pair: `queries` of one embodiment against `gallery` of another
PairMetrics score_pair(const std::vector<RetrievalItem>& items, const std::vector<std::vector<float>>& unit,
                       const std::vector<size_t>& queries, const std::vector<size_t>& gallery, int precision_k) {
  PairMetrics pm;
  std::set<std::string> gallery_labels;
  for (size_t g : gallery) gallery_labels.insert(items[g].label);
  // per class: sums of the three metrics over its queries
  std::map<std::string, std::array<double, 4>> per_class;  // r1, pk, ap, count
  std::vector<std::pair<float, size_t>> ranked(gallery.size());
  std::vector<uint8_t> rel(gallery.size());
  for (size_t q : queries) {
    if (!gallery_labels.count(items[q].label)) {
      ++pm.skipped;
      continue;
    }
    rank_gallery(items, unit, q, gallery, ranked, rel);
    const size_t k = std::min<size_t>(size_t(precision_k), rel.size());
    auto& c = per_class[items[q].label];
    c[0] += rel[0];
    c[1] += double(std::accumulate(rel.begin(), rel.begin() + long(k), 0)) / double(k);
    c[2] += average_precision(rel);
    c[3] += 1;
    ++pm.queries;
  }
  if (per_class.empty()) return pm;
  for (const auto& [label, c] : per_class) {
    pm.recall_at_1 += c[0] / c[3];
    pm.precision_at_k += c[1] / c[3];
    pm.mean_ap += c[2] / c[3];
  }
  pm.recall_at_1 /= double(per_class.size());
  pm.precision_at_k /= double(per_class.size());
  pm.mean_ap /= double(per_class.size());
  return pm;
}

// the report's totals: the macro average over the directed pairs that scored a query
Status average_over_pairs(RetrievalReport& report) {
  int scored = 0;
  for (const auto& p : report.pairs) {
    if (p.queries == 0) continue;
    report.recall_at_1 += p.recall_at_1;
    report.precision_at_k += p.precision_at_k;
    report.mean_ap += p.mean_ap;
    ++scored;
  }
  if (scored == 0) return invalid_argument("no query has a positive in another embodiment's gallery");
  report.recall_at_1 /= scored;
  report.precision_at_k /= scored;
  report.mean_ap /= scored;
  return Status::ok();
}

}  // namespace

const char* to_string(RetrievalTrack t) { return t == RetrievalTrack::kRobotOnly ? "robot-only" : "all"; }

bool is_human_item(const RetrievalItem& item, const RetrievalOptions& o) {
  if (!item.embodiment_kind.empty()) return item.embodiment_kind == "human_hand";
  return std::find(o.human_embodiments.begin(), o.human_embodiments.end(), item.embodiment) !=
         o.human_embodiments.end();
}

Result<RetrievalReport> cross_embodiment_retrieval(const std::vector<RetrievalItem>& all_items,
                                                   const RetrievalOptions& o) {
  if (all_items.empty()) return invalid_argument("no retrieval items");
  if (o.precision_k < 1) return invalid_argument("precision k must be at least 1");
  RetrievalReport report;
  report.precision_k = o.precision_k;
  report.track = o.track;
  // the track's items (a copy only when some are dropped)
  std::vector<RetrievalItem> robot_items;
  if (o.track == RetrievalTrack::kRobotOnly)
    for (const auto& it : all_items) {
      if (is_human_item(it, o))
        ++report.dropped_human;
      else
        robot_items.push_back(it);
    }
  const std::vector<RetrievalItem>& items = o.track == RetrievalTrack::kRobotOnly ? robot_items : all_items;
  report.items = int64_t(items.size());
  if (items.empty())
    return invalid_argument(fmt::format("the robot-only track has no items: all {} are human", all_items.size()),
                            {.field = "track"});
  GALA_ASSIGN_OR_RETURN(const std::vector<std::vector<float>> unit, unit_features(items, o.allow_zero_features));
  std::map<std::string, std::vector<size_t>> by_embodiment;
  for (size_t i = 0; i < items.size(); ++i) by_embodiment[items[i].embodiment].push_back(i);
  for (const auto& [e, rows] : by_embodiment) report.embodiments.push_back(e);
  if (by_embodiment.size() < 2)
    return invalid_argument(
        o.track == RetrievalTrack::kRobotOnly
            ? fmt::format("retrieval across embodiments needs at least two embodiments; the robot-only track keeps "
                          "{} ({} human items dropped)",
                          fmt::join(report.embodiments, ", "), report.dropped_human)
            : std::string("retrieval across embodiments needs at least two embodiments"),
        {.field = "embodiment"});
  for (const auto& [eq, queries] : by_embodiment) {
    for (const auto& [eg, gallery] : by_embodiment) {
      if (eq == eg) continue;
      PairMetrics pm = score_pair(items, unit, queries, gallery, o.precision_k);
      pm.query_embodiment = eq;
      pm.gallery_embodiment = eg;
      report.pairs.push_back(std::move(pm));
    }
  }
  GALA_RETURN_IF_ERROR(average_over_pairs(report));
  return report;
}

nlohmann::json RetrievalReport::to_json() const {
  nlohmann::json j = {{"recall_at_1", recall_at_1},
                      {"precision_at_k", precision_at_k},
                      {"k", precision_k},
                      {"mean_ap", mean_ap},
                      {"track", to_string(track)},
                      {"items", items},
                      {"dropped_human", dropped_human},
                      {"embodiments", embodiments}};
  auto& pj = j["pairs"] = nlohmann::json::array();
  for (const auto& p : pairs)
    pj.push_back({{"query", p.query_embodiment},
                  {"gallery", p.gallery_embodiment},
                  {"recall_at_1", p.recall_at_1},
                  {"precision_at_k", p.precision_at_k},
                  {"mean_ap", p.mean_ap},
                  {"queries", p.queries},
                  {"skipped", p.skipped}});
  return j;
}

std::string RetrievalReport::to_text() const {
  std::string out = fmt::format("track {}: {} items over {} embodiments", to_string(track), items, embodiments.size());
  if (track == RetrievalTrack::kRobotOnly) out += fmt::format(" ({} human items dropped)", dropped_human);
  out += "\n";
  out += fmt::format("{:<20} {:<20} {:>7} {:>7} {:>7} {:>8}\n", "query", "gallery", "R@1",
                                fmt::format("P@{}", precision_k), "mAP", "queries");
  for (const auto& p : pairs)
    out += fmt::format("{:<20} {:<20} {:>7.2f} {:>7.2f} {:>7.2f} {:>8}\n", p.query_embodiment, p.gallery_embodiment,
                       100 * p.recall_at_1, 100 * p.precision_at_k, 100 * p.mean_ap, p.queries);
  out += fmt::format("{:<41} {:>7.2f} {:>7.2f} {:>7.2f}\n", "macro average (%)", 100 * recall_at_1,
                     100 * precision_at_k, 100 * mean_ap);
  return out;
}

namespace {

// calls `row(line, text)` for each non-blank line (1-based line numbers); stops at the
// first error and returns it
// "line N" for an annotation read from a file, "annotation N" (1-based) for one made in code
std::string where_of(const RetrievalAnnotation& a, size_t index) {
  return a.line > 0 ? fmt::format("line {}", a.line) : fmt::format("annotation {}", index + 1);
}

}  // namespace

Result<std::vector<RetrievalItem>> load_retrieval_items(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(std::string text, read_file(path));
  std::vector<RetrievalItem> items;
  GALA_RETURN_IF_ERROR(pairs::for_each_json_line(text, [&](int64_t line, const std::string& row) -> Status {
    try {
      const auto j = nlohmann::json::parse(row);
      RetrievalItem it{j.at("embodiment").get<std::string>(), j.at("label").get<std::string>(),
                       j.at("feature").get<std::vector<float>>()};
      if (j.contains("episode")) it.episode = j["episode"].get<std::string>();
      if (j.contains("start")) it.start = j["start"].get<int>();
      if (j.contains("goal")) it.goal = j["goal"].get<int>();
      if (j.contains("embodiment_kind")) it.embodiment_kind = j["embodiment_kind"].get<std::string>();
      items.push_back(std::move(it));
    } catch (const std::exception& e) {
      return invalid_argument(fmt::format("line {}: {}", line, e.what()), {.path = path});
    }
    return Status::ok();
  }));
  return items;
}

Status write_retrieval_items(const std::string& path, const std::vector<RetrievalItem>& items) {
  std::string out;
  for (const auto& it : items) {
    out += fmt::format("{{\"embodiment\": {}, \"label\": {}", nlohmann::json(it.embodiment).dump(),
                       nlohmann::json(it.label).dump());
    if (!it.episode.empty()) out += fmt::format(", \"episode\": {}", nlohmann::json(it.episode).dump());
    if (it.start >= 0) out += fmt::format(", \"start\": {}", it.start);
    if (it.goal >= 0) out += fmt::format(", \"goal\": {}", it.goal);
    if (!it.embodiment_kind.empty())
      out += fmt::format(", \"embodiment_kind\": {}", nlohmann::json(it.embodiment_kind).dump());
    // fmt writes the shortest decimal that reads back to the same float
    out += fmt::format(", \"feature\": [{}]}}\n", fmt::join(it.feature, ", "));
  }
  return write_file_atomic(path, out);
}

Result<std::vector<RetrievalAnnotation>> load_retrieval_annotations(const std::string& path) {
  return pairs::read_annotations(path, /*require_label=*/true);
}

namespace {

using EpisodeIndex = std::unordered_map<std::string, size_t>;  // episode id → its row in a sidecar's episode list

std::vector<EpisodeIndex> index_episodes(const std::vector<LatentSource>& sources) {
  std::vector<EpisodeIndex> index(sources.size());
  for (size_t k = 0; k < sources.size(); ++k)
    for (size_t i = 0; i < sources[k].codes.episode_ids.size(); ++i)
      index[k].emplace(sources[k].codes.episode_ids[i], i);
  return index;
}

// every episode of `a` is in `b` (whose index is `b_index`) with the same frame count;
// the messages name the pair of files compared, `first` and `s`
Status episodes_contained(const LatentSource& first, const LatentSource& s, const LatentSource& a,
                          const LatentSource& b, const EpisodeIndex& b_index) {
  for (size_t i = 0; i < a.codes.episode_ids.size(); ++i) {
    const std::string& id = a.codes.episode_ids[i];
    const auto it = b_index.find(id);
    if (it == b_index.end())
      return invalid_argument(fmt::format("latent-code files {} and {} hold different episodes: '{}' is in {} but not "
                                          "in {}",
                                          first.name, s.name, id, a.name, b.name),
                              {.path = b.name, .episode = id});
    if (a.codes.episode_frames[i] != b.codes.episode_frames[it->second])
      return invalid_argument(fmt::format("latent-code files {} and {} hold different episodes: '{}' has {} frames in "
                                          "{} but {} in {}",
                                          first.name, s.name, id, a.codes.episode_frames[i], a.name,
                                          b.codes.episode_frames[it->second], b.name),
                              {.path = b.name, .episode = id, .field = "episodes.frames"});
  }
  return Status::ok();
}

// the sidecars agree: one horizon, the same episodes with the same frame counts
Status check_sources_agree(const std::vector<LatentSource>& sources, const std::vector<EpisodeIndex>& index) {
  const LatentSource& first = sources.front();
  const int H = first.codes.horizon;
  for (size_t k = 1; k < sources.size(); ++k) {
    const LatentSource& s = sources[k];
    if (s.codes.horizon != H)
      return invalid_argument(
          fmt::format("horizon mismatch: {} has horizon {}, {} has {}", s.name, s.codes.horizon, first.name, H),
          {.path = s.name, .field = "header.horizon"});
    GALA_RETURN_IF_ERROR(episodes_contained(first, s, first, s, index[k]));
    GALA_RETURN_IF_ERROR(episodes_contained(first, s, s, first, index[0]));
  }
  return Status::ok();
}

// the annotation an item is built from, and how errors name it
struct AnnotationSite {
  const RetrievalAnnotation& a;
  std::string at;  ///< "line N" or "annotation N"
  const std::string& annotations_path;
  ErrorContext ctx(std::string field) const {
    return ErrorContext{.path = annotations_path, .episode = a.episode, .frame = a.start, .field = std::move(field)};
  }
};

// the frame count of the annotated episode in the sidecars, once the pair (start,
// start + H) is known to lie in it as they encode it
Result<int> annotated_episode_frames(const AnnotationSite& site, const LatentSource& first, const EpisodeIndex& index) {
  const RetrievalAnnotation& a = site.a;
  const std::string& at = site.at;
  const int H = first.codes.horizon;
  const auto it = index.find(a.episode);
  if (it == index.end())
    return not_found(fmt::format("{}: episode '{}' is not in latent-code file {}", at, a.episode, first.name),
                     site.ctx("episode"));
  const int frames = first.codes.episode_frames[it->second];
  if (a.start < 0 || a.start >= frames)
    return invalid_argument(
        fmt::format("{}: start {} is outside episode '{}' (frames 0 to {})", at, a.start, a.episode, frames - 1),
        site.ctx("start"));
  if (a.goal && *a.goal != a.start + H)
    return invalid_argument(fmt::format("{}: goal {} is not start + horizon = {} + {} = {} (the pair the latent-code "
                                        "files encode)",
                                        at, *a.goal, a.start, H, a.start + H),
                            site.ctx("goal"));
  return frames;
}

// an item's embodiment, its kind and the episode's frame count in the dataset
struct ItemEmbodiment {
  std::string embodiment, kind;
  int dataset_frames = -1;  // -1: the episode is not in the dataset (or there is none)
};

// the annotation's embodiment, else that of the episode in `dataset` (which must have
// the sidecars' frame count `frames` when that is known, >= 0); the kind is the dataset
// episode's; `first_name` names the first sidecar
Result<ItemEmbodiment> item_embodiment(const AnnotationSite& site, int frames, const shard::Dataset* dataset,
                                       const std::string& first_name) {
  const RetrievalAnnotation& a = site.a;
  const std::string& at = site.at;
  ItemEmbodiment out;
  std::string& embodiment = out.embodiment;
  embodiment = a.embodiment;
  if (dataset) {
    const int64_t d = dataset->find(a.episode);
    if (d >= 0) {
      GALA_ASSIGN_OR_RETURN(shard::EpisodeView v, dataset->episode(d));
      if (frames >= 0 && v.num_frames() != frames)
        return invalid_argument(
            fmt::format("{}: episode '{}' has {} frames in the dataset but {} in latent-code file {}", at, a.episode,
                        v.num_frames(), frames, first_name),
            site.ctx("episode"));
      if (embodiment.empty()) embodiment = v.embodiment();
      out.kind = v.embodiment_kind();
      out.dataset_frames = v.num_frames();
    } else if (embodiment.empty()) {
      return not_found(
          fmt::format("{}: episode '{}' is not in the dataset and the line gives no \"embodiment\"", at, a.episode),
          site.ctx("embodiment"));
    }
  }
  if (embodiment.empty())
    return invalid_argument(
        fmt::format("{}: no embodiment: the line gives no \"embodiment\" and no dataset is given", at),
        site.ctx("embodiment"));
  return out;
}

// the concatenated features (`dim` values) of the sidecar rows (episode, start)
Result<std::vector<float>> item_feature(const AnnotationSite& site, const std::vector<LatentSource>& sources,
                                        const std::vector<EpisodeIndex>& index, int frames, int dim) {
  const RetrievalAnnotation& a = site.a;
  const std::string& at = site.at;
  const int H = sources.front().codes.horizon;
  std::vector<float> feature;
  feature.resize(size_t(dim));
  float* out = feature.data();
  for (size_t k = 0; k < sources.size(); ++k) {
    const LatentSource& s = sources[k];
    const int32_t* c = s.codes.at(index[k].at(a.episode), a.start);
    auto has = s.row_has_codes(c, a.episode, a.start);
    if (!has.is_ok()) return data_loss(at + ": " + has.status().message(), site.ctx("codes"));
    if (!*has)
      return invalid_argument(
          fmt::format("{}: latent-code file {} has no codes for episode '{}' at start {} (-1: no pair there, {})", at,
                      s.name, a.episode, a.start,
                      a.start + H >= frames ? fmt::format("start + horizon {} is past the episode's last frame {}",
                                                          a.start + H, frames - 1)
                                            : std::string("nothing valid at both ends")),
          site.ctx("codes"));
    s.feature(c, out);
    out += s.feature_dim();
  }
  return feature;
}

// the feature files agree on the horizon with each other and with the sidecars'
// (`codes_horizon`, 0 without sidecars); returns the common horizon, 0 when none declares one
Result<int> feature_horizon(const std::vector<FeatureSource>& features, int codes_horizon,
                            const std::string& codes_name) {
  int horizon = codes_horizon;
  std::string from = codes_name;
  for (const auto& f : features) {
    if (f.horizon <= 0) continue;
    if (horizon <= 0) {
      horizon = f.horizon;
      from = f.name;
    } else if (f.horizon != horizon) {
      return invalid_argument(
          fmt::format("horizon mismatch: {} has horizon {}, {} has {}", f.name, f.horizon, from, horizon),
          {.path = f.name, .field = "description.horizon"});
    }
  }
  return horizon;
}

// the goal of an annotation without sidecars: its own, else start + the feature files'
// horizon; the start and goal are checked against each other (the episode's frame
// count is checked later, against the dataset)
Result<int> free_goal(const AnnotationSite& site, int horizon, const std::vector<FeatureSource>& features) {
  const RetrievalAnnotation& a = site.a;
  if (a.start < 0)
    return invalid_argument(fmt::format("{}: start {} is negative", site.at, a.start), site.ctx("start"));
  int goal = 0;
  if (a.goal) {
    goal = *a.goal;
  } else if (horizon > 0) {
    goal = a.start + horizon;
  } else {
    return invalid_argument(fmt::format("{}: no goal: the line gives no \"goal\" and feature file {} has no horizon "
                                        "(description.horizon)",
                                        site.at, features.front().name),
                            site.ctx("goal"));
  }
  if (goal <= a.start)
    return invalid_argument(fmt::format("{}: goal {} is not after start {}", site.at, goal, a.start),
                            site.ctx("goal"));
  return goal;
}

// appends the rows (episode, start, goal) of the feature files to `feature`
Status append_feature_rows(const AnnotationSite& site, const std::vector<FeatureSource>& features, int goal,
                           std::vector<float>* feature) {
  const RetrievalAnnotation& a = site.a;
  for (const auto& f : features) {
    const int64_t r = f.find(a.episode, a.start, goal);
    if (r < 0)
      return not_found(fmt::format("{}: feature file {} has no row for episode '{}' start {} goal {}", site.at, f.name,
                                   a.episode, a.start, goal),
                       site.ctx("features"));
    feature->insert(feature->end(), f.row(r), f.row(r) + f.dim());
  }
  return Status::ok();
}

}  // namespace

Result<std::vector<RetrievalItem>> build_retrieval_items(const std::vector<RetrievalAnnotation>& annotations,
                                                         const std::vector<LatentSource>& sources,
                                                         const shard::Dataset* dataset,
                                                         const std::string& annotations_path) {
  if (sources.empty()) return invalid_argument("no latent-code file to take the features from");
  return build_retrieval_items(annotations, sources, {}, dataset, annotations_path);
}

Result<std::vector<RetrievalItem>> build_retrieval_items(const std::vector<RetrievalAnnotation>& annotations,
                                                         const std::vector<LatentSource>& sources,
                                                         const std::vector<FeatureSource>& features,
                                                         const shard::Dataset* dataset,
                                                         const std::string& annotations_path) {
  if (sources.empty() && features.empty())
    return invalid_argument("no latent-code or feature file to take the features from");
  if (annotations.empty()) return invalid_argument("no annotations", {.path = annotations_path});
  const std::vector<EpisodeIndex> index = index_episodes(sources);
  if (!sources.empty()) GALA_RETURN_IF_ERROR(check_sources_agree(sources, index));
  const int codes_horizon = sources.empty() ? 0 : sources.front().codes.horizon;
  GALA_ASSIGN_OR_RETURN(const int horizon,
                        feature_horizon(features, codes_horizon, sources.empty() ? "" : sources.front().name));

  int dim = 0;
  for (const auto& s : sources) dim += s.feature_dim();
  std::vector<RetrievalItem> items;
  items.reserve(annotations.size());
  for (size_t n = 0; n < annotations.size(); ++n) {
    const RetrievalAnnotation& a = annotations[n];
    const AnnotationSite site{a, where_of(a, n), annotations_path};
    RetrievalItem item;
    item.label = a.label;
    item.episode = a.episode;
    item.start = a.start;
    int frames = -1;  // the sidecars' frame count of the episode
    if (!sources.empty()) {
      GALA_ASSIGN_OR_RETURN(frames, annotated_episode_frames(site, sources.front(), index[0]));
      item.goal = a.start + codes_horizon;
    } else {
      GALA_ASSIGN_OR_RETURN(item.goal, free_goal(site, horizon, features));
    }
    GALA_ASSIGN_OR_RETURN(const ItemEmbodiment e,
                          item_embodiment(site, frames, dataset, sources.empty() ? "" : sources.front().name));
    item.embodiment = e.embodiment;
    item.embodiment_kind = e.kind;
    // (with sidecars, their row says why a pair past the end has no codes)
    if (sources.empty() && e.dataset_frames >= 0 && item.goal >= e.dataset_frames)
      return invalid_argument(fmt::format("{}: goal {} is outside episode '{}' (frames 0 to {})", site.at, item.goal,
                                          a.episode, e.dataset_frames - 1),
                              site.ctx("goal"));
    if (!sources.empty()) {
      GALA_ASSIGN_OR_RETURN(item.feature, item_feature(site, sources, index, frames, dim));
    }
    GALA_RETURN_IF_ERROR(append_feature_rows(site, features, item.goal, &item.feature));
    items.push_back(std::move(item));
  }
  return items;
}

}  // namespace gala::eval
