#!/usr/bin/env python3
"""Writes the hostile torch.save-style zips in hostile/ (standard library only; rerun to
regenerate). Each is a hand-written pickle of a one-tensor state dict with one thing wrong; the
file name says what, tests/models/test_torch_zip.cpp names the error each must give."""
import struct
import zipfile


def X(s):
    b = s.encode()
    return b"X" + struct.pack("<I", len(b)) + b


def J(v):
    return b"J" + struct.pack("<i", v)


def tensor_dict(numel=3, offset=0, size=(3,), stride=(1,), key="w"):
    tup = lambda vs: b"(" + b"".join(J(v) for v in vs) + b"t"
    return (b"\x80\x02ccollections\nOrderedDict\n)R(" + X(key) +
            b"ctorch._utils\n_rebuild_tensor_v2\n(" +
            b"(" + X("storage") + b"ctorch\nFloatStorage\n" + X("0") + X("cpu") + J(numel) + b"tQ" +
            J(offset) + tup(size) + tup(stride) + b"\x89ccollections\nOrderedDict\n)Rt" + b"R" + b"u.")


def write(name, pkl, storage=struct.pack("<3f", 1, 2, 3)):
    with zipfile.ZipFile("hostile/" + name, "w", zipfile.ZIP_STORED) as z:
        z.writestr("archive/data.pkl", pkl)
        z.writestr("archive/data/0", storage)
        z.writestr("archive/version", "3\n")


write("valid.pt", tensor_dict())
write("view_past_storage.pt", tensor_dict(size=(4,)))
write("offset_past_storage.pt", tensor_dict(offset=2, size=(2,)))
write("negative_size.pt", tensor_dict(size=(-1,)))
write("storage_size_mismatch.pt", tensor_dict(numel=4))
write("memo_before_set.pt", b"\x80\x02h\x05.")
write("huge_string.pt", b"\x80\x02X" + struct.pack("<I", 0xFFFFFFF0) + b"abc.")
# a list that holds itself (a cycle through the memo) as the value of a state-dict key
write("self_cycle.pt", b"\x80\x02}" + X("x") + b"]q\x00h\x00as.")
write("stack_underflow.pt", b"\x80\x02a.")
# data.pkl declaring 2^31 bytes (local and central headers patched): bounded by the archive size
write("huge_entry.pt", tensor_dict())
raw = bytearray(open("hostile/huge_entry.pt", "rb").read())
n = len(tensor_dict())
for sig, off in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
    at = raw.find(sig)
    assert struct.unpack_from("<I", raw, at + off)[0] == n
    struct.pack_into("<I", raw, at + off, 0x7FFFFFFF)
open("hostile/huge_entry.pt", "wb").write(bytes(raw))
