#!/usr/bin/env python3
"""Reads a torch.save()-format state dict without PyTorch (tools/torch_pickle.py: Python's pickle
with stand-in torch classes) and prints "name dtype shape sum" per entry: an independent check that
files written by `noiseerasar export-weights` are what torch.load expects.
usage: tools/read_torch_zip.py FILE.pt"""
import collections
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import torch_pickle  # noqa: E402


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__)
    try:
        with torch_pickle.Archive(argv[1]) as a:
            if not isinstance(a.root, collections.OrderedDict):
                sys.exit("%s: not a state dict (top object is %s)" % (argv[1], type(a.root).__name__))
            for k, t in a.root.items():
                if not isinstance(t, torch_pickle.TensorRef):
                    sys.exit("%s: entry %s is not a tensor" % (argv[1], k))
                print(k, t.storage, list(t.size), "%.6g" % sum(a.values(t)))
    except torch_pickle.ArchiveError as e:
        sys.exit(str(e))


if __name__ == "__main__":
    main(sys.argv)
