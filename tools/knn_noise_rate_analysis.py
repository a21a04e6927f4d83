#!/usr/bin/env python3
"""Why a kNN noise-rate estimate is biased on a weak encoder: neighbourhood purity against the
estimates (analysis only, numpy; docs/pretrain.md "Why the estimate misses").

  noiseerasar eval --knn --config ENC/config.json --ckpt ENC/encoder.pt --embedding-out emb_joint.npy
  tools/knn_noise_rate_analysis.py --dataset data/nw-ucla --labels symmetric-0.2-seed1,... \
      --embedding joint=emb_joint.npy --embedding bone=emb_bone.npy

Per embedding and label file: the k-NN purity against the TRUE labels (the share of a sample's
nearest neighbours of its own true class, k = 1, 2, 5, 20: a user never has this), the
deconvolution estimate (the largest symmetric rate at which the q-quantile of the off-diagonal
entries of T^-1 M T^-1 is >= 0, M the own-label x neighbour-label co-occurrence) at q = 0.1 / 0.5,
and the third-order estimate (HOC, Zhu et al. 2021) on the triplet (sample, 1st, 2nd neighbour)
under the symmetric model, the true-class patterns of the triplet free except all-three-different.
"""
import argparse
import json
import pathlib

import numpy as np


def neighbours(emb, k):
    e = emb / np.linalg.norm(emb, axis=1, keepdims=True)
    s = e @ e.T
    np.fill_diagonal(s, -np.inf)
    return np.argsort(-s, axis=1, kind="stable")[:, :k]


def deconvolution(own, nb_labels, C, q):
    M = np.zeros((C, C))
    for j in range(nb_labels.shape[1]):
        np.add.at(M, (own, nb_labels[:, j]), 1)
    M /= M.sum()
    M = (M + M.T) / 2
    off = ~np.eye(C, dtype=bool)
    I, J = np.eye(C), np.ones((C, C))

    def score(r):
        A = (I - r / (C - 1) * J) / (1 - r * C / (C - 1))
        v = np.sort((A @ M @ A)[off])
        return v[max(1, int(q * C * (C - 1))) - 1]

    lo, hi = 0.0, 0.98 * (C - 1) / C
    if score(0) < 0:
        return 0.0
    if score(hi) >= 0:
        return hi
    for _ in range(50):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if score(mid) >= 0 else (lo, mid)
    return lo


def hoc_symmetric(a, b, c, C):
    p_ab, p_ac, p_bc = np.mean(a == b), np.mean(a == c), np.mean(b == c)
    p_abc = np.mean((a == b) & (b == c))
    best = None
    for r in np.linspace(0, 0.89, 446):
        beta = 1 - r * C / (C - 1)
        base = (1 - beta ** 2) / C
        x = [(p - base) / beta ** 2 for p in (p_ab, p_ac, p_bc)]  # P(true classes equal) per pair
        s3 = (sum(x) - 1) / 2  # all three of one class (patterns sum to 1, none all-different)
        two = sum(x) - 3 * s3
        e, o = 1 - r, r / (C - 1)
        pred = s3 * (e ** 3 + (C - 1) * o ** 3) + two * (e * e * o + o * o * e + (C - 2) * o ** 3)
        err = (pred - p_abc) ** 2 + (1.0 if min([s3] + [xx - s3 for xx in x]) < -0.02 else 0.0)
        if best is None or err < best[0]:
            best = (err, r)
    return best[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--labels", required=True, help="comma-separated label-file names (labels/NAME.npy)")
    ap.add_argument("--embedding", action="append", required=True, help="NAME=FILE.npy (training split order)")
    ap.add_argument("--k", type=int, default=20)
    a = ap.parse_args()
    ds = pathlib.Path(a.dataset)
    truth = np.load(ds / "train_label.npy")
    C = len(json.loads((ds / "meta.json").read_text())["class_names"])
    embs = dict(e.split("=", 1) for e in a.embedding)
    print("| labels | realised | embedding | purity@1 / 2 / 5 / 20 | deconv q0.1 / q0.5 | HOC |")
    print("|---|---:|---|---|---|---:|")
    nbs = {}
    for name, f in embs.items():
        emb = np.load(f)
        if emb.shape[0] != truth.shape[0]:
            raise SystemExit(f"{f}: {emb.shape[0]} rows, the training split has {truth.shape[0]}")
        nbs[name] = neighbours(emb, a.k)
    for lf in a.labels.split(","):
        own = np.load(ds / "labels" / f"{lf}.npy")
        real = float(np.mean(own != truth))
        for name, nb in nbs.items():
            pur = [np.mean(truth[nb[:, :k]] == truth[:, None]) for k in (1, 2, 5, a.k)]
            nbl = own[nb]
            d1, d5 = deconvolution(own, nbl, C, 0.1), deconvolution(own, nbl, C, 0.5)
            h = hoc_symmetric(own, nbl[:, 0], nbl[:, 1], C)
            print(f"| {lf} | {real:.3f} | {name} | {' / '.join(f'{p:.2f}' for p in pur)} | {d1:.3f} / {d5:.3f} | {h:.3f} |")


if __name__ == "__main__":
    main()
