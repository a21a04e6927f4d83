#!/usr/bin/env python3
"""Trains the official CTR-GCN (model/ctrgcn.py and feeders/feeder_ucla.py of a CTR-GCN checkout,
imported unchanged; not part of this repository) on NW-UCLA with the official recipe of
config/ucla/default.yaml and main.py (SGD momentum 0.9 Nesterov, lr 0.1 with a 5-epoch linear
warm-up then x0.1 at each step, weight decay 1e-4, batch 16, test batch 64, seed 1), with the
epochs, steps and repeat of our fidelity recipe (configs/nw-ucla-ce-30ep.json: 30 epochs, step
23, repeat 1) and optionally under PyTorch's own bf16 autocast on the CPU (torch.autocast; the
loss in fp32). Prints one JSON line per epoch (train loss, test top-1, seconds) and writes them to
--out. Beside `noiseerasar train --config configs/nw-ucla-ce-30ep.json [--precision bf16]`, it says
whether a bf16 accuracy cost is ours or bf16 training's (docs/perf.md).

    cd CTR-GCN && ln -s /path/to/nw-ucla/all_sqe data/NW-UCLA/all_sqe   # the feeder reads data/NW-UCLA/all_sqe/
    /usr/bin/python3 /path/to/tools/train_official_ctrgcn.py --repo . --threads 1 [--autocast] --out log.jsonl

Differences from main.py, none of which changes the numbers' meaning: CPU instead of CUDA,
num_workers 0 (the feeder's random draws then come from this process's seeded generators), and
numpy's removed np.int aliased to int so that the feeder's test branch runs on numpy >= 1.24.
Needs PyTorch (Debian: python3-torch) and numpy.
"""
import argparse
import json
import os
import random
import sys
import time

import numpy as np
import torch

ap = argparse.ArgumentParser()
ap.add_argument("--repo", required=True, help="CTR-GCN checkout, with data/NW-UCLA/all_sqe beside it")
ap.add_argument("--threads", type=int, default=1)
ap.add_argument("--epochs", type=int, default=30)
ap.add_argument("--steps", type=int, nargs="*", default=[23])
ap.add_argument("--repeat", type=int, default=1)
ap.add_argument("--seed", type=int, default=1)
ap.add_argument("--autocast", action="store_true", help="bf16 autocast on the CPU (torch.autocast)")
ap.add_argument("--out", required=True, help="JSON lines, one per epoch")
a = ap.parse_args()

if not hasattr(np, "int"):
    np.int = int  # feeder_ucla's test branch uses the alias numpy 1.24 removed
os.chdir(a.repo)
sys.path.insert(0, os.getcwd())
from feeders.feeder_ucla import Feeder  # noqa: E402  (the official files, unchanged)
from model.ctrgcn import Model  # noqa: E402

torch.set_num_threads(a.threads)
random.seed(a.seed)
np.random.seed(a.seed)
torch.manual_seed(a.seed)

train = Feeder("joint", "train", repeat=a.repeat, random_choose=True, window_size=52)
test = Feeder("joint", "val")
g = torch.Generator()
g.manual_seed(a.seed)
train_loader = torch.utils.data.DataLoader(train, batch_size=16, shuffle=True, num_workers=0, drop_last=True,
                                           generator=g)
test_loader = torch.utils.data.DataLoader(test, batch_size=64, shuffle=False, num_workers=0)
model = Model(num_class=10, num_point=20, num_person=1, graph="graph.ucla.Graph",
              graph_args={"labeling_mode": "spatial"})
base_lr, warmup = 0.1, 5
opt = torch.optim.SGD(model.parameters(), lr=base_lr, momentum=0.9, nesterov=True, weight_decay=1e-4)
loss_fn = torch.nn.CrossEntropyLoss()


def autocast():
    return torch.autocast("cpu", dtype=torch.bfloat16, enabled=a.autocast)


def lr_at(epoch):  # main.py's adjust_learning_rate
    if epoch < warmup:
        return base_lr * (epoch + 1) / warmup
    return base_lr * 0.1 ** sum(epoch >= s for s in a.steps)


with open(a.out + ".tmp", "w") as log:
    for epoch in range(a.epochs):
        for p in opt.param_groups:
            p["lr"] = lr_at(epoch)
        model.train()
        t0, losses = time.perf_counter(), []
        for x, y, _ in train_loader:
            with autocast():
                out = model(x.float())
            loss = loss_fn(out.float(), y.long())
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
        t_train = time.perf_counter() - t0
        model.eval()
        right = 0
        with torch.no_grad(), autocast():
            for x, y, _ in test_loader:
                right += (model(x.float()).float().argmax(1) == y.long()).sum().item()
        rec = {"epoch": epoch + 1, "lr": lr_at(epoch), "train_loss": float(np.mean(losses)),
               "test_top1": right / len(test), "train_s": t_train, "autocast": a.autocast, "threads": a.threads}
        print(json.dumps(rec), flush=True)
        log.write(json.dumps(rec) + "\n")
        log.flush()
os.replace(a.out + ".tmp", a.out)
