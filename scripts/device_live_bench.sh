#!/usr/bin/env bash
# The DDS loopback transport of docs/live.md ("Numbers") on the GPU machine's idle cores (the
# device tool, with .devcarry from cuda/device_pack.sh): a 300k-point PointCloud2 from 1 and 3
# publisher topics at 30 Hz, publisher and reader pinned to two cores as on the 2-core VM.
#   device: bash scripts/device_live_bench.sh
set -u
source "$(dirname "$0")/../cuda/device_env.sh"
log "DDS loopback transport (tpsc_live_bench), cores 6-7"
for cams in 1 3; do
  taskset -c 6,7 timeout 60 "$D/bin/tpsc_live_bench" 300000 150 30 "$cams" 2>&1 | tail -2 | tee -a "$S"
done
