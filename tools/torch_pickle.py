"""Reading PyTorch zip archives without PyTorch: both torch.save() files (a state dict) and
LibTorch OutputArchive files (state.pt: a module object holding named tensors). Python's pickle
with stand-in classes; a tensor becomes a TensorRef (storage key, storage type, offset, size,
stride) and no tensor data is read until `values` asks for one. Standard library only.
Used by tools/read_torch_zip.py and tools/sop_u_report.py."""
import collections
import math
import pickle
import struct
import zipfile

# storage type -> (struct code, bytes per element)
STORAGE = {"FloatStorage": ("f", 4), "DoubleStorage": ("d", 8), "LongStorage": ("q", 8), "IntStorage": ("i", 4)}

# storage_numel: the element count the pickle declares for the tensor's storage
TensorRef = collections.namedtuple("TensorRef", "key storage storage_numel offset size stride")


class Module:
    """Stand-in for an archive's __torch__ Module objects: keeps their attributes (name -> value)."""

    def __setstate__(self, state):
        self.attrs = state


class ArchiveError(Exception):
    pass


class _Unpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if module.startswith("__torch__") and name == "Module":
            return Module
        if module == "torch._utils" and name == "_rebuild_tensor_v2":
            return lambda storage, offset, size, stride, *rest: TensorRef(
                storage[0], storage[1], storage[2], offset, tuple(size), tuple(stride))
        if module == "torch" and name.endswith("Storage"):
            return name
        if module == "collections" and name == "OrderedDict":
            return collections.OrderedDict
        raise pickle.UnpicklingError("unexpected global %s.%s" % (module, name))

    def persistent_load(self, pid):
        if len(pid) != 5 or pid[0] != "storage":
            raise pickle.UnpicklingError("unexpected persistent id %r" % (pid,))
        _kind, storage, key, _loc, numel = pid
        return (key, storage, numel)


class Archive:
    """An open archive: `root` is the unpickled top object, `values(t)` reads one tensor."""

    def __init__(self, path):
        self.path = path
        try:
            self.z = zipfile.ZipFile(path)
        except (OSError, zipfile.BadZipFile) as e:
            raise ArchiveError("%s: not a PyTorch zip archive (%s)" % (path, e))
        pkl = [x for x in self.z.namelist() if x.endswith("/data.pkl")]
        if len(pkl) != 1:
            raise ArchiveError("%s: no data.pkl: not a PyTorch zip archive" % path)
        self.prefix = pkl[0][: -len("data.pkl")]
        try:
            with self.z.open(pkl[0]) as f:
                self.root = _Unpickler(f).load()
        except (pickle.UnpicklingError, EOFError, ValueError, TypeError) as e:
            raise ArchiveError("%s: unreadable data.pkl (%s)" % (path, e))

    def close(self):
        self.z.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def values(self, t):
        """Tensor t's elements in row-major order of its size, as a flat list."""
        if t.storage not in STORAGE:
            raise ArchiveError("%s: storage type %s not supported" % (self.path, t.storage))
        code, width = STORAGE[t.storage]
        ints = [t.offset, t.storage_numel] + list(t.size) + list(t.stride)
        if any(not isinstance(v, int) or v < 0 for v in ints) or len(t.size) != len(t.stride):
            raise ArchiveError("%s: tensor on storage %s has a bad offset, size or stride" % (self.path, t.key))
        raw = self.z.read(self.prefix + "data/" + t.key)
        if len(raw) != width * t.storage_numel:
            raise ArchiveError("%s: storage %s has %d bytes, expected %d elements" % (
                self.path, t.key, len(raw), t.storage_numel))
        numel = tensor_numel(t)
        reach = t.offset + sum((d - 1) * s for d, s in zip(t.size, t.stride)) + 1 if numel else 0
        if reach > t.storage_numel:
            raise ArchiveError("%s: a tensor on storage %s reaches element %d of its %d" % (
                self.path, t.key, reach - 1, t.storage_numel))
        contiguous = all(s == c for d, s, c in zip(t.size, t.stride, _row_major_strides(t.size)) if d > 1)
        if contiguous:
            return list(struct.unpack_from("<%d%s" % (numel, code), raw, width * t.offset))
        store = struct.unpack("<%d%s" % (t.storage_numel, code), raw)
        return [store[t.offset + sum(i * s for i, s in zip(idx, t.stride))] for idx in _indices(t.size)]


def tensor_numel(t):
    """The number of elements of tensor t (1 for a 0-dim tensor)."""
    return math.prod(t.size)


def _row_major_strides(size):
    strides, acc = [], 1
    for d in reversed(size):
        strides.append(acc)
        acc *= d
    return list(reversed(strides))


def _indices(size):
    if not size:
        yield ()
        return
    for i in range(size[0]):
        for rest in _indices(size[1:]):
            yield (i,) + rest
