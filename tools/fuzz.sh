#!/usr/bin/env bash
# libFuzzer on the file parsers (tests/fuzz/fuzz_<name>.cpp), under ASan+UBSan, in a torch-free
# clang build (-DNE_FUZZ=ON) in build-fuzz/.
#   tools/fuzz.sh TARGET SECONDS [libFuzzer flags...]   run one target for SECONDS
#   tools/fuzz.sh all SECONDS                           every target in turn, SECONDS each
#   tools/fuzz.sh build                                 only install, configure and build
# TARGET is npy, ntu_skeleton, npz, nw_ucla, meta, labels, grid_config, generic_manifest, generic_csv,
# torch_zip, train_config, stream_frame, kinetics_clip, openpose_frame or pyskl. Seeds come from
# tests/fuzz/corpus/TARGET (never written to); new inputs go to a temporary working corpus.
# A crash, leak, UB report, timeout (FUZZ_TIMEOUT s per input, default 10) or an RSS above
# 2048 MB stops the run: the input is saved under build-fuzz/artifacts/ and the exit status is
# non-zero. Keep such an input as a regression test (tests/fuzz/corpus/TARGET/regress-*, and a
# Catch2 case in tests/common or tests/import). Env: FUZZ_BUILD_DIR (build-fuzz), JOBS (nproc),
# FUZZ_NO_BUILD=1 (run the binaries as built).
set -euo pipefail
cd "$(dirname "$0")/.."
TARGETS=(npy ntu_skeleton npz nw_ucla meta labels grid_config generic_manifest generic_csv torch_zip train_config stream_frame kinetics_clip openpose_frame pyskl)
BUILD_DIR=${FUZZ_BUILD_DIR:-build-fuzz}
JOBS=${JOBS:-$(nproc)}

usage() { sed -n '2,14p' "$0" >&2; exit 2; }
[ $# -ge 1 ] || usage

install_deps() {  # like tools/install-deps.sh: only what is missing, apt-get update only then
  local pkgs=(clang libclang-rt-14-dev cmake ninja-build nlohmann-json3-dev libfmt-dev catch2 libzip-dev) missing=()
  for p in "${pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  echo "fuzz: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

build() {  # build [targets...]
  [ -z "${FUZZ_NO_BUILD:-}" ] || return 0
  install_deps
  if [ ! -f "$BUILD_DIR/build.ninja" ]; then
    CC=clang CXX=clang++ cmake -S . -B "$BUILD_DIR" -G Ninja -DNE_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
  fi
  cmake --build "$BUILD_DIR" -j "$JOBS" ${1:+--target "$@"}
}

# Real samples seed the parsers' corpora at run time from ../shared/data (never copied into the repo);
# absent folder: the committed corpus alone.
SHARED=${NE_SHARED_DATA:-../shared/data}
shared_seeds() {  # shared_seeds TARGET: a folder of real inputs for TARGET, or nothing
  case $1 in
    nw_ucla) [ -d "$SHARED/nw-ucla/all_sqe" ] && echo "$SHARED/nw-ucla/all_sqe" ;;
    ntu_skeleton) [ -d "$SHARED/ntu-rgbd-60-raw-samples/nturgb+d_skeletons" ] && echo "$SHARED/ntu-rgbd-60-raw-samples/nturgb+d_skeletons" ;;
  esac
  return 0
}

run_one() {  # run_one TARGET SECONDS [flags...]
  local t=$1 secs=$2
  # the targets that take a path write each input to a scratch file under $TMPDIR: keep it in RAM
  [ -n "${TMPDIR:-}" ] || { [ -w /dev/shm ] && export TMPDIR=/dev/shm; }
  shift 2
  local work scratch log
  work=$(mktemp -d "${TMPDIR:-/tmp}/ne-fuzz-$t.XXXXXX")
  scratch=$(mktemp -d "${TMPDIR:-/tmp}/ne-fuzz-$t-scratch.XXXXXX")  # the target's files; gone after a crash too
  mkdir -p "$BUILD_DIR/artifacts" "$BUILD_DIR/logs"
  log="$BUILD_DIR/logs/$t.log"
  echo "fuzz: $t for ${secs}s (log $log)"
  local rc=0
  ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0} \
  UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} TMPDIR="$scratch" \
    "$BUILD_DIR/fuzz_$t" -max_total_time="$secs" -rss_limit_mb=2048 -timeout="${FUZZ_TIMEOUT:-10}" \
    -print_final_stats=1 -artifact_prefix="$BUILD_DIR/artifacts/$t-" "$@" "$work" "tests/fuzz/corpus/$t" $(shared_seeds "$t") \
    >"$log" 2>&1 || rc=$?
  local execs cov
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -Eo 'cov: [0-9]+ ft: [0-9]+' "$log" | tail -1 || true)
  echo "fuzz: $t: ${execs:-?} runs, ${cov:-no coverage line}, $(find "$work" -type f | wc -l) new corpus inputs, exit $rc"
  rm -rf "$work" "$scratch"
  if [ $rc -ne 0 ]; then
    grep -E 'ERROR|SUMMARY|runtime error|artifact|Test unit written' "$log" | head -20 >&2 || true
    return $rc
  fi
}

case $1 in
  build) build ;;
  all)
    [ $# -ge 2 ] || usage
    build
    failed=()
    for t in "${TARGETS[@]}"; do run_one "$t" "$2" || failed+=("$t"); done
    [ ${#failed[@]} -eq 0 ] || { echo "fuzz: findings in ${failed[*]}" >&2; exit 1; }
    ;;
  *)
    [ $# -ge 2 ] || usage
    [[ " ${TARGETS[*]} " == *" $1 "* ]] || { echo "fuzz: unknown target '$1' (${TARGETS[*]})" >&2; exit 2; }
    build "fuzz_$1"
    t=$1 secs=$2
    shift 2
    run_one "$t" "$secs" "$@"
    ;;
esac
