// Cross-embodiment retrieval metrics.
#include "eval/retrieval.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>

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

Result<RetrievalReport> cross_embodiment_retrieval(const std::vector<RetrievalItem>& items, const RetrievalOptions& o) {
  if (items.empty()) return invalid_argument("no retrieval items");
  if (o.precision_k < 1) return invalid_argument("precision k must be at least 1");
  const size_t dim = items.front().feature.size();
  std::vector<std::vector<float>> unit(items.size());
  for (size_t i = 0; i < items.size(); ++i) {
    const auto& f = items[i].feature;
    if (f.size() != dim || dim == 0)
      return invalid_argument(fmt::format("item {} has a feature of {} values, expected {}", i, f.size(), dim),
                              {.field = "feature"});
    double n2 = 0;
    for (float v : f) n2 += double(v) * v;
    if (!(n2 > 0) || !std::isfinite(n2))
      return invalid_argument(fmt::format("item {} ({}, {}) has a zero or non-finite feature", i, items[i].embodiment,
                                          items[i].label),
                              {.field = "feature"});
    const double inv = 1.0 / std::sqrt(n2);
    unit[i].resize(dim);
    for (size_t k = 0; k < dim; ++k) unit[i][k] = float(f[k] * inv);
  }
  std::map<std::string, std::vector<size_t>> by_embodiment;
  for (size_t i = 0; i < items.size(); ++i) by_embodiment[items[i].embodiment].push_back(i);
  if (by_embodiment.size() < 2) return invalid_argument("retrieval across embodiments needs at least two embodiments");

  RetrievalReport report;
  report.precision_k = o.precision_k;
  for (const auto& [eq, queries] : by_embodiment) {
    for (const auto& [eg, gallery] : by_embodiment) {
      if (eq == eg) continue;
      PairMetrics pm;
      pm.query_embodiment = eq;
      pm.gallery_embodiment = eg;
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
        for (size_t j = 0; j < gallery.size(); ++j) {
          double dot = 0;
          const auto& a = unit[q];
          const auto& b = unit[gallery[j]];
          for (size_t k = 0; k < dim; ++k) dot += double(a[k]) * b[k];
          ranked[j] = {float(dot), j};
        }
        std::stable_sort(ranked.begin(), ranked.end(),
                         [](const auto& x, const auto& y) { return x.first > y.first; });
        for (size_t j = 0; j < ranked.size(); ++j) rel[j] = items[gallery[ranked[j].second]].label == items[q].label;
        const size_t k = std::min<size_t>(size_t(o.precision_k), rel.size());
        auto& c = per_class[items[q].label];
        c[0] += rel[0];
        c[1] += double(std::accumulate(rel.begin(), rel.begin() + long(k), 0)) / double(k);
        c[2] += average_precision(rel);
        c[3] += 1;
        ++pm.queries;
      }
      if (per_class.empty()) {
        report.pairs.push_back(pm);
        continue;
      }
      for (const auto& [label, c] : per_class) {
        pm.recall_at_1 += c[0] / c[3];
        pm.precision_at_k += c[1] / c[3];
        pm.mean_ap += c[2] / c[3];
      }
      pm.recall_at_1 /= double(per_class.size());
      pm.precision_at_k /= double(per_class.size());
      pm.mean_ap /= double(per_class.size());
      report.pairs.push_back(pm);
    }
  }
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
  return report;
}

nlohmann::json RetrievalReport::to_json() const {
  nlohmann::json j = {{"recall_at_1", recall_at_1}, {"precision_at_k", precision_at_k}, {"k", precision_k},
                      {"mean_ap", mean_ap}};
  auto& pj = j["pairs"] = nlohmann::json::array();
  for (const auto& p : pairs)
    pj.push_back({{"query", p.query_embodiment}, {"gallery", p.gallery_embodiment}, {"recall_at_1", p.recall_at_1},
                  {"precision_at_k", p.precision_at_k}, {"mean_ap", p.mean_ap}, {"queries", p.queries},
                  {"skipped", p.skipped}});
  return j;
}

std::string RetrievalReport::to_text() const {
  std::string out = fmt::format("{:<20} {:<20} {:>7} {:>7} {:>7} {:>8}\n", "query", "gallery", "R@1", fmt::format("P@{}", precision_k),
                                "mAP", "queries");
  for (const auto& p : pairs)
    out += fmt::format("{:<20} {:<20} {:>7.2f} {:>7.2f} {:>7.2f} {:>8}\n", p.query_embodiment, p.gallery_embodiment,
                       100 * p.recall_at_1, 100 * p.precision_at_k, 100 * p.mean_ap, p.queries);
  out += fmt::format("{:<41} {:>7.2f} {:>7.2f} {:>7.2f}\n", "macro average (%)", 100 * recall_at_1, 100 * precision_at_k,
                     100 * mean_ap);
  return out;
}

Result<std::vector<RetrievalItem>> load_retrieval_items(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(std::string text, read_file(path));
  std::vector<RetrievalItem> items;
  size_t start = 0;
  int64_t line = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    ++line;
    const std::string row = text.substr(start, end - start);
    start = end + 1;
    if (row.find_first_not_of(" \t\r") == std::string::npos) continue;
    try {
      const auto j = nlohmann::json::parse(row);
      items.push_back({j.at("embodiment").get<std::string>(), j.at("label").get<std::string>(),
                       j.at("feature").get<std::vector<float>>()});
    } catch (const std::exception& e) {
      return invalid_argument(fmt::format("line {}: {}", line, e.what()), {.path = path});
    }
  }
  return items;
}

}  // namespace gala::eval
