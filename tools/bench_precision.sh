#!/bin/bash
# fp32 against bf16, ours against the official CTR-GCN under PyTorch (fp32 and its own bf16 autocast),
# interleaved per batch so that the four measurements of a batch share the machine's state:
#   bash tools/bench_precision.sh BINARY CTRGCN_CHECKOUT THREADS "16 32 64" [STEPS WARMUP] > out.jsonl
# Full-width CTR-GCN, T 64, M 2, K 60. One JSON object per line (our bench's --json and
# tools/bench_official_ctrgcn.py's), each with its batch, mode and precision.
set -euo pipefail
bin=$1 repo=$2 threads=$3 batches=$4 steps=${5:-3} warmup=${6:-3}
here=$(cd "$(dirname "$0")" && pwd)
for b in $batches; do
  for p in fp32 bf16; do
    "$bin" bench --backbone ctrgcn --batch "$b" --threads "$threads" --steps "$steps" --warmup "$warmup" --precision "$p" --json
    /usr/bin/python3 "$here/bench_official_ctrgcn.py" --repo "$repo" --batch "$b" --threads "$threads" --steps "$steps" \
      --warmup "$warmup" $([ "$p" = bf16 ] && echo --autocast)
  done
done
