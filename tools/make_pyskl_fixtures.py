#!/usr/bin/python3
"""Writes the pyskl annotation fixtures of tests/import/data/pyskl/ with Python's own pickle and
numpy (the format's own tools: pyskl / mmcv dump with pickle), and the arrays `prepare pyskl` must
produce from them, computed here by a numpy restatement of the documented rules (docs/importers.md):
persons ranked by mean keypoint_score (stable), 2D normalised by img_shape as pyskl's
PreNormalize2D, keypoint_score appended as the last channel, (C, T, V, M) zero-padded to the
longest sample. Run: /usr/bin/python3 tools/make_pyskl_fixtures.py tests/import/data/pyskl
"""
import os
import pickle
import sys

import numpy as np


def ntu3d():
    rng = np.random.default_rng(7)
    anns = []
    for k, (m, t, label) in enumerate([(1, 5, 0), (2, 7, 2), (1, 4, 1)]):
        anns.append(dict(frame_dir=f"S001C001P00{k + 1}R001A00{label + 1}", label=label if k != 1 else np.int64(label),
                         total_frames=t, keypoint=rng.standard_normal((m, t, 25, 3)).astype(np.float32)))
    split = {"xsub_train": [anns[0]["frame_dir"], anns[1]["frame_dir"]], "xsub_val": [anns[2]["frame_dir"]]}
    return dict(split=split, annotations=anns)


def coco2d():
    rng = np.random.default_rng(11)
    anns = []
    for k, (m, t, label) in enumerate([(3, 6, 1), (1, 3, 0), (2, 5, 1)]):
        kp = (rng.uniform(0, 1, (m, t, 17, 2)) * np.array([1920, 1080])).astype(np.float16)
        score = rng.uniform(0, 1, (m, t, 17)).astype(np.float16)
        anns.append(dict(frame_dir=f"clip{k}", label=label, total_frames=t, img_shape=(1080, 1920),
                         original_shape=(1080, 1920), keypoint=kp, keypoint_score=score))
    split = {"train": ["clip0", "clip2"], "val": ["clip1"]}
    return dict(split=split, annotations=anns)


def expected(data, splits, persons=2, normalize=True, score=True):
    anns = {a["frame_dir"]: a for a in data["annotations"]}
    chosen = [[anns[n] for n in data["split"][s]] for s in splits]
    T = max(a["keypoint"].shape[1] for group in chosen for a in group)
    out = []
    for group in chosen:
        arrs = []
        for a in group:
            kp = a["keypoint"].astype(np.float32)
            m, t, v, c = kp.shape
            sc = a.get("keypoint_score")
            sc = None if sc is None else sc.astype(np.float32)
            order = np.arange(m) if sc is None else np.argsort(-sc.reshape(m, -1).astype(np.float64).mean(axis=1), kind="stable")
            order = order[:persons]
            if normalize and c == 2:
                h, w = a["img_shape"]
                kp[..., 0] = ((kp[..., 0].astype(np.float64) - w / 2) / (w / 2)).astype(np.float32)
                kp[..., 1] = ((kp[..., 1].astype(np.float64) - h / 2) / (h / 2)).astype(np.float32)
            feats = kp if (sc is None or not score) else np.concatenate([kp, sc[..., None]], -1)
            x = np.zeros((feats.shape[-1], T, v, persons), np.float32)
            for slot, p in enumerate(order):
                x[:, :t, :, slot] = feats[p].transpose(2, 0, 1)
            arrs.append(x)
        out.append(np.stack(arrs))
    return out


def synthetic2d(n_per_class=16, classes=4, frames=16):
    """A learnable 2D COCO-17 set for the end-to-end test: class c moves the wrists in a class-own
    rhythm and shifts the whole body by c; float16 keypoints + scores, as the HRNet files."""
    rng = np.random.default_rng(3)
    base = rng.uniform(0.3, 0.7, (17, 2))
    anns, train, val = [], [], []
    for c in range(classes):
        for k in range(n_per_class):
            t = np.arange(frames)[:, None]
            kp = np.repeat(base[None], frames, 0) + 0.02 * rng.standard_normal((frames, 17, 2))
            kp[:, :, 0] += 0.08 * c
            kp[:, 9:11, 1] += 0.1 * np.sin(2 * np.pi * (c + 1) * t / frames)
            kp = (kp * np.array([1920, 1080]))[None].astype(np.float16)
            score = rng.uniform(0.5, 1.0, (1, frames, 17)).astype(np.float16)
            name = f"c{c}_{k:02d}"
            anns.append(dict(frame_dir=name, label=c, total_frames=frames, img_shape=(1080, 1920),
                             keypoint=kp, keypoint_score=score))
            (val if k % 4 == 0 else train).append(name)
    return dict(split=dict(train=train, val=val), annotations=anns)


class BadArray:
    """Pickles as a numpy array whose declared shape needs more bytes than it holds."""

    def __reduce__(self):
        from numpy.core.multiarray import _reconstruct
        return (_reconstruct, (np.ndarray, (0,), b"b"), (1, (1, 4, 17, 2), np.dtype("float32"), False, b"\0" * 16))


def main(out):
    os.makedirs(out, exist_ok=True)
    n3 = ntu3d()
    with open(f"{out}/ntu3d_p2.pkl", "wb") as f:
        pickle.dump(n3, f, protocol=2)
    for name, arr in zip(["train", "test"], expected(n3, ["xsub_train", "xsub_val"])):
        np.save(f"{out}/ntu3d_expected_{name}.npy", arr)
    c2 = coco2d()
    for proto in (4, 5):
        with open(f"{out}/coco2d_p{proto}.pkl", "wb") as f:
            pickle.dump(c2, f, protocol=proto)
    for name, arr in zip(["train", "test"], expected(c2, ["train", "val"])):
        np.save(f"{out}/coco2d_expected_{name}.npy", arr)
    with open(f"{out}/synthetic2d.pkl", "wb") as f:
        pickle.dump(synthetic2d(), f, protocol=4)
    # hostile files
    raw = open(f"{out}/coco2d_p4.pkl", "rb").read()
    open(f"{out}/truncated.pkl", "wb").write(raw[: len(raw) // 2])
    bad = coco2d()
    bad["annotations"][1]["keypoint"] = BadArray()
    with open(f"{out}/short_array.pkl", "wb") as f:
        pickle.dump(bad, f, protocol=4)
    bad = coco2d()
    bad["annotations"][2]["keypoint"] = bad["annotations"][2]["keypoint"][:, :, :16]
    bad["annotations"][2]["keypoint_score"] = bad["annotations"][2]["keypoint_score"][:, :, :16]
    with open(f"{out}/joint_count.pkl", "wb") as f:
        pickle.dump(bad, f, protocol=4)
    bad = coco2d()
    bad["annotations"][2]["label"] = 5
    with open(f"{out}/label_range.pkl", "wb") as f:
        pickle.dump(bad, f, protocol=4)
    with open(f"{out}/classes2.txt", "w") as f:
        f.write("stand\nwave\n")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/import/data/pyskl")
