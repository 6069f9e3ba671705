// Prefetching loader: workers claim batch indices, build them outside the lock and park
// them in an ordered map until next() takes them.
#include "pairs/loader.h"

#include <algorithm>
#include <chrono>

namespace gala::pairs {

PairLoader::PairLoader(PairSampler sampler, const LoaderOptions& options)
    : sampler_(std::move(sampler)), options_(options) {
  options_.threads = std::max(1, options_.threads);
  options_.capacity = std::max(1, options_.capacity);
  options_.batch_stride = std::max<int64_t>(1, options_.batch_stride);
  for (int i = 0; i < options_.threads; ++i) workers_.emplace_back([this] { work(); });
}

PairLoader::~PairLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  space_cv_.notify_all();
  for (auto& t : workers_) t.join();
}

void PairLoader::work() {
  PairBatch batch;
  for (;;) {
    int64_t b;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      space_cv_.wait(lock, [&] { return stop_ || claimed_ < consumed_ + options_.capacity; });
      if (stop_) return;
      b = claimed_++;
    }
    const int64_t global = options_.first_batch + b * options_.batch_stride;
    Status s = sampler_.make_batch(global * options_.batch_size, options_.batch_size, &batch);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (s.is_ok()) {
        done_.emplace(b, std::move(batch));
      } else {
        done_.emplace(b, s);
      }
    }
    batch = PairBatch{};
    ready_cv_.notify_all();
  }
}

Result<PairBatch> PairLoader::next() {
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_);
  ready_cv_.wait(lock, [&] { return done_.count(consumed_) > 0; });
  auto it = done_.find(consumed_);
  Result<PairBatch> r = std::move(it->second);
  done_.erase(it);
  ++consumed_;
  wait_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  lock.unlock();
  space_cv_.notify_all();
  return r;
}

}  // namespace gala::pairs
