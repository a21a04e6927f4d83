#!/usr/bin/env python3
"""Reads a torch.save()-format state dict without PyTorch (Python's pickle with stand-in torch
classes) and prints "name dtype shape sum" per entry: an independent check that files written by
`noiseerasar export-weights` are what torch.load expects.  usage: tools/read_torch_zip.py FILE.pt
"""
import collections
import pickle
import struct
import sys
import zipfile

FMT = {"FloatStorage": ("f", 4), "DoubleStorage": ("d", 8), "LongStorage": ("q", 8), "IntStorage": ("i", 4)}


class Unpickler(pickle.Unpickler):
    def __init__(self, f, z, prefix):
        super().__init__(f)
        self.z, self.prefix = z, prefix

    def find_class(self, module, name):
        if module == "torch._utils" and name == "_rebuild_tensor_v2":
            def rebuild(storage, offset, size, stride, requires_grad, hooks, *rest):
                vals, tname = storage
                total = 0.0
                for idx in _indices(size):
                    total += vals[offset + sum(i * s for i, s in zip(idx, stride))]
                return (tname, tuple(size), total)
            return rebuild
        if module == "torch":
            return name
        if module == "collections" and name == "OrderedDict":
            return collections.OrderedDict
        raise pickle.UnpicklingError("unexpected global %s.%s" % (module, name))

    def persistent_load(self, pid):
        kind, tname, key, loc, numel = pid
        assert kind == "storage" and loc == "cpu"
        code, size = FMT[tname]
        raw = self.z.read(self.prefix + "data/" + key)
        assert len(raw) == numel * size, (key, len(raw), numel)
        return (struct.unpack("<%d%s" % (numel, code), raw), tname)


def _indices(size):
    if not size:
        yield ()
        return
    for i in range(size[0]):
        for rest in _indices(size[1:]):
            yield (i,) + rest


def main():
    with zipfile.ZipFile(sys.argv[1]) as z:
        pkl = [n for n in z.namelist() if n.endswith("/data.pkl")][0]
        prefix = pkl[: -len("data.pkl")]
        assert z.read(prefix + "version").strip() in (b"1", b"2", b"3")
        with z.open(pkl) as f:
            sd = Unpickler(f, z, prefix).load()
    assert isinstance(sd, collections.OrderedDict)
    for k, (t, shape, total) in sd.items():
        print(k, t, list(shape), "%.6g" % total)


if __name__ == "__main__":
    main()
