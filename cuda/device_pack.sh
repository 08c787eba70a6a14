#!/usr/bin/env bash
# Builds the CUDA targets here (no GPU needed) and packs what cuda/device_check.sh runs on a GPU
# machine into .devcarry/ (git-ignored): executables, plugins, and the shared libraries they need
# that are not part of the C library or the CUDA driver. Then, with the device tool:
#   run(command="bash cuda/device_check.sh", carry=[".devcarry"])
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
B=${TPSC_BUILD:-$ROOT/build-cuda}
JOBS=${JOBS:-1}
# Without ccache the launchers are removed, not just left unset: a build folder configured
# earlier with ccache keeps them in its cache and every compile would fail "ccache: not found".
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_CUDA_COMPILER_LAUNCHER=ccache)
else
  launcher=(-UCMAKE_CXX_COMPILER_LAUNCHER -UCMAKE_CUDA_COMPILER_LAUNCHER)
fi
cmake -S "$ROOT" -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=Release -DTPSC_WITH_CUDA=ON "${launcher[@]}" >/dev/null
targets="tpsc_cuda_tests tpsc_cuda_plugin_tests tpsc_cuda_bench tpsc_cuda tpsc_filter tpsc_likelihood"
# The suite that runs every registered likelihood in the CPU filter, the GPU ones too.
[ "${WITH_PIPELINE:-1}" = 1 ] && targets="$targets tpsc_filter_plugin_tests"
# The loopback transport bench of docs/live.md, for a figure on idle cores.
[ "${WITH_PIPELINE:-1}" = 1 ] && targets="$targets tpsc_live_bench tpsc_dds"
[ "${WITH_PIPELINE:-1}" = 1 ] && targets="$targets tpsc tpsc_synthetic tpsc_preprocess tpsc_primitives tpsc_constraints tpsc_evaluation tpsc_sequence tpsc_pcl_tracker tpsc_model tpsc_detection tpsc_features"
cmake --build "$B" -j"$JOBS" --target $targets
exclude=$(git -C "$ROOT" rev-parse --git-path info/exclude)  # a worktree's .git is a file
mkdir -p "$(dirname "$exclude")"
grep -q '^/.devcarry/' "$exclude" 2>/dev/null || echo '/.devcarry/' >> "$exclude"
D="$ROOT/.devcarry"
rm -rf "$D"; mkdir -p "$D/bin" "$D/plugins" "$D/lib"
cp "$B"/tests/cuda/tpsc_cuda_tests "$B"/tests/cuda/tpsc_cuda_plugin_tests "$B"/tests/cuda/tpsc_cuda_bench "$D/bin/"
if [ -x "$B/apps/tpsc/tpsc" ] && [ "${WITH_PIPELINE:-1}" = 1 ]; then
  # the thin executable loads the command line from libtpsc_cli.so beside it
  cp "$B/apps/tpsc/tpsc" "$B/apps/tpsc/libtpsc_cli.so" "$D/bin/"
  cp "$B/tests/filter/tpsc_filter_plugin_tests" "$D/bin/"
  cp "$B/tests/live/tpsc_live_bench" "$D/bin/"
fi
for p in tpsc_cuda tpsc_filter tpsc_likelihood; do cp "$B/plugins/$p.so" "$D/plugins/"; done
if [ "${WITH_PIPELINE:-1}" = 1 ]; then
  for p in tpsc_synthetic tpsc_preprocess tpsc_primitives tpsc_constraints tpsc_evaluation \
           tpsc_sequence tpsc_pcl_tracker tpsc_model tpsc_detection tpsc_features tpsc_dds; do
    [ -f "$B/plugins/$p.so" ] && cp "$B/plugins/$p.so" "$D/plugins/"
  done
fi
strip --strip-unneeded "$D"/bin/* "$D"/plugins/*.so 2>/dev/null || true
# Shared libraries: everything ldd resolves except glibc's own and the CUDA driver.
for f in "$D"/bin/* "$D"/plugins/*.so; do ldd "$f" | awk '/=> \//{print $3}'; done | sort -u |
  grep -vE '/(libc|libm|libdl|libpthread|librt|ld-linux[^/]*|libcuda|libnvidia[^/]*)\.so' |
  while read -r l; do cp -L "$l" "$D/lib/"; done
# Compressed: the PCL/VTK closure of the pipeline plugins is ~160 MB raw, ~23 MB as .tar.xz
# (the device tool carries at most 64 MiB); device_check.sh unpacks it to /tmp.
tar -C "$D" -cf - lib | xz -T2 -6 > "$D/lib.tar.xz"
rm -rf "$D/lib"
du -sh "$D" "$D"/*
