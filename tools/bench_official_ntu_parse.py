#!/usr/bin/env python3
"""Times the official CTR-GCN NTU parser (get_raw_bodies_data in data/ntu/get_raw_skes_data.py)
per file on real .skeleton files, for docs/perf.md. The official script is not part of this
repository: pass the path of a CTR-GCN checkout's data/ntu/get_raw_skes_data.py.

    /usr/bin/python3 tools/bench_official_ntu_parse.py --official CTR-GCN/data/ntu/get_raw_skes_data.py \
        --raw ../shared/data/ntu-rgbd-60-raw-samples/nturgb+d_skeletons --reps 5

Needs numpy. numpy >= 1.24 removed `np.int`, which the official script uses for frame-drop
records; it is aliased to int here so the script runs unchanged. Its per-file progress print goes
to /dev/null (a terminal would add time).
"""
import argparse
import contextlib
import glob
import importlib.util
import logging
import os
import sys
import time

import numpy as np

if not hasattr(np, "int"):
    np.int = int  # removed in numpy 1.24; the official script uses it

ap = argparse.ArgumentParser()
ap.add_argument("--official", required=True, help="path to CTR-GCN data/ntu/get_raw_skes_data.py")
ap.add_argument("--raw", required=True, help="folder of .skeleton files")
ap.add_argument("--reps", type=int, default=5)
a = ap.parse_args()

spec = importlib.util.spec_from_file_location("official_raw", a.official)
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
names = sorted(os.path.basename(f)[:-9] for f in glob.glob(os.path.join(a.raw, "*.skeleton")))
if not names:
    sys.exit(f"no .skeleton files in {a.raw}")
logger = logging.getLogger("frames_drop")
logger.addHandler(logging.NullHandler())
drops = {}
with open(os.devnull, "w") as null, contextlib.redirect_stdout(null):
    mod.get_raw_bodies_data(a.raw, names[0], drops, logger)  # warm-up (imports, page cache)
    t0 = time.perf_counter()
    for _ in range(a.reps):
        for n in names:
            mod.get_raw_bodies_data(a.raw, n, drops, logger)
    dt = time.perf_counter() - t0
print(f"official get_raw_bodies_data: {len(names)} files x {a.reps} reps, "
      f"{1000 * dt / (len(names) * a.reps):.2f} ms/file (numpy {np.__version__})")
