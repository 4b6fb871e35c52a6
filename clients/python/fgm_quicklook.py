#!/usr/bin/python3
"""fgm-quicklook: a PNG of Bx, By, Bz and |B| against time for one probe.

Sources: a live fgmcald stream for a duration, an SSL recording, or a CSV
(time,bx,by,bz[,...,probe]). SSL or DSL (topic dsl/<probe> live; recordings and
CSV as recorded). Titled with probe, data type, rate and cal record time.

usage: fgm_quicklook.py (--input ENDPOINT --duration S | --recording FILE | --csv FILE)
                        [--probe tha] [--coordinates ssl|dsl] --out PNG [--width 1200 --height 800]
"""
import argparse
import csv
import os
import sys
from datetime import datetime, timezone

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fgmclient import Subscriber, read_recording  # noqa: E402


def iso(t):
    return datetime.fromtimestamp(t, tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def main():
    ap = argparse.ArgumentParser(description="Quicklook PNG of THEMIS FGM SSL/DSL vectors")
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--input", help="fgmcald output endpoint (live)")
    src.add_argument("--recording", help="SSL recording (fgm-record --kind ssl, or fgmcal apply)")
    src.add_argument("--csv", help="CSV with time,bx,by,bz")
    ap.add_argument("--duration", type=float, default=10.0, help="seconds to collect live")
    ap.add_argument("--probe", default="tha", choices=["tha", "thb", "thc", "thd", "the"])
    ap.add_argument("--coordinates", default="ssl", choices=["ssl", "dsl"])
    ap.add_argument("--out", required=True, help="PNG file")
    ap.add_argument("--width", type=int, default=1200, help="pixels")
    ap.add_argument("--height", type=int, default=800, help="pixels")
    a = ap.parse_args()

    meta = {"datatype": "?", "rate": float("nan"), "cal_time": None}
    if a.csv:
        with open(a.csv) as f:
            rows = [r for r in csv.DictReader(f) if r.get("probe", a.probe) == a.probe]
        if not rows:
            sys.exit(f"fgm-quicklook: no rows for {a.probe} in {a.csv}")
        t = np.array([float(r["time"]) for r in rows])
        b = np.array([[float(r["bx"]), float(r["by"]), float(r["bz"])] for r in rows])
        if "cal_time" in rows[0] and rows[0]["cal_time"]:
            meta["cal_time"] = float(rows[0]["cal_time"])
        if len(t) > 1:
            meta["rate"] = 1.0 / np.median(np.diff(t))
    else:
        if a.recording:
            frames = [f for f in read_recording(a.recording) if f.probe == a.probe and f.coordinates == a.coordinates]
        else:
            topic = a.probe if a.coordinates == "ssl" else f"dsl/{a.probe}"
            sub = Subscriber(a.input, probes=[topic], duration=a.duration)
            frames = [f for f in sub if f.topic == topic]
            sub.close()
        if not frames:
            sys.exit(f"fgm-quicklook: no {a.coordinates} frames for {a.probe}")
        t = np.concatenate([f.t for f in frames])
        b = np.concatenate([f.b for f in frames])
        meta.update(datatype=frames[-1].datatype, rate=frames[-1].sample_rate, cal_time=frames[-1].cal_time)
    mag = np.sqrt((b ** 2).sum(axis=1))
    dpi = 100
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(a.width / dpi, a.height / dpi), dpi=dpi)
    x = t - t[0]
    for ax, y, name in zip(axes, [b[:, 0], b[:, 1], b[:, 2], mag], ["Bx", "By", "Bz", "|B|"]):
        ax.plot(x, y, lw=0.8)
        ax.set_ylabel(f"{name} [nT]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(f"seconds since {iso(t[0])}")
    cal = iso(meta["cal_time"]) if meta["cal_time"] else "?"
    fig.suptitle(f"{a.probe.upper()} FGM {meta['datatype'].upper()} {meta['rate']:g} Hz, {a.coordinates.upper()}, "
                 f"cal record {cal}")
    fig.savefig(a.out, dpi=dpi)
    print(f"fgm-quicklook: {len(t)} samples -> {a.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
