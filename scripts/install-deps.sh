#!/usr/bin/env bash
# Installs the Debian bookworm packages that build, test and run tryon, and the npm packages of the
# Node e2e tests and the Node example (tests/e2e/draco3d, tests/e2e/gltf, examples/node).
# Idempotent: packages that are already present are skipped, and apt and npm are only asked when
# something is missing.
# Usage: scripts/install-deps.sh [--runtime]   (--runtime: only what tryon-server needs to run)
set -euo pipefail

build_pkgs=(
  cmake g++ ninja-build pkg-config ccache
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libeigen3-dev libcgal-dev libdraco-dev draco libspdlog-dev prometheus-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev libssl-dev nlohmann-json3-dev libmetis-dev
  # libdraco's glTF decoder header includes tinygltf's
  libtinygltf-dev
  # openssl: the TLS tests make their certificates with it
  openssl
  # test tools: the Python interop client, config checkers
  python3-grpcio python3-protobuf yamllint prometheus clang-format
)
runtime_pkgs=(libgrpc++1.51 libprotobuf32 libdraco7 libspdlog1.10 libprometheus-cpp-core1.0
  libprometheus-cpp-pull1.0 libgmp10 libmpfr6 libmetis5 ca-certificates)

pkgs=("${build_pkgs[@]}")
[[ "${1:-}" == "--runtime" ]] && pkgs=("${runtime_pkgs[@]}")
# The Node folders (tests/e2e/draco3d, tests/e2e/gltf, examples/node): node, npm and their npm
# packages, only where they are: not for --runtime, nor in the image's build stage, which copies
# this script alone.
root="$(cd "$(dirname "$0")/.." && pwd)"
node_dirs=()
if [[ "${1:-}" != "--runtime" ]]; then
  for d in "$root/tests/e2e/draco3d" "$root/tests/e2e/gltf" "$root/examples/node"; do
    [[ -f "$d/package-lock.json" ]] && node_dirs+=("$d")
  done
fi

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# node and npm asked by command, not by package: a NodeSource nodejs brings its own npm and
# conflicts with Debian's.
if ((${#node_dirs[@]} > 0)); then
  command -v node >/dev/null || missing+=(nodejs)
  command -v npm >/dev/null || missing+=(npm)
fi
if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#pkgs[@]} packages present"
else
  echo "install-deps: installing ${missing[*]}"
  SUDO=""
  [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# Each folder's npm packages, as its package-lock.json pins them; only when the lock is newer
# than what npm ci last installed.
for d in "${node_dirs[@]}"; do
  installed_lock="$d/node_modules/.package-lock.json"
  if [[ ! -f "$installed_lock" || "$d/package-lock.json" -nt "$installed_lock" ]]; then
    echo "install-deps: npm ci in ${d#"$root"/}"
    (cd "$d" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
  fi
done
