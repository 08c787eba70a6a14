#!/usr/bin/env bash
# Runs every fuzz target SECONDS (default 60) on a many-core machine, one libFuzzer process per
# core (FUZZ_WORKERS, default nproc), from the build packed by tests/fuzz/device_pack.sh; the
# summary table, the logs and any crash inputs go to $OUT (default ./device_out/fuzz).
#   device: bash tests/fuzz/device_run.sh [SECONDS]
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT=${OUT:-$PWD/device_out}/fuzz
mkdir -p "$OUT"
U=/tmp/tpsc-fuzz-carry
if [ ! -d "$U/fuzz" ]; then
  mkdir -p "$U"
  python3 -c "import tarfile,sys; tarfile.open(sys.argv[1]).extractall(sys.argv[2])" \
    "$ROOT/.devcarry/fuzz.tar.xz" "$U" || exit 1
fi
export LD_LIBRARY_PATH="$U/fuzz/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export TPSC_FUZZ_PLUGIN_DIR="$U/fuzz/plugins"
FUZZ_BUILD_DIR="$U/fuzz" FUZZ_NO_BUILD=1 FUZZ_WORKERS=${FUZZ_WORKERS:-$(nproc)} \
  bash "$ROOT/tests/fuzz/run.sh" "${1:-60}" 2>&1 | tee "$OUT/summary.txt"
status=${PIPESTATUS[0]}
cp "$U"/fuzz/fuzz-*.log "$OUT/" 2>/dev/null
for d in "$U"/fuzz/fuzz-artifacts/*/; do
  [ -n "$(ls -A "$d" 2>/dev/null)" ] && mkdir -p "$OUT/artifacts" && cp -r "$d" "$OUT/artifacts/"
done
exit "$status"
