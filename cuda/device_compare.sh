#!/usr/bin/env bash
# One device call for issue 5's comparison on a quiet host (with .devcarry from
# cuda/device_pack.sh):   run(command="bash cuda/device_compare.sh", carry=[".devcarry"])
# The CUDA tests (the CPU likelihood they compare against), then `tpsc compare` on the two mOSD
# sequences pinned to 2 cores (taskset -c 0,1; the CPU topology is logged: whether those are two
# physical cores or two hyperthreads of one). Logs under $OUT. TESTS=0: no tests.
set -u
. "$(dirname "$0")/device_env.sh"
log_host
if [ "${TESTS:-1}" = 1 ]; then
  cuda_tests "^\[ *(FAILED|PASSED|SKIPPED) |parity|max"
fi
for sc in "test0 20" "test31 30"; do
  set -- $sc
  "$T" make-sequence "$ROOT/tests/data/real/mosd/$1.pcd" --label "$2" --out "/tmp/seq_$1" --frames-free 45 --frames-slide 45 > /dev/null 2>&1
  log "tpsc compare $1 (label $2), 2 pinned cores (taskset -c ${CORES:-0,1})"
  timeout 200 taskset -c "${CORES:-0,1}" "$T" compare --sequence "/tmp/seq_$1" --particles 300 --repeat ${REPEAT:-3} 2>&1 | tee -a "$S"
done
log "done $(date -u)"
