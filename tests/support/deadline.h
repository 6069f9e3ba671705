// Runs a call that must return on its own (a reader given a damaged file): a call
// that hangs fails the test with a message and ends the process instead of hanging
// the suite.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <string>
#include <thread>

namespace gala::testing {

/// fn() on another thread; if it has not returned after `seconds`, prints `what` and
/// exits the test process with status 1 (a hung thread cannot be stopped).
template <typename Fn>
auto within_deadline(double seconds, const std::string& what, Fn fn) -> decltype(fn()) {
  using R = decltype(fn());
  auto task = std::make_shared<std::packaged_task<R()>>(std::move(fn));
  std::future<R> done = task->get_future();
  std::thread([task] { (*task)(); }).detach();
  if (done.wait_for(std::chrono::duration<double>(seconds)) != std::future_status::ready) {
    std::fprintf(stderr, "HUNG: %s did not return within %.0f s\n", what.c_str(), seconds);
    std::fflush(stderr);
    std::_Exit(1);
  }
  return done.get();
}

}  // namespace gala::testing
