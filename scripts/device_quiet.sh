#!/usr/bin/env bash
# Figures that need a quiet machine, taken on the GPU machine's idle cores (the device tool, with
# .devcarry from cuda/device_pack.sh): each job pinned to two cores of its own, as on the 2-core
# development machine, the three at once on separate cores:
#   - soak drift: scripts/soak.py on the synthetic scene played in a loop (SOAK_SYNTH frames,
#     default 10000; fitted after 1500, once the loop has shown all its content) and on a real
#     sequence played in a loop (SOAK_REAL, default 100000): RSS slope and ms/frame drift;
#   - detection time per detector (`tpsc detect --repeat 20` on a real frame);
# then the CUDA tests (QUIET_CUDA=0: not). Everything under $OUT (default ./device_out).
#   device: bash scripts/device_quiet.sh
set -u
source "$(dirname "$0")/../cuda/device_env.sh"
log_host
SEQ=/tmp/quiet-seq0
"$T" make-sequence "$ROOT/tests/data/real/mosd/test0.pcd" --label 20 --out "$SEQ" >"$OUT/make.log" 2>&1
real=(--set source.cameras=$SEQ/cameras.yaml --set source.groundtruth=$SEQ/groundtruth.txt
  --set model.file=$SEQ/model.yaml --set source.loop=true)
log "soaks (cores 0-1 synthetic, 2-3 real) and detection timing (cores 4-5)"
taskset -c 0,1 python3 "$ROOT/scripts/soak.py" --tpsc "$T" --frames "${SOAK_SYNTH:-10000}" \
  --out "$OUT/soak_synth" --no-goals --every 2 --warmup 1500 "$ROOT/pipelines/tpsc.yaml" \
  --set source.loop=true >"$OUT/soak_synth.log" 2>&1 &
taskset -c 2,3 python3 "$ROOT/scripts/soak.py" --tpsc "$T" --frames "${SOAK_REAL:-100000}" \
  --out "$OUT/soak_real" --no-goals --every 1 "$ROOT/pipelines/pcd_sequence.yaml" "${real[@]}" \
  >"$OUT/soak_real.log" 2>&1 &
for d in primitives features cascade; do
  taskset -c 4,5 "$T" detect "$SEQ/frames/cloud0000.pcd" --model "$SEQ/model.yaml" \
    --cameras "$SEQ/cameras.yaml" --groundtruth "$SEQ/groundtruth.txt" --top 1 --repeat 20 \
    --detector "tpsc.pose_detector.$d" 2>&1 | grep -E "per call|^1 " | tee -a "$S"
done
wait
for f in soak_synth soak_real; do log "$f"; tail -12 "$OUT/$f.log" | tee -a "$S"; done
# QUIET_CUDA=0 leaves the CUDA tests out (when cuda/device_check.sh ran them in the same visit).
[ "${QUIET_CUDA:-1}" = 1 ] && cuda_tests "^\[ *(OK|FAILED|PASSED) "
