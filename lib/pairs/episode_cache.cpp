// EpisodeCache: a mutex-guarded LRU map of shared episode views, bounded in bytes.
#include "pairs/episode_cache.h"

#include <algorithm>
#include <vector>

namespace gala::pairs {

EpisodeCache::EpisodeCache(shard::Dataset dataset, size_t budget_bytes)
    : EpisodeCache(std::vector<shard::Dataset>{std::move(dataset)}, budget_bytes) {}

EpisodeCache::EpisodeCache(std::vector<shard::Dataset> datasets, size_t budget_bytes)
    : datasets_(std::move(datasets)), budget_(budget_bytes) {
  int64_t first = 0;
  for (const auto& d : datasets_) {
    first_.push_back(first);
    first += d.num_episodes();
  }
}

Result<std::shared_ptr<const shard::EpisodeView>> EpisodeCache::get(int64_t i) const {
  {
    std::lock_guard lock(mutex_);
    auto it = entries_.find(i);
    if (it != entries_.end()) {
      ++stats_.hits;
      lru_.splice(lru_.begin(), lru_, it->second.position);
      return it->second.view;
    }
  }
  // open outside the lock: other threads keep drawing from cached episodes meanwhile
  // (two threads may open the same episode at once; the second insert keeps the first)
  // the dataset holding ordinal i: the last whose first episode is <= i
  const size_t d = size_t(std::upper_bound(first_.begin(), first_.end(), i) - first_.begin()) - 1;
  GALA_ASSIGN_OR_RETURN(shard::EpisodeView opened, datasets_[d].episode(i - first_[d]));
  auto view = std::make_shared<const shard::EpisodeView>(std::move(opened));
  std::vector<std::shared_ptr<const shard::EpisodeView>> dropped;
  {
    std::lock_guard lock(mutex_);
    ++stats_.misses;
    auto [it, inserted] = entries_.try_emplace(i);
    if (!inserted) {
      lru_.splice(lru_.begin(), lru_, it->second.position);
      return it->second.view;
    }
    lru_.push_front(i);
    it->second = Entry{view, view->memory_bytes(), lru_.begin()};
    stats_.resident_bytes += it->second.bytes;
    while (budget_ > 0 && stats_.resident_bytes > budget_ && lru_.size() > 1) {
      auto victim = entries_.find(lru_.back());
      stats_.resident_bytes -= victim->second.bytes;
      dropped.push_back(std::move(victim->second.view));
      entries_.erase(victim);
      lru_.pop_back();
      ++stats_.evictions;
    }
    stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.resident_bytes);
  }
  // outside the lock: a dropped episode's mapped pages leave the RSS (views still held
  // elsewhere stay valid and fault their bytes in again)
  for (const auto& d : dropped) d->release_pages();
  return view;
}

EpisodeCache::Stats EpisodeCache::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace gala::pairs
