#include "server/warm_start.h"

#include <malloc.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "core/geometry/primitives.h"
#include "core/mesh/draco_codec.h"

namespace tryon::server {
namespace {

// glibc refuses mmap thresholds above 32 MiB (half its heap size) on 64-bit.
constexpr int kMmapThreshold = 32 << 20;
// The pre-faulted heap is touched in blocks below the mmap threshold so that they come from,
// and return to, the heap.
constexpr int64_t kBlock = 8 << 20;

}  // namespace

void WarmStart(int64_t heap_mb) {
  if (heap_mb <= 0) return;
  // One arena: every thread (gRPC's, the workers, the decode helpers) allocates from the one
  // heap warmed below; per-thread arenas would each start cold. The work is a few large
  // allocations per job, so the shared lock costs little (checked with tryon bench -c 4).
  mallopt(M_ARENA_MAX, 1);
  mallopt(M_MMAP_THRESHOLD, kMmapThreshold);
  // Freed memory stays with malloc (resident) instead of going back to the kernel at each free.
  mallopt(M_TRIM_THRESHOLD,
          static_cast<int>(std::min<int64_t>(heap_mb << 21, std::numeric_limits<int>::max())));
  std::vector<std::unique_ptr<char[]>> blocks;
  for (int64_t done = 0; done < (heap_mb << 20); done += kBlock) {
    blocks.emplace_back(new char[kBlock]);
    std::memset(blocks.back().get(), 0, kBlock);  // fault the pages in now
  }
  blocks.clear();
  // Draco's code and tables paged in before the first request needs them.
  const mesh::TriMesh tube = geometry::MakeTube(16, 16, 10, 100);
  if (auto bytes = mesh::EncodeDraco(tube); bytes.ok()) {
    (void)mesh::DecodeDraco(*bytes, "warm_start");
  }
}

}  // namespace tryon::server
