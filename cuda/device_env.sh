# Sourced by the cuda/device_*.sh scripts on the GPU machine (with .devcarry from
# cuda/device_pack.sh): $OUT (logs), $ROOT, $D (.devcarry), the carried libraries unpacked and on
# LD_LIBRARY_PATH, the carried plugins on TPSC_PLUGIN_PATH, $S (summary log), $T (tpsc), log(),
# and cuda_tests PATTERN (the kernel and plugin tests; PATTERN picks the kernel tests' lines).
OUT=${OUT:-$PWD/device_out}; mkdir -p "$OUT"
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd); D="$ROOT/.devcarry"
mkdir -p /tmp/devcarry && tar -C /tmp/devcarry -xJf "$D/lib.tar.xz"
export LD_LIBRARY_PATH=/tmp/devcarry/lib TPSC_PLUGIN_PATH="$D/plugins"
S="$OUT/summary.txt"; T="$D/bin/tpsc"
log() { echo "== $*" | tee -a "$S"; }
cuda_tests() {
  log "CUDA tests"
  timeout 150 "$D/bin/tpsc_cuda_tests" --gtest_color=no > "$OUT/tests.log" 2>&1; echo "rc=$?" | tee -a "$S"
  grep -E "$1" "$OUT/tests.log" | tee -a "$S"
  timeout 60 "$D/bin/tpsc_cuda_plugin_tests" --gtest_color=no > "$OUT/plugin_tests.log" 2>&1
  echo "plugin tests rc=$?" | tee -a "$S"
  grep -E "^\[ *(OK|PASSED|FAILED) " "$OUT/plugin_tests.log" | tee -a "$S"
  # Every registered likelihood, the GPU ones included, in the CPU filter.
  for t in tpsc_filter_plugin_tests; do
    [ -x "$D/bin/$t" ] || continue
    # One test over every registered likelihood type; it prints the GPU ones it had to skip.
    timeout 120 "$D/bin/$t" --gtest_color=no --gtest_filter="LikelihoodConformance.*" > "$OUT/$t.log" 2>&1
    echo "$t rc=$?" | tee -a "$S"
    grep -E "^\[ *(OK|PASSED|FAILED) |skipped" "$OUT/$t.log" | tail -20 | tee -a "$S"
  done
}
# The date, the GPU and the CPU topology (whether cores 0 and 1 are two physical cores or two
# hyperthreads of one), for the 2-core pinned measurements.
log_host() {
  log "$(date -u)"; nvidia-smi --query-gpu=name --format=csv,noheader | tee -a "$S"
  lscpu | grep -E "Model name|^CPU\(s\)|Thread|Core|Socket" | tee -a "$S"
  for c in 0 1; do echo "cpu$c siblings: $(cat /sys/devices/system/cpu/cpu$c/topology/thread_siblings_list)"; done | tee -a "$S"
}
