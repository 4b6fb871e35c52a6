#!/usr/bin/python3
"""The layer rule of CONTRIBUTING.md, checked on every build.

Reads the spec cmake/FgmcalLayers.cmake writes (each target: its folder, its
sources, the include/fgmcal/ headers it owns, what it links and what it links
PUBLIC) and the #include lines of every file of every target. Fails, naming
file:line and the reason, when
  - a file includes a header owned by a target that its own target does not
    link (directly or through PUBLIC links of what it links);
  - a public header includes one its owner does not link PUBLIC (its users
    could not compile it);
  - a file includes a third-party header (#include <zmq.hpp>, <sqlite3.h>,
    <spdlog/...>: THIRD_PARTY below) of a package its target does not link,
    or, in a public header, does not link PUBLIC (so core, linking Eigen
    only, includes no ZeroMQ, spdlog or SQLite);
  - a header in include/fgmcal/ is owned by no target or by two, or is used by
    no target but its owner (then it belongs beside its owner's sources).
Private headers (quoted includes found beside the including file or in its
target's folder) are followed as part of the including target. System and
standard headers (<vector>, <unistd.h>) are not checked.
"""
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^">]+)[">]')

# The third-party headers, by name or by prefix ("dir/"), and the link items
# (as target_link_libraries names them) any one of which lets a target include
# them. One table: a new package adds its line here.
THIRD_PARTY = [
    (("zmq.h",), ("cppzmq", "cppzmq-static", "libzmq", "libzmq-static")),
    (("zmq.hpp", "zmq_addon.hpp"), ("cppzmq", "cppzmq-static")),
    (("spdlog/",), ("spdlog::spdlog", "spdlog::spdlog_header_only")),
    (("fmt/",), ("fmt::fmt", "fmt::fmt-header-only", "spdlog::spdlog", "spdlog::spdlog_header_only")),
    (("sqlite3.h", "sqlite3ext.h"), ("SQLite::SQLite3",)),
    (("httplib.h",), ("PkgConfig::HTTPLIB", "httplib::httplib")),
    (("google/protobuf/",), ("protobuf::libprotobuf", "protobuf::libprotobuf-lite")),
    (("CLI/",), ("CLI11::CLI11",)),
    (("toml++/",), ("tomlplusplus::tomlplusplus",)),
    (("Eigen/", "unsupported/Eigen/"), ("Eigen3::Eigen",)),
    (("zlib.h", "zconf.h"), ("ZLIB::ZLIB",)),
    (("systemd/",), ("PkgConfig::SYSTEMD",)),
    (("gtest/", "gmock/"), ("GTest::gtest", "GTest::gtest_main", "GTest::gmock", "GTest::gmock_main",
                            "GTest::GTest", "GTest::Main")),
    (("benchmark/",), ("benchmark::benchmark", "benchmark::benchmark_main")),
]


def package_of(inc):
    """The link items that allow `inc`, or None for a header not in THIRD_PARTY."""
    for names, items in THIRD_PARTY:
        if any(inc == n or (n.endswith("/") and inc.startswith(n)) for n in names):
            return items
    return None


def read_spec(path):
    include_dir, targets, cur = None, {}, None
    for line in open(path):
        key, _, val = line.rstrip("\n").partition(" ")
        if key == "include":
            include_dir = val
        elif key == "target":
            cur = targets.setdefault(val, {"dir": "", "sources": [], "headers": [], "generated": [],
                                           "links": [], "public": []})
        elif key == "dir":
            cur["dir"] = val
        elif key in ("source", "header", "generated", "links", "public"):
            cur[key + ("s" if key in ("source", "header") else "")].append(val)
    return include_dir, targets


def closure(targets, start, first_key):
    """What `start` sees: its own links (first_key), then PUBLIC links of those."""
    seen, todo = set(), list(targets.get(start, {}).get(first_key, []))
    while todo:
        t = todo.pop()
        if t in seen:
            continue
        seen.add(t)
        todo.extend(targets.get(t, {}).get("public", []))
    return seen


def includes(path):
    with open(path, errors="replace") as f:
        for n, line in enumerate(f, 1):
            m = INCLUDE.match(line)
            if m:
                yield n, m.group(1) == "<", m.group(2)


def main():
    include_dir, targets = read_spec(sys.argv[1])
    errors = []
    owner, generated = {}, {}
    for t, d in targets.items():
        for h in d["headers"]:
            if h in owner:
                errors.append(f"include/fgmcal/{h}: declared by {owner[h]} and {t} (one owner per header)")
            owner[h] = t
            if not os.path.isfile(os.path.join(include_dir, h)):
                errors.append(f"include/fgmcal/{h}: declared by {t} but missing")
        for h in d["generated"]:
            generated[h] = t
    for h in sorted(os.listdir(include_dir)):
        if h.endswith(".h") and h not in owner:
            errors.append(f"include/fgmcal/{h}: owned by no target (declare it in its folder's fgmcal_layer())")

    users = {h: set() for h in owner}    # targets whose own files include h
    via = {h: set() for h in owner}      # public headers including h
    for t, d in targets.items():
        sees = closure(targets, t, "links") | {t}
        sees_public = closure(targets, t, "public") | {t}
        files = [(s, False) for s in d["sources"]] + [(os.path.join(include_dir, h), True) for h in d["headers"]]
        done = set()
        while files:
            path, public = files.pop()
            if path in done or not os.path.isfile(path):
                continue
            done.add(path)
            rel = os.path.relpath(path, os.path.dirname(include_dir.rstrip("/")) + "/..")
            for n, angled, inc in includes(path):
                if inc.startswith("fgmcal/"):
                    h = inc[len("fgmcal/"):]
                    o = owner.get(h)
                    if o is None:
                        continue  # reported above if the file exists
                    if public:
                        via[h].add(os.path.basename(path))
                        users[h].add(t)  # part of t's contract
                        if o not in sees_public:
                            errors.append(f"{rel}:{n}: public header includes {inc} of {o}, "
                                          f"which {t} does not link PUBLIC")
                    else:
                        users[h].add(t)
                        if o not in sees:
                            errors.append(f"{rel}:{n}: {t} includes {inc} of {o}, which it does not link "
                                          f"(the layers point down: CONTRIBUTING.md)")
                elif inc in generated:
                    o = generated[inc]
                    if o not in (sees_public if public else sees):
                        errors.append(f"{rel}:{n}: {t} includes {inc} of {o}, which it does not link"
                                      + (" PUBLIC" if public else ""))
                else:
                    local = None
                    for base in ((os.path.dirname(path), d["dir"]) if not angled else ()):
                        cand = os.path.normpath(os.path.join(base, inc))
                        if os.path.isfile(cand):
                            local = cand
                            break
                    if local:
                        files.append((local, public))
                        continue
                    items = package_of(inc)
                    if items is None:
                        continue  # a system or standard header
                    if public and not sees_public & set(items):
                        errors.append(f"{rel}:{n}: public header includes <{inc}>, but {t} does not link "
                                      f"{' or '.join(items[:2])} PUBLIC (its users could not compile it; "
                                      f"hide it in the sources: CONTRIBUTING.md)")
                    elif not public and not sees & set(items):
                        errors.append(f"{rel}:{n}: {t} includes <{inc}>, but does not link "
                                      f"{' or '.join(items[:2])} (the layers point down: CONTRIBUTING.md)")

    # Used beyond its owner: directly, or through a public header that is.
    used = {h: bool(users[h] - {owner[h]}) for h in owner}
    changed = True
    while changed:
        changed = False
        for h in owner:
            if not used[h] and any(used.get(p) for p in via[h] if owner.get(p) == owner[h]):
                used[h] = changed = True
    for h in sorted(owner):
        if not used[h]:
            errors.append(f"include/fgmcal/{h}: used only by {owner[h]}: move it beside its sources "
                          f"(include/fgmcal/ holds what more than one target uses)")
    for e in errors:
        print("layer rule: " + e, file=sys.stderr)
    if errors:
        sys.exit(1)


if __name__ == "__main__":
    main()
