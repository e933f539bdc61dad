#!/usr/bin/env bash
# Service benchmarks behind docs/BENCHMARKS.md: starts tryon-server on a free loopback port, then
#  1. a 100k-triangle transfer, 10 requests one at a time (the first factors, the rest hit the
#     solver cache): service overhead = decode + encode + RPC + queue vs. the job's own stages;
#  2. the same at 400k triangles (5 requests);
#  3. tryon bench -c 4 -n 200 on the demo's default sleeve (4.6k vertices), summary and JSON;
#  4. the issue-2 overhead figure: the first (uncached) 100k-triangle request on each of six fresh
#     servers, with Draco results and with --raw-result: overhead = client latency minus the
#     job's own stages (validate, prepare, transfer), one line each and the medians.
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
port_of() {  # port_of LOG: the port a tryon-server logged, once it listens
  for _ in $(seq 100); do
    grep -q "listening on" "$1" 2>/dev/null && break
    sleep 0.1
  done
  grep -o 'listening on [^ ]*:[0-9]*' "$1" | grep -o '[0-9]*$' || true
}
port=$(port_of "$out/server.log")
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

first_request() {  # first_request N [transfer flags]: N fresh servers, one first request each
  local n=$1
  shift
  for i in $(seq "$n"); do
    "$build/tryon-server" --listen 127.0.0.1:0 --metrics-listen off --workers 2 \
      --log-level warn > "$out/fresh.log" 2>&1 &
    local fresh=$!
    local p
    p=$(port_of "$out/fresh.log")
    # shellcheck disable=SC2046
    "$tryon" bench --server "127.0.0.1:$p" -c 1 -n 1 --format json \
      $(job "$out/100k") "$@" > "$out/first_$i.json"
    kill -TERM $fresh
    wait $fresh || true
  done
  python3 - "$out" "$n" <<'PY'
import json, statistics, sys
out, n = sys.argv[1], int(sys.argv[2])
rows = []
for i in range(1, n + 1):
    r = json.load(open(f"{out}/first_{i}.json"))
    st = {k: v["average"] for k, v in r["stages_ms"].items()}
    lat = r["latency_ms"]["average"]
    job = sum(st.get(k, 0) for k in ("validate", "prepare", "transfer"))
    rows.append((lat, job, lat - job, 100 * (lat - job) / lat, r["request_ms"]["average"],
                 st.get("decode", 0), st.get("encode", 0), r["response_ms"]["average"]))
    print("  latency %6.1f  job %6.1f  overhead %5.1f ms  %4.1f%%  (request %2.0f, decode %4.1f,"
          " encode %4.1f, response %2.0f ms)" % rows[-1])
med = [statistics.median(c) for c in zip(*rows)]
print("  median  %6.1f  job %6.1f  overhead %5.1f ms  %4.1f%%" % tuple(med[:4]))
PY
}
echo "== 100k triangles, first request on each of 6 fresh servers, Draco results"
first_request 6
echo "== the same with --raw-result (raw float32 positions, rebuilt by the client)"
first_request 6 --raw-result
uptime
