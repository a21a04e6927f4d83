#!/usr/bin/env python3
"""How well the label-free embedding can correct noisy labels (analysis only, numpy; issue 29,
docs/pretrain.md "Relabelling by label propagation").

  noiseerasar eval --knn --config ENC/config.json --ckpt ENC/encoder.pt --embedding-out emb_joint.npy
  tools/knn_relabel_analysis.py --dataset data/nw-ucla --labels symmetric-0.5-seed1,symmetric-0.8-seed1 \
      --embedding joint=emb_joint.npy [--embedding bone=...]

Per label file and embedding (and "all": the modalities' propagated label shares averaged), the
share of training samples whose corrected label is their TRUE class (a user never has the truth;
it is read here only to report): the given labels themselves, a weighted kNN vote (k = 20, 50,
100), and label propagation on the kNN graph (Zhou et al. 2004 as used by Iscen et al. 2019:
k = 50 neighbours, weights s^3 of the cosine similarity, symmetric normalisation, alpha = 0.99;
the literature's defaults, not tuned here), with the accuracy of its most confident half.
"""
import argparse
import json
import pathlib

import numpy as np


def knn_graph(emb, k):
    e = emb / np.linalg.norm(emb, axis=1, keepdims=True)
    s = e @ e.T
    np.fill_diagonal(s, -np.inf)
    nb = np.argsort(-s, axis=1, kind="stable")[:, :k]
    w = np.take_along_axis(s, nb, axis=1)
    return nb, np.clip(w, 0, None)


def knn_vote(nb, w, own, C, k):
    out = np.zeros((own.shape[0], C))
    for j in range(k):
        np.add.at(out, (np.arange(own.shape[0]), own[nb[:, j]]), w[:, j])
    return out


def loo_propagate(nb, w, own, C, k, alpha, gamma=3):
    """Leave-one-out shares: (R Y) - diag(R) Y, R = (I - alpha S)^-1 (select/label_propagation.h)."""
    N = own.shape[0]
    W = np.zeros((N, N))
    rows = np.repeat(np.arange(N), k)
    W[rows, nb[:, :k].ravel()] = (np.clip(w[:, :k], 0, None) ** gamma).ravel()
    W = W + W.T
    d = W.sum(1)
    d[d == 0] = 1
    S = W / np.sqrt(d)[:, None] / np.sqrt(d)[None, :]
    R = np.linalg.inv(np.eye(N) - alpha * S)
    np.fill_diagonal(R, 0)
    F = np.clip(R @ np.eye(C)[own], 0, None)
    return F / np.maximum(F.sum(1, keepdims=True), 1e-12)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--labels", required=True, help="comma-separated label-file names (labels/NAME.npy)")
    ap.add_argument("--embedding", action="append", required=True, help="NAME=FILE.npy (training split order)")
    a = ap.parse_args()
    ds = pathlib.Path(a.dataset)
    truth = np.load(ds / "train_label.npy")
    C = len(json.loads((ds / "meta.json").read_text())["class_names"])
    graphs = {}
    for spec in a.embedding:
        name, f = spec.split("=", 1)
        emb = np.load(f)
        if emb.shape[0] != truth.shape[0]:
            raise SystemExit(f"{f}: {emb.shape[0]} rows, the training split has {truth.shape[0]}")
        graphs[name] = knn_graph(emb, 100)
    print("| labels | embedding | given | kNN k=20 / 50 / 100 | LOO propagation (chosen) | its top half |")
    print("|---|---|---:|---|---:|---:|")
    for lf in a.labels.split(","):
        own = np.load(ds / "labels" / f"{lf}.npy")
        given = np.mean(own == truth)
        props = []
        for name, (nb, w) in graphs.items():
            votes = [np.mean(knn_vote(nb, w, own, C, k).argmax(1) == truth) for k in (20, 50, 100)]
            grid = {(k, al): loo_propagate(nb, w, own, C, k, al) for k in (10, 20, 50) for al in (0.5, 0.9, 0.99)}
            props.append(grid)
            row(lf, name, given, votes, choose(grid, own), truth)
        if len(props) > 1:
            row(lf, "all", given, None, choose({key: np.mean([p[key] for p in props], axis=0) for key in props[0]}, own), truth)


def choose(grid, own):
    return max(grid.values(), key=lambda F: np.mean(F.argmax(1) == own))


def row(lf, name, given, votes, F, truth):
    pred, conf = F.argmax(1), F.max(1)
    top = conf >= np.median(conf)
    v = " / ".join(f"{x:.3f}" for x in votes) if votes else "-"
    print(f"| {lf} | {name} | {given:.3f} | {v} | {np.mean(pred == truth):.3f} | {np.mean(pred[top] == truth[top]):.3f} |")


if __name__ == "__main__":
    main()
