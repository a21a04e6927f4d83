#!/usr/bin/env python3
"""SOP's per-sample noise variable u against the injected truth. Reads u (the tensor named `sop_u`,
float32, one row per training-split sample) from a SOP stage's state.pt without PyTorch
(tools/torch_pickle.py: Python's pickle with stand-in classes for the archive's modules and tensors), and the
true and noisy training labels from the dataset folder, and prints the mean clamped u^2 on the
correctly and the wrongly labelled samples, and per true class on the correctly labelled ones:
a class whose clean samples all carry a large u is one SOP has stopped learning from. Standard
library only.

usage: sop_u_report.py SOP_STAGE_DIR DATASET_DIR LABELS
  e.g. sop_u_report.py runs/nw-ucla-cpu-sym50-seed2/sop-joint data/nw-ucla symmetric-0.50-seed2"""
import ast
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import torch_pickle  # noqa: E402


def read_npy(path):
    """A 1-D little-endian integer .npy file as a list of ints."""
    with open(path, "rb") as f:
        if f.read(6) != b"\x93NUMPY":
            sys.exit("%s: not an .npy file" % path)
        major = f.read(2)[0]
        hlen = struct.unpack("<H" if major == 1 else "<I", f.read(2 if major == 1 else 4))[0]
        header = ast.literal_eval(f.read(hlen).decode("latin1"))
        fmt = {"<i8": "q", "<i4": "i", "|u1": "B", "<i2": "h"}.get(header["descr"])
        if fmt is None or header["fortran_order"] or len(header["shape"]) != 1:
            sys.exit("%s: expected a 1-D integer array, got %s" % (path, header))
        n = header["shape"][0]
        return list(struct.unpack("<%d%s" % (n, fmt), f.read(n * struct.calcsize(fmt))))


def read_u(state, n):
    """The tensor named sop_u (n x 1 float32) of a SOP stage's state.pt, by name."""
    try:
        with torch_pickle.Archive(state) as a:
            attrs = getattr(a.root, "attrs", {})
            if "sop_u" not in attrs:
                sys.exit("%s: no tensor named sop_u (not a SOP stage's state.pt?)" % state)
            u = attrs["sop_u"]
            if u.storage != "FloatStorage" or torch_pickle.tensor_numel(u) != n:
                sys.exit("%s: sop_u is %s %s, expected %d float32 values, one per training sample" % (
                    state, u.storage, list(u.size), n))
            return a.values(u)
    except torch_pickle.ArchiveError as e:
        sys.exit(str(e))


def main(argv):
    if len(argv) != 4:
        sys.exit(__doc__)
    stage, dataset, labels = argv[1:]
    true = read_npy(os.path.join(dataset, "train_label.npy"))
    noisy = read_npy(os.path.join(dataset, "labels", labels + ".npy"))
    if len(noisy) != len(true):
        sys.exit("%s: %d labels for %d training samples" % (labels, len(noisy), len(true)))
    u2 = [min(max(x * x, 0.0), 1.0) for x in read_u(os.path.join(stage, "state.pt"), len(true))]
    clean = [a == b for a, b in zip(noisy, true)]
    mean = lambda xs: sum(xs) / len(xs) if xs else float("nan")
    print("mean u^2: all %.3f, correctly labelled %.3f, mislabelled %.3f" % (
        mean(u2), mean([u for u, c in zip(u2, clean) if c]), mean([u for u, c in zip(u2, clean) if not c])))
    print("| true class | correctly labelled samples | mean u^2 | with u^2 > 0.5 |")
    print("|---:|---:|---:|---:|")
    for k in sorted(set(true)):
        us = [u for u, c, t in zip(u2, clean, true) if c and t == k]
        print("| %d | %d | %.2f | %d |" % (k, len(us), mean(us), sum(u > 0.5 for u in us)))


if __name__ == "__main__":
    main(sys.argv)
