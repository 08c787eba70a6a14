#!/usr/bin/env bash
# Packs the fuzz build (clang-14, ASan + UBSan + libFuzzer: tests/fuzz/run.sh's build-fuzz, or
# FUZZ_BUILD_DIR) for a machine without the project's dependencies: the four fuzz executables,
# the instrumented plugins the pipeline target loads, and every shared library they need beyond
# glibc, as .devcarry/fuzz.tar.xz (git-ignored). tests/fuzz/device_run.sh unpacks and runs it:
#   device: bash tests/fuzz/device_run.sh SECONDS     (with .devcarry carried along)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
B=$(realpath -m "${FUZZ_BUILD_DIR:-$ROOT/build-fuzz}")
cmake --build "$B" -j "${JOBS:-2}" --target tpsc_fuzz_pipeline tpsc_fuzz_model tpsc_fuzz_cloud \
  tpsc_fuzz_groundtruth
exclude=$(git -C "$ROOT" rev-parse --git-path info/exclude)
mkdir -p "$(dirname "$exclude")"
grep -q '^/.devcarry/' "$exclude" 2>/dev/null || echo '/.devcarry/' >>"$exclude"
S=$(mktemp -d)
trap 'rm -rf "$S"' EXIT
mkdir -p "$S/fuzz/tests/fuzz" "$S/fuzz/plugins" "$S/fuzz/lib"
cp "$B"/tests/fuzz/tpsc_fuzz_{pipeline,model,cloud,groundtruth} "$S/fuzz/tests/fuzz/"
cp "$B"/plugins/*.so "$S/fuzz/plugins/"
strip --strip-unneeded "$S"/fuzz/plugins/*.so 2>/dev/null || true
for f in "$S"/fuzz/tests/fuzz/* "$S"/fuzz/plugins/*.so; do ldd "$f" | awk '/=> \//{print $3}'; done |
  sort -u | grep -vE '/(libc|libm|libdl|libpthread|librt|ld-linux[^/]*)\.so' |
  while read -r l; do cp -L "$l" "$S/fuzz/lib/"; done
mkdir -p "$ROOT/.devcarry"
tar -C "$S" -cf - fuzz | xz -T2 -6 >"$ROOT/.devcarry/fuzz.tar.xz"
du -sh "$ROOT/.devcarry/fuzz.tar.xz"
