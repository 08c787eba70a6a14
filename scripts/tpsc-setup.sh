#!/usr/bin/env bash
# Installs tpsc's dependencies (Debian 12 packages), builds, and then either runs the default
# pipeline (`run`) or the whole test suite (`test`). The README's two commands and .ci/run use it.
#   bash scripts/tpsc-setup.sh run  [extra `tpsc run` args]
#   bash scripts/tpsc-setup.sh test [extra ctest args]
# Environment: BUILD_DIR (default build), JOBS (default: nproc), SKIP_APT=1 to skip installing.
# `test` then also builds the suite with ASan + UBSan (+ LeakSanitizer) and libFuzzer coverage
# (clang-14, -DTPSC_FUZZ=ON, -O1, no CUDA) in SAN_BUILD_DIR (default build-san), runs it, and runs
# every fuzz target FUZZ_SECONDS (default 10; 0: none) over its seeds (docs/reliability.md).
# SANITIZE=0 skips both.
set -euo pipefail
mode=${1:-}
shift || true
case "$mode" in run|test) ;; *) echo "usage: $0 run|test [args...]" >&2; exit 2 ;; esac

cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}

packages=(build-essential cmake ninja-build pkg-config
  libpcl-dev libeigen3-dev libboost-dev libboost-filesystem-dev
  libyaml-cpp-dev libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev
  libgtest-dev libbenchmark-dev gnuplot-nox cyclonedds-dev cyclonedds-tools zlib1g-dev)
# npm: three.js for `tpsc report`'s 3-D view (docs/report.md); a Node.js from elsewhere (e.g.
# NodeSource) brings its own npm and conflicts with Debian's package.
command -v npm >/dev/null 2>&1 || packages+=(npm)
SANITIZE=${SANITIZE:-1}
[ "$mode" = test ] || SANITIZE=0
# The report page's test loads it in headless Chromium (tests/report/); the live tests
# (tests/live/) read metrics.json with jq and python3 and put the tracker and its cameras in a
# network namespace of their own (iproute2).
if [ "$mode" = test ]; then packages+=(chromium jq python3 iproute2); fi
# The sanitizer / fuzz build: clang with its sanitizer runtimes, libFuzzer and OpenMP.
if [ "$SANITIZE" = 1 ]; then packages+=(clang-14 libclang-rt-14-dev libfuzzer-14-dev libomp-14-dev llvm-14); fi

if [ "${SKIP_APT:-0}" != 1 ]; then
  missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "tpsc-setup: installing ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update
    apt-get install -y --no-install-recommends "${missing[@]}"
  fi
fi

launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}"
cmake --build "$BUILD_DIR" -j "$JOBS"

if [ "$mode" = run ]; then
  exec "$BUILD_DIR/apps/tpsc/tpsc" run pipelines/tpsc.yaml --out "$BUILD_DIR/run-tpsc" "$@"
fi
status=0
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" "$@" || status=1
if [ "$SANITIZE" = 1 ]; then
  bash scripts/sanitize.sh || status=1
fi
exit $status
