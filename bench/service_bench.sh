#!/usr/bin/env bash
# Service benchmarks behind docs/BENCHMARKS.md: starts tryon-server on a free loopback port, then
#  1. a 100k-triangle transfer, 10 requests one at a time (the first factors, the rest hit the
#     solver cache): service overhead = decode + encode + RPC + queue vs. the job's own stages;
#  2. the same at 400k triangles (5 requests);
#  3. tryon bench -c 4 -n 200 on the demo's default sleeve (4.6k vertices), summary and JSON.
# Traffic goes to 127.0.0.1 only, bounded in count. Usage: bench/service_bench.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
out="$(mktemp -d /tmp/tryon-bench.XXXXXX)"
tryon="$build/tryon"

echo "== meshes (written by tryon demo, which also runs one job on its own server)"
"$tryon" demo --out "$out/small" > /dev/null
"$tryon" demo --out "$out/100k" --around 200 --along 250 > /dev/null
"$tryon" demo --out "$out/400k" --around 400 --along 500 > /dev/null

"$build/tryon-server" --listen 127.0.0.1:0 --metrics-listen off --workers 2 --queue-size 256 \
  --log-level warn > "$out/server.log" 2>&1 &
server=$!
trap 'kill -TERM $server 2>/dev/null; wait $server 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  grep -q "listening on" "$out/server.log" 2>/dev/null && break
  sleep 0.1
done
port=$(grep -o 'listening on [^ ]*:[0-9]*' "$out/server.log" | grep -o '[0-9]*$' || true)
[[ -n "$port" ]] || { echo "tryon-server did not start:"; cat "$out/server.log"; exit 1; }
addr="127.0.0.1:$port"

job() {  # job DIR
  echo transfer --source-ref "$1/source_reference.obj" --source-deformed "$1/source_deformed.obj" \
    --target "$1/target.obj"
}
echo "== 100k triangles, -c 1 -n 10"
# shellcheck disable=SC2046
"$tryon" bench --server "$addr" -c 1 -n 10 $(job "$out/100k")
echo "== 400k triangles, -c 1 -n 5"
# shellcheck disable=SC2046
"$tryon" bench --server "$addr" --timeout 120 -c 1 -n 5 $(job "$out/400k")
echo "== small sleeve, -c 4 -n 200"
# shellcheck disable=SC2046
"$tryon" bench --server "$addr" -c 4 -n 200 $(job "$out/small")
# shellcheck disable=SC2046
"$tryon" bench --server "$addr" -c 4 -n 200 --format json $(job "$out/small") > "$out/bench.json"
echo "JSON report: $out/bench.json"
