#!/usr/bin/python3
"""Prints the CTest entries of a unittest file, one per line, for tests/CMakeLists.txt.

One entry per test method ("Class.test_x"), so cases run in parallel and fail
alone. A class says otherwise with a class attribute:
  CTEST_ENTRY = "class"  one entry for the whole class (quick cases sharing set-up)
  CTEST_ENTRY = "none"   not discovered (registered by hand, e.g. with its own label)
Read with ast, not imported: configuring needs no test dependency.
"""
import ast
import sys


def entries(path):
    tree = ast.parse(open(path).read(), path)
    for node in tree.body:
        if not isinstance(node, ast.ClassDef):
            continue
        mode = "method"
        for stmt in node.body:
            if (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1
                    and getattr(stmt.targets[0], "id", "") == "CTEST_ENTRY"
                    and isinstance(stmt.value, ast.Constant)):
                mode = stmt.value.value
        methods = [s.name for s in node.body
                   if isinstance(s, (ast.FunctionDef, ast.AsyncFunctionDef)) and s.name.startswith("test")]
        if not methods or mode == "none":
            continue
        if mode == "class":
            yield node.name
        elif mode == "method":
            yield from (f"{node.name}.{m}" for m in methods)
        else:
            sys.exit(f"{path}: class {node.name}: CTEST_ENTRY must be 'class' or 'none', not {mode!r}")


if __name__ == "__main__":
    names = list(entries(sys.argv[1]))
    if not names:
        sys.exit(f"{sys.argv[1]}: no test cases found")
    print(";".join(names))
