#!/usr/bin/env python3
"""Two label-free noise-rate estimates that do NOT assume symmetric noise, measured against the
realised rate (a diagnostic for docs/pretrain.md "Asymmetric noise: what else was tried"; not
used by the pipeline):

  hoc    HOC (Zhu, Song, Liu, ICML 2021): fit p and a full C x C transition T to the first-,
         second- and third-order consensus of each sample's label and its two nearest
         neighbours' labels (assumes the three share the true class), rate = 1 - sum_c p_c T_cc.
  core   anchor points: among the densest samples (mean cosine to the k neighbours; the top
         10 / 25 / 50 / 100%), the share whose own label differs from the neighbours' majority.

Usage: anchor_estimates.py --embedding E.npy --truth train_label.npy LABELS.npy [LABELS.npy ...]
(E.npy: `noiseerasar eval --knn --embedding-out`, rows in training split order.)"""
import argparse

import numpy as np
from scipy.optimize import minimize

from knn_noise_rate_analysis import neighbours


def density(emb, nb):
    """Each sample's mean cosine similarity to its neighbours nb."""
    e = emb / np.linalg.norm(emb, axis=1, keepdims=True)
    return np.einsum('nd,nkd->n', e, e[nb]) / nb.shape[1]


def hoc(lab, nb, C):
    Y = np.eye(C)[lab]
    N = len(lab)
    c1 = Y.mean(0)
    c2 = (np.einsum('na,nb->ab', Y, Y[nb[:, 0]]) + np.einsum('na,nb->ab', Y, Y[nb[:, 1]])) / (2 * N)
    c3 = np.einsum('na,nb,nd->abd', Y, Y[nb[:, 0]], Y[nb[:, 1]]) / N

    def unpack(x):
        p = np.exp(x[:C] - x[:C].max())
        L = x[C:].reshape(C, C)
        T = np.exp(L - L.max(1, keepdims=True))
        return p / p.sum(), T / T.sum(1, keepdims=True)

    def loss(x):
        p, T = unpack(x)
        return (((c1 - T.T @ p) ** 2).sum() + ((c2 - np.einsum('c,ca,cb->ab', p, T, T)) ** 2).sum()
                + ((c3 - np.einsum('c,ca,cb,cd->abd', p, T, T, T)) ** 2).sum())

    x0 = np.concatenate([np.zeros(C), (np.eye(C) * 3).ravel()])
    p, T = unpack(minimize(loss, x0, method='L-BFGS-B', options={'maxiter': 3000}).x)
    return 1 - (p * np.diag(T)).sum()


def core(lab, nb, dens, C, fractions=(0.1, 0.25, 0.5, 1.0)):
    maj = np.array([np.bincount(r, minlength=C).argmax() for r in lab[nb]])
    order = np.argsort(-dens)
    return [1 - (lab[order[:int(f * len(lab))]] == maj[order[:int(f * len(lab))]]).mean() for f in fractions]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--embedding', required=True)
    ap.add_argument('--truth', required=True)
    ap.add_argument('--k', type=int, default=20)
    ap.add_argument('labels', nargs='+')
    a = ap.parse_args()
    y = np.load(a.truth)
    C = int(y.max()) + 1
    emb = np.load(a.embedding)
    nb2 = neighbours(emb, 2)
    nbk = neighbours(emb, a.k)
    dens = density(emb, nbk)
    print(f'purity of the {a.k} neighbours: all {(y[nbk] == y[:, None]).mean():.2f}')
    print('labels | realised | hoc | core top 10 / 25 / 50 / 100%')
    for f in a.labels:
        lab = np.load(f)
        cr = ' / '.join(f'{v:.3f}' for v in core(lab, nbk, dens, C))
        print(f'{f} | {(lab != y).mean():.3f} | {hoc(lab, nb2, C):.3f} | {cr}', flush=True)


if __name__ == '__main__':
    main()
