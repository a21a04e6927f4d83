#!/usr/bin/env python3
"""Fails when a Catch2 TEST_CASE under the given tests folder has no tier tag or more than one
([unit], [smoke], [e2e]; hidden benchmarks tagged [.bench] are exempt): such a case would be in
no ctest entry, or in two. Also fails on a ';' in a case's name: catch_discover_tests splits the
name there into two ctest entries that each match no case (they fail, as --warn NoTests says)."""
import pathlib
import re
import sys

TIERS = ("[unit]", "[smoke]", "[e2e]")
root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "tests")
bad = []
count = 0
for f in sorted(root.rglob("*.cpp")):
    if "fuzz" in f.parts:
        continue
    text = f.read_text()
    for m in re.finditer(r'TEST_CASE\(\s*((?:"(?:[^"\\]|\\.)*"\s*)+),\s*"([^"]*)"\s*\)', text):
        tags = m.group(2)
        if tags.startswith("[."):
            continue
        count += 1
        name = "".join(re.findall(r'"((?:[^"\\]|\\.)*)"', m.group(1)))
        if ";" in name:
            line = text[: m.start()].count("\n") + 1
            bad.append(f"{f}:{line}: the name {name!r} holds a ';' (ctest would split it into two entries)")
            continue
        n = sum(tags.count(t) for t in TIERS)
        if n != 1:
            line = text[: m.start()].count("\n") + 1
            bad.append(f"{f}:{line}: tags {tags!r} carry {n} tier tags (want exactly one of {', '.join(TIERS)})")
if count == 0:
    print(f"check_test_tiers: no TEST_CASE found under {root}", file=sys.stderr)
    sys.exit(2)
for b in bad:
    print(b, file=sys.stderr)
print(f"{count - len(bad)} passed, {len(bad)} failed")
sys.exit(1 if bad else 0)
