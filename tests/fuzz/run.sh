#!/usr/bin/env bash
# Builds the libFuzzer targets (clang-14, -DTPSC_FUZZ=ON) and runs each for SECONDS (default 60),
# one after the other; prints per target the executions, execs/s and libFuzzer's final coverage
# (cov: edges, ft: features, corpus size), then a summary table. docs/reliability.md, "Fuzzing".
#   tests/fuzz/run.sh [SECONDS]
# FUZZ_RUNS=N instead runs each target for N executions from libFuzzer seed 1 over a fresh corpus
# (FUZZ_RUNS=gate: per target about 10 s worth): the same inputs on every machine, so a gate (CI)
# fails only on a change of the code, never on a lucky mutation (exploring is what timed runs do).
# FUZZ_WORKERS=N runs each timed target as N libFuzzer processes at once (summed in the table).
# Environment: FUZZ_BUILD_DIR (default build-fuzz), FUZZ_TARGETS (default: all: pipeline model
# cloud groundtruth mesh, and pointcloud2 and pointcloud2_cdr where the build has Cyclone DDS), JOBS
# (default 2), FUZZ_NO_BUILD=1 (use the build as is). The corpus grows in
# $FUZZ_BUILD_DIR/fuzz-corpus/<target> across runs; crashes land in fuzz-artifacts/<target>/
# (to be copied into tests/fuzz/regressions/<target>/ with the fix). Exit 1 if any target failed.
set -euo pipefail
secs=${1:-60}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cd "$root"
build=$(realpath -m "${FUZZ_BUILD_DIR:-build-fuzz}")  # absolute: the targets change directory
targets=(${FUZZ_TARGETS:-})
jobs=${JOBS:-2}

if [ "${FUZZ_NO_BUILD:-0}" != 1 ]; then
  command -v clang++-14 >/dev/null || {
    echo "run.sh: clang++-14 missing: apt-get install -y clang-14 libfuzzer-14-dev" >&2
    exit 2
  }
  launcher=()
  command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  if [ ! -f "$build/CMakeCache.txt" ]; then
    cmake -S . -B "$build" -G Ninja -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
      -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
      -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DTPSC_FUZZ=ON -DTPSC_WITH_CUDA=OFF \
      "${launcher[@]}" >/dev/null
  fi
  if [ ${#targets[@]} -eq 0 ]; then
    cmake --build "$build" -j "$jobs" --target tpsc_fuzz_all
  else
    cmake --build "$build" -j "$jobs" --target $(printf 'tpsc_fuzz_%s ' "${targets[@]}")
  fi
fi
if [ ${#targets[@]} -eq 0 ]; then
  targets=(pipeline model cloud groundtruth mesh)
  # The live source's PointCloud2 target, where the build has Cyclone DDS.
  [ -x "$build/tests/fuzz/tpsc_fuzz_pointcloud2" ] && targets+=(pointcloud2)
  [ -x "$build/tests/fuzz/tpsc_fuzz_pointcloud2_cdr" ] && targets+=(pointcloud2_cdr)
fi

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:suppressions=$root/scripts/sanitizers/asan.supp}
export LSAN_OPTIONS=${LSAN_OPTIONS:-use_tls=0:suppressions=$root/scripts/sanitizers/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

# The seed corpus of a target, written into $1 (a fresh directory).
seed() {
  local t=$1 dir=$2
  mkdir -p "$dir"
  cp -f "$here"/regressions/"$t"/* "$dir"/ 2>/dev/null || true
  case $t in
    pipeline)
      # Each shipped (and each known-bad) pipeline, alone and with one --set override after a NUL.
      local f n
      for f in pipelines/*.yaml examples/third_party_plugin/*.yaml tests/framework/bad/*.yaml; do
        n=$(basename "$(dirname "$f")")_$(basename "$f" .yaml)
        cp "$f" "$dir/$n.yaml"
        { cat "$f"; printf '\0source.object=box'; } >"$dir/$n.set1"
        { cat "$f"; printf '\0prefetch=1\0filter.likelihood.alpha_c=0.5'; } >"$dir/$n.set2"
      done ;;
    model) cp models/*.yaml "$dir"/ ;;
    *) cp "$here"/seeds/"$t"/* "$dir"/ ;;
  esac
}

declare -A gate_runs=([pipeline]=20000 [model]=1000 [cloud]=40000 [groundtruth]=60000 [pointcloud2]=60000 [pointcloud2_cdr]=60000 [mesh]=40000)
declare -A max_len=([pipeline]=8192 [model]=4096 [cloud]=16384 [groundtruth]=4096 [pointcloud2]=4096 [pointcloud2_cdr]=4096 [mesh]=8192)
rows=()
status=0
total=0
for t in "${targets[@]}"; do
  corpus=$build/fuzz-corpus/$t
  seeds=$build/fuzz-seeds/$t
  art=$build/fuzz-artifacts/$t
  rm -rf "$seeds"
  seed "$t" "$seeds"
  budget=(-max_total_time="$secs")
  what="${secs}s"
  if [ -n "${FUZZ_RUNS:-}" ]; then
    runs=$FUZZ_RUNS
    [ "$runs" = gate ] && runs=${gate_runs[$t]}
    rm -rf "$corpus"
    budget=(-runs="$runs" -seed=1 -reload=0)
    what="$runs runs from seed 1"
  fi
  # FUZZ_WORKERS=N: N independent libFuzzer processes sharing the corpus directory (timed runs
  # only; -fork restarts a process per job and ran 10x slower), each logging to its own file.
  jobs_dir=$build/fuzz-$t.jobs
  rm -rf "$jobs_dir"
  mkdir -p "$jobs_dir"
  if [ "${FUZZ_WORKERS:-1}" -gt 1 ] && [ -z "${FUZZ_RUNS:-}" ]; then
    budget+=(-jobs="$FUZZ_WORKERS" -workers="$FUZZ_WORKERS")
    what="$what, $FUZZ_WORKERS processes"
  fi
  # Reproducible runs also need one thread and fixed addresses (the comparison tables that guide
  # the mutations hold pointer values).
  fixed=()
  if [ -n "${FUZZ_RUNS:-}" ]; then
    export OMP_NUM_THREADS=1
    setarch "$(uname -m)" -R true 2>/dev/null && fixed=(setarch "$(uname -m)" -R)
  fi
  mkdir -p "$corpus" "$art"
  log=$build/fuzz-$t.log
  dict=()
  [ -f "$here/$t.dict" ] && dict=(-dict="$here/$t.dict")
  echo "== fuzz $t: $what (log $log)"
  rc=0
  (cd "$jobs_dir" && "${fixed[@]}" "$build/tests/fuzz/tpsc_fuzz_$t" "$corpus" "$seeds" \
    "${dict[@]}" "${budget[@]}" -max_len="${max_len[$t]}" -timeout=10 -rss_limit_mb=2048 \
    -malloc_limit_mb=1024 -print_final_stats=1 -artifact_prefix="$art/") >"$log" 2>&1 || rc=$?
  logs=("$log")
  if compgen -G "$jobs_dir/fuzz-*.log" >/dev/null; then
    logs=("$jobs_dir"/fuzz-*.log)
    if [ "$rc" = 0 ] && grep -qE 'ERROR: |runtime error|deadly signal|Test unit written' "${logs[@]}"; then
      rc=1
    fi
  fi
  sum() { sed -n "s/^$1: *//p" "${logs[@]}" | awk '{s += $1} END {if (NR) print s}'; }
  execs=$(sum stat::number_of_executed_units)
  eps=$(sum stat::average_exec_per_sec)
  last=$(grep -hE '^#[0-9]+' "${logs[@]}" | tail -1)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
  corp=$(sed -n 's/.* corp: \([0-9]*\/[0-9]*[a-zA-Z]*\).*/\1/p' <<<"$last")
  result=ok
  if [ "$rc" != 0 ]; then
    result="FAILED (rc $rc): $(grep -h -m1 -E 'ERROR: |runtime error|==ERROR|deadly signal|Test unit written' "${logs[@]}" | head -1 || true)"
    status=1
  fi
  echo "   $last"
  echo "   execs ${execs:-?}, ${eps:-?} exec/s, cov ${cov:-?}, ft ${ft:-?}: $result"
  total=$((total + ${execs:-0}))
  rows+=("$(printf '| %-11s | %10s | %7s | %6s | %6s | %-12s | %s |' "$t" "${execs:-?}" "${eps:-?}" \
    "${cov:-?}" "${ft:-?}" "${corp:-?}" "$result")")
done
echo
echo "| target      |      execs | exec/s  |   cov  |   ft   | corpus       | result |"
echo "|-------------|-----------:|--------:|-------:|-------:|--------------|--------|"
printf '%s\n' "${rows[@]}"
if [ -n "${FUZZ_RUNS:-}" ]; then
  echo "total executions: $total (FUZZ_RUNS=$FUZZ_RUNS)"
else
  echo "total executions: $total (${secs}s per target${FUZZ_WORKERS:+, $FUZZ_WORKERS processes})"
fi
exit $status
