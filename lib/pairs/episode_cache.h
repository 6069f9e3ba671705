// A bounded, thread-safe cache of opened episodes for readers that draw frames at random
// from a dataset larger than memory (the pair sampler): least recently used episodes are
// dropped, their mapped pages released, once the cache holds more than its budget.
#pragma once

#include <cstddef>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "core/status.h"
#include "shard/reader.h"

namespace gala::pairs {

class EpisodeCache {
 public:
  struct Stats {
    int64_t hits = 0;
    int64_t misses = 0;     ///< opens (an episode read again after eviction counts again)
    int64_t evictions = 0;
    size_t resident_bytes = 0;  ///< EpisodeView::memory_bytes of the episodes held now
    size_t peak_bytes = 0;
  };

  /// `budget_bytes`: the most the cache holds (the most recently used episode is always
  /// kept, so one episode larger than the budget still reads). 0 = unbounded.
  EpisodeCache(shard::Dataset dataset, size_t budget_bytes);
  /// Several datasets under one budget (a mixture): ordinal i counts the episodes of the
  /// datasets in order, each dataset's in its own ordinal order.
  EpisodeCache(std::vector<shard::Dataset> datasets, size_t budget_bytes);

  /// Episode `i` (its ordinal), opened and checked on first use.
  /// Errors are the reader's (data_loss naming the shard, episode and field).
  Result<std::shared_ptr<const shard::EpisodeView>> get(int64_t i) const;

  size_t budget_bytes() const { return budget_; }
  Stats stats() const;

 private:
  using Lru = std::list<int64_t>;  ///< episode ordinals, most recent first
  struct Entry {
    std::shared_ptr<const shard::EpisodeView> view;
    size_t bytes = 0;
    Lru::iterator position;
  };
  std::vector<shard::Dataset> datasets_;
  std::vector<int64_t> first_;  ///< ordinal of each dataset's first episode
  size_t budget_;
  mutable std::mutex mutex_;
  mutable Lru lru_;
  mutable std::unordered_map<int64_t, Entry> entries_;
  mutable Stats stats_;
};

}  // namespace gala::pairs
