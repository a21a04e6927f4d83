#!/usr/bin/env python3
"""Writes a torch.save()-format zip (PyTorch >= 1.6) without PyTorch, using Python's own pickle
with stand-in `torch` modules, so the C++ reader is tested against a real pickler's output.
The state dict (DataParallel-style "module." names, an OrderedDict with _metadata, a view with
a storage offset and a transposed stride, an int64 scalar):
  module.a  float32 (2, 3) = [[0, 1, 2], [3, 4, 5]]
  module.b  float32 (3, 2) = a.T (strided view of a's storage)
  module.c  float32 (2,)   = [4, 5] (offset 4 into a's storage)
  module.n  int64   ()     = 7
usage: tools/make_torch_zip_fixture.py OUT.pt
"""
import collections
import io
import pickle
import struct
import sys
import types
import zipfile

torch = types.ModuleType("torch")
utils = types.ModuleType("torch._utils")
sys.modules["torch"], sys.modules["torch._utils"] = torch, utils
torch._utils = utils


class FloatStorage:
    pass


class LongStorage:
    pass


FloatStorage.__module__ = LongStorage.__module__ = "torch"
torch.FloatStorage, torch.LongStorage = FloatStorage, LongStorage


def _rebuild_tensor_v2(*args):
    raise RuntimeError("not used when writing")


_rebuild_tensor_v2.__module__ = "torch._utils"
utils._rebuild_tensor_v2 = _rebuild_tensor_v2


class Storage:
    def __init__(self, key, cls, values, fmt):
        self.key, self.cls, self.values, self.fmt = key, cls, values, fmt


class Tensor:
    def __init__(self, storage, offset, size, stride):
        self.storage, self.offset, self.size, self.stride = storage, offset, size, stride

    def __reduce_ex__(self, proto):
        return (_rebuild_tensor_v2, (self.storage, self.offset, self.size, self.stride, False, collections.OrderedDict()))


class Pickler(pickle.Pickler):
    def persistent_id(self, obj):
        if isinstance(obj, Storage):
            return ("storage", obj.cls, obj.key, "cpu", len(obj.values))
        return None


def main():
    out = sys.argv[1]
    s0 = Storage("0", FloatStorage, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0], "<6f")
    s1 = Storage("1", LongStorage, [7], "<q")
    sd = collections.OrderedDict()
    sd["module.a"] = Tensor(s0, 0, (2, 3), (3, 1))
    sd["module.b"] = Tensor(s0, 0, (3, 2), (1, 3))
    sd["module.c"] = Tensor(s0, 4, (2,), (1,))
    sd["module.n"] = Tensor(s1, 0, (), ())
    sd._metadata = collections.OrderedDict([("", {"version": 1})])
    buf = io.BytesIO()
    Pickler(buf, protocol=2).dump(sd)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as z:
        z.writestr("fixture/data.pkl", buf.getvalue())
        z.writestr("fixture/data/0", struct.pack(s0.fmt, *s0.values))
        z.writestr("fixture/data/1", struct.pack(s1.fmt, *s1.values))
        z.writestr("fixture/version", "3\n")


if __name__ == "__main__":
    main()
