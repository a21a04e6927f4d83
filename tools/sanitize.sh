#!/usr/bin/env bash
# The torch-free tests under ASan+UBSan (clang, build-fuzz/, -DNE_FUZZ=ON; no LibTorch): the
# Catch2 tests that need no torch (ne_san_tests: tests/common, tests/import/test_hostile_inputs)
# and one pass of every fuzz target over its committed corpus (tests/fuzz/corpus/<name>, the
# regress-* inputs included). A few minutes on 2 cores. Env: FUZZ_BUILD_DIR, JOBS (see fuzz.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${FUZZ_BUILD_DIR:-build-fuzz}
bash tools/fuzz.sh build
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=()
echo "sanitize: ne_san_tests"
"$BUILD_DIR/ne_san_tests" --warn NoTests || failed+=(ne_san_tests)
for t in npy ntu_skeleton npz nw_ucla meta labels grid_config generic_manifest generic_csv torch_zip train_config stream_frame kinetics_clip openpose_frame pyskl; do
  files=(tests/fuzz/corpus/$t/*)
  # plus a few real samples from ../shared/data when it is there (read in place, never committed)
  case $t in
    nw_ucla) shared="${NE_SHARED_DATA:-../shared/data}/nw-ucla/all_sqe" ;;
    ntu_skeleton) shared="${NE_SHARED_DATA:-../shared/data}/ntu-rgbd-60-raw-samples/nturgb+d_skeletons" ;;
    *) shared="" ;;
  esac
  if [ -n "$shared" ] && [ -d "$shared" ]; then
    mapfile -t real < <(ls "$shared" | head -3)
    files+=("${real[@]/#/$shared/}")
  fi
  echo "sanitize: fuzz_$t over ${#files[@]} corpus inputs"
  scratch=$(mktemp -d "${TMPDIR:-/tmp}/ne-sanitize-$t.XXXXXX")
  TMPDIR="$scratch" "$BUILD_DIR/fuzz_$t" -rss_limit_mb=2048 -timeout=30 "${files[@]}" >"$BUILD_DIR/sanitize-$t.log" 2>&1 ||
    { tail -30 "$BUILD_DIR/sanitize-$t.log" >&2; failed+=("fuzz_$t"); }
  rm -rf "$scratch"
done
[ ${#failed[@]} -eq 0 ] || { echo "sanitize: FAILED: ${failed[*]}" >&2; exit 1; }
echo "sanitize: all passed"
