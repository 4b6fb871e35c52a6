#!/usr/bin/python3
"""The size rule of CONTRIBUTING.md, checked on every build: no source file
over 350 lines and no function over 100 lines (comments and blank lines not
counted) under src/, daemon/ and tools/.

A function is recognised the way clang-format lays ours out: it starts at a
line in column 0 that is not a declaration ending in ';' (nor a namespace,
type, template, preprocessor or using line) and ends at the next '}' in
column 0. PENDING lists the files still over the rule, each with the issue
that splits it: the build fails on any other, and on a PENDING file that no
longer needs its entry (so the list only shrinks).

usage: check_sizes.py SOURCE_DIR
"""
import os
import re
import sys

MAX_FILE, MAX_FUNCTION = 350, 100
PENDING = {
}
SKIP = re.compile(r"^(namespace|struct|class|enum|union|extern|template|#|using|static_assert|\)|\{)")


def code_lines(path):
    out, block = [], False
    for n, line in enumerate(open(path, errors="replace"), 1):
        s = line.strip()
        if block:
            if "*/" not in s:
                continue
            block, s = False, s.split("*/", 1)[1].strip()
        if s.startswith("/*"):
            block = "*/" not in s
            continue
        if s and not s.startswith("//"):
            out.append((n, line.rstrip("\n")))
    return out


def check(path, rel):
    lines, errors = code_lines(path), []
    if len(lines) > MAX_FILE:
        errors.append(f"{rel}: {len(lines)} lines of code, over {MAX_FILE}")
    start = None
    for i, (n, line) in enumerate(lines):
        if line.startswith("}"):
            if start is not None and not line.startswith("}  //"):
                if i - start[0] + 1 > MAX_FUNCTION:
                    errors.append(f"{rel}:{start[1]}: function of {i - start[0] + 1} lines, over {MAX_FUNCTION}")
                start = None
            continue
        if SKIP.match(line):
            continue
        if start is None and re.match(r"^[A-Za-z_]", line) and not line.rstrip().endswith(";"):
            start = (i, n)
    return errors


def main():
    root = sys.argv[1]
    failures, pending_seen = [], set()
    for top in ("src", "daemon", "tools"):
        for dirpath, _, files in os.walk(os.path.join(root, top)):
            for f in sorted(files):
                if not f.endswith((".cpp", ".h")):
                    continue
                path = os.path.join(dirpath, f)
                rel = os.path.relpath(path, root)
                errors = check(path, rel)
                if rel in PENDING:
                    if errors:
                        pending_seen.add(rel)
                    continue
                failures += errors
    for rel in sorted(set(PENDING) - pending_seen):
        failures.append(f"{rel}: within the size rule now: remove it from PENDING in cmake/check_sizes.py")
    for e in failures:
        print(f"size rule (CONTRIBUTING.md): {e}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
