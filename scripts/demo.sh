#!/usr/bin/env bash
# Sets up a fresh Debian bookworm machine, builds tryon, then runs the demo end to end: the
# client makes its own sample meshes, starts tryon-server on a free loopback port, runs a real
# transfer job, writes the meshes to demo-out/ and stops the server.
# Usage: bash scripts/demo.sh [OUT_DIR]     (default: demo-out)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-demo-out}"
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DTRYON_BUILD_TESTS=OFF -DTRYON_BUILD_BENCH=OFF
cmake --build build -j"$(nproc)" --target tryon tryon-server health_probe
./build/tryon demo --out "$out"
