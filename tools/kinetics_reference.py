#!/usr/bin/python3
"""A numpy restatement of ST-GCN's Kinetics-skeleton feeder rules (mmskeleton
deprecated/origin_stgcn_repo/feeder/feeder_kinetics.py), the yardstick of `prepare kinetics-skeleton`.

Usage: tools/kinetics_reference.py ROOT OUT.npz [--labels FILE.json ...] [--max-frames 300] [--persons 2]

ROOT holds train/ (or kinetics_train/) and val/ (or kinetics_val/) with <id>.json clips. OUT.npz
gets `data` float32 (N, 3, T, 18, M) and `label` int64 (N,) (the ids are printed), N = the train clips
sorted by id, then the val clips sorted by id (the importer's order), each filled as the feeder does:
a float64 (3, T, 18, 5) array written at row frame_index by the first 5 persons of each frame,
x and y minus 0.5, x = y = 0 where the score is 0, then per frame the persons ordered by their
summed score, descending (a stable sort: ties keep the earlier person), the first M kept, cast to
float32. Clips with has_skeleton false in a label file are left out; a clip in no label file keeps
its own label_index. It also checks that the feeder's own argsort (numpy's default kind) and a
sequential sum over the joints give the same order, and prints the frames with tied persons.
Standard library + numpy; run with /usr/bin/python3.
"""
import argparse
import json
import os

import numpy as np

SLOTS, JOINTS = 5, 18


def split_dirs(root):
    out = []
    for split, names in (("train", ("train", "kinetics_train")), ("test", ("val", "kinetics_val"))):
        found = [os.path.join(root, n) for n in names if os.path.isdir(os.path.join(root, n))]
        if len(found) > 1:
            raise SystemExit(f"{root}: both {names[0]}/ and {names[1]}/ exist")
        out.append((split, found[0] if found else None))
    return out


def fill(clip, T):
    """The feeder's float64 (C, T, V, num_person_in) array before centring."""
    a = np.zeros((3, T, JOINTS, SLOTS))
    for frame in clip["data"]:
        t = frame["frame_index"]
        if not 0 <= t < T:
            raise SystemExit(f"frame_index {t} outside 0..{T - 1}")
        for m, person in enumerate(frame["skeleton"][:SLOTS]):
            a[0, t, :, m] = person["pose"][0::2]
            a[1, t, :, m] = person["pose"][1::2]
            a[2, t, :, m] = person["score"]
    return a


def rank(a, stats):
    """Per-frame order of the person slots by summed score, descending, stable; checked against the
    feeder's default argsort and a sequential sum."""
    sums = a[2].sum(axis=1)  # (T, slots)
    order = (-sums).argsort(axis=1, kind="stable")
    default = (-sums).argsort(axis=1)
    seq = np.zeros_like(sums)
    for j in range(JOINTS):
        seq = seq + a[2, :, j, :]
    stats["default_kind_differs"] += int((order != default).any(axis=1).sum())
    stats["sequential_sum_differs"] += int((order != (-seq).argsort(axis=1, kind="stable")).any(axis=1).sum())
    for t in range(sums.shape[0]):
        live = sums[t][sums[t] != 0]
        if len(live) != len(set(live.tolist())):
            stats["tied_frames"].append(t)
    return order


def feeder_sample(clip, T, M, stats):
    a = fill(clip, T)
    a[0:2] -= 0.5
    a[0][a[2] == 0] = 0
    a[1][a[2] == 0] = 0
    order = rank(a, stats)
    for t in range(T):
        a[:, t, :, :] = a[:, t, :, order[t]].transpose((1, 2, 0))
    return a[:, :, :, :M].astype(np.float32)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("root")
    ap.add_argument("out")
    ap.add_argument("--labels", action="append", default=[])
    ap.add_argument("--max-frames", type=int, default=300)
    ap.add_argument("--persons", type=int, default=2)
    args = ap.parse_args()
    info = {}
    for f in args.labels:
        with open(f) as fh:
            info.update(json.load(fh))
    data, labels, names = [], [], []
    for split, folder in split_dirs(args.root):
        files = sorted(f for f in os.listdir(folder) if f.endswith(".json")) if folder else []
        for f in files:
            cid = f[: -len(".json")]
            if cid in info and not info[cid]["has_skeleton"]:
                continue
            with open(os.path.join(folder, f)) as fh:
                clip = json.load(fh)
            if cid in info and info[cid]["label_index"] != clip["label_index"]:
                raise SystemExit(f"{f}: label_index differs from the label file")
            stats = {"default_kind_differs": 0, "sequential_sum_differs": 0, "tied_frames": []}
            data.append(feeder_sample(clip, args.max_frames, args.persons, stats))
            labels.append(clip["label_index"])
            names.append(cid)
            people = [len(fr["skeleton"]) for fr in clip["data"]]
            frames = [fr["frame_index"] for fr in clip["data"]]
            print(f"{split} {cid}: label {clip['label_index']}, frame_index {min(frames)}..{max(frames)}, "
                  f"at most {max(people)} people, {sum(p > SLOTS for p in people)} frames over {SLOTS}, "
                  f"tied frames {stats['tied_frames']}, default argsort differs in {stats['default_kind_differs']}, "
                  f"sequential sum differs in {stats['sequential_sum_differs']}")
    np.savez_compressed(args.out, data=np.stack(data), label=np.array(labels, dtype=np.int64))
    print("order:", " ".join(names))


if __name__ == "__main__":
    main()
