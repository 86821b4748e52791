// The one parallel loop of the project. Work items are independent and each
// writes only its own result slot, so outputs never depend on the number of
// threads; progress is reported from the calling thread while work runs.
#pragma once

#include <cstddef>
#include <functional>

namespace mvg {

// Called with the number of items done so far, from the calling thread, with
// non-decreasing values, ending with the total.
using ProgressCallback = std::function<void(size_t done)>;

// The thread count a user asked for: 0 means every core (at least 1).
// Throws std::invalid_argument for a negative count.
int ResolveNumThreads(int num_threads);

// Runs fn(i) for every i in [0, n) on up to num_threads threads (0: every
// core); the calling thread reports progress as items finish. If fn throws,
// no new items start, the remaining workers finish their current item, and
// the first exception is rethrown on the calling thread. If the system
// cannot start as many threads as asked, the loop runs on those it got (at
// least the calling thread).
void ParallelFor(size_t n, int num_threads, const std::function<void(size_t)>& fn,
                 const ProgressCallback& progress = nullptr);

}  // namespace mvg
