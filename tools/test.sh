#!/usr/bin/env bash
# Installs missing dependencies, builds, and runs the Catch2 suite under ctest: every tier (unit,
# smoke, e2e, fuzz-replay: ctest labels, tests/CMakeLists.txt; `ctest -L TIER` picks one). With
# --fast, after the build, the unit tier alone: each test executable once over its [unit] cases
# (one process per folder rather than one per case: loading LibTorch costs ~1-2 s a process),
# two at a time. Other arguments go to ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
fast=0
args=()
for a in "$@"; do
  if [ "$a" = "--fast" ]; then fast=1; else args+=("$a"); fi
done
bash tools/build.sh
BUILD_DIR=${BUILD_DIR:-build}
if [ "$fast" = 1 ]; then
  start=$(date +%s)
  mapfile -t bins < <(ls "$BUILD_DIR"/tests/test_* 2>/dev/null | grep -v '\.cmake$' || true)
  [ "${#bins[@]}" -gt 0 ] || { echo "test.sh --fast: no test executables in $BUILD_DIR/tests" >&2; exit 2; }
  logdir=$(mktemp -d "${TMPDIR:-/tmp}/ne-fast.XXXXXX")
  printf '%s\n' "${bins[@]}" | NE_THREADS=1 xargs -P "${CTEST_JOBS:-2}" -I{} sh -c \
    'b="$1"; d="$2"; "$b" "[unit]" --reporter compact > "$d/$(basename "$b").log" 2>&1; echo $? > "$d/$(basename "$b").rc"' _ {} "$logdir"
  pass=0; fail=0; bad=()
  for b in "${bins[@]}"; do
    n=$(basename "$b")
    rc=$(cat "$logdir/$n.rc")
    # compact reporter's last line: "Passed all N test cases with M assertions." or "Failed ..."
    cases=$(grep -oE '[0-9]+ test cases?' "$logdir/$n.log" | tail -1 | grep -oE '^[0-9]+' || echo 0)
    failed=$(grep -oE 'Failed [0-9]+ test cases?' "$logdir/$n.log" | grep -oE '[0-9]+' || echo 0)
    if [ "$rc" = 0 ]; then pass=$((pass + cases)); else fail=$((fail + ${failed:-1})); pass=$((pass + cases - ${failed:-1})); bad+=("$n"); fi
  done
  for n in "${bad[@]}"; do echo "--- $n"; tail -40 "$logdir/$n.log"; done
  rm -rf "$logdir"
  echo "unit tier in $(( $(date +%s) - start )) s:"
  echo "${pass} passed, ${fail} failed"
  [ "$fail" = 0 ]
  exit
fi
cd "$BUILD_DIR"
ctest --output-on-failure -j "${CTEST_JOBS:-2}" "${args[@]}"
