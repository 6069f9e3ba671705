// Cross-embodiment latent-action retrieval (paper Sec. IV-B): features are ℓ2-normalised
// and compared by cosine similarity; each query is retrieved against every other
// embodiment separately; R@1, P@k and mAP are macro-averaged over motion classes, then
// over directed embodiment pairs.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "core/status.h"

namespace gala::eval {

/// One annotated transition: its embodiment, motion label (e.g. "grasp", "hold",
/// "release") and its frozen representation (e.g. the flattened post-quantisation latent).
struct RetrievalItem {
  std::string embodiment;
  std::string label;
  std::vector<float> feature;
};

struct RetrievalOptions {
  int precision_k = 5;  ///< k of P@k
};

/// Metrics of one directed pair (queries of one embodiment against another's gallery).
struct PairMetrics {
  std::string query_embodiment, gallery_embodiment;
  double recall_at_1 = 0;     ///< macro over classes of the share of queries whose nearest item matches
  double precision_at_k = 0;  ///< macro over classes of the mean share of matches among the top k
  double mean_ap = 0;         ///< macro over classes of the mean average precision over the full ranking
  int queries = 0;            ///< queries scored (those whose label occurs in the gallery)
  int skipped = 0;            ///< queries whose label has no positive in the gallery
};

struct RetrievalReport {
  double recall_at_1 = 0, precision_at_k = 0, mean_ap = 0;  ///< macro over directed pairs
  int precision_k = 5;
  std::vector<PairMetrics> pairs;
  nlohmann::json to_json() const;
  /// A table in percent, one row per directed pair and the macro average.
  std::string to_text() const;
};

/// Runs the benchmark. Ties in similarity rank the earlier gallery item first. Errors:
/// fewer than two embodiments, features of different lengths, an all-zero or non-finite
/// feature (it has no direction), naming the item.
Result<RetrievalReport> cross_embodiment_retrieval(const std::vector<RetrievalItem>& items,
                                                   const RetrievalOptions& options = {});

/// Average precision of a ranking given as relevance flags in rank order (1 = positive):
/// mean over positives of the precision at their rank; 0 when there is no positive.
double average_precision(const std::vector<uint8_t>& relevant_in_rank_order);

/// Reads items from JSON Lines: {"embodiment": ..., "label": ..., "feature": [...]} per line.
Result<std::vector<RetrievalItem>> load_retrieval_items(const std::string& path);

}  // namespace gala::eval
