#!/usr/bin/env python3
"""Variants of the co-occurrence test (src/train/select/cooccurrence_rate.h) on small sets, a
diagnostic for docs/pretrain.md "The co-occurrence test" (numpy; not used by the pipeline):

  shipped  the pipeline's rule in numpy (bootstrap sd, Bonferroni over the class pairs)
  c0=X     a continuity correction: X flipped samples' worth of variance, X ((1 - r) / N)^2,
           added to every pair's bootstrap variance, so a pair without flips is not certain
  pooled   the chi-bar-squared statistic of all pairs' negative z, with the Poisson floor's
           variance (each flipped sample carrying all its neighbour pairs)

Usage: cooccurrence_variants.py --embedding E.npy --truth train_label.npy [--c0 0.25 --c0 1]
       LABELS.npy [...]   (E.npy: `noiseerasar eval --knn --embedding-out`)"""
import argparse

import numpy as np
from scipy.special import comb
from scipy.stats import chi2, norm

from knn_noise_rate_analysis import neighbours


def neighbour_counts(nb, lab, C):
    """How many of each sample's neighbours nb carry each label (N x C)."""
    return np.stack([np.bincount(r, minlength=C) for r in lab[nb]]).astype(float)


def cooccurrence(cnt, own, C, w):
    M = np.zeros((C, C))
    np.add.at(M, own, w[:, None] * cnt)
    M /= M.sum()
    return (M + M.T) / 2


def orthant_critical(P, size=0.05):
    weights = comb(P, np.arange(P + 1)) / 2.0 ** P

    def p_value(s):
        return weights[0] * float(s <= 0) + sum(weights[j] * chi2.sf(s, j) for j in range(1, P + 1))

    lo, hi = 0.0, 500.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if p_value(mid) > size else (lo, mid)
    return hi


def estimate(cnt, own, C, mode, c0=0.0, B=200, seed=1, step=0.002):
    N = len(own)
    rng = np.random.default_rng(seed)
    Ms = [cooccurrence(cnt, own, C, np.ones(N))]
    for _ in range(B):
        Ms.append(cooccurrence(cnt, own, C, np.bincount(rng.integers(0, N, N), minlength=N).astype(float)))
    Ms = np.array(Ms)
    iu = np.triu_indices(C, 1)
    P = len(iu[0])
    E = Ms[:, iu[0], iu[1]]
    rows = Ms.sum(2)
    ms = rows[:, iu[0]] + rows[:, iu[1]]
    zc = norm.isf(0.05 / P)
    scrit = orthant_critical(P) if mode == 'pooled' else None
    r, last, top = 0.0, 0.0, 0.98 * (C - 1) / C
    while r <= top:
        beta = r / (C - 1)
        X = E - beta * ms + beta ** 2
        var = X[1:].var(0, ddof=1)
        if mode == 'pooled':
            var = var + np.maximum(beta * ms[0] - beta ** 2, 0) * (1 - r) / N
        else:
            var = var + c0 * ((1 - r) / N) ** 2
        z = X[0] / np.sqrt(np.maximum(var, 1e-300))
        bad = (np.minimum(z, 0) ** 2).sum() > scrit if mode == 'pooled' else np.any(z < -zc)
        if bad:
            return last
        last, r = r, r + step
    return last


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--embedding', required=True)
    ap.add_argument('--truth', required=True)
    ap.add_argument('--k', type=int, default=20)
    ap.add_argument('--c0', type=float, action='append', default=[])
    ap.add_argument('labels', nargs='+')
    a = ap.parse_args()
    y = np.load(a.truth)
    C = int(y.max()) + 1
    nb = neighbours(np.load(a.embedding), a.k)
    modes = [('shipped', 0.0)] + [(f'c0={c}', c) for c in a.c0] + [('pooled', 0.0)]
    print('labels | realised | ' + ' | '.join(m for m, _ in modes))
    for f in a.labels:
        lab = np.load(f)
        cnt = neighbour_counts(nb, lab, C)
        vals = [estimate(cnt, lab, C, 'pooled' if m == 'pooled' else 'wald', c0) for m, c0 in modes]
        print(f'{f} | {(lab != y).mean():.3f} | ' + ' | '.join(f'{v:.3f}' for v in vals), flush=True)


if __name__ == '__main__':
    main()
