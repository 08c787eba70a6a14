#!/usr/bin/env bash
# Live over DDS, as separate processes on loopback (docs/live.md): three `tpsc publish` cameras
# and `tpsc run pipelines/live.yaml`, on the synthetic scene's frames recorded to PCD.
#   live_loopback.sh TPSC SOURCE_DIR WORK_DIR [accuracy|restart]
# accuracy: the live trajectory scores like the file-based run (pipelines/pcd_sequence.yaml) on
#           the same frames; SIGINT ends the run cleanly (exit 0, metrics, trajectory).
# restart:  camera 1 is killed (SIGKILL) mid-run and started again: no crash, the camera is
#           reported missing, then rejoined, and tracking goes on.
# In a network namespace of its own (unshare -rn) where the machine allows it, else on plain
# loopback with a DDS domain id of its own; exit 77 (skipped) when DDS cannot run at all.
set -euo pipefail
TPSC=$1 SRC=$2 WORK=$3 MODE=${4:-accuracy}
if [ -z "${TPSC_LIVE_INNER:-}" ]; then
  if unshare -rn true 2>/dev/null; then
    export TPSC_LIVE_INNER=netns
    exec unshare -rn bash -c 'ip link set lo up && exec bash "$0" "$@"' "$0" "$@"
  fi
  export TPSC_LIVE_INNER=loopback
  echo "live test: no network namespace here; plain loopback, DDS domain of its own"
fi
if [ "$TPSC_LIVE_INNER" = netns ]; then export ROS_DOMAIN_ID=7; else export ROS_DOMAIN_ID=$((100 + $$ % 100)); fi
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
FRAMES=${TPSC_LIVE_FRAMES:-90}
RATE=${TPSC_LIVE_RATE:-15}   # playback rate [Hz]: the frames' own (30 Hz) stamps, paced slower
rm -rf "$WORK" && mkdir -p "$WORK"
fail() { echo "FAIL: $*"; exit 1; }
pids=()
cleanup() { for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

# The frames: the synthetic scene, written as a three-camera recording.
"$TPSC" run "$SRC/tests/live/record_synthetic.yaml" --frames "$FRAMES" --out "$WORK/rec" -q
REC=$WORK/rec/source
python3 "$SRC/tests/live/make_rig.py" "$REC" > /dev/null
GT=$REC/groundtruth.txt
# The filter starts from the first ground-truth pose in both runs (x y z roll pitch yaw); live,
# frame 0 is cropped around it (the file-based run crops around the ground truth).
INIT=$(python3 - "$GT" <<'PY'
import math, sys
l = [x for x in open(sys.argv[1]) if x.strip() and not x.startswith("#")][0].split()
t, (x, y, z, w) = l[1:4], map(float, l[4:8])
r = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
p = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
q = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
print("[%s,%s,%s,%.9f,%.9f,%.9f] [%s,%s,%s]" % (t[0], t[1], t[2], r, p, q, t[0], t[1], t[2]))
PY
)
read -r INIT CENTER <<< "$INIT"

# Latest N live processes: tracker first (it waits for the cameras), cameras from a common start.
start_tracker() {  # $1 out dir
  "$TPSC" run "$SRC/pipelines/live.yaml" --set source.cameras="$REC/rig.yaml" \
    --set model.object=juice --set filter.init=pose --set "filter.initial_pose=$INIT" \
    --set "crop.center=$CENTER" --set source.sync_wait=0.05 \
    --out "$1" > "$1.stdout" 2> "$1.stderr" &
  TRACKER=$!
  pids+=("$TRACKER")
}
start_camera() {  # $1 camera, $2 start time
  "$TPSC" publish --sequence "$REC/rig.yaml" --camera "$1" --start "$2" --rate "$RATE" \
    >> "$WORK/cam$1.log" 2>&1 &
  CAM[$1]=$!
  pids+=("${CAM[$1]}")
}
stop_tracker() {  # SIGINT: the live run's clean end
  kill -INT "$TRACKER"
  local rc=0
  wait "$TRACKER" || rc=$?
  [ "$rc" = 0 ] || { tail -5 "$1.stderr"; fail "tracker exit $rc after SIGINT (want 0)"; }
  jq -e '.status == "ok" and .stopped == "signal"' "$1/metrics.json" > /dev/null ||
    fail "$1/metrics.json: want status ok, stopped signal"
}
score() {  # $1 trajectory -> "rms_x rms_y rms_z tracked" in mm
  "$TPSC" score "$GT" "$1" --json | jq -r '"\(.rms_mm.x) \(.rms_mm.y) \(.rms_mm.z) \(.tracked_fraction)"'
}
declare -a CAM
now() { python3 -c 'import time; print("%.3f" % time.time())'; }

mkdir -p "$WORK/live"
start_tracker "$WORK/live/run"
T0=$(python3 -c "print($(now) + 4.0)")  # the tracker configures, the cameras discover it
for k in 0 1 2; do start_camera $k "$T0"; done
DURATION=$(python3 -c "print($FRAMES / $RATE)")
if [ "$MODE" = restart ]; then
  sleep "$(python3 -c "print($T0 - $(now) + $DURATION * 0.3)")"
  kill -9 "${CAM[1]}"; wait "${CAM[1]}" 2>/dev/null || true
  sleep 1.0
  start_camera 1 "$T0"   # same start: it skips to the present frame
fi
for k in 0 1 2; do wait "${CAM[$k]}" || fail "camera $k: publish failed: $(tail -2 "$WORK/cam$k.log")"; done
sleep 1.0
stop_tracker "$WORK/live/run"
M=$WORK/live/run/metrics.json
TRAJ=$WORK/live/run/trajectory.txt
[ -s "$TRAJ" ] || fail "no trajectory.txt"
read -r LX LY LZ LT <<< "$(score "$TRAJ")"
FR=$(jq '.nodes.source.frames' "$M")
echo "live: $FR frames, dropped $(jq '.nodes.source.dropped' "$M"), degraded $(jq '.nodes.source.degraded' "$M"), latency p50 $(jq '.nodes.sink.latency_ms.p50' "$M") ms p99 $(jq '.nodes.sink.latency_ms.p99' "$M") ms, transport p99 $(jq '.nodes.source.transport_ms.p99' "$M") ms"
echo "live RMS mm: $LX $LY $LZ, tracked $LT"
[ "$(jq '.nodes.sink.latency_ms.samples' "$M")" -gt 0 ] || fail "no latency measured"
# The filter's covariance reached the sink: a deviation of a tracked object, not zero, not metres.
jq -e '.nodes.sink.position_std_mm.p50 > 0.01 and .nodes.sink.position_std_mm.p50 < 20
       and .nodes.sink.rotation_std_deg.p50 > 0.001 and .nodes.sink.rotation_std_deg.p50 < 20' "$M" \
  > /dev/null || fail "covariance deviations implausible: $(jq -c '.nodes.sink | {position_std_mm, rotation_std_deg}' "$M")"
echo "covariance: position std p50 $(jq '.nodes.sink.position_std_mm.p50' "$M") mm, rotation std p50 $(jq '.nodes.sink.rotation_std_deg.p50' "$M") deg"
python3 -c "import sys; sys.exit(0 if $FR >= 0.5 * $FRAMES else 1)" || fail "only $FR of $FRAMES frames tracked live"

if [ "$MODE" = accuracy ]; then
  # The file-based run on the same frames, same graph but the file source and the evaluation.
  "$TPSC" run "$SRC/pipelines/pcd_sequence.yaml" --set source.cameras="$REC/rig.yaml" \
    --set source.groundtruth="$GT" --set model.object=juice --out "$WORK/file" -q
  read -r FX FY FZ FT <<< "$(score "$WORK/file/evaluation/trajectory.txt")"
  echo "file RMS mm: $FX $FY $FZ, tracked $FT"
  python3 - "$LX $LY $LZ $LT" "$FX $FY $FZ $FT" <<'PY' || fail "live accuracy off the file-based run's"
import sys
l, f = [list(map(float, a.split())) for a in sys.argv[1:3]]
# within noise: 1.5 mm per axis or 50% of the file run's RMS, and as much tracked (2% slack)
ok = all(l[i] <= f[i] + max(1.5, 0.5 * f[i]) for i in range(3)) and l[3] >= f[3] - 0.02
sys.exit(0 if ok else 1)
PY
  [ "$(jq '.nodes.source.degraded' "$M")" = 0 ] || echo "note: frames degraded: $(grep -c missing "$WORK/live/run.stderr")"
else
  ERR=$WORK/live/run.stderr
  grep -q "camera cam1 (rt/tpsc/cam1/points) missing" "$ERR" || fail "cam1's outage not reported"
  grep -q "camera cam1 (rt/tpsc/cam1/points) rejoined" "$ERR" || fail "cam1's return not reported"
  jq -e '.nodes.source.cameras.cam1.outages >= 1 and .nodes.source.cameras.cam1.rejoined >= 1
         and .nodes.source.degraded >= 1' "$M" \
    > /dev/null || fail "metrics.json: cam1 outage/rejoin not counted"
  grep -q "frames published" "$WORK/cam1.log" || fail "restarted cam1 did not publish"
  python3 -c "import sys; sys.exit(0 if $LT >= 0.9 else 1)" || fail "tracked only $LT"
fi
echo "ok ($TPSC_LIVE_INNER)"
