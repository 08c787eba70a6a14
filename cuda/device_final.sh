#!/usr/bin/env bash
# One device call for the closing measurements (with .devcarry from cuda/device_pack.sh):
#   run(command="bash cuda/device_final.sh", carry=[".devcarry"])
# CUDA tests; the benchmark tests/cuda/bench_main.cpp (tpsc_cuda_bench) on the cropped 300k-point
# frame, structure field and exact, the CPU on all host cores and (same call) on 2 pinned cores
# (taskset -c 0,1, OMP_NUM_THREADS=2); the uncropped room frame; Nsight Compute on the field and
# exact likelihood kernels at 100 000 particles; the full-TPSC GPU pipeline. Logs under $OUT.
set -u
. "$(dirname "$0")/device_env.sh"
B="$D/bin/tpsc_cuda_bench"
log "$(date -u)"; nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee -a "$S"
nproc | sed 's/^/cores: /' | tee -a "$S"
cuda_tests "^\[ *(OK|FAILED|PASSED|SKIPPED) |parity|predict|field cells"
log "bench roi 300k, all cores"
timeout 120 "$B" --scene roi --structure field --particles 500,10000,100000 2>&1 | tee -a "$S"
timeout 60 "$B" --scene roi --structure exact --particles 500,10000,100000 --cpu-max-particles 10000 --frames 10 2>&1 | tee -a "$S"
log "bench roi 300k, 2 pinned cores (taskset -c 0,1)"
OMP_NUM_THREADS=2 timeout 100 taskset -c 0,1 "$B" --scene roi --structure field --particles 500,10000,100000 2>&1 | tee -a "$S"
OMP_NUM_THREADS=2 timeout 60 taskset -c 0,1 "$B" --scene roi --structure exact --particles 500,10000 --cpu-max-particles 500 --frames 10 2>&1 | tee -a "$S"
log "bench room 300k (uncropped: field over its cap, exact grid on both), all cores"
timeout 60 "$B" --scene room --structure field --particles 500,100000 --cpu-max-particles 500 --frames 10 --no-filter 2>&1 | tee -a "$S"
NCU=$(command -v ncu || ls /usr/local/cuda*/bin/ncu /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1)
if [ -n "$NCU" ]; then
  for st in field ${NCU_EXACT:+exact}; do
    log "Nsight Compute: $st likelihood kernel, 100000 particles"
    timeout 100 "$NCU" --launch-skip 3 --launch-count 1 -k regex:'k_likelihood' --section SpeedOfLight --section MemoryWorkloadAnalysis --section ComputeWorkloadAnalysis --section Occupancy --section LaunchStats "$B" --scene roi --structure $st --particles 100000 --cpu-max-particles 0 --min-time 0.05 --no-filter > "$OUT/ncu_$st.log" 2>&1; echo "rc=$?" | tee -a "$S"
    grep -E "k_likelihood|Duration|Throughput|Pipe|Busy|Hit Rate|Registers|Achieved Occupancy|Theoretical Occupancy|Issue|Executed Ipc" "$OUT/ncu_$st.log" | head -40 | tee -a "$S"
  done
else
  log "ncu not found"
fi
if [ -x "$T" ]; then
  log "GPU full TPSC pipeline (structure field)"
  timeout 60 "$T" run "$ROOT/pipelines/tpsc_cuda.yaml" --out /tmp/gpu_tpsc --set evaluation.plots=false > "$OUT/run_tpsc_cuda.log" 2>&1; echo "rc=$?" | tee -a "$S"
  tail -16 "$OUT/run_tpsc_cuda.log" | tee -a "$S"
fi
if [ -x "$T" ] && [ -f "$ROOT/tests/data/real/mosd/test0.pcd" ]; then
  # Issue 5's comparison on a quiet host: 2 pinned cores, as on the development machine.
  for sc in "test0 20" "test31 30"; do
    set -- $sc
    "$T" make-sequence "$ROOT/tests/data/real/mosd/$1.pcd" --label "$2" --out "/tmp/seq_$1" --frames-free 45 --frames-slide 45 > /dev/null 2>&1
    log "tpsc compare $1 (label $2), 2 pinned cores (taskset -c 0,1, OMP_NUM_THREADS=2)"
    OMP_NUM_THREADS=2 OMP_WAIT_POLICY=passive timeout 200 taskset -c 0,1 "$T" compare --sequence "/tmp/seq_$1" --particles 300 --repeat 3 2>&1 | tee -a "$S"
  done
  log "CPU full TPSC (pipelines/tpsc.yaml), 2 pinned cores"
  OMP_NUM_THREADS=2 timeout 100 taskset -c 0,1 "$T" run "$ROOT/pipelines/tpsc.yaml" --out /tmp/cpu_tpsc --set evaluation.plots=false 2>&1 | tail -14 | tee -a "$S"
fi
log "done $(date -u)"
