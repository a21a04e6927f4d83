#!/usr/bin/env python3
"""The gradients of one bf16 training step against fp32 on the official CTR-GCN (model/ctrgcn.py
and feeders/feeder_ucla.py of a CTR-GCN checkout, imported unchanged; not part of this
repository) under PyTorch's own autocast, beside `noiseerasar bench --grad-error` on the same
weights and batch (docs/perf.md, issue 30's bf16 accuracy question).

It draws a batch of NW-UCLA training sequences through the official feeder (augmented, seed 1),
trains the official model --steps SGD steps in fp32 from its initialisation (so that alpha and the
graph units' BatchNorms are not at their initial values), and writes into --out: the weights
(official.pt, for `noiseerasar import-weights`), the batch (x.npy, y.npy) and its own
measurement (official.json: relative errors of the logits and gradients, all parameters and per
group, grouped and thresholded as `bench --grad-error` does). Then:

    noiseerasar import-weights --from OUT/official.pt --out OUT/ours.pt --layout ucla20 --classes 10 --persons 1
    noiseerasar bench --grad-error OUT/ours.pt --input OUT/x.npy --labels OUT/y.npy --precision bf16 --json

    cd CTR-GCN && ln -s /path/to/nw-ucla/all_sqe data/NW-UCLA/all_sqe
    /usr/bin/python3 tools/grad_error_official.py --repo CTR-GCN --out /tmp/gradp [--steps 20]

Needs PyTorch (Debian: python3-torch) and numpy.
"""
import argparse
import json
import os
import random
import re
import sys

import numpy as np
import torch

ap = argparse.ArgumentParser()
ap.add_argument("--repo", required=True, help="CTR-GCN checkout, with data/NW-UCLA/all_sqe beside it")
ap.add_argument("--out", required=True)
ap.add_argument("--steps", type=int, default=20, help="fp32 SGD steps before the measurement")
ap.add_argument("--batch", type=int, default=16)
ap.add_argument("--threads", type=int, default=1)
a = ap.parse_args()
out = os.path.abspath(a.out)
os.makedirs(out, exist_ok=True)
if not hasattr(np, "int"):
    np.int = int  # the feeder's test branch uses the alias numpy 1.24 removed
os.chdir(a.repo)
sys.path.insert(0, os.getcwd())
from feeders.feeder_ucla import Feeder  # noqa: E402  (the official files, unchanged)
from model.ctrgcn import Model  # noqa: E402

torch.set_num_threads(a.threads)
random.seed(1)
np.random.seed(1)
torch.manual_seed(1)
train = Feeder("joint", "train", repeat=1, random_choose=True, window_size=52)


def batch(indices):
    items = [train[i] for i in indices]
    return (torch.tensor(np.stack([t[0] for t in items])).float(), torch.tensor([t[1] for t in items]).long())


x, y = batch(list(range(0, len(train), 64))[: a.batch])
np.save(os.path.join(out, "x.npy"), x.numpy())
np.save(os.path.join(out, "y.npy"), y.numpy().astype(np.int64))
model = Model(num_class=10, num_point=20, num_person=1, graph="graph.ucla.Graph", graph_args={"labeling_mode": "spatial"})
opt = torch.optim.SGD(model.parameters(), lr=0.05, momentum=0.9, nesterov=True, weight_decay=1e-4)
model.train()
for step in range(a.steps):
    bx, by = batch([(step * a.batch + j) % len(train) for j in range(a.batch)])
    loss = torch.nn.functional.cross_entropy(model(bx), by)
    opt.zero_grad()
    loss.backward()
    opt.step()
torch.save(model.state_dict(), os.path.join(out, "official.pt"))


def one_pass(autocast):
    model.zero_grad()
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=autocast):
        logits = model(x)
    loss = torch.nn.functional.cross_entropy(logits.float(), y)
    loss.backward()
    grads = {n: p.grad.detach().clone() for n, p in model.named_parameters() if p.grad is not None}
    return logits.float().detach(), float(loss), grads


def rel(p, q):
    d = float(q.norm())
    return float((p - q).norm()) / d if d > 0 else 0.0


def group(key):  # as models/grad_error.h's grad_group
    parts = key.split(".")
    if re.fullmatch(r"l\d+", parts[0]):
        parts = parts[1:]
    return ".".join(p for p in parts if not p.isdigit())


o32, l32, g32 = one_pass(False)
o16, l16, g16 = one_pass(True)
total = float(torch.sqrt(sum(g.norm() ** 2 for g in g32.values())))
kept = [k for k in g32 if float(g32[k].norm()) >= 1e-6 * total]
groups = {}
for k in g32:
    groups.setdefault(group(k), []).append(k)
rep = {"model": "official ctrgcn, PyTorch %s autocast" % torch.__version__, "precision": "bf16",
       "logits_rel_error": rel(o16, o32), "loss_fp32": l32, "loss": l16,
       "all_rel_error": rel(torch.cat([g16[k].flatten() for k in kept]), torch.cat([g32[k].flatten() for k in kept])),
       "excluded_zero_grad": len(g32) - len(kept), "groups": []}
for name in sorted(groups):
    ks = groups[name]
    p = torch.cat([g16[k].flatten() for k in ks])
    q = torch.cat([g32[k].flatten() for k in ks])
    rep["groups"].append({"group": name, "tensors": len(ks), "fp32_norm": float(q.norm()), "rel_error": rel(p, q),
                          "zero_gradient": float(q.norm()) < 1e-6 * total})
with open(os.path.join(out, "official.json"), "w") as f:
    json.dump(rep, f, indent=1)
print(json.dumps({k: rep[k] for k in rep if k != "groups"}))
