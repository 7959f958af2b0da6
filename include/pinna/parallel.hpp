// pinna — a parallel loop whose result does not depend on the thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace pinna {

/// The threads to use for a request of `threads` (0 = one per core).
inline int resolveThreads(int threads) {
  return threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

/// Runs fn(0) ... fn(n - 1) on up to `threads` threads, in no set order. Each
/// call must write only its own slot, so the result is the same for any
/// thread count; fn must not throw.
template <typename Fn>
void parallelFor(size_t n, int threads, Fn fn) {
  size_t workers = std::min(n, static_cast<size_t>(std::max(1, threads)));
  if (workers <= 1) {
    for (size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (size_t w = 0; w < workers; ++w)
    pool.emplace_back([&] {
      for (size_t i = next++; i < n; i = next++) fn(i);
    });
  for (std::thread& t : pool) t.join();
}

}  // namespace pinna
