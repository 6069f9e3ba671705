// A feature sidecar (pairs/features.h) as an input of the probe and of retrieval: the
// table, its index by (episode, start, goal), and how the reports name its block.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "core/status.h"
#include "pairs/features.h"

namespace gala::eval {

struct FeatureSource {
  std::string name;    ///< file path or a label, for messages
  std::string label;   ///< block name: description.branch, else description.method, else the file name
  std::string method;  ///< description.method, or empty
  std::string branch;  ///< description.branch, or empty
  int horizon = 0;     ///< description.horizon of a dense file (pairs (s, s + H)); 0 when absent
  /// Shared so that copies of a source keep the index pointing at a live table.
  std::shared_ptr<const pairs::FeatureTable> table;
  std::shared_ptr<const pairs::FeatureIndex> index;

  int dim() const { return table->dim; }
  /// Row of the transition (episode id, start, goal), or -1.
  int64_t find(std::string_view episode, int start, int goal) const { return index->find(episode, start, goal); }
  const float* row(int64_t r) const { return index->row(r); }
  /// "method native, dense horizon 15" and the like, for the report's block list.
  std::string detail() const;
};

/// Checks the description keys the evaluators read (`branch`, `method`: strings;
/// `horizon`: a positive integer) and indexes the rows. Errors: invalid_argument naming
/// the file and the field.
Result<FeatureSource> make_feature_source(pairs::FeatureTable table, std::string name);
/// Reads a feature file (pairs::read_features) and makes its source.
Result<FeatureSource> load_feature_source(const std::string& path);

}  // namespace gala::eval
