#!/usr/bin/env bash
# Issue 12 on a quiet GPU host (with .devcarry from cuda/device_pack.sh, which carries the five
# mOSD scenes):   run(command="ONLY='^test0_' bash cuda/device_robustness.sh", carry=[".devcarry"])
# The CUDA tests (kernels, parity, the CUDA filter's motion model), then `tpsc eval --corpus` of
# the entries matching $ONLY with TPSC on the CPU, TPSC on CUDA and PCL's tracker, pinned to two
# cores (taskset -c 0,1), so that the CPU ratios are those of a 2-core machine. TESTS=0: no tests.
# Logs, the Markdown tables and the JSON under $OUT.
set -u
. "$(dirname "$0")/device_env.sh"
log_host
if [ "${TESTS:-1}" = 1 ]; then
  cuda_tests "^\[ *(FAILED|PASSED|SKIPPED) |parity|max"
fi
if [ -n "${ONLY:-}" ]; then
  tag=$(echo "$ONLY" | tr -c 'A-Za-z0-9\n' '_')
  log "tpsc eval --corpus robustness --only '$ONLY' (2 pinned cores: taskset -c ${CORES:-0,1})"
  timeout "${LIMIT:-480}" taskset -c "${CORES:-0,1}" "$T" eval --corpus "$ROOT/tests/corpus/robustness.yaml" \
    --data "$ROOT/tests/data/real" --work /tmp/corpus --only "$ONLY" --trackers "${TRACKERS:-tpsc,cuda,pcl}" \
    --json "$OUT/corpus_$tag.json" --out "$OUT/corpus_$tag" > "$OUT/corpus_$tag.md" 2> "$OUT/corpus_$tag.log"
  echo "eval rc=$?" | tee -a "$S"
  tail -40 "$OUT/corpus_$tag.md" | tee -a "$S"
fi
log "done $(date -u)"
