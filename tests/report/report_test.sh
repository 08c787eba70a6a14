#!/usr/bin/env bash
# The tests of `tpsc report` (tests/report/CMakeLists.txt):
#   report_test.sh errors|run|chromium|without-three|partial TPSC SOURCE_DIR WORK
# `run` makes WORK/run (40 frames of pipelines/tpsc.yaml with --report); the others read it.
# Exit 77 = skipped (no node or no Chromium).
set -uo pipefail
mode=$1 tpsc=$2 src=$3 work=$4
fail() { echo "FAIL: $*"; exit 1; }
check_page() {
  command -v node >/dev/null || { echo "SKIP: node is not installed (apt install npm)"; exit 77; }
  node "$src/tests/report/check_page.mjs" "$@"
}
# One line on stderr, naming $2, and exit code 2.
expect_usage_error() {
  local what=$1 name=$2
  shift 2
  "$@" >"$work/out.txt" 2>"$work/err.txt"
  local rc=$?
  [ $rc -eq 2 ] || fail "$what: exit $rc, expected 2 ($(cat "$work/err.txt"))"
  [ "$(wc -l <"$work/err.txt")" -eq 1 ] || fail "$what: stderr is not one line: $(cat "$work/err.txt")"
  grep -qF -- "$name" "$work/err.txt" || fail "$what: the error does not name $name: $(cat "$work/err.txt")"
  echo "ok: $what -> $(cat "$work/err.txt")"
}

mkdir -p "$work"
case "$mode" in
errors)
  rm -rf "$work/errors" && mkdir -p "$work/errors/empty" "$work/errors/bad"
  expect_usage_error "missing directory" "$work/errors/nope" "$tpsc" report "$work/errors/nope"
  echo x >"$work/errors/file"
  expect_usage_error "a file, not a directory" "$work/errors/file" "$tpsc" report "$work/errors/file"
  expect_usage_error "a directory that is no run" "$work/errors/empty" "$tpsc" report "$work/errors/empty"
  echo '{"frames": ' >"$work/errors/bad/metrics.json"
  expect_usage_error "metrics.json that is not JSON" "$work/errors/bad/metrics.json" \
    "$tpsc" report "$work/errors/bad"
  expect_usage_error "run --report without --out" "--out" \
    "$tpsc" run "$src/pipelines/tpsc.yaml" --frames 1 --report
  [ ! -e "$work/errors/empty/report.html" ] || fail "a page was written for a directory that is no run"
  ;;
run)
  rm -rf "$work/run"
  before=$(ls -a "$src/pipelines" | wc -l)
  "$tpsc" run "$src/pipelines/tpsc.yaml" --frames 40 --out "$work/run" --report -q \
    --set scene.max_points=1200 \
    2>"$work/run-err.txt" || fail "tpsc run --report failed: $(cat "$work/run-err.txt")"
  page="$work/run/report.html"
  [ -s "$page" ] || fail "no $page"
  for f in scene/frames.json scene/scene.bin scene/model.bin evaluation/errors.csv; do
    [ -s "$work/run/$f" ] || fail "the run has no $f"
  done
  most=$(grep -o '"count":[0-9]*' "$work/run/scene/frames.json" | cut -d: -f2 | sort -n | tail -1)
  [ "$most" -gt 600 ] && [ "$most" -le 1200 ] || fail "$most points in a frame, expected 600..1200 (--set scene.max_points=1200)"
  [ "$(ls -a "$src/pipelines" | wc -l)" -eq "$before" ] || fail "a copy of the pipeline was left in pipelines/"
  grep -q "\"file\": \"$src/pipelines/tpsc.yaml\"" "$work/run/metrics.json" ||
    fail "metrics.json does not name the pipeline that was given: $(grep '"file"' "$work/run/metrics.json")"
  size=$(stat -c %s "$page")
  # 40 frames of at most 1200 points, 9 bytes each, compressed; three.js compressed (~230 KB).
  [ "$size" -lt 900000 ] || fail "the page is $size bytes, expected < 900 KB for 40 frames"
  grep -q 'id="three-src">[A-Za-z0-9+/]\{1000\}' "$page" || fail "three.js is not in the page"
  grep -q '"points_deflate_b64":"[A-Za-z0-9+/]' "$page" || fail "the scene points are not in the page"
  grep -q '<script src\|<link ' "$page" && fail "the page loads something from elsewhere"
  # tpsc report on the same directory writes the same page (but for its time stamp).
  "$tpsc" report "$work/run" --out "$work/again.html" >"$work/out.txt" || fail "tpsc report failed"
  grep -q "with the 3-D view" "$work/out.txt" || fail "tpsc report: $(cat "$work/out.txt")"
  cmp -s <(sed 's/"generated":"[^"]*"//' "$page") <(sed 's/"generated":"[^"]*"//' "$work/again.html") ||
    fail "tpsc report differs from run --report"
  echo "ok: $page, $size bytes"
  ;;
chromium)
  check_page "$work/run/report.html" --screenshot "$work/report.png" --expect-3d --expect-plots 9
  ;;
without-three)
  TPSC_THREE_JS=/nonexistent/three.module.min.js "$tpsc" report "$work/run" --out "$work/no3d.html" \
    >"$work/out.txt" 2>"$work/err.txt" || fail "tpsc report failed without three.js: $(cat "$work/err.txt")"
  [ "$(wc -l <"$work/err.txt")" -eq 1 ] || fail "expected one line on stderr: $(cat "$work/err.txt")"
  grep -q "no 3-D view: three.js not found at /nonexistent" "$work/err.txt" ||
    fail "the line does not say why: $(cat "$work/err.txt")"
  [ -s "$work/no3d.html" ] || fail "no page without three.js"
  echo "ok: $(cat "$work/err.txt")"
  check_page "$work/no3d.html" --expect-no-3d --expect-plots 9 --expect-note "three.js not found"
  ;;
partial)
  rm -rf "$work/partial" && mkdir -p "$work/partial"
  cp "$work/run/metrics.json" "$work/partial/"
  "$tpsc" report "$work/partial" >"$work/out.txt" 2>"$work/err.txt" ||
    fail "tpsc report failed on a run directory with metrics.json only: $(cat "$work/err.txt")"
  grep -q "evaluation/errors.csv is missing" "$work/err.txt" || fail "no note on the errors: $(cat "$work/err.txt")"
  grep -q "scene record .* is missing or incomplete" "$work/err.txt" || fail "no note on the scene: $(cat "$work/err.txt")"
  echo "ok: $(tr '\n' '|' <"$work/err.txt")"
  check_page "$work/partial/report.html" --expect-no-3d --expect-note "errors.csv is missing"
  ;;
*) fail "unknown mode $mode" ;;
esac
