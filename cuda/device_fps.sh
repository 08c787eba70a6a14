#!/usr/bin/env bash
# One device call (with .devcarry from cuda/device_pack.sh):
#   run(command="bash cuda/device_fps.sh", carry=[".devcarry"])
# The CUDA kernel and plugin tests, then the full-TPSC GPU pipeline (pipelines/tpsc_cuda.yaml,
# render included) under prefetch 2/0 and OpenMP's passive/active waiting and a few team sizes
# (the render's OpenMP team and the frame loop share the host's cores), and the CPU pipeline
# (pipelines/tpsc.yaml) on the same host for reference. Logs under $OUT. TESTS=0: no tests.
set -u
. "$(dirname "$0")/device_env.sh"
log "$(date -u)"; nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee -a "$S"
nproc | sed 's/^/cores: /' | tee -a "$S"
if [ "${TESTS:-1}" = 1 ]; then
cuda_tests "^\[ *(OK|FAILED|PASSED|SKIPPED) |parity|predict|field cells|max"
fi
run() {  # label, pipeline, extra args...
  local label=$1 p=$2; shift 2
  timeout 60 "$T" run "$ROOT/pipelines/$p" --out "/tmp/run_$label" --set evaluation.plots=false "$@" > "$OUT/run_$label.log" 2>&1
  echo "-- $label ($p $*): rc=$?" | tee -a "$S"
  grep -E "fps|^(source|filter|normals|detector|voxel|crop|fuse|solver|evaluation) |all stages|prefetch|RMS" "$OUT/run_$label.log" | tee -a "$S"
}
for w in passive active; do
  for pf in 2 0; do
    OMP_WAIT_POLICY=$w run "gpu_${w}_pf$pf" tpsc_cuda.yaml --prefetch $pf
  done
done
for n in 4 8; do OMP_WAIT_POLICY=passive OMP_NUM_THREADS=$n run "gpu_passive_omp$n" tpsc_cuda.yaml; done
OMP_WAIT_POLICY=passive run cpu_passive tpsc.yaml
log "done $(date -u)"
