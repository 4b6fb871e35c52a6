"""Locates the generated protobuf module (fgm_pb2) produced by the build."""
import glob
import os
import sys


def load():
    try:
        import fgm_pb2  # noqa: F401  (on PYTHONPATH already)
        return sys.modules["fgm_pb2"]
    except ImportError:
        pass
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = []
    if os.environ.get("FGMCAL_BUILD"):
        candidates.append(os.path.join(os.environ["FGMCAL_BUILD"], "python"))
    root = os.path.abspath(os.path.join(here, "..", "..", ".."))
    candidates += [os.path.join(root, "build", "release", "python")] + sorted(glob.glob(os.path.join(root, "build", "*", "python")))
    for c in candidates:
        if os.path.exists(os.path.join(c, "fgm_pb2.py")):
            sys.path.insert(0, c)
            import fgm_pb2  # noqa: F401
            return sys.modules["fgm_pb2"]
    raise ImportError("fgm_pb2 not found: build the project (it generates build/<preset>/python/fgm_pb2.py) "
                      "or set FGMCAL_BUILD")


pb = load()
