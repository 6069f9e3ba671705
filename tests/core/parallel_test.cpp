// parallel_for covers every index exactly once, at any thread count and grain.
#include "core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace gala {
namespace {

TEST(ParallelTest, EveryIndexOnce) {
  for (int threads : {1, 2, 4}) {
    for (int64_t grain : {1, 7, 1000}) {
      std::vector<std::atomic<int>> hits(1234);
      parallel_for(
          1234,
          [&](int64_t b, int64_t e) {
            for (int64_t i = b; i < e; ++i) hits[size_t(i)].fetch_add(1);
          },
          threads, grain);
      for (auto& h : hits) ASSERT_EQ(h.load(), 1);
    }
  }
}

TEST(ParallelTest, EmptyRangeCallsNothing) {
  bool called = false;
  parallel_for(0, [&](int64_t, int64_t) { called = true; });
  EXPECT_FALSE(called);
}

TEST(ParallelTest, ExceptionsPropagate) {
  EXPECT_THROW(parallel_for(
                   100,
                   [](int64_t b, int64_t) {
                     if (b == 0) throw std::runtime_error("boom");
                   },
                   2, 10),
               std::runtime_error);
}

}  // namespace
}  // namespace gala
