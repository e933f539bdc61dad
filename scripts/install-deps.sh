#!/usr/bin/env bash
# Installs the Debian bookworm packages that build, test and run tryon. Idempotent: packages that are
# already present are skipped, and apt is only asked when something is missing.
# Usage: scripts/install-deps.sh [--runtime]   (--runtime: only what tryon-server needs to run)
set -euo pipefail

build_pkgs=(
  cmake g++ ninja-build pkg-config ccache
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libeigen3-dev libcgal-dev libdraco-dev draco libspdlog-dev prometheus-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev libssl-dev nlohmann-json3-dev
  # test tools: the Python interop client, config checkers
  python3-grpcio python3-protobuf yamllint prometheus clang-format
)
runtime_pkgs=(libgrpc++1.51 libprotobuf32 libdraco7 libspdlog1.10 libprometheus-cpp-core1.0
  libprometheus-cpp-pull1.0 libgmp10 libmpfr6 ca-certificates)

pkgs=("${build_pkgs[@]}")
[[ "${1:-}" == "--runtime" ]] && pkgs=("${runtime_pkgs[@]}")

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[[ $(id -u) -ne 0 ]] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
