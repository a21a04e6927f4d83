#!/usr/bin/env python3
"""Fails when a function under the given source folder is longer than a limit (default 80 lines),
counted brace to brace: from the line of its opening '{' to the line of its closing '}', both
included. A function is a '{' at namespace or class scope whose head (the text since the previous
';', '{' or '}' at that scope) holds a parameter list: free functions, member functions defined in
or out of their class, constructors (with their initializer lists), operators. Lambdas, local
classes and blocks count toward the function that holds them. Comments, string and character
literals and preprocessor lines are blanked first, so their braces do not count.

Usage: check_function_length.py [SRC_DIR] [--max N] [--allow PATH:NAME]... Prints each long
function as 'FILE:LINE: NAME is N lines (max M)' and 'N passed, M failed'. --allow (PATH relative
to SRC_DIR, NAME as printed) lets one known function through while its refactor is pending; it is
reported, and an allowance that no longer matches a long function is reported as stale."""
import pathlib
import re
import sys

LITERAL = re.compile(
    r'//[^\n]*|/\*.*?\*/|R"([^(\s]*)\(.*?\)\1"|"(?:[^"\\\n]|\\.)*"|\'(?:[^\'\\\n]|\\.)*\'', re.S)
# a ' between digits is a digit separator (1'000'000), not a character literal
DIGIT_SEP = re.compile(r"(?<=[0-9a-fA-F])'(?=[0-9a-fA-F])")
CLASS_HEAD = re.compile(r"^(?:template\s*<.*>\s*)?(?:class|struct|union|enum)\b", re.S)


def blank(text):
    """Comments, literals and preprocessor lines as spaces, newlines kept (line numbers hold)."""
    text = DIGIT_SEP.sub(" ", text)
    text = LITERAL.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)
    # preprocessor directives, with their continuation lines
    return re.sub(r"^[ \t]*#(?:[^\n]*\\\n)*[^\n]*", lambda m: re.sub(r"[^\n]", " ", m.group(0)), text,
                  flags=re.M)


def matching(code, i):
    """Index of the '}' that closes the '{' at i."""
    depth = 0
    for j in range(i, len(code)):
        if code[j] == "{":
            depth += 1
        elif code[j] == "}":
            depth -= 1
            if depth == 0:
                return j
    return len(code) - 1


def kind_of(head):
    """'function', 'scope' (namespace, class, extern "C": look inside) or 'data' (an initializer)."""
    h = " ".join(head.split())
    if re.search(r"\bnamespace\b", h) or re.match(r"^extern\s*$", h) or CLASS_HEAD.match(h):
        return "scope"
    if "(" in h and ")" in h and not re.search(r"(?<![=!<>])=(?![=])", h.split("(")[0]):
        return "function"
    return "data"


def init_list_brace(code, head_start, i):
    """True when the '{' at i is a member's brace initializer inside a constructor's initializer
    list (`Foo() : a_{1}, b_{} {`): the head holds ') :' and the '{' follows a name or '>'."""
    head = code[head_start:i]
    if not re.search(r"\)\s*(?:noexcept\s*)?:(?!:)", head):
        return False
    before = head.rstrip()
    return bool(before) and (before[-1].isalnum() or before[-1] in "_>")


def name_of(head):
    h = " ".join(head.split())
    m = re.search(r"([~\w:<>=!+\-*/%&|^\[\]]+)\s*\(", h)
    return m.group(1) if m else h[:40]


def functions(code, start=0, end=None):
    """(name, first line, line count) of each function in code[start:end] at namespace/class scope."""
    end = len(code) if end is None else end
    out = []
    head_start = start
    i = start
    while i < end:
        c = code[i]
        if c in ";}":
            head_start = i + 1
        elif c == "{":
            head = code[head_start:i]
            # a brace inside the head: in a parameter list (`T x = {}`, `f({1, 2})`) or a member's
            # brace initializer in a constructor's initializer list; the head goes on after it
            if head.count("(") > head.count(")") or init_list_brace(code, head_start, i):
                i = matching(code, i) + 1
                continue
            close = matching(code, i)
            kind = kind_of(head)
            if kind == "scope":
                out += functions(code, i + 1, close)
            elif kind == "function":
                first = code.count("\n", 0, i) + 1
                last = code.count("\n", 0, close) + 1
                out.append((name_of(head), first, last - first + 1))
            i = close + 1
            head_start = i
            continue
        i += 1
    return out


def main(argv):
    limit = 80
    allowed = set()
    args = list(argv)
    while "--max" in args or "--allow" in args:
        k = args.index("--max") if "--max" in args else args.index("--allow")
        if args[k] == "--max":
            limit = int(args[k + 1])
        else:
            allowed.add(args[k + 1])
        del args[k:k + 2]
    root = pathlib.Path(args[0] if args else "src")
    files = sorted(p for p in root.rglob("*") if p.suffix in (".cpp", ".h", ".hpp", ".cc"))
    if not files:
        print(f"check_function_length: no C++ sources under {root}", file=sys.stderr)
        return 2
    passed, failed, used = 0, [], set()
    for f in files:
        for name, line, n in functions(blank(f.read_text())):
            key = f"{f.relative_to(root).as_posix()}:{name}"
            if n <= limit:
                passed += 1
            elif key in allowed:
                used.add(key)
                passed += 1
                print(f"{f}:{line}: {name} is {n} lines (max {limit}), allowed while its refactor is pending")
            else:
                failed.append(f"{f}:{line}: {name} is {n} lines (max {limit})")
    for key in sorted(allowed - used):
        print(f"stale --allow {key}: no function by that name is over {limit} lines; drop the allowance")
    for msg in failed:
        print(msg, file=sys.stderr)
    print(f"{passed} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
