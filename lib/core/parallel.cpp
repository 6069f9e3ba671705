// parallel_for over TBB, in an arena sized to the requested thread count.
#include "core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cstdlib>
#include <thread>

namespace gala {

int default_threads() {
  if (const char* env = std::getenv("GALA_THREADS")) {
    const int v = std::atoi(env);
    if (v > 0) return v;
  }
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? int(hw) : 1;
}

void parallel_for(int64_t n, const std::function<void(int64_t, int64_t)>& body, int threads, int64_t grain) {
  if (n <= 0) return;
  if (threads <= 0) threads = default_threads();
  if (grain < 1) grain = 1;
  if (threads == 1 || n <= grain) {
    body(0, n);
    return;
  }
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, n, size_t(grain)),
                      [&](const tbb::blocked_range<int64_t>& r) { body(r.begin(), r.end()); });
  });
}

}  // namespace gala
