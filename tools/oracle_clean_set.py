#!/usr/bin/env python3
"""An oracle diagnostic, never a choice: the clean set of a run with its wrong labels removed.

Reads RUN/select/clean_indices.npy, the given training labels and the dataset's true training
labels, and writes the clean set's samples whose given label is right (int64 .npy). Training the
CM-MoE on it (`noiseerasar moe --config RUN_MOE/config.json --clean OUT ...`) measures what the
clean set's wrong labels cost the fused model (docs/results-notes.md 5s). It reads the truth, so
nothing may be chosen on what it gives.

  /usr/bin/python3 tools/oracle_clean_set.py --run runs/nw-ucla-cpu-pretrain-sym50-seed1 \
      --dataset data/nw-ucla --labels symmetric-0.50-seed1 --out /tmp/oracle-seed1.npy
"""
import argparse
import sys

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", required=True, help="run folder with select/clean_indices.npy")
    ap.add_argument("--dataset", required=True, help="dataset folder (train_label.npy, labels/)")
    ap.add_argument("--labels", required=True, help="the label file's name in DATASET/labels")
    ap.add_argument("--out", required=True, help="where to write the oracle subset (.npy)")
    a = ap.parse_args()
    clean = np.load(f"{a.run}/select/clean_indices.npy")
    given = np.load(f"{a.dataset}/labels/{a.labels}.npy")
    true = np.load(f"{a.dataset}/train_label.npy")
    if given.shape != true.shape:
        sys.exit(f"{a.labels}: {given.shape[0]} labels against {true.shape[0]} training samples")
    if clean.size and (clean.min() < 0 or clean.max() >= true.shape[0]):
        sys.exit(f"{a.run}/select/clean_indices.npy: an index outside the {true.shape[0]} training samples")
    right = clean[given[clean] == true[clean]].astype(np.int64)
    np.save(a.out, right)
    print(f"clean set {clean.size}, right-labelled {right.size} ({right.size / max(clean.size, 1):.3f}) -> {a.out}")


if __name__ == "__main__":
    main()
