#!/usr/bin/env python3
"""Markdown table of noise-rate estimates: for each `train --forget-rate auto` run directory,
the true rate of its label file (known because the noise was injected; the estimator never saw
it), the confident-learning estimate with its interval, the loss-mixture estimate, and the test
top-1 (last epoch) when the run trained past the estimate. Standard library only.

usage: noise_rate_table.py RUN_DIR [RUN_DIR ...]"""
import json
import os
import sys


def main():
    rows = ["| run | labels | true rate | estimate (95% interval) | loss mixture | error | test top-1 last |",
            "|---|---|---:|---:|---:|---:|---:|"]
    for run in sys.argv[1:]:
        res = json.load(open(os.path.join(run, "result.json")))
        cfg = json.load(open(os.path.join(run, "config.json")))
        lab = json.load(open(os.path.join(cfg["dataset"], "labels", cfg["labels"] + ".json")))
        true = lab.get("realised_rate", lab.get("ratio"))
        e = res.get("noise_rate_estimate")
        if e is None:  # a run told the forget rate (e.g. the true ratio), for comparison
            rows.append("| %s | %s | %.3f | - (tau given) | - | - | %.2f |" % (
                os.path.basename(run.rstrip("/")), cfg["labels"], true, 100 * res["last"]["top1"]))
            continue
        mix = e.get("loss_mixture", {}).get("value")
        trained = cfg["epochs"] > e["epoch"] + 1
        top1 = "%.2f" % (100 * res["last"]["top1"]) if trained else "(estimate only)"
        rows.append("| %s | %s | %.3f | %.3f (%.3f-%.3f) | %s | %+.3f | %s |" % (
            os.path.basename(run.rstrip("/")), cfg["labels"], true, e["value"], e["low"], e["high"],
            "%.3f" % mix if mix is not None else "-", e["value"] - true, top1))
    print("\n".join(rows))


if __name__ == "__main__":
    main()
