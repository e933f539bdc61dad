#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang, -DTRYON_FUZZ=ON, ASan + UBSan), assembles each
# target's seed corpus from ../shared/data (files that are missing are skipped) plus generated and
# hand-written seeds, and runs every target in turn for FUZZ_SECONDS. Prints per target: executions,
# exec/s, coverage (libFuzzer's final cov:), and whether it crashed. Exits non-zero when a target
# crashed or failed to build. See tests/fuzz/README.md.
#
# Usage: bash scripts/fuzz.sh [BUILD_DIR] [TARGET...]    (default build-fuzz, every target)
# Environment:
#   FUZZ_SECONDS=30        seconds per target (-max_total_time)
#   FUZZ_TIMEOUT=10        seconds one input may take before libFuzzer reports a hang (-timeout)
#   FUZZ_RSS_MB=2048       memory limit (-rss_limit_mb; also -malloc_limit_mb)
#   FUZZ_BUILD_JOBS=2      parallel compile jobs
#   FUZZ_ARGS=...          more libFuzzer flags for every target (e.g. -max_len=4096)
#   TRYON_DATA_DIR=...     the shared data (default ../shared/data beside the project)
# Layout under BUILD_DIR: fuzz/fuzz_<name> (binaries), fuzz-seeds/<name>/ (rebuilt on every run:
# generated seeds and links to the real files), fuzz-corpus/<name>/ (what libFuzzer found; kept
# between runs), fuzz-artifacts/<name>/ (crash-*, timeout-*, oom-* inputs), fuzz-logs/<name>.log.
set -uo pipefail
cd "$(dirname "$0")/.."
root="$(pwd)"
build="${1:-build-fuzz}"
shift || true
seconds="${FUZZ_SECONDS:-30}"
timeout="${FUZZ_TIMEOUT:-10}"
rss_mb="${FUZZ_RSS_MB:-2048}"
jobs="${FUZZ_BUILD_JOBS:-2}"
data="${TRYON_DATA_DIR:-$root/../shared/data}"
all_targets=(draco obj glb bvh template template_json mhclo markers labels silhouette request)
if [ "$#" -gt 0 ]; then targets=("$@"); else targets=("${all_targets[@]}"); fi
for name in "${targets[@]}"; do
  if [[ " ${all_targets[*]} " != *" $name "* ]]; then
    echo "fuzz.sh: unknown target '$name' (targets: ${all_targets[*]})" >&2
    exit 2
  fi
done

case "$build" in /*) ;; *) build="$root/$build" ;; esac
if [ -d "$data" ]; then
  data="$(cd "$data" && pwd)"
else
  echo "fuzz.sh: no shared data at $data: only generated and hand-written seeds" >&2
fi

echo "== configure $build (clang++, Debug + -O1, ASan + UBSan)"
start=$(date +%s)
if ! cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER=clang++ \
    -DTRYON_FUZZ=ON -DTRYON_DATA_DIR="$data" -DCGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE=TRUE \
    > "$build.configure.log" 2>&1; then
  cat "$build.configure.log" >&2
  echo "fuzz.sh: cmake configure failed" >&2
  exit 1
fi
rm -f "$build.configure.log"
mkdir -p "$build/fuzz-logs"

echo "== build (-j$jobs)"
declare -A built
if ! cmake --build "$build" --target fuzz_make_seeds -j"$jobs" > "$build/fuzz-logs/build.log" 2>&1; then
  tail -40 "$build/fuzz-logs/build.log" >&2
  echo "fuzz.sh: the seed maker (and the library every target links) failed to build" >&2
  exit 1
fi
for name in "${targets[@]}"; do
  # One target at a time, so one that fails to build leaves the others to run.
  if cmake --build "$build" --target "fuzz_$name" -j"$jobs" >> "$build/fuzz-logs/build.log" 2>&1; then
    built[$name]=1
  else
    built[$name]=0
    echo "fuzz.sh: fuzz_$name failed to build (see $build/fuzz-logs/build.log)" >&2
  fi
done
echo "   built in $(( $(date +%s) - start )) s"

echo "== seeds"
seeds="$build/fuzz-seeds"
rm -rf "$seeds"
"$build/fuzz/fuzz_make_seeds" "$data" "$seeds" || { echo "fuzz.sh: fuzz_make_seeds failed" >&2; exit 1; }
# Real files, linked in as they are (never copied into the repository). Files over 1 MB are left
# out: libFuzzer's default -max_len (1 MB) would cut them; fuzz_make_seeds writes pieces of them.
link() {  # link TARGET FILE...: the files that exist, into the target's seed folder
  local target="$1" file
  shift
  mkdir -p "$seeds/$target"
  for file in "$@"; do
    if [ ! -f "$file" ]; then
      echo "   skipping $file (missing)"
    elif [ "$(stat -c %s "$file")" -gt 1048576 ]; then
      echo "   skipping $file (over 1 MB)"
    else
      ln -sf "$file" "$seeds/$target/real_$(basename "$file")"
    fi
  done
}
shopt -s nullglob
link draco "$data"/draco/*.drc
link obj "$data"/draco/*.obj "$data"/makehuman/clothes/*/*.obj \
  "$data"/garments/pattern_generator/bodies/f_smpl_template.obj
link glb "$data"/rigged/godot_male_base_mesh/male_base_mesh.glb "$data"/rigged/simple_skin.gltf
link bvh "$data"/makehuman/poses/*.bvh
link template_json "$data"/makehuman/default.mhskel
link mhclo "$data"/makehuman/clothes/*/*.mhclo
link labels "$data"/garments/korosteleva2021_tees/*/*_segmentation.txt
shopt -u nullglob

echo "== fuzz ${seconds} s per target, one at a time"
status=0
summary=()
for name in "${targets[@]}"; do
  if [ "${built[$name]:-0}" != 1 ]; then
    summary+=("$(printf '%-14s %12s %9s %8s  %s' "$name" - - - "FAILED TO BUILD")")
    status=1
    continue
  fi
  corpus="$build/fuzz-corpus/$name"
  artifacts="$build/fuzz-artifacts/$name"
  log="$build/fuzz-logs/$name.log"
  mkdir -p "$corpus" "$artifacts" "$seeds/$name"
  dirs=("$corpus" "$seeds/$name")
  [ -d "tests/fuzz/seeds/$name" ] && dirs+=("$root/tests/fuzz/seeds/$name")
  echo "-- fuzz_$name (${#dirs[@]} corpus folders)"
  # shellcheck disable=SC2086
  TRYON_DATA_DIR="$data" UBSAN_OPTIONS="print_stacktrace=1:${UBSAN_OPTIONS:-}" \
    "$build/fuzz/fuzz_$name" -max_total_time="$seconds" -timeout="$timeout" \
    -rss_limit_mb="$rss_mb" -malloc_limit_mb="$rss_mb" -print_final_stats=1 \
    -artifact_prefix="$artifacts/" ${FUZZ_ARGS:-} "${dirs[@]}" > "$log" 2>&1
  rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  artifact=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -1)
  if [ "$rc" -ne 0 ] || [ -n "$artifact" ]; then
    what=$(grep -m1 -oE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer|UndefinedBehaviorSanitizer): [a-zA-Z-]+|runtime error: .*|FUZZ_CHECK failed.*|deadly signal|out-of-memory|timeout' "$log")
    result="CRASHED (exit $rc${what:+: $what}) ${artifact:-}"
    status=1
  else
    result="ok"
  fi
  summary+=("$(printf '%-14s %12s %9s %8s  %s' "$name" "${execs:-?}" "${rate:-?}" "${cov:-?}" "$result")")
  echo "   $result"
done

echo
echo "== summary (${seconds} s per target; logs in $build/fuzz-logs)"
printf '%-14s %12s %9s %8s  %s\n' target executions exec/s cov result
for line in "${summary[@]}"; do echo "$line"; done
exit "$status"
