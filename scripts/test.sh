#!/usr/bin/env bash
# Sets up a fresh Debian bookworm machine, builds tryon and runs every test (ctest).
# Usage: bash scripts/test.sh [BUILD_DIR]     (default: build)
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
bash scripts/install-deps.sh
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DTRYON_BUILD_TESTS=ON -DTRYON_BUILD_BENCH=ON
cmake --build "$build" -j"$(nproc)"
# Service tests assert latencies (a worker freed within 200 ms): they run serially (RUN_SERIAL),
# the rest in parallel.
ctest --test-dir "$build" -j"$(nproc)" --output-on-failure --timeout 300
