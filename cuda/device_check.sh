#!/usr/bin/env bash
# Runs the CUDA tests and benchmarks on a GPU machine, logs to $OUT (default ./device_out).
#
# The GPU machines of this workplace have the CUDA driver, nvcc, cmake and ninja but none of the
# project's host dependencies (Eigen, PCL, yaml-cpp, Boost, GTest, spdlog...), so the project
# cannot be configured there. Instead, cuda/device_pack.sh builds the targets on the development
# machine (-DTPSC_WITH_CUDA=ON) and packs the executables, the plugins they need and their shared
# libraries into .devcarry/ (git-ignored; x86-64, glibc >= 2.36); this script runs them there:
#   device: bash cuda/device_check.sh            (with .devcarry carried along)
# With a configured build tree instead (a machine that has the dependencies):
#   TPSC_BUILD=build-cuda bash cuda/device_check.sh
set -u
OUT=${OUT:-$PWD/device_out}
mkdir -p "$OUT"
ROOT=$(cd "$(dirname "$0")/.." && pwd)
if [ -n "${TPSC_BUILD:-}" ]; then
  BIN="$TPSC_BUILD/tests/cuda"; APP="$TPSC_BUILD/apps/tpsc"; PLUG="$TPSC_BUILD/plugins"; LIB=""
else
  BIN="$ROOT/.devcarry/bin"; APP="$ROOT/.devcarry/bin"; PLUG="$ROOT/.devcarry/plugins"
  LIB="$ROOT/.devcarry/lib"
  if [ ! -d "$LIB" ] && [ -f "$ROOT/.devcarry/lib.tar.xz" ]; then
    mkdir -p /tmp/devcarry
    python3 -c "import tarfile,sys; tarfile.open(sys.argv[1]).extractall(sys.argv[2])" \
        "$ROOT/.devcarry/lib.tar.xz" /tmp/devcarry
    LIB=/tmp/devcarry/lib
  fi
fi
export LD_LIBRARY_PATH="${LIB}${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export TPSC_PLUGIN_PATH="$PLUG"
log() { echo "== $*" | tee -a "$OUT/summary.txt"; }

log "$(date -u) on $(hostname)"
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm --format=csv 2>&1 | tee -a "$OUT/summary.txt"
nproc | sed 's/^/cores: /' | tee -a "$OUT/summary.txt"

log "kernel + parity tests"
timeout 150 "$BIN/tpsc_cuda_tests" --gtest_color=no 2>&1 | tee "$OUT/tests.log" | grep -E "^\[ *(OK|FAILED|SKIPPED|PASSED) |parity|predict" | tee -a "$OUT/summary.txt"
log "plugin tests"
timeout 60 "$BIN/tpsc_cuda_plugin_tests" --gtest_color=no 2>&1 | tee "$OUT/plugin_tests.log" | grep -E "^\[ *(OK|FAILED|SKIPPED|PASSED) " | tee -a "$OUT/summary.txt"

log "benchmark (GPU vs CPU, 300k-point frame, 1000 model points)"
timeout 150 "$BIN/tpsc_cuda_bench" --scene roi --structure field,exact --particles 500,10000,100000 \
    --cpu-max-particles 10000 2>&1 | tee "$OUT/bench.log" | tee -a "$OUT/summary.txt"

if [ -x "$APP/tpsc" ]; then
  # The same full-TPSC pipeline on the CPU (filter and likelihood swapped back): trajectories.
  sed -e 's/tpsc.cuda.filter.particle/tpsc.filter.particle/' -e 's/tpsc.cuda.likelihood/tpsc.likelihood/' \
      "$ROOT/pipelines/tpsc_cuda.yaml" > /tmp/tpsc_cpu.yaml
  for p in "$ROOT/pipelines/tpsc_cuda.yaml" /tmp/tpsc_cpu.yaml; do
    n=$(basename "$p" .yaml)
    timeout 80 "$APP/tpsc" run "$p" --frames 100 --out "/tmp/run_$n" > "$OUT/run_$n.log" 2>&1
    echo "-- tpsc run $n: rc=$?" | tee -a "$OUT/summary.txt"
    tail -14 "$OUT/run_$n.log" | tee -a "$OUT/summary.txt"
  done
  python3 - <<'PY' 2>&1 | tee -a "$OUT/summary.txt"
import math, os
def load(p):
    rows = {}
    for line in open(p):
        if line.startswith('#') or not line.strip(): continue
        v = [float(x) for x in line.split()]
        rows[round(v[0], 6)] = v[1:]
    return rows
a = '/tmp/run_tpsc_cuda/evaluation/trajectory.txt'; b = '/tmp/run_tpsc_cpu/evaluation/trajectory.txt'
if os.path.exists(a) and os.path.exists(b):
    A, B = load(a), load(b)
    dt = dr = 0.0
    for k in sorted(set(A) & set(B)):
        p, q = A[k], B[k]
        dt = max(dt, math.dist(p[:3], q[:3]))
        d = abs(sum(x * y for x, y in zip(p[3:7], q[3:7])))
        dr = max(dr, 2 * math.degrees(math.acos(min(1.0, d))))
    print(f"pipeline trajectories GPU vs CPU over {len(set(A) & set(B))} frames: max |dt| = {dt*1e3:.4f} mm, max angle = {dr:.4f} deg")
else:
    print("trajectory files missing:", os.path.exists(a), os.path.exists(b))
PY
fi
log "done $(date -u)"
