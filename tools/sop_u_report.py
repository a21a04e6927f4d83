#!/usr/bin/env python3
"""SOP's per-sample noise variable u against the injected truth. Reads u (the tensor named `sop_u`,
float32, one row per training-split sample) from a SOP stage's state.pt without PyTorch (Python's
pickle with stand-in classes for the archive's modules and tensors), and the
true and noisy training labels from the dataset folder, and prints the mean clamped u^2 on the
correctly and the wrongly labelled samples, and per true class on the correctly labelled ones:
a class whose clean samples all carry a large u is one SOP has stopped learning from. Standard
library only.

usage: sop_u_report.py SOP_STAGE_DIR DATASET_DIR LABELS
  e.g. sop_u_report.py runs/nw-ucla-cpu-sym50-seed2/sop-joint data/nw-ucla symmetric-0.50-seed2"""
import ast
import collections
import os
import pickle
import struct
import sys
import zipfile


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


class _Module:
    """Stand-in for the archive's __torch__ Module objects: keeps their attributes."""

    def __setstate__(self, state):
        self.attrs = state


class _Unpickler(pickle.Unpickler):
    """Reads a LibTorch OutputArchive's data.pkl without PyTorch: modules become _Module, tensors
    (storage key, dtype, offset, size, stride) tuples; no tensor data is read here."""

    def find_class(self, module, name):
        if module.startswith("__torch__") and name == "Module":
            return _Module
        if module == "torch._utils" and name == "_rebuild_tensor_v2":
            return lambda storage, offset, size, stride, *rest: (storage[0], storage[1], offset, tuple(size), tuple(stride))
        if module == "torch" and name.endswith("Storage"):
            return name
        if module == "collections" and name == "OrderedDict":
            return collections.OrderedDict
        raise pickle.UnpicklingError("unexpected global %s.%s" % (module, name))

    def persistent_load(self, pid):
        kind, dtype, key, _loc, _numel = pid
        if kind != "storage":
            raise pickle.UnpicklingError("unexpected persistent id %r" % (pid,))
        return (key, dtype)


def read_u(state, n):
    """The tensor named sop_u (n x 1 float32) of a SOP stage's state.pt, by name."""
    try:
        z = zipfile.ZipFile(state)
    except (OSError, zipfile.BadZipFile) as e:
        sys.exit("%s: not a LibTorch archive (%s)" % (state, e))
    with z:
        pkl = [x for x in z.namelist() if x.endswith("/data.pkl")]
        if len(pkl) != 1:
            sys.exit("%s: no data.pkl: not a LibTorch archive" % state)
        prefix = pkl[0][: -len("data.pkl")]
        with z.open(pkl[0]) as f:
            top = _Unpickler(f).load()
        attrs = getattr(top, "attrs", {})
        if "sop_u" not in attrs:
            sys.exit("%s: no tensor named sop_u (not a SOP stage's state.pt?)" % state)
        key, dtype, offset, size, stride = attrs["sop_u"]
        numel = 1
        for d in size:
            numel *= d
        if dtype != "FloatStorage" or numel != n or (len(size) == 2 and stride[0] != 1):
            sys.exit("%s: sop_u is %s %s, expected %d float32 values, one per training sample" % (
                state, dtype, list(size), n))
        raw = z.read(prefix + "data/" + key)
        if len(raw) < 4 * (offset + n):
            sys.exit("%s: sop_u's storage is truncated" % state)
        return list(struct.unpack_from("<%df" % n, raw, 4 * offset))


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
