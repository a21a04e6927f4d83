#!/usr/bin/python3
"""Plot a pipeline run: per stage, validation accuracy and (co-teaching) kept-set precision per epoch.

usage: /usr/bin/python3 tools/plot_run.py runs/demo [out.png]
Reads <run>/*/metrics.jsonl (written by noiseerasar train/run) and <run>/summary.json.
Needs python3-matplotlib (apt-get install python3-matplotlib); not used by the build or tests.
"""
import json
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    return [json.loads(l) for l in path.read_text().splitlines() if l.strip()]


def main():
    run = pathlib.Path(sys.argv[1])
    out = pathlib.Path(sys.argv[2]) if len(sys.argv) > 2 else run / "curves.png"
    stages = sorted(p.parent for p in run.glob("*/metrics.jsonl"))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for st in stages:
        m = load(st / "metrics.jsonl")
        ep = [r["epoch"] + 1 for r in m]
        axes[0].plot(ep, [r["train_loss"] for r in m], label=st.name)
        axes[1].plot(ep, [max(r["val_acc"]) for r in m], label=st.name)
        if "kept_precision" in m[0]:
            axes[2].plot(ep, [r["kept_precision"][0] for r in m], label=st.name)
    axes[0].set_title("training loss")
    axes[1].set_title("validation accuracy (noisy labels)")
    axes[2].set_title("co-teaching kept-set precision (true labels)")
    for a in axes:
        a.set_xlabel("epoch")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    summ = run / "summary.json"
    if summ.exists():
        s = json.loads(summ.read_text())
        fig.suptitle("{}: {} noise {:.0f}%".format(s["dataset"], s["noise"]["type"], 100 * s["noise"]["ratio"]))
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
