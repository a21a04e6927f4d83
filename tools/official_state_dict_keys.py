#!/usr/bin/env python3
"""Writes the state_dict() key lists (name + shape, in order) of the official Python models
(CTR-GCN model/ctrgcn.py, ST-GCN net/st_gcn.py, HD-GCN model/HDGCN.py) for NTU-60 (V=25, M=2,
K=60, 3 channels), without PyTorch: the module trees are restated here from reading the official
code (registration order; own parameters, own buffers, then children, as nn.Module.state_dict).

Check against real PyTorch with the snippet in docs/models.md (prints the same lines).
usage: tools/official_state_dict_keys.py OUT_DIR
"""
import os
import sys

V, M, K, C_IN = 25, 2, 60, 3


class Mod:
    def __init__(self):
        self.entries = []  # (name, shape) own params then own buffers
        self.children = []  # (name, Mod)

    def param(self, n, *shape):
        self.entries.append((n, shape))

    def child(self, n, m):
        self.children.append((n, m))
        return m

    def keys(self, prefix=""):
        out = [(prefix + n, s) for n, s in self.entries]
        for n, c in self.children:
            out += c.keys(prefix + n + ".")
        return out


def conv(i, o, kh=1, kw=1, bias=True):
    m = Mod()
    m.param("weight", o, i, kh, kw)
    if bias:
        m.param("bias", o)
    return m


def conv1d(i, o):
    m = Mod()
    m.param("weight", o, i, 1)
    m.param("bias", o)
    return m


def bn(c):
    m = Mod()
    for n in ("weight", "bias"):
        m.param(n, c)
    for n in ("running_mean", "running_var"):
        m.param(n, c)
    m.param("num_batches_tracked")
    return m


def linear(i, o):
    m = Mod()
    m.param("weight", o, i)
    m.param("bias", o)
    return m


def seq(*mods):
    m = Mod()
    for i, c in enumerate(mods):
        if c is not None:
            m.child(str(i), c)
    return m


def empty():
    return None  # ReLU, MaxPool, Dropout: no state


def temporal_conv(i, o, k, separate_bias):
    m = Mod()
    if separate_bias:  # HD-GCN: conv(bias=False) then self.bias = Parameter(1, o, 1, 1)
        m.param("bias", 1, o, 1, 1)
    m.child("conv", conv(i, o, k, 1, bias=not separate_bias))
    m.child("bn", bn(o))
    return m


def mstcn(c, separate_bias):
    b = c // 4
    m = Mod()
    br = m.child("branches", Mod())
    for i in range(2):
        br.child(str(i), seq(conv(c, b), bn(b), empty(), temporal_conv(b, b, 5, separate_bias)))
    br.child("2", seq(conv(c, b), bn(b), empty(), empty(), bn(b)))
    br.child("3", seq(conv(c, b), bn(b)))
    return m


def ctrgc(i, o):
    r = 8 if i in (3, 9) else i // 8
    m = Mod()
    m.child("conv1", conv(i, r))
    m.child("conv2", conv(i, r))
    m.child("conv3", conv(i, o))
    m.child("conv4", conv(r, o))
    return m


def unit_gcn(i, o):
    m = Mod()
    m.param("PA", 3, V, V)
    m.param("alpha", 1)
    convs = m.child("convs", Mod())
    for k in range(3):
        convs.child(str(k), ctrgc(i, o))
    if i != o:
        m.child("down", seq(conv(i, o), bn(o)))
    m.child("bn", bn(o))
    return m


def edge_conv(i, o):
    m = Mod()
    m.child("conv", seq(conv(2 * i, o, bias=False), bn(o), empty()))
    return m


def hd_gconv(i, o, att, L=6):
    inter = o // 4
    m = Mod()
    m.param("PA", L, 3, V, V)
    cd = m.child("conv_down", Mod())
    cv = m.child("conv", Mod())
    last = None
    for l in range(L):
        cd.child(str(l), seq(conv(i, inter), bn(inter), empty()))
        d = Mod()
        for j in range(3):
            d.child(str(j), seq(conv(inter, inter), bn(inter)))
        d.child("3", edge_conv(inter, inter))
        cv.child(str(l), d)
        last = d
    m.child("conv_d", last)  # the official code leaves self.conv_d registered (same tensors)
    if att:
        a = m.child("aha", Mod())
        a.child("conv_down", seq(conv(o, inter), bn(inter), empty()))
        a.child("edge_conv", edge_conv(inter, inter))
        a.child("aggregate", conv1d(inter, o))
    if i != o:
        m.child("down", seq(conv(i, o), bn(o)))
    m.child("bn", bn(o))
    return m


def trunk(gcn, separate_bias):
    m = Mod()
    m.child("data_bn", bn(M * V * C_IN))
    b = 64
    spec = [(C_IN, b, 1, False), (b, b, 1, True), (b, b, 1, True), (b, b, 1, True), (b, 2 * b, 2, True),
            (2 * b, 2 * b, 1, True), (2 * b, 2 * b, 1, True), (2 * b, 4 * b, 2, True), (4 * b, 4 * b, 1, True),
            (4 * b, 4 * b, 1, True)]
    for n, (i, o, s, res) in enumerate(spec, 1):
        u = m.child("l%d" % n, Mod())
        u.child("gcn1", gcn(n, i, o))
        u.child("tcn1", mstcn(o, separate_bias))
        if res and not (i == o and s == 1):
            r = u.child("residual", Mod())
            r.child("conv", conv(i, o))
            r.child("bn", bn(o))
    m.child("fc", linear(4 * b, K))
    return m


def stgcn():
    m = Mod()
    m.param("A", 3, V, V)  # register_buffer
    m.child("data_bn", bn(C_IN * V))
    nets = m.child("st_gcn_networks", Mod())
    spec = [(C_IN, 64, 1, False), (64, 64, 1, True), (64, 64, 1, True), (64, 64, 1, True), (64, 128, 2, True),
            (128, 128, 1, True), (128, 128, 1, True), (128, 256, 2, True), (256, 256, 1, True), (256, 256, 1, True)]
    for n, (i, o, s, res) in enumerate(spec):
        blk = nets.child(str(n), Mod())
        g = blk.child("gcn", Mod())
        g.child("conv", conv(i, 3 * o))
        blk.child("tcn", seq(bn(o), empty(), conv(o, o, 9, 1), bn(o), empty()))
        if res and not (i == o and s == 1):
            blk.child("residual", seq(conv(i, o), bn(o)))
    imp = m.child("edge_importance", Mod())
    for n in range(len(spec)):
        imp.param(str(n), 3, V, V)
    m.child("fcn", conv(256, K))
    return m


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    models = {
        "ctrgcn_ntu60": trunk(lambda n, i, o: unit_gcn(i, o), False),
        "hdgcn_ntu60": trunk(lambda n, i, o: hd_gconv(i, o, att=n != 1), True),
        "stgcn_ntu60": stgcn(),
    }
    for name, m in models.items():
        with open(os.path.join(out, name + "_keys.txt"), "w") as f:
            for k, s in m.keys():
                f.write("%s [%s]\n" % (k, ", ".join(str(d) for d in s)))


if __name__ == "__main__":
    main()
