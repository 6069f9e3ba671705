// Cross-embodiment latent-action retrieval (paper Sec. IV-B): features are ℓ2-normalised
// and compared by cosine similarity; each query is retrieved against every other
// embodiment separately; R@1, P@k and mAP are macro-averaged over motion classes, then
// over directed embodiment pairs. Items come ready-made (JSON Lines) or are built from
// annotated transitions and the latent-code sidecars gala-encode writes, or feature
// files (any span); the robot-only track leaves the human items out.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "eval/feature_source.h"
#include "eval/probe.h"
#include "pairs/annotations.h"
#include "shard/reader.h"

namespace gala::eval {

/// One annotated transition: its embodiment, motion label (e.g. "grasp", "hold",
/// "release") and its frozen representation (e.g. the flattened post-quantisation latent).
struct RetrievalItem {
  std::string embodiment;
  std::string label;
  std::vector<float> feature;
  std::string episode;  ///< where the item comes from, when known (built from annotations); not used by the metrics
  int start = -1;       ///< its start frame, when known
  int goal = -1;        ///< its goal frame, when known
  /// The dataset episode's embodiment kind ("human_hand", "dexterous_hand", "gripper"),
  /// when known; decides the robot-only track.
  std::string embodiment_kind;
};

/// Which items take part: all, or only the robots' (the items that are not human).
enum class RetrievalTrack : uint8_t { kAll, kRobotOnly };
const char* to_string(RetrievalTrack track);  ///< "all", "robot-only"

/// Embodiment names gala's human converters write (gala-convert mano and egodex).
inline const std::vector<std::string> kDefaultHumanEmbodiments = {"mano"};

struct RetrievalOptions {
  int precision_k = 5;  ///< k of P@k
  RetrievalTrack track = RetrievalTrack::kAll;
  /// Embodiments taken as human for an item without an embodiment kind.
  std::vector<std::string> human_embodiments = kDefaultHumanEmbodiments;
  /// An all-zero feature (no motion, e.g. a native joint-state change of a hold) has
  /// cosine 0 with every item instead of being an error.
  bool allow_zero_features = false;
};

/// Whether an item is human: its embodiment kind is "human_hand" when it has one, else
/// its embodiment is one of `options.human_embodiments`.
bool is_human_item(const RetrievalItem& item, const RetrievalOptions& options);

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
  RetrievalTrack track = RetrievalTrack::kAll;
  int64_t items = 0;                     ///< items scored (after the track's filter)
  int64_t dropped_human = 0;             ///< human items the robot-only track left out
  std::vector<std::string> embodiments;  ///< those scored, in name order (the pairs' order)
  std::vector<PairMetrics> pairs;        ///< every directed pair (e_q, e_g), e_q then e_g in name order
  nlohmann::json to_json() const;
  /// A table in percent, one row per directed pair and the macro average.
  std::string to_text() const;
};

/// Runs the benchmark on the items of `options.track`. Ties in similarity rank the
/// earlier gallery item first. Errors: fewer than two embodiments (after the track's
/// filter), features of different lengths, a non-finite feature or (unless
/// allow_zero_features) an all-zero one (it has no direction), naming the item.
Result<RetrievalReport> cross_embodiment_retrieval(const std::vector<RetrievalItem>& items,
                                                   const RetrievalOptions& options = {});

/// Average precision of a ranking given as relevance flags in rank order (1 = positive):
/// mean over positives of the precision at their rank; 0 when there is no positive.
double average_precision(const std::vector<uint8_t>& relevant_in_rank_order);

/// Reads items from JSON Lines: {"embodiment": ..., "label": ..., "feature": [...]} per line,
/// optionally "episode", "start", "goal" and "embodiment_kind"; other keys are ignored.
/// Errors name the line.
Result<std::vector<RetrievalItem>> load_retrieval_items(const std::string& path);
/// Writes items in the format load_retrieval_items reads (features as the shortest text
/// that reads back to the same float, so a reloaded file gives the same report).
/// Errors: io_error.
Status write_retrieval_items(const std::string& path, const std::vector<RetrievalItem>& items);

/// One annotated transition (start, goal) of an episode (pairs/annotations.h): with
/// latent-code sidecars the goal is start + H (H their horizon); with feature files only it
/// is free.
using RetrievalAnnotation = pairs::Annotation;

/// Reads an annotation file with pairs::read_annotations, a "label" required on every line.
/// Errors (invalid_argument) name the file and the line.
Result<std::vector<RetrievalAnnotation>> load_retrieval_annotations(const std::string& path);

/// Builds one item per annotation: its feature is the concatenation, over `sources` in
/// order, of the frozen post-quantisation feature (LatentSource::feature: codebook rows
/// of the codes, or one-hot without a codebook) of the sidecar row (episode, start), the
/// pair (start, start + H); its embodiment is the annotation's, else that of the episode
/// in `dataset` (may be null). `annotations_path` (may be empty) names the file in
/// errors. Errors: no sources or annotations; sidecars with different horizons or
/// episode lists (naming both files); and, naming the annotation line: an episode not in
/// the sidecars, a start outside the episode, a row without codes (-1: no pair at that
/// start), a goal that is not start + H, no embodiment (none given and no dataset, or the
/// episode is not in it), an episode whose frame count differs between dataset and
/// sidecars, a code outside the codebook (data_loss).
Result<std::vector<RetrievalItem>> build_retrieval_items(const std::vector<RetrievalAnnotation>& annotations,
                                                         const std::vector<LatentSource>& sources,
                                                         const shard::Dataset* dataset = nullptr,
                                                         const std::string& annotations_path = {});

/// As above with feature files too: each item's feature is the code blocks (`sources` in
/// order), then the row (episode, start, goal) of each feature file in order. With
/// sidecars the goal is start + H as above; without, an annotation's goal is free (its
/// `goal`, else start + the feature files' description.horizon). The item's
/// embodiment_kind is the dataset episode's. Further errors: neither sidecars nor
/// feature files; feature files whose horizons disagree with each other or the
/// sidecars' (naming both files); and, naming the line: no goal and no horizon, a goal
/// not after the start, a goal past the dataset episode's last frame, a transition a
/// feature file has no row for (naming the file, episode, start and goal).
Result<std::vector<RetrievalItem>> build_retrieval_items(const std::vector<RetrievalAnnotation>& annotations,
                                                         const std::vector<LatentSource>& sources,
                                                         const std::vector<FeatureSource>& features,
                                                         const shard::Dataset* dataset = nullptr,
                                                         const std::string& annotations_path = {});

}  // namespace gala::eval
