#pragma once
// ParallelFor: runs fn(i) for i in [0, n) on up to `max_threads` threads (the caller's included),
// each taking the next index. For a job's independent pieces (decoding its meshes); the job's
// latency drops while the pool's worker count still bounds the service's parallelism overall.

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace tryon::util {

template <typename Fn>
void ParallelFor(int n, int max_threads, Fn&& fn) {
  const int threads = std::max(1, std::min(n, max_threads));
  std::atomic<int> next{0};
  auto drain = [&] {
    for (int i = next.fetch_add(1); i < n; i = next.fetch_add(1)) fn(i);
  };
  std::vector<std::thread> helpers;
  helpers.reserve(threads - 1);
  for (int t = 1; t < threads; ++t) helpers.emplace_back(drain);
  drain();
  for (std::thread& t : helpers) t.join();
}

// Hardware threads, at least 1.
inline int HardwareThreads() { return std::max(1u, std::thread::hardware_concurrency()); }

}  // namespace tryon::util
