#!/usr/bin/python3
"""Draw the PNG figures of a `noiseerasar report` from the data files it writes.

usage: /usr/bin/python3 tools/plot_report.py REPORT_DIR

Reads REPORT_DIR/figures/ and writes the PNGs next to the inputs. Every input is optional:

  acc_vs_noise.csv   dataset,backbone,method,noise_type,ratio,mean,std,n  (ratio 0..1, mean/std in %)
                     -> acc_vs_noise_<dataset>_<backbone>.png (one subplot per noise type)
  curves.csv         run,stage,epoch,train_loss,val_acc,kept_precision   (fractions, may be empty)
                     -> curves_<run>.png (first 24 runs in file order)
  selection.csv      run,set,precision,recall  (set: joint/bone/motion/union; fractions 0..1, or
                     percent when any value is above 1) -> selection.png
  confusion.json     [{"title", "name", "csv"}], csv relative to REPORT_DIR or absolute, layout
                     "true\\pred,0,1,...,name" -> confusion_<name>.png (row-normalised)
  qualitative.json   {"title", "samples": [{"index", "true", "true_name",
                     "top5": [[class, name, score], ...]}]} -> qualitative.png (first 30 samples)

Names in output files are sanitised ([A-Za-z0-9._-], anything else -> '_'). Each PNG is written
to a temporary name and renamed into place.
Exit codes: 0 all present inputs drawn (or nothing to draw), 1 a malformed input (named on
stderr; the other inputs are still drawn), 2 usage / REPORT_DIR missing, 3 matplotlib missing.
Needs python3-matplotlib and numpy (Debian: apt-get install python3-matplotlib).
"""
import argparse
import csv
import json
import math
import os
import textwrap
import re
import sys

DPI = 120
MAX_RUNS = 24
MAX_SAMPLES = 30
SET_ORDER = ["joint", "bone", "motion", "union"]

plt = None  # matplotlib.pyplot, imported in main()
np = None
MaxNLocator = None


class InputError(Exception):
    """A malformed input file; str() names the file."""


# ----------------------------------------------------------------------------- helpers


def sanitise(name):
    return re.sub(r"[^A-Za-z0-9._-]", "_", str(name)) or "_"


def truncate(text, width):
    text = str(text)
    return text if len(text) <= width else text[: width - 1] + "\u2026"


def rel(path, root):
    try:
        return os.path.relpath(path, root)
    except ValueError:
        return path


def save(fig, figdir, name, root):
    """Save fig as figdir/name atomically; return the path relative to REPORT_DIR."""
    final = os.path.join(figdir, name)
    tmp = os.path.join(figdir, ".{}.{}.tmp".format(name, os.getpid()))
    try:
        if fig.get_layout_engine() is None:  # figures made with layout="constrained" keep theirs
            fig.tight_layout()
        fig.savefig(tmp, dpi=DPI, format="png")
        os.replace(tmp, final)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    return rel(final, root)


def read_csv(path, required, shown):
    """Rows of a CSV with a header as (line number, dict); checks the required columns."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as e:
        raise InputError("{}: cannot read: {}".format(shown, e))
    if not rows or not any(c.strip() for c in rows[0]):
        raise InputError("{}: empty file (no header row)".format(shown))
    header = [c.strip() for c in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError("{}: missing column(s) {} (header: {})".format(
            shown, ", ".join(missing), ",".join(header)))
    out = []
    for i, r in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in r):
            continue
        if len(r) != len(header):
            raise InputError("{} line {}: {} fields, header has {}".format(shown, i, len(r), len(header)))
        out.append((i, {k: v.strip() for k, v in zip(header, r)}))
    return out


def num(row, col, shown, line, optional=False, integer=False):
    """Parse row[col]; None when empty and optional (NaN counts as empty too)."""
    text = row[col]
    if text == "" and optional:
        return None
    try:
        v = float(text)
    except ValueError:
        raise InputError("{} line {}: column {}: not a number: {!r}".format(shown, line, col, text))
    if math.isnan(v) and optional:
        return None
    if integer:
        if not v.is_integer():
            raise InputError("{} line {}: column {}: not an integer: {!r}".format(shown, line, col, text))
        return int(v)
    return v


def read_json(path, shown):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, UnicodeDecodeError) as e:
        raise InputError("{}: cannot read: {}".format(shown, e))
    except json.JSONDecodeError as e:
        raise InputError("{}: invalid JSON: {}".format(shown, e))


def need(obj, key, types, shown, where):
    if not isinstance(obj, dict) or key not in obj:
        raise InputError("{}: {}: missing key {!r}".format(shown, where, key))
    v = obj[key]
    if not isinstance(v, types) or isinstance(v, bool):
        raise InputError("{}: {}: key {!r} has the wrong type ({})".format(shown, where, key, type(v).__name__))
    return v


# ----------------------------------------------------------------------------- 1. accuracy vs noise


def load_acc_vs_noise(path, shown):
    cols = ["dataset", "backbone", "method", "noise_type", "ratio", "mean", "std", "n"]
    groups = {}  # (dataset, backbone) -> list of points, file order
    for line, r in read_csv(path, cols, shown):
        n = num(r, "n", shown, line, optional=True, integer=True)
        pt = {
            "method": r["method"],
            "noise_type": r["noise_type"] or "-",
            "ratio": num(r, "ratio", shown, line),
            "mean": num(r, "mean", shown, line),
            "std": num(r, "std", shown, line, optional=True),
            "n": 1 if n is None else n,
        }
        groups.setdefault((r["dataset"], r["backbone"]), []).append(pt)
    return groups


def draw_acc_vs_noise(groups, figdir, root):
    written = []
    for (dataset, backbone), pts in groups.items():
        noise_types = list(dict.fromkeys(p["noise_type"] for p in pts))
        methods = list(dict.fromkeys(p["method"] for p in pts))
        colours = {m: "C{}".format(i % 10) for i, m in enumerate(methods)}
        k = len(noise_types)
        fig, axes = plt.subplots(1, k, figsize=(5.6 * k, 4.4), sharey=True, squeeze=False)
        for ax, nt in zip(axes[0], noise_types):
            ratios = set()
            for m in methods:
                sel = sorted((p for p in pts if p["noise_type"] == nt and p["method"] == m),
                             key=lambda p: p["ratio"])
                if not sel:
                    continue
                x = [100 * p["ratio"] for p in sel]
                y = [p["mean"] for p in sel]
                ratios.update(x)
                ax.plot(x, y, marker="o", color=colours[m], label=m)
                eb = [(xi, yi, p["std"]) for xi, yi, p in zip(x, y, sel) if p["n"] > 1 and p["std"]]
                if eb:
                    ax.errorbar([e[0] for e in eb], [e[1] for e in eb], yerr=[e[2] for e in eb],
                                fmt="none", ecolor=colours[m], capsize=4, elinewidth=1.2)
            ax.set_xticks(sorted(ratios))
            ax.set_xticklabels(["{:g}".format(v) for v in sorted(ratios)])
            ax.set_title("{} noise".format(nt))
            ax.set_xlabel("noise ratio (%)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=9, title="method", title_fontsize=9)
        axes[0][0].set_ylabel("top-1 accuracy (%)")
        fig.suptitle(textwrap.fill("{} / {}: top-1 vs label-noise ratio (error bars: std over seeds)".format(dataset, backbone), 60))
        name = "acc_vs_noise_{}_{}.png".format(sanitise(dataset), sanitise(backbone))
        written.append(save(fig, figdir, name, root))
    return written


# ----------------------------------------------------------------------------- 2. training curves


def load_curves(path, shown):
    cols = ["run", "stage", "epoch", "train_loss", "val_acc", "kept_precision"]
    runs = {}  # run -> stage -> list of (epoch, loss, val, kept)
    for line, r in read_csv(path, cols, shown):
        rec = (num(r, "epoch", shown, line),
               num(r, "train_loss", shown, line, optional=True),
               num(r, "val_acc", shown, line, optional=True),
               num(r, "kept_precision", shown, line, optional=True))
        runs.setdefault(r["run"], {}).setdefault(r["stage"] or "-", []).append(rec)
    return runs


def draw_curves(runs, figdir, root):
    written = []
    names = list(runs)
    if len(names) > MAX_RUNS:
        print("curves: {} run(s) beyond the first {} skipped".format(len(names) - MAX_RUNS, MAX_RUNS))
    panels = [(1, "training loss", "loss", 1.0),
              (2, "validation accuracy", "val top-1 (%)", 100.0),
              (3, "kept-set precision", "precision (%)", 100.0)]
    for run in names[:MAX_RUNS]:
        fig, axes = plt.subplots(1, 3, figsize=(16, 4.4))
        for ax, (col, title, ylabel, scale) in zip(axes, panels):
            drawn = 0
            for i, (stage, recs) in enumerate(runs[run].items()):
                pts = sorted((rec[0], rec[col] * scale) for rec in recs if rec[col] is not None)
                if not pts:
                    continue
                ax.plot([p[0] for p in pts], [p[1] for p in pts], color="C{}".format(i % 10),
                        marker="o" if len(pts) <= 30 else None, markersize=3.5, label=stage)
                drawn += 1
            ax.set_xlabel("epoch")
            ax.set_ylabel(ylabel)
            if drawn:
                ax.set_title(title)
                ax.grid(alpha=0.3)
                ax.xaxis.set_major_locator(MaxNLocator(integer=True))
                ax.legend(fontsize=9, title="stage", title_fontsize=9)
            else:
                ax.set_title("{}: not recorded for any stage".format(title))
                ax.set_xticks([])
                ax.set_yticks([])
                ax.text(0.5, 0.5, "no data", ha="center", va="center", color="0.5",
                        fontsize=12, transform=ax.transAxes)
        fig.suptitle("run {}".format(run))
        written.append(save(fig, figdir, "curves_{}.png".format(sanitise(run)), root))
    return written


# ----------------------------------------------------------------------------- 3. selection quality


def load_selection(path, shown):
    rows = []
    for line, r in read_csv(path, ["run", "set", "precision", "recall"], shown):
        rows.append((r["run"], r["set"],
                     num(r, "precision", shown, line, optional=True),
                     num(r, "recall", shown, line, optional=True)))
    return rows


def draw_selection(rows, figdir, root):
    sets = [s for s in SET_ORDER if any(r[1] == s for r in rows)]
    sets += [s for s in dict.fromkeys(r[1] for r in rows) if s not in sets]
    nruns = len(set(r[0] for r in rows))
    values = [v for r in rows for v in r[2:] if v is not None]
    scale = 100.0 if values and max(values) <= 1.0 else 1.0
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(sets) + 2), 4.6))
    x = np.arange(len(sets))
    width = 0.38
    for j, (metric, colour) in enumerate([("precision", "C0"), ("recall", "C1")]):
        means, stds = [], []
        for s in sets:
            v = [r[2 + j] * scale for r in rows if r[1] == s and r[2 + j] is not None]
            means.append(np.mean(v) if v else np.nan)
            stds.append(np.std(v, ddof=1) if len(v) > 1 else 0.0)
        pos = x + (j - 0.5) * width
        bars = ax.bar(pos, means, width, color=colour, label=metric,
                      yerr=stds if nruns > 1 else None, capsize=4, error_kw={"elinewidth": 1.2})
        for b, m, sd in zip(bars, means, stds):
            if not np.isnan(m):
                ax.text(b.get_x() + b.get_width() / 2, m + sd + 1.0, "{:.1f}".format(m),
                        ha="center", va="bottom", fontsize=8.5)
    ax.set_xticks(x)
    ax.set_xticklabels(sets)
    ax.set_xlabel("selection set")
    ax.set_ylabel("%")
    ax.set_ylim(0, 112)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
    what = "mean \u00b1 std over {} runs".format(nruns) if nruns > 1 else "1 run"
    ax.set_title("clean-sample selection: precision / recall per set ({})".format(what))
    return [save(fig, figdir, "selection.png", root)]


# ----------------------------------------------------------------------------- 4. confusion matrices


def load_confusion_matrix(path, shown):
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = [r for r in csv.reader(f) if any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as e:
        raise InputError("{}: cannot read: {}".format(shown, e))
    if len(rows) < 2:
        raise InputError("{}: needs a header row and at least one class row".format(shown))
    header = [c.strip() for c in rows[0]]
    if len(header) < 3 or header[-1] != "name":
        raise InputError("{}: header must be 'true\\pred,<classes...>,name', got {}".format(shown, ",".join(header)))
    pred = header[1:-1]
    true_idx, names, counts = [], [], []
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise InputError("{} line {}: {} fields, header has {}".format(shown, i, len(r), len(header)))
        try:
            true_idx.append(r[0].strip())
            counts.append([float(c) for c in r[1:-1]])
        except ValueError:
            raise InputError("{} line {}: non-numeric count".format(shown, i))
        names.append(r[-1].strip())
    return {"pred": pred, "true": true_idx, "names": names, "counts": np.array(counts)}


def load_confusion(path, shown, root):
    entries = read_json(path, shown)
    if not isinstance(entries, list):
        raise InputError("{}: expected a JSON list of {{title, name, csv}}".format(shown))
    out = []
    for i, e in enumerate(entries):
        where = "entry {}".format(i)
        title = need(e, "title", str, shown, where)
        name = need(e, "name", str, shown, where)
        csv_path = need(e, "csv", str, shown, where)
        full = csv_path if os.path.isabs(csv_path) else os.path.join(root, csv_path)
        if not os.path.isfile(full):
            raise InputError("{}: {}: confusion CSV not found: {}".format(shown, where, full))
        out.append((title, name, load_confusion_matrix(full, rel(full, root))))
    return out


def draw_confusion(entries, figdir, root):
    written = []
    for title, name, m in entries:
        counts = m["counts"]
        nr, nc = counts.shape
        sums = counts.sum(axis=1, keepdims=True)
        norm = np.divide(counts, sums, out=np.zeros_like(counts), where=sums > 0)
        side = min(16.0, max(5.5, 0.42 * max(nr, nc) + 2.5))
        fig, ax = plt.subplots(figsize=(side + 2.6, side), layout="constrained")
        im = ax.imshow(norm, cmap="Blues", vmin=0.0, vmax=1.0, aspect="equal", interpolation="nearest")
        cb = fig.colorbar(im, ax=ax, shrink=0.8, pad=0.02)
        cb.set_label("fraction of the true class")
        tick_fs = max(4.0, min(10.0, 0.7 * 72.0 * side / max(nr, nc, 1)))
        ax.set_xticks(range(nc))
        ax.set_xticklabels(m["pred"], fontsize=tick_fs, rotation=90 if nc > 20 else 0)
        ax.set_yticks(range(nr))
        ax.set_yticklabels(["{} {}".format(t, truncate(n, 18)) for t, n in zip(m["true"], m["names"])],
                           fontsize=tick_fs)
        ax.set_xlabel("predicted class")
        ax.set_ylabel("true class")
        if nr <= 20 and nc <= 20:
            cell_fs = max(6.0, min(10.0, 0.32 * 72.0 * side / max(nr, nc)))
            for i in range(nr):
                for j in range(nc):
                    c = counts[i, j]
                    ax.text(j, i, "{:g}".format(c), ha="center", va="center", fontsize=cell_fs,
                            color="white" if norm[i, j] > 0.55 else "black")
        total = counts.sum()
        diag = sum(counts[i, j] for i in range(nr) for j in range(nc) if m["true"][i] == m["pred"][j])
        acc = " (top-1 {:.1f}% of {:g})".format(100.0 * diag / total, total) if total > 0 else ""
        ax.set_title(textwrap.fill(title + acc, 60))
        written.append(save(fig, figdir, "confusion_{}.png".format(sanitise(name)), root))
    return written


# ----------------------------------------------------------------------------- 5. qualitative examples


def load_qualitative(path, shown):
    data = read_json(path, shown)
    if not isinstance(data, dict):
        raise InputError("{}: expected a JSON object {{title, samples}}".format(shown))
    title = need(data, "title", str, shown, "top level")
    samples = need(data, "samples", list, shown, "top level")
    out = []
    for i, s in enumerate(samples):
        where = "sample {}".format(i)
        top5 = need(s, "top5", list, shown, where)
        entries = []
        for k, t in enumerate(top5):
            ok = (isinstance(t, list) and len(t) == 3 and isinstance(t[0], int) and isinstance(t[1], str)
                  and isinstance(t[2], (int, float)) and not isinstance(t[2], bool))
            if not ok:
                raise InputError("{}: {}: top5[{}] must be [class, name, score]".format(shown, where, k))
            entries.append((t[0], t[1], float(t[2])))
        if not entries:
            raise InputError("{}: {}: empty top5".format(shown, where))
        out.append({"index": need(s, "index", int, shown, where), "true": need(s, "true", int, shown, where),
                    "true_name": need(s, "true_name", str, shown, where), "top5": entries})
    return title, out


def draw_qualitative(data, figdir, root):
    title, samples = data
    if len(samples) > MAX_SAMPLES:
        print("qualitative: {} sample(s) beyond the first {} skipped".format(len(samples) - MAX_SAMPLES, MAX_SAMPLES))
        samples = samples[:MAX_SAMPLES]
    cols = min(3, len(samples))
    nrows = math.ceil(len(samples) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(max(5.4 * cols, 8.0), 2.5 * nrows + 1.0), squeeze=False)
    for ax in axes.flat[len(samples):]:
        ax.axis("off")
    for ax, s in zip(axes.flat, samples):
        top = s["top5"]
        y = np.arange(len(top))
        hit = [c == s["true"] for c, _, _ in top]
        ax.barh(y, [sc for _, _, sc in top], color=["tab:green" if h else "0.65" for h in hit], height=0.7)
        ax.set_yticks(y)
        ax.set_yticklabels(["{} {}".format(c, truncate(n, 24)) for c, n, _ in top], fontsize=8.5)
        ax.invert_yaxis()
        ax.set_xlim(0, 1.12)
        for yi, (_, _, sc) in zip(y, top):
            ax.text(sc + 0.01, yi, "{:.2f}".format(sc), va="center", fontsize=8)
        ax.set_xlabel("softmax probability", fontsize=9)
        ax.grid(axis="x", alpha=0.3)
        if any(hit):
            t = "test #{}: true {}".format(s["index"], truncate(s["true_name"], 30))
            colour = "darkgreen" if hit[0] else "darkorange"
        else:
            t = "test #{}\ntrue: {} (not in top 5)".format(s["index"], truncate(s["true_name"], 30))
            colour = "firebrick"
        ax.set_title(t, fontsize=9.5, color=colour)
    fig.suptitle("{}\nbars: green = true class, grey = other classes\n"
                 "titles: green = top-1 correct, orange = true class in top 5, red = not in top 5".format(title))
    return [save(fig, figdir, "qualitative.png", root)]


# ----------------------------------------------------------------------------- driver


def figures(root):
    """(label, input file, loader, drawer) for each figure kind."""
    return [
        ("acc_vs_noise", "acc_vs_noise.csv", load_acc_vs_noise, draw_acc_vs_noise),
        ("curves", "curves.csv", load_curves, draw_curves),
        ("selection", "selection.csv", load_selection, draw_selection),
        ("confusion", "confusion.json", lambda p, s: load_confusion(p, s, root), draw_confusion),
        ("qualitative", "qualitative.json", load_qualitative, draw_qualitative),
    ]


def main(argv=None):
    ap = argparse.ArgumentParser(description="Draw the PNG figures of a noiseerasar report.")
    ap.add_argument("report_dir", metavar="REPORT_DIR")
    args = ap.parse_args(argv)
    root = args.report_dir
    if not os.path.isdir(root):
        print("plot_report: error: report directory not found: {}".format(root), file=sys.stderr)
        return 2

    global plt, np, MaxNLocator
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as _plt
        import numpy as _np
        from matplotlib.ticker import MaxNLocator
    except ImportError as e:
        print("plot_report: matplotlib/numpy not available for {} ({}); use /usr/bin/python3 or "
              "apt-get install python3-matplotlib".format(sys.executable, e), file=sys.stderr)
        return 3
    plt, np = _plt, _np
    plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10,
                         "figure.titlesize": 12, "legend.fontsize": 9})

    figdir = os.path.join(root, "figures")
    if not os.path.isdir(figdir):
        print("nothing to draw: no figures folder at {}".format(figdir))
        return 0

    failed = 0
    found = 0
    for label, fname, load, draw in figures(root):
        path = os.path.join(figdir, fname)
        shown = rel(path, root)
        if not os.path.isfile(path):
            print("skipped {}: {} not found".format(label, shown))
            continue
        found += 1
        try:
            data = load(path, shown)
        except InputError as e:
            print("plot_report: error: malformed input {}".format(e), file=sys.stderr)
            failed += 1
            continue
        if not data or (label == "qualitative" and not data[1]):
            print("skipped {}: {} has no data rows".format(label, shown))
            continue
        for out in draw(data, figdir, root):
            print("wrote {}".format(out))
    if not found:
        print("nothing to draw: no input files in {}".format(figdir))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
