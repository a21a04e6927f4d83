#!/usr/bin/env python3
"""Writes the small importer test fixtures under tests/import/data/ (standard library only).

  ntu/*.skeleton  a valid 2-frame NTU file and one corrupt variant per parser error path
  npz/*.npz       CTR-GCN-style npz files (stored and deflated) and rejected variants

Run from the repository root: python3 tools/make_import_fixtures.py
"""
import os
import struct
import zipfile

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "import", "data")

BODY_INFO = "72057594037931101 0 1 1 1 1 0 -0.2 0.1 2"


def joint_line(f, j):
    # x y z depthX depthY colorX colorY orientW orientX orientY orientZ trackingState
    x, y, z = 0.01 * j + 0.1 * f, 0.04 * j - 0.5, 3.0 + 0.001 * j
    return f"{x:.6f} {y:.6f} {z:.6f} 250.5 200.25 1000.5 500.25 0.1 0.2 0.3 0.9 2"


def frame_lines(f, bodies=1, joints=25):
    out = [str(bodies)]
    for _ in range(bodies):
        out += [BODY_INFO, str(joints)] + [joint_line(f, j) for j in range(joints)]
    return out


def valid_lines(frames=2):
    out = [str(frames)]
    for f in range(frames):
        out += frame_lines(f)
    return out


def write(name, lines, eol="\r\n"):
    with open(os.path.join(ROOT, "ntu", name), "w", newline="") as fh:
        fh.write(eol.join(lines) + eol)


def ntu_fixtures():
    write("valid.skeleton", valid_lines())                                   # 57 lines, CRLF
    write("valid_lf.skeleton", valid_lines(), eol="\n")
    v = valid_lines()
    bad = list(v); bad[9] = bad[9].replace("250.5", "25O.5"); write("bad_token.skeleton", bad)       # line 10
    write("truncated.skeleton", v[:40])                                        # ends inside frame 2
    more = list(v); more[0] = "1"; write("frame_count_mismatch.skeleton", more)  # 2 frames, header says 1
    j24 = list(v); j24[3] = "24"; write("joint_count.skeleton", j24)           # line 4
    absurd = list(v); absurd[0] = "1000000000"; write("absurd_frames.skeleton", absurd)
    bodies = list(v); bodies[1] = "1000000"; write("absurd_bodies.skeleton", bodies)  # line 2
    info = list(v); info[2] = "72057594037931101 0 1"; write("body_info_tokens.skeleton", info)  # line 3
    short = list(v); short[33] = " ".join(short[33].split()[:11]); write("joint_tokens.skeleton", short)  # line 34
    write("no_bodies.skeleton", ["2", "0", "0"])
    count = list(v); count[29] = "1 1"; write("count_tokens.skeleton", count)    # line 30
    neg = list(v); neg[1] = "-1"; write("negative_count.skeleton", neg)         # line 2
    bid = list(v); bid[30] = BODY_INFO.replace("931101", "93x101"); write("bad_body_id.skeleton", bid)  # line 31
    fld = list(v); fld[2] = BODY_INFO.replace("-0.2", "-0.2.1"); write("body_info_field.skeleton", fld)  # line 3
    xyz = list(v); xyz[5] = xyz[5].replace("-0.460000", "-0.46a"); write("bad_xyz.skeleton", xyz)  # line 6, y
    nan = list(v); nan[4] = "nan" + nan[4][nan[4].index(" "):]; write("nan_xyz.skeleton", nan)  # line 5, x
    inf = list(v); inf[34] = inf[34].replace("3.002000", "-inf"); write("inf_xyz.skeleton", inf)  # line 35, z
    # the same bodyID twice in a frame: in a 1-frame file (line 30), and after a dropped frame (line 31)
    write("dup_body.skeleton", ["1"] + frame_lines(0, bodies=2))
    write("dup_body_dropped.skeleton", ["3", "0"] + frame_lines(0, bodies=2) + ["0"])
    # two bodies of 12 all-zero frames: both kept by the denoising rules, then every frame is cut
    zero = ["12"]
    for _ in range(12):
        zero.append("2")
        for body_id in ("72057594037931101", "72057594037931102"):
            zero += [body_id + BODY_INFO[BODY_INFO.index(" "):], "25"] + ["0 0 0 0 0 0 0 0 0 0 0 2"] * 25
    write("all_zero.skeleton", zero)


def npy_bytes(descr, shape, payload, fortran=False):
    sh = "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    d = "{'descr': '%s', 'fortran_order': %s, 'shape': %s, }" % (descr, "True" if fortran else "False", sh)
    total = 10 + len(d) + 1
    d += " " * ((64 - total % 64) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(d)) + d.encode("latin1") + payload


def x_value(split, n, t, col):
    # exactly representable in float32
    return (1000 if split == "test" else 0) + n * 100 + t + col / 256.0


def npz(name, compression, x_descr="<f4", fortran=False, cols=150, T=4, counts=(3, 2), K=60):
    with zipfile.ZipFile(os.path.join(ROOT, "npz", name), "w", compression) as z:
        for split, N in zip(("train", "test"), counts):
            vals = [x_value(split, n, t, c) for n in range(N) for t in range(T) for c in range(cols)]
            if x_descr == "<f4":
                payload = struct.pack("<%df" % len(vals), *vals)
            else:  # "<i4"
                payload = struct.pack("<%di" % len(vals), *[int(v) for v in vals])
            z.writestr("x_%s.npy" % split, npy_bytes(x_descr, (N, T, cols), payload, fortran))
            y = []
            for n in range(N):
                row = [0.0] * K
                row[(7 * n + (5 if split == "test" else 0)) % K] = 1.0
                y += row
            z.writestr("y_%s.npy" % split, npy_bytes("<f8", (N, K), struct.pack("<%dd" % len(y), *y)))


def npz_fixtures():
    npz("ntu_stored.npz", zipfile.ZIP_STORED)
    npz("ntu_deflated.npz", zipfile.ZIP_DEFLATED)
    npz("bad_dtype.npz", zipfile.ZIP_STORED, x_descr="<i4")
    npz("fortran_order.npz", zipfile.ZIP_STORED, fortran=True)
    npz("bad_shape.npz", zipfile.ZIP_DEFLATED, cols=149)


if __name__ == "__main__":
    os.makedirs(os.path.join(ROOT, "ntu"), exist_ok=True)
    os.makedirs(os.path.join(ROOT, "npz"), exist_ok=True)
    ntu_fixtures()
    npz_fixtures()
