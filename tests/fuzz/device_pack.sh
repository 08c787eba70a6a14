#!/usr/bin/env bash
# Packs the fuzz build (clang-14, ASan + UBSan + libFuzzer: tests/fuzz/run.sh's build-fuzz, or
# FUZZ_BUILD_DIR) for a machine without the project's dependencies: the fuzz executables of
# FUZZ_TARGETS (default: pipeline model cloud groundtruth mesh), the instrumented plugins when the
# pipeline target is packed (it loads them), and every shared library they need beyond glibc, as
# .devcarry/fuzz.tar.xz (git-ignored; debug info stripped, symbols kept for the reports; the
# pipeline target's plugins make it ~55 MB, too much beside the tree for the device's 64 MiB).
# tests/fuzz/device_run.sh unpacks and runs it:
#   device: FUZZ_TARGETS="..." bash tests/fuzz/device_run.sh SECONDS   (with .devcarry carried)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
B=$(realpath -m "${FUZZ_BUILD_DIR:-$ROOT/build-fuzz}")
read -r -a targets <<<"${FUZZ_TARGETS:-pipeline model cloud groundtruth mesh}"
cmake --build "$B" -j "${JOBS:-2}" --target $(printf 'tpsc_fuzz_%s ' "${targets[@]}")
exclude=$(git -C "$ROOT" rev-parse --git-path info/exclude)
mkdir -p "$(dirname "$exclude")"
grep -q '^/.devcarry/' "$exclude" 2>/dev/null || echo '/.devcarry/' >>"$exclude"
S=$(mktemp -d)
trap 'rm -rf "$S"' EXIT
mkdir -p "$S/fuzz/tests/fuzz" "$S/fuzz/plugins" "$S/fuzz/lib"
for t in "${targets[@]}"; do cp "$B/tests/fuzz/tpsc_fuzz_$t" "$S/fuzz/tests/fuzz/"; done
strip --strip-debug "$S"/fuzz/tests/fuzz/*
if [[ " ${targets[*]} " == *" pipeline "* ]]; then
  cp "$B"/plugins/*.so "$S/fuzz/plugins/"
  strip --strip-unneeded "$S"/fuzz/plugins/*.so 2>/dev/null || true
fi
for f in "$S"/fuzz/tests/fuzz/* "$S"/fuzz/plugins/*.so; do
  if [ -e "$f" ]; then ldd "$f" | awk '/=> \//{print $3}'; fi
done |
  sort -u | grep -vE '/(libc|libm|libdl|libpthread|librt|ld-linux[^/]*)\.so' |
  while read -r l; do cp -L "$l" "$S/fuzz/lib/"; done
mkdir -p "$ROOT/.devcarry"
tar -C "$S" -cf - fuzz | xz -T2 -6 >"$ROOT/.devcarry/fuzz.tar.xz"
du -sh "$ROOT/.devcarry/fuzz.tar.xz"
