// Prefetching batch loader: worker threads assemble the batches of the global pair
// stream ahead of the trainer into a bounded queue, handed out strictly in order.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "pairs/sampler.h"

namespace gala::pairs {

struct LoaderOptions {
  int batch_size = 32;
  int64_t first_batch = 0;  ///< batch b holds global pairs [b·batch_size, (b+1)·batch_size)
  /// The k-th batch handed out is batch first_batch + k·batch_stride (e.g. one rank of R:
  /// first_batch = rank, batch_stride = R).
  int64_t batch_stride = 1;
  int threads = 1;          ///< assembling threads (each builds whole batches)
  int capacity = 4;         ///< batches ready or in flight at most
};

/// Batches of a PairSampler in order, assembled in the background. The content of batch
/// b depends only on the sampler and b, never on thread count or timing.
class PairLoader {
 public:
  PairLoader(PairSampler sampler, const LoaderOptions& options);
  ~PairLoader();
  PairLoader(const PairLoader&) = delete;
  PairLoader& operator=(const PairLoader&) = delete;

  /// The next batch (blocks until it is ready). Errors: the sampler's Status.
  Result<PairBatch> next();
  /// Index of the batch the next call returns.
  int64_t next_index() const { return options_.first_batch + consumed_ * options_.batch_stride; }
  /// Seconds next() has spent waiting for a batch, in total.
  double wait_seconds() const { return wait_s_; }

 private:
  void work();

  PairSampler sampler_;
  LoaderOptions options_;
  std::mutex mutex_;
  std::condition_variable ready_cv_, space_cv_;
  std::map<int64_t, Result<PairBatch>> done_;
  int64_t claimed_ = 0;   // position (k) of the next batch a worker takes
  int64_t consumed_ = 0;  // position of the next batch next() returns
  bool stop_ = false;
  double wait_s_ = 0;
  std::vector<std::thread> workers_;
};

}  // namespace gala::pairs
