// Internal: the collectives of a data-parallel run over libtorch's c10d (Gloo). Only
// trainer.cpp and distributed.cpp include this (it pulls in torch).
#pragma once

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "core/status.h"
#include "train/distributed.h"

namespace gala::train::detail {

/// The process group of one job. Every member function is a collective: every rank calls
/// it, in the same order, with tensors of the same shape and type. c10d errors (a peer
/// that died, a timeout) are thrown as std::runtime_error naming the operation.
class Communicator {
 public:
  /// Joins the job (blocks until every rank has arrived or options.timeout_s passes).
  /// Errors: io_error naming the store (address or file) and what c10d said.
  static Result<std::unique_ptr<Communicator>> connect(const DistributedOptions& options);
  ~Communicator();

  int rank() const;
  int world_size() const;
  /// Element-wise sum over the ranks, in place; the tensors travel as one flat buffer.
  void sum(const std::vector<torch::Tensor>& tensors);
  /// Every rank's `t`, in rank order (same on every rank).
  std::vector<torch::Tensor> gather(const torch::Tensor& t);
  void barrier();
  /// Wall time spent in the calls above so far, seconds: exchanging, and waiting for the
  /// slowest rank to arrive.
  double seconds() const;

 private:
  Communicator();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gala::train::detail
