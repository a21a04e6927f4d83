#!/usr/bin/env bash
# Importer benchmark (not a test): `prepare ntu` speed per file and peak RSS on the 21 real NTU
# files replicated under synthetic names, and (optionally) the numpy reference parser's speed.
#   tools/bench_importers.sh BUILD_DIR COPIES   e.g. tools/bench_importers.sh build 100
# Prints: files, wall seconds, seconds per file, peak RSS (KiB).
set -euo pipefail
BIN=${1:-build}/noiseerasar
COPIES=${2:-20}
SRC=${NE_SHARED_DATA:-$(dirname "$0")/../../shared/data}/ntu-rgbd-60-raw-samples/nturgb+d_skeletons
WORK=$(mktemp -d /tmp/ne-bench-XXXXXX)
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$WORK/raw" "$WORK/stats"
: > "$WORK/stats/skes_available_name.txt"
for s in label performer camera setup replication; do : > "$WORK/stats/$s.txt"; done
n=0
for ((k = 0; k < COPIES; k++)); do
  for f in "$SRC"/*.skeleton; do
    b=$(basename "$f" .skeleton)
    # New setup number per copy (S001..S017 cycle) and replication 1/2, keep C, P, A: unique names.
    setup=$(( (k % 17) + 1 )); rep=$(( (k / 17) % 2 + 1 )); blk=$(( k / 34 ))
    cam=${b:5:3}; perf=${b:9:3}; act=${b:17:3}
    perf=$(printf '%03d' $(( (10#$perf + blk * 40 - 1) % 40 + 1 )))
    name=$(printf 'S%03dC%sP%sR%03dA%s' $setup $cam $perf $rep $act)
    [ -e "$WORK/raw/$name.skeleton" ] && continue
    ln -s "$f" "$WORK/raw/$name.skeleton"
    echo "$name" >> "$WORK/stats/skes_available_name.txt"
    echo $((10#$act)) >> "$WORK/stats/label.txt"; echo $((10#$perf)) >> "$WORK/stats/performer.txt"
    echo $((10#$cam)) >> "$WORK/stats/camera.txt"; echo $setup >> "$WORK/stats/setup.txt"
    echo $rep >> "$WORK/stats/replication.txt"
    n=$((n + 1))
  done
done
/usr/bin/time -f "%e %M" -o "$WORK/time" "$BIN" prepare ntu --raw "$WORK/raw" --stats "$WORK/stats" \
  --out "$WORK/out" --benchmarks xsub -q > /dev/null
read -r wall rss < "$WORK/time"
echo "files $n wall_s $wall s_per_file $(python3 -c "print(round($wall / $n, 5))") peak_rss_kib $rss"
