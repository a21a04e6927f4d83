#!/usr/bin/env python3
"""Times the official CTR-GCN model (model/ctrgcn.py of a CTR-GCN checkout, imported unchanged; not
part of this repository) the way `noiseerasar bench` times ours: eval forwards under
inference_mode and training steps (forward, cross-entropy, backward, SGD-Nesterov) on seeded
random input after warm-up steps, optionally under torch.autocast('cpu', torch.bfloat16). Prints
one JSON object per mode (samples/s, ms/step, peak RSS of the process so far).

    /usr/bin/python3 tools/bench_official_ctrgcn.py --repo CTR-GCN --batch 16 --threads 2 [--autocast] [--mode train]

Needs PyTorch (Debian: python3-torch) and numpy.
"""
import argparse
import json
import resource
import sys
import time

import torch

ap = argparse.ArgumentParser()
ap.add_argument("--repo", required=True, help="CTR-GCN checkout (holds model/ctrgcn.py and graph/)")
ap.add_argument("--batch", type=int, default=16)
ap.add_argument("--frames", type=int, default=64)
ap.add_argument("--persons", type=int, default=2)
ap.add_argument("--classes", type=int, default=60)
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--steps", type=int, default=3)
ap.add_argument("--warmup", type=int, default=3)
ap.add_argument("--mode", choices=["infer", "train", "both"], default="both")
ap.add_argument("--autocast", action="store_true", help="bf16 autocast on the CPU (torch.autocast)")
a = ap.parse_args()

sys.path.insert(0, a.repo)
from model.ctrgcn import Model  # noqa: E402  (the official file, unchanged)

torch.set_num_threads(a.threads)
torch.manual_seed(1)
model = Model(num_class=a.classes, num_point=25, num_person=a.persons, graph="graph.ntu_rgb_d.Graph",
              graph_args={"labeling_mode": "spatial"}, in_channels=3)
x = torch.randn(a.batch, 3, a.frames, 25, a.persons)
y = torch.randint(a.classes, (a.batch,))


def autocast():
    return torch.autocast("cpu", dtype=torch.bfloat16, enabled=a.autocast)


def peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def timed(mode, step):
    for _ in range(a.warmup):
        step()
    t0 = time.perf_counter()
    for _ in range(a.steps):
        step()
    s = (time.perf_counter() - t0) / a.steps
    print(json.dumps({"model": "official ctrgcn", "mode": mode, "batch": a.batch, "frames": a.frames,
                      "persons": a.persons, "threads": torch.get_num_threads(),
                      "precision": "bf16 autocast" if a.autocast else "fp32", "samples_per_s": a.batch / s,
                      "ms_per_step": 1000 * s, "peak_rss_mb": peak_rss_mb(), "torch": torch.__version__}),
          flush=True)


if a.mode != "train":
    model.eval()

    def infer():
        with torch.inference_mode(), autocast():
            model(x)
    timed("infer", infer)
if a.mode != "infer":
    model.train()
    opt = torch.optim.SGD(model.parameters(), lr=0.01, momentum=0.9, nesterov=True, weight_decay=4e-4)

    def train():
        opt.zero_grad()
        with autocast():
            out = model(x)
        loss = torch.nn.functional.cross_entropy(out.float(), y)
        loss.backward()
        opt.step()
    timed("train", train)
