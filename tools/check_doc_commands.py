#!/usr/bin/env python3
"""Checks the example commands of README.md and docs/*.md against the binary, cheaply: every
indented line that starts with `noiseerasar SUB` must name a subcommand that exists, every
`--flag` on it must be one of that subcommand's options (`SUB --help`), and every `configs/*.json`
it names must exist. The cheap ones (`--list-stages`, `--list`, `--dump-config`, `--help`, written
as a plain command line without placeholders) also run, as written, in a folder holding only a
copy of `configs/` (what a fresh clone has before its first run), and must exit 0.
Usage: check_doc_commands.py BINARY REPO_ROOT. Prints 'N passed, M failed'."""
import pathlib
import re
import shlex
import shutil
import subprocess
import sys
import tempfile

binary, root = str(pathlib.Path(sys.argv[1]).resolve()), pathlib.Path(sys.argv[2])
pages = [root / "README.md"] + sorted((root / "docs").glob("*.md"))
helps = {}


def options_of(sub):
    if sub not in helps:
        r = subprocess.run([binary, sub, "--help"], capture_output=True, text=True)
        helps[sub] = None if r.returncode != 0 else set(re.findall(r"--([a-z0-9][a-z0-9-]*)", r.stdout))
    return helps[sub]


passed, failed = 0, []
fresh = pathlib.Path(tempfile.mkdtemp(prefix="ne-doc-commands-"))
shutil.copytree(root / "configs", fresh / "configs")
CHEAP = ("--list-stages", "--list", "--dump-config", "--help")


def run_cheap(line):
    """Runs a cheap example command in the fresh folder; returns an error text or None."""
    text = line.split("#")[0]
    if not any(w in CHEAP for w in text.split()) or any(c in text for c in "[]<>~|&$\\"):
        return None  # not cheap, or a placeholder / shell line (its options are checked above)
    words = shlex.split(text)
    if not words or words[0] not in ("noiseerasar", "build/noiseerasar", "./build/noiseerasar"):
        return None  # a shell line (cd ...): its options are checked above
    r = subprocess.run([binary] + words[1:], cwd=fresh, capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        return f"exit {r.returncode} in a fresh folder: {(r.stderr or r.stdout).strip().splitlines()[-1:]}"
    return None

for page in pages:
    for n, line in enumerate(page.read_text().splitlines(), 1):
        # an indented (code) line running the binary, also inside $(...)
        m = re.match(r"^\s{4,}(?:.*?[\s($])?(?:\./build/|build/)?noiseerasar\s+([a-z][a-z-]*)(.*)$", line)
        if not m:
            continue
        sub, rest = m.group(1), m.group(2).split("#")[0]
        where = f"{page.relative_to(root)}:{n}"
        opts = options_of(sub)
        if opts is None:
            failed.append(f"{where}: no subcommand '{sub}'")
            continue
        bad = [f for f in re.findall(r"(?<![\w-])--([a-z0-9][a-z0-9-]*)", rest) if f not in opts]
        missing = [c for c in re.findall(r"(configs/[\w.-]+\.json)", rest) if not (root / c).exists()]
        if bad:
            failed.append(f"{where}: {sub}: unknown option(s) {', '.join('--' + b for b in bad)}")
        elif missing:
            failed.append(f"{where}: {sub}: no such file {', '.join(missing)}")
        elif (err := run_cheap(line.strip())) is not None:
            failed.append(f"{where}: {line.strip()}: {err}")
        else:
            passed += 1
shutil.rmtree(fresh, ignore_errors=True)
for f in failed:
    print(f, file=sys.stderr)
print(f"{passed} passed, {len(failed)} failed")
sys.exit(1 if failed or passed == 0 else 0)
