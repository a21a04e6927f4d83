#!/usr/bin/env python3
"""The co-occurrence test (src/train/select/cooccurrence_rate.h) with a flip pattern estimated from
the data, for asymmetric noise (numpy; a diagnostic for docs/pretrain.md, not used by the pipeline).

The shipped test deconvolves the own-label x neighbour-label co-occurrence M with the symmetric
transition matrix. Here the flip pattern comes from the direction of the disagreements: D[l][m]
counts the samples labelled l whose k neighbours' majority label is m; a class t whose samples
were flipped to l adds to D[l][t] but not to D[t][l], while confusable classes add to both, so
P[t] = max(D[.][t] - D[t][.], 0), normalised, is the estimated partner distribution of class t.
For each mixture Q = lam P + (1 - lam) U (U: the symmetric pattern) the rate is the largest r at
which no class pair of T^-T M T^-1 (T = (1 - r) I + r Q) is significantly negative (bootstrap sd,
Bonferroni over the pairs, as shipped); the estimate is the largest over lam.

Usage: flip_pattern_rate.py --dataset data/nw-ucla --embedding E.npy [--k 20] LABELS [...]
       (E.npy: `noiseerasar eval --knn --embedding-out`; LABELS: names under DATASET/labels/)"""
import argparse
from statistics import NormalDist

import numpy as np

from knn_noise_rate_analysis import neighbours


def cooccurrence(own, cnt, w, C):
    M = np.zeros((C, C))
    np.add.at(M, own, w[:, None] * cnt)
    M /= M.sum()
    return (M + M.T) / 2


def flip_pattern(own, cnt, C):
    Dm = np.zeros((C, C))
    np.add.at(Dm, (own, cnt.argmax(1)), 1)  # [label][neighbours' majority]
    F = np.maximum(Dm.T - Dm, 0)
    np.fill_diagonal(F, 0)
    U = (1 - np.eye(C)) / (C - 1)
    return np.array([F[t] / F[t].sum() if F[t].sum() > 0 else U[t] for t in range(C)])


def estimate(own, cnt, C, lams, B=200, seed=1, step=0.005):
    N = len(own)
    rng = np.random.default_rng(seed)
    Ms = np.array([cooccurrence(own, cnt, np.ones(N), C)] +
                  [cooccurrence(own, cnt, np.bincount(rng.integers(0, N, N), minlength=N).astype(float), C)
                   for _ in range(B)])
    P = flip_pattern(own, cnt, C)
    U = (1 - np.eye(C)) / (C - 1)
    iu = np.triu_indices(C, 1)
    zc = NormalDist().inv_cdf(1 - 0.05 / len(iu[0]))
    out = {}
    for lam in lams:
        Q = lam * P + (1 - lam) * U
        r = last = 0.0
        while r <= 0.98 * (C - 1) / C:
            T = (1 - r) * np.eye(C) + r * Q
            if abs(np.linalg.det(T)) < 1e-6:
                break
            Ti = np.linalg.inv(T)
            X = np.einsum("ji,bjk,kl->bil", Ti, Ms, Ti)[:, iu[0], iu[1]]
            if np.any(X[0] / np.maximum(X[1:].std(0, ddof=1), 1e-300) < -zc):
                break
            last, r = r, r + step
        out[lam] = last
    return out, P


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--embedding", required=True)
    ap.add_argument("--k", type=int, default=20)
    ap.add_argument("labels", nargs="+")
    a = ap.parse_args()
    truth = np.load(f"{a.dataset}/train_label.npy")
    C = int(truth.max()) + 1
    nb = neighbours(np.load(a.embedding), a.k)
    lams = [0, 0.25, 0.5, 0.75, 1.0]
    for name in a.labels:
        lab = np.load(f"{a.dataset}/labels/{name}.npy")
        cnt = np.stack([np.bincount(r, minlength=C) for r in lab[nb]]).astype(float)
        est, P = estimate(lab, cnt, C, lams)
        print(f"{name}: realised {(lab != truth).mean():.3f}; by lam " +
              " ".join(f"{l}: {v:.3f}" for l, v in est.items()) +
              f"; estimate {max(est.values()):.3f}; partners {np.argmax(P, 1).tolist()}", flush=True)


if __name__ == "__main__":
    main()
