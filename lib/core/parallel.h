// Parallel loops over index ranges (TBB underneath, kept out of this header).
#pragma once

#include <cstdint>
#include <functional>

namespace gala {

/// Worker threads used when a caller passes threads <= 0: GALA_THREADS from the
/// environment if set, else the hardware concurrency.
int default_threads();

/// Calls `body(begin, end)` on disjoint chunks covering [0, n), on up to `threads`
/// threads (<= 0: default_threads()). Chunks hold at least `grain` indices. Results must
/// not depend on the chunking: gala's determinism rests on that. Exceptions thrown by
/// `body` propagate to the caller.
void parallel_for(int64_t n, const std::function<void(int64_t begin, int64_t end)>& body, int threads = 0,
                  int64_t grain = 1);

}  // namespace gala
