#!/usr/bin/env python3
"""Tables for docs/results.md from committed pipeline summaries.

usage: tools/results_md.py RESULTS_DIR [RESULTS_DIR ...]

Reads every RESULTS_DIR/*/summary.json written by `noiseerasar run` (one directory per
config x seed, e.g. results/nw-ucla-cpu/nw-ucla-cpu-sym50-seed1/), groups the runs by noise
ratio and prints, per ratio, one Markdown table: each row (method, modality, model selection)
with the test top-1 as mean +- sample std over the seeds (and the seeds' values), plus the
global selection's precision/recall and each run's wall time when the run recorded it.
Only the Python standard library is used.
"""
import glob
import json
import os
import statistics
import sys


def fmt(vals):
    vals = [100 * v for v in vals]
    if len(vals) == 1:
        return f"{vals[0]:.2f}"
    return f"{statistics.mean(vals):.2f} ± {statistics.stdev(vals):.2f}"


def main(dirs):
    runs = []
    for d in dirs:
        for p in sorted(glob.glob(os.path.join(d, "*", "summary.json"))):
            with open(p) as f:
                runs.append((os.path.dirname(p), json.load(f)))
    if not runs:
        sys.exit("no summary.json under " + ", ".join(dirs))
    by_ratio = {}
    for path, s in runs:
        key = (s["dataset"], s["noise"]["type"], s["noise"]["ratio"])
        by_ratio.setdefault(key, []).append((path, s))
    out = []
    for (dataset, ntype, ratio), group in sorted(by_ratio.items(), key=lambda kv: kv[0][2]):
        out.append(f"### {dataset}, {ntype} {100 * ratio:.0f}% noise ({len(group)} seed{'s' if len(group) > 1 else ''})\n")
        rows, order = {}, []
        for _, s in group:
            for r in s["rows"]:
                k = (r["method"], r["modality"], r["selected"])
                if k not in rows:
                    rows[k] = []
                    order.append(k)
                rows[k].append(r["top1"])
        out.append("| method | modality | model selection | test top-1 (%) | per seed |")
        out.append("|---|---|---|---:|---|")
        for k in order:
            v = rows[k]
            out.append(f"| {k[0]} | {k[1]} | {k[2]} | {fmt(v)} | {', '.join(f'{100 * x:.2f}' for x in v)} |")
        sel = [s["selection"] for _, s in group if "selection" in s]
        if sel:
            out.append("")
            out.append("Global selection (union): precision " + fmt([x["precision"] for x in sel]).replace("%", "")
                       + " %, recall " + fmt([x["recall"] for x in sel]) + " %, kept "
                       + fmt([x["fraction"] for x in sel]) + " % of the training split.")
        walls = [(os.path.basename(p), s["wall_s"]) for p, s in group if "wall_s" in s]
        if walls:
            out.append("")
            out.append("Wall time: " + "; ".join(
                f"{n}: " + ", ".join(f"{k} {v / 60:.1f} min" for k, v in w.items()) for n, w in walls) + ".")
        out.append("")
        out.append("Runs: " + ", ".join(f"`{os.path.relpath(p)}`" for p, _ in group) + ".\n")
    print("\n".join(out))


if __name__ == "__main__":
    main(sys.argv[1:] or ["results/nw-ucla-cpu"])
