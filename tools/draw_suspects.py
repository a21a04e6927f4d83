#!/usr/bin/env python3
"""Draws the keyframe strips of `noiseerasar suspects`: RUN_DIR/suspects_keyframes.json ->
RUN_DIR/suspects/suspect_NNNN.png (one strip per suspect: up to 6 keyframes of actor 1, x-y
projection, bones from the dataset's layout, title = given vs proposed class).
Needs matplotlib (Debian: apt-get install python3-matplotlib); no numpy needed."""
import json
import os
import sys


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: draw_suspects.py RUN_DIR")
    run = sys.argv[1]
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.exit("draw_suspects.py: matplotlib is not installed (apt-get install python3-matplotlib)")
    with open(os.path.join(run, "suspects_keyframes.json")) as f:
        items = json.load(f)
    os.makedirs(os.path.join(run, "suspects"), exist_ok=True)
    for it in items:
        frames = it["frames"]
        fig, axes = plt.subplots(1, len(frames), figsize=(1.3 * len(frames), 1.8), squeeze=False)
        xs = [j[0] for fr in frames for j in fr["joints"] if j[0] != 0 or j[1] != 0] or [0, 1]
        ys = [j[1] for fr in frames for j in fr["joints"] if j[0] != 0 or j[1] != 0] or [0, 1]
        pad = 0.05 * max(max(xs) - min(xs), max(ys) - min(ys), 1e-3)
        for ax, fr in zip(axes[0], frames):
            pts = fr["joints"]
            for a, b in it["edges"]:
                if a < len(pts) and b < len(pts):
                    ax.plot([pts[a][0], pts[b][0]], [pts[a][1], pts[b][1]], color="#1f5fa8", linewidth=1.2)
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=3, color="#c0392b", zorder=3)
            ax.set_xlim(min(xs) - pad, max(xs) + pad)
            ax.set_ylim(min(ys) - pad, max(ys) + pad)
            ax.set_aspect("equal")
            ax.set_title("t=%d" % fr["t"], fontsize=6)
            ax.axis("off")
        fig.suptitle("#%d  given: %s  ->  proposed: %s" % (it["rank"], it["given"], it["proposed"]), fontsize=7)
        fig.tight_layout()
        out = os.path.join(run, it["image"])
        tmp = out + ".tmp.png"
        fig.savefig(tmp, dpi=110)
        plt.close(fig)
        os.replace(tmp, out)
    print("draw_suspects.py: %d strips in %s" % (len(items), os.path.join(run, "suspects")))


if __name__ == "__main__":
    main()
