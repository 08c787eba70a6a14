#!/usr/bin/env bash
# One device call for the closing measurements (with .devcarry from cuda/device_pack.sh):
# CUDA tests, an Nsight Compute profile of the likelihood kernel (when ncu exists), the GPU/CPU
# benchmark, the GPU vs CPU full-TPSC pipeline (CPU likelihood on the exact dense grid, so the
# trajectories are comparable), and the CPU numbers on 2 pinned cores (taskset -c 0,1), which
# are quieter than the shared development machine.
set -u
OUT=${OUT:-$PWD/device_out}; mkdir -p "$OUT"
ROOT=$(cd "$(dirname "$0")/.." && pwd); D="$ROOT/.devcarry"
mkdir -p /tmp/devcarry && tar -C /tmp/devcarry -xJf "$D/lib.tar.xz"
export LD_LIBRARY_PATH=/tmp/devcarry/lib TPSC_PLUGIN_PATH="$D/plugins"
S="$OUT/summary.txt"; T="$D/bin/tpsc"
log() { echo "== $*" | tee -a "$S"; }
log "$(date -u)"; nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee -a "$S"
log "CUDA tests"
timeout 120 "$D/bin/tpsc_cuda_tests" --gtest_color=no > "$OUT/tests.log" 2>&1; echo "rc=$?" | tee -a "$S"
grep -E "^\[ *(OK|FAILED|PASSED|SKIPPED) |parity|predict" "$OUT/tests.log" | tee -a "$S"
timeout 60 "$D/bin/tpsc_cuda_plugin_tests" --gtest_color=no > "$OUT/plugin_tests.log" 2>&1; echo "plugin tests rc=$?" | tee -a "$S"
grep -E "^\[ *(PASSED|FAILED) " "$OUT/plugin_tests.log" | tee -a "$S"
log "CPU, 2 pinned cores: likelihood bench"
OMP_NUM_THREADS=2 timeout 90 taskset -c 0,1 "$T" bench --no-pipeline --particles 150,500,2000 --min-time 0.3 2>&1 | tail -8 | tee -a "$S"
for p in only3d color3d 3d_psc tpsc; do
  log "CPU, 2 pinned cores: tpsc run $p (150 frames)"
  OMP_NUM_THREADS=2 timeout 60 taskset -c 0,1 "$T" run "$ROOT/pipelines/$p.yaml" --out "/tmp/cpu_$p" --set evaluation.plots=false > "$OUT/run_$p.log" 2>&1; echo "rc=$?" | tee -a "$S"
  tail -16 "$OUT/run_$p.log" | tee -a "$S"
done
log "GPU bench (300k-point frame, 1000 model points)"
timeout 100 "$D/bin/tpsc_cuda_bench" 500,10000,100000 300000 20 2>&1 | tee -a "$S"
log "GPU full TPSC pipeline"
timeout 60 "$T" run "$ROOT/pipelines/tpsc_cuda.yaml" --out /tmp/gpu_tpsc --set evaluation.plots=false > "$OUT/run_tpsc_cuda.log" 2>&1; echo "rc=$?" | tee -a "$S"
tail -16 "$OUT/run_tpsc_cuda.log" | tee -a "$S"
NCU=$(command -v ncu || ls /usr/local/cuda*/bin/ncu 2>/dev/null | head -1)
if [ -n "$NCU" ]; then
  log "Nsight Compute: likelihood kernel at 100000 particles"
  timeout 120 "$NCU" --launch-skip 2 --launch-count 1 -k regex:'[Ll]ikelihood|dp|score' --section SpeedOfLight --section MemoryWorkloadAnalysis "$D/bin/tpsc_cuda_bench" 100000 300000 3 > "$OUT/ncu.log" 2>&1; echo "rc=$?" | tee -a "$S"
  grep -E "Kernel|==PROF==|Throughput|Duration|Memory \[%\]|Compute \(SM\)|L1|L2|DRAM|Bound|roofline" "$OUT/ncu.log" | head -40 | tee -a "$S"
else
  log "ncu not found"
fi
log "done $(date -u)"
