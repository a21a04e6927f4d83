#!/usr/bin/env python3
"""Markdown tables of noise-rate estimates. For each `train --forget-rate auto` run directory: the
true rate of its label file (known because the noise was injected; the estimator never saw it),
the confident-learning estimate with its interval, the loss-mixture estimate, and the test top-1
(last epoch) when the run trained past the estimate. Standard library only.

With --paired: one row per (dataset, label file) that has both a trained `auto` run and a run told
the true rate (forget_rate "true"), with both runs' test top-1 (best-val and last epoch).

usage: noise_rate_table.py [--paired] RUN_DIR [RUN_DIR ...]"""
import json
import os
import sys


def load(run):
    res = json.load(open(os.path.join(run, "result.json")))
    cfg = json.load(open(os.path.join(run, "config.json")))
    lab = json.load(open(os.path.join(cfg["dataset"], "labels", cfg["labels"] + ".json")))
    return res, cfg, lab.get("realised_rate", lab.get("ratio"))


def top1(res, which):
    # coteach: the expert at the best-val epoch / the last epoch
    r = res.get("best_val" if which == "best" else "last")
    return 100 * r["top1"] if r else float("nan")


def plain(runs):
    rows = ["| run | labels | true rate | estimate (95% interval) | loss mixture | error | test top-1 last |",
            "|---|---|---:|---:|---:|---:|---:|"]
    for run in runs:
        res, cfg, true = load(run)
        e = res.get("noise_rate_estimate")
        if e is None:  # a run told the forget rate (e.g. the true ratio), for comparison
            rows.append("| %s | %s | %.3f | - (tau given) | - | - | %.2f |" % (
                os.path.basename(run.rstrip("/")), cfg["labels"], true, top1(res, "last")))
            continue
        mix = e.get("loss_mixture", {}).get("value")
        trained = cfg["epochs"] > e["epoch"] + 1
        t1 = "%.2f" % top1(res, "last") if trained else "(estimate only)"
        rows.append("| %s | %s | %.3f | %.3f (%.3f-%.3f) | %s | %+.3f | %s |" % (
            os.path.basename(run.rstrip("/")), cfg["labels"], true, e["value"], e["low"], e["high"],
            "%.3f" % mix if mix is not None else "-", e["value"] - true, t1))
    return rows


def paired(runs):
    auto, given = {}, {}
    for run in runs:
        res, cfg, true = load(run)
        key = (os.path.basename(cfg["dataset"].rstrip("/")), cfg["labels"])
        e = res.get("noise_rate_estimate")
        if e is not None and cfg["epochs"] > e["epoch"] + 1:
            auto[key] = (res, cfg, true, run)
        elif e is None and cfg.get("method", {}).get("forget_rate") in (-1, -1.0, "true"):
            given[key] = (res, cfg, true, run)
    rows = ["| dataset | labels | true rate | estimate (95% interval) | error | top-1 auto τ best-val / last "
            "| top-1 true τ best-val / last | last: auto − true |",
            "|---|---|---:|---:|---:|---:|---:|---:|"]
    for key in sorted(set(auto) & set(given)):
        ra, ca, true, _ = auto[key]
        rt = given[key][0]
        e = ra["noise_rate_estimate"]
        rows.append("| %s | %s | %.3f | %.3f (%.3f-%.3f) | %+.3f | %.2f / %.2f | %.2f / %.2f | %+.2f |" % (
            key[0], key[1], true, e["value"], e["low"], e["high"], e["value"] - true, top1(ra, "best"),
            top1(ra, "last"), top1(rt, "best"), top1(rt, "last"), top1(ra, "last") - top1(rt, "last")))
    return rows


def main():
    args = sys.argv[1:]
    if not args or args[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if args else 2
    if args[0] == "--paired":
        print("\n".join(paired(args[1:])))
    else:
        print("\n".join(plain(args)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
