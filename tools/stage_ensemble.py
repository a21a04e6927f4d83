#!/usr/bin/env python3
"""A fixed-weight softmax ensemble of a run's stages from their saved scores (a diagnostic outside
the pipeline, e.g. of the semi-<modality> experts): test top-1 against the true test labels and
accuracy on the stages' shared validation hold-out against the run's (noisy) labels.

    tools/stage_ensemble.py RUN_DIR --dataset data/nw-ucla --labels symmetric-0.50-seed1 \
        --stages semi-joint,semi-bone,semi-motion [--weights 0.6,0.6,0.4] [--out FILE.json]

Each stage folder needs test_scores.npy, val_scores.npy and val_index.npy (every training stage
writes them); the stages must share one hold-out (refused otherwise)."""
import argparse, json, os, sys

import numpy as np


def softmax(x):
    x = x - x.max(1, keepdims=True)
    e = np.exp(x)
    return e / e.sum(1, keepdims=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--labels", required=True, help="the run's label file name (labels/NAME.npy)")
    ap.add_argument("--stages", required=True)
    ap.add_argument("--weights", default="")
    ap.add_argument("--out", default="")
    a = ap.parse_args()
    stages = a.stages.split(",")
    w = [float(x) for x in a.weights.split(",")] if a.weights else [1.0] * len(stages)
    if len(w) != len(stages):
        sys.exit(f"stage_ensemble: {len(w)} weights for {len(stages)} stages")
    y_test = np.load(os.path.join(a.dataset, "test_label.npy"))
    noisy = np.load(os.path.join(a.dataset, "labels", a.labels + ".npy"))
    test = val = idx = None
    for s, wi in zip(stages, w):
        d = os.path.join(a.run_dir, s)
        for f in ("test_scores.npy", "val_scores.npy", "val_index.npy"):
            if not os.path.exists(os.path.join(d, f)):
                sys.exit(f"stage_ensemble: {os.path.join(d, f)}: missing")
        vi = np.load(os.path.join(d, "val_index.npy"))
        if idx is not None and not np.array_equal(vi, idx):
            sys.exit(f"stage_ensemble: {d}: its validation hold-out differs from {stages[0]}'s")
        idx = vi
        t, v = wi * softmax(np.load(os.path.join(d, "test_scores.npy"))), wi * softmax(np.load(os.path.join(d, "val_scores.npy")))
        test, val = (t, v) if test is None else (test + t, val + v)
    out = {"stages": stages, "weights": w, "labels": a.labels,
           "test_top1": float((test.argmax(1) == y_test).mean()),
           "val_acc_noisy": float((val.argmax(1) == noisy[idx]).mean()), "val_samples": int(len(idx))}
    print(json.dumps(out, indent=1))
    if a.out:
        with open(a.out + ".tmp", "w") as f:
            json.dump(out, f, indent=1)
        os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
