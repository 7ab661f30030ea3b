#pragma once
// parallel_for(n, f): calls f(i) for i in [0, n) on up to `threads` threads (0 = all cores).
// Each index is handled exactly once; results written to per-index slots are therefore
// identical to a serial run. The first exception thrown by f is rethrown to the caller.
#include <cstddef>
#include <functional>

namespace startrail {

void parallel_for(std::size_t n, const std::function<void(std::size_t)>& f, unsigned threads = 0);

}  // namespace startrail
