#!/usr/bin/env python3
"""Top operators of a `noiseerasar bench --profile FILE` trace (FILE.infer.json / FILE.train.json,
chrome://tracing events): per operator name its calls, self time (its duration less that of the
operators it called, on the same thread) and share of all self time, the largest first.
Usage: profile_top.py TRACE.json [--top N] [--steps S] (S: the timed steps, for ms per step)."""
import argparse
import collections
import json

ap = argparse.ArgumentParser()
ap.add_argument("trace")
ap.add_argument("--top", type=int, default=12)
ap.add_argument("--steps", type=int, default=1)
a = ap.parse_args()
text = open(a.trace).read().rstrip().rstrip(",")
if not text.endswith("]"):
    text += "]"
events = [e for e in json.loads(text) if e.get("ph") == "X"]
by_tid = collections.defaultdict(list)
for e in events:
    by_tid[e.get("tid")].append(e)
self_us, calls = collections.Counter(), collections.Counter()
for evs in by_tid.values():
    evs.sort(key=lambda e: (e["ts"], -e["dur"]))
    stack = []  # open events: [end, name, child time]
    def close(upto):
        while stack and stack[-1][0] <= upto:
            end, name, child, dur = stack.pop()
            self_us[name] += dur - child
            if stack:
                stack[-1][2] += dur
    for e in evs:
        close(e["ts"])
        calls[e["name"]] += 1
        stack.append([e["ts"] + e["dur"], e["name"], 0.0, e["dur"]])
    close(float("inf"))
total = sum(self_us.values())
print(f"{'operator':<40} {'calls':>8} {'self ms/step':>13} {'share':>7}")
for name, us in self_us.most_common(a.top):
    print(f"{name:<40} {calls[name] // a.steps:>8} {us / 1000 / a.steps:>13.1f} {100 * us / total:>6.1f}%")
print(f"{'(all)':<40} {sum(calls.values()) // a.steps:>8} {total / 1000 / a.steps:>13.1f}")
