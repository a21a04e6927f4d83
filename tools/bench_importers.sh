#!/usr/bin/env bash
# Importer benchmark (not a test): `prepare ntu` wall time per file and peak RSS at NTU-60 scale.
# Takes the first N names of the real NTU-60 statistics (all 56,578 by default) with their real
# labels, performers, cameras, setups and replications, and links each name to one of the 21 real
# .skeleton files in ../shared/data (round robin), so the importer does the full-size job: the
# official split sizes (X-Sub 40,091 / 16,487) and a 7.2 GB X-Sub training array.
#   tools/bench_importers.sh [BUILD_DIR] [N|all] [BENCHMARKS]   e.g. tools/bench_importers.sh build all xsub
# Needs ~10 GB free under ${TMPDIR:-/tmp} for X-Sub at full size. Prints names, wall seconds,
# milliseconds per file and peak RSS (MiB). The per-file parse time of our parser and of the
# official Python parser: `build/tests/test_import "[.bench]"` and tools/bench_official_ntu_parse.py.
set -euo pipefail
BIN=${1:-build}/noiseerasar
N=${2:-all}
BENCH=${3:-xsub}
DATA=${NE_SHARED_DATA:-$(cd "$(dirname "$0")/../.." && pwd)/shared/data}/ntu-rgbd-60-raw-samples
SRC=$DATA/nturgb+d_skeletons
STATS=$DATA/statistics
[ -d "$SRC" ] && [ -f "$STATS/skes_available_name.txt" ] || { echo "no NTU samples/statistics under $DATA" >&2; exit 1; }
WORK=$(mktemp -d "${TMPDIR:-/tmp}/ne-bench-XXXXXX")
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$WORK/raw" "$WORK/stats"
if [ "$N" = all ]; then N=$(grep -c . "$STATS/skes_available_name.txt"); fi
for s in skes_available_name label performer camera setup replication; do
  head -n "$N" "$STATS/$s.txt" | tr -d '\r' > "$WORK/stats/$s.txt"
done
mapfile -t files < <(ls "$SRC"/*.skeleton)
i=0
while read -r name || [ -n "$name" ]; do
  ln -s "${files[$((i % ${#files[@]}))]}" "$WORK/raw/$name.skeleton"
  i=$((i + 1))
done < "$WORK/stats/skes_available_name.txt"
/usr/bin/time -f "%e %M" -o "$WORK/time" "$BIN" prepare ntu --raw "$WORK/raw" --stats "$WORK/stats" \
  --out "$WORK/out" --benchmarks "$BENCH" -q > /dev/null
read -r wall rss < "$WORK/time"
du -sh "$WORK/out" | cut -f1 | sed 's/^/output /'
awk -v n="$i" -v w="$wall" -v r="$rss" -v b="$BENCH" \
  'BEGIN { printf "names %d benchmarks %s wall_s %.1f ms_per_file %.3f peak_rss_mib %.0f\n", n, b, w, 1000 * w / n, r / 1024 }'
