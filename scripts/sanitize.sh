#!/usr/bin/env bash
# The sanitizer stage of `scripts/tpsc-setup.sh test` (docs/reliability.md): builds the whole test
# suite with ASan + UBSan (+ LeakSanitizer) and libFuzzer coverage, clang-14, -O1, no CUDA, in
# SAN_BUILD_DIR (default build-san); runs it with the checked-in suppressions; then runs each fuzz
# target FUZZ_SECONDS (default 10; 0: none) from its seeds; under CI=true instead a fixed number of
# runs from a fixed seed (FUZZ_RUNS=gate, tests/fuzz/run.sh), so the gate is reproducible. Exit 1
# on any finding.
#   bash scripts/sanitize.sh [extra ctest args]
# Environment: SAN_BUILD_DIR, JOBS (default: nproc), FUZZ_SECONDS, SAN_EXCLUDE (ctest -E regex of
# the tests left out of this build; default below).
set -euo pipefail
cd "$(dirname "$0")/.."
SAN_BUILD_DIR=${SAN_BUILD_DIR:-build-san}
JOBS=${JOBS:-$(nproc)}
FUZZ_SECONDS=${FUZZ_SECONDS:-10}
supp=$PWD/scripts/sanitizers

launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B "$SAN_BUILD_DIR" -G Ninja -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DTPSC_FUZZ=ON -DTPSC_WITH_CUDA=OFF \
  "${launcher[@]}"
cmake --build "$SAN_BUILD_DIR" -j "$JOBS"

export ASAN_OPTIONS=detect_leaks=1:check_initialization_order=1:strict_init_order=1:suppressions=$supp/asan.supp
# use_tls=0: see scripts/sanitizers/lsan.supp.
export LSAN_OPTIONS=use_tls=0:suppressions=$supp/lsan.supp:print_suppressions=0
# Symbolized reports (llvm-14 has the symbolizer).
[ -x /usr/lib/llvm-14/bin/llvm-symbolizer ] &&
  export ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-14/bin/llvm-symbolizer
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=$supp/ubsan.supp
# Tests that go through PCL code which creates PCL point clouds with Eigen's class operator new
# (malloc: Debian's PCL is built without C++17 aligned new) and releases them through the C++17
# global operator delete: pcl::io::loadPolygonFileOBJ (vtk2mesh) and pcl::tracking (PCL's
# tracker). PCL's mismatch, the same glibc allocator underneath, outside our code; ASan cannot
# suppress it by stack, so only these tests run with alloc_dealloc_mismatch=0.
# The detectors' plugins hold PCL sample-consensus models the same way (DetectionPlugin,
# FeaturesPlugin: the primitives core's SAC models released in ~PrimitiveDetector; CascadeDetector:
# the features detector behind the primitive matcher).
PCL_MISMATCH_TESTS=${PCL_MISMATCH_TESTS:-'ObjMesh|PclBaseline|DetectionPlugin|FeaturesPlugin|CascadeDetector|LikelihoodConformance'}
# Left out of this build, for time only (each over 60 s under the sanitizers; the same code runs
# in the other tests at fewer frames): the full 150-frame tracking runs on the synthetic scene,
# and the corpus slice evaluation (both trackers over every CI entry: over 300 s). Also the live
# loopback runs: three cameras publish in real time at 15 Hz and the tracker, 3-5x slower under
# the sanitizers, tracks only the frames it keeps up with (38 of 90); their DDS code runs in the
# live.Dds tests. And the multi-object runs of 150 frames (each MultiObjectRun process runs
# multi_object.yaml and three single-object runs: over 7 min under the sanitizers); the same
# pipeline runs at 20 frames in multi.MultiObject.TheSameSeed... and in the parallel and faults
# tests.
SAN_EXCLUDE=${SAN_EXCLUDE:-'multi\.MultiObjectRun|multi\.MultiObject\.MutualOcclusion|live\.loopback|CorpusEval\.CiSlice|PscEndToEnd\.(FullTpsc|ThreeDPsc)|EndToEnd\.(Color3d|Only3d)Tracks|EndToEnd\.SameSeedGivesAnIdenticalTrajectoryFile|PrefetchPipeline\.Only3dGivesTheSame|Stamps\.SyntheticSourceAtTenHz'}
[ -n "$SAN_EXCLUDE" ] || SAN_EXCLUDE='^$'  # an empty alternative would match every test
status=0
ctest --test-dir "$SAN_BUILD_DIR" --output-on-failure -j "$JOBS" -E "$PCL_MISMATCH_TESTS|$SAN_EXCLUDE" \
  "$@" || status=1
ASAN_OPTIONS=$ASAN_OPTIONS:alloc_dealloc_mismatch=0 \
  ctest --test-dir "$SAN_BUILD_DIR" --output-on-failure -j "$JOBS" -R "$PCL_MISMATCH_TESTS" \
  -E "$SAN_EXCLUDE" "$@" || status=1

if [ "$FUZZ_SECONDS" -gt 0 ]; then
  [ "${CI:-}" = true ] && export FUZZ_RUNS=${FUZZ_RUNS:-gate}
  FUZZ_BUILD_DIR=$SAN_BUILD_DIR FUZZ_NO_BUILD=1 bash tests/fuzz/run.sh "$FUZZ_SECONDS" || status=1
fi
exit $status
