#pragma once
// Warm start: makes the first job on a fresh server run on warm memory and warm code, as later
// jobs do. A fresh process pays a page fault for every 4 KiB it touches for the first time (the
// request's bytes, the decoded meshes, the factor) and glibc's default thresholds hand large
// blocks back to the kernel on free, so even later jobs fault them in again; the first Draco
// decode also pays for code paging in. Measured on a 100k-triangle transfer: the request's
// receive and the decode took ~10 ms more on a fresh server than on a warm one.

#include <cstdint>

namespace tryon::server {

// Sets glibc malloc to one arena, blocks up to 32 MiB from the heap and no trimming, then
// touches `heap_mb` MiB of heap once (freed at once, kept by malloc for later allocations) and
// runs a small Draco round trip. Call before any thread starts (gRPC's included). heap_mb = 0:
// does nothing (glibc defaults). The kept memory stays resident: heap_mb is a floor of the RSS.
void WarmStart(int64_t heap_mb);

}  // namespace tryon::server
