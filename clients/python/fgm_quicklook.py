#!/usr/bin/python3
"""fgm-quicklook: a PNG of Bx, By, Bz (one panel, blue/green/red) above |B|
against UT for one probe.

Sources: a live fgmcald stream for a duration, an SSL recording, or a CSV
(time,bx,by,bz[,...,probe]). SSL, DSL, GSE or GSM (topics dsl/<probe>, gse/<probe>, gsm/<probe> live; recordings and
CSV as recorded). Titled with the probe, every data type and rate present and
the cal record time. Values are shown as they are (no offset notation: a
constant 53.62 nT reads 53.62); with more samples than pixels each pixel
column shows the min..max envelope of its samples, so any length plots in
bounded time and memory.

usage: fgm_quicklook.py (--input ENDPOINT --duration S | --recording FILE | --csv FILE)
                        [--probe tha] [--coordinates ssl|dsl|gse|gsm] [--spin-fits] --out PNG
                        [--width 1200 --height 800]
"""
import argparse
import csv
import os
import sys
from datetime import datetime, timezone

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.dates as mdates  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker as mticker  # noqa: E402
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
    ap.add_argument("--coordinates", default="ssl", choices=["ssl", "dsl", "gse", "gsm"])
    ap.add_argument("--spin-fits", action="store_true",
                    help="live: plot the spin fits (topic fgs/<probe>) in --coordinates dsl, gse or gsm "
                         "(default with this flag: gsm) instead of the waveform")
    ap.add_argument("--server-key", help="CURVE: the daemon's PREFIX.pub (with --client-key)")
    ap.add_argument("--client-key", help="CURVE: this client's PREFIX.key from `fgmcald keygen` (mode 0600)")
    ap.add_argument("--out", required=True, help="PNG file")
    ap.add_argument("--width", type=int, default=1200, help="pixels")
    ap.add_argument("--height", type=int, default=800, help="pixels")
    a = ap.parse_args()
    if (a.server_key is None) != (a.client_key is None):
        sys.exit("fgm-quicklook: --server-key and --client-key go together")
    keys = dict(server_key=a.server_key, client_key=a.client_key)

    meta = {"kinds": set(), "cal_time": None}
    if a.spin_fits:
        if not a.input:
            sys.exit("fgm-quicklook: --spin-fits is for a live --input")
        if a.coordinates == "ssl":
            a.coordinates = "gsm"  # spin fits are despun: what scientists read first
        sub = Subscriber(a.input, probes=[f"fgs/{a.probe}"], duration=a.duration, **keys)
        fits = [f for f in sub if getattr(f, "b_dsl", None) is not None]
        sub.close()
        pick = {"dsl": lambda f: f.b_dsl, "gse": lambda f: f.gse, "gsm": lambda f: f.gsm}[a.coordinates]
        fits = [f for f in fits if pick(f) is not None]
        if not fits:
            sys.exit(f"fgm-quicklook: no {a.coordinates.upper()} spin fits for {a.probe}")
        t = np.array([f.time for f in fits])
        b = np.array([pick(f) for f in fits])
        meta["kinds"] = {("fgs", float(np.round(1.0 / np.median(np.diff(t)), 3)) if len(t) > 1 else 0.0)}
    elif a.csv:
        with open(a.csv) as f:
            rows = [r for r in csv.DictReader(f) if r.get("probe", a.probe) == a.probe]
        if not rows:
            sys.exit(f"fgm-quicklook: no rows for {a.probe} in {a.csv}")
        t = np.array([float(r["time"]) for r in rows])
        b = np.array([[float(r["bx"]), float(r["by"]), float(r["bz"])] for r in rows])
        if "cal_time" in rows[0] and rows[0]["cal_time"]:
            meta["cal_time"] = float(rows[0]["cal_time"])
        if len(t) > 1:  # the CSV has no data type: the rate from the time steps
            meta["kinds"].add(("fg?", float(np.round(1.0 / np.median(np.diff(np.sort(t))), 3))))
    else:
        if a.recording:
            frames = [f for f in read_recording(a.recording) if f.probe == a.probe and f.coordinates == a.coordinates]
        else:
            topic = a.probe if a.coordinates == "ssl" else f"{a.coordinates}/{a.probe}"
            sub = Subscriber(a.input, probes=[topic], duration=a.duration, **keys)
            frames = [f for f in sub if f.topic == topic]
            sub.close()
        if not frames:
            sys.exit(f"fgm-quicklook: no {a.coordinates} frames for {a.probe}")
        t = np.concatenate([f.t for f in frames])
        b = np.concatenate([f.b for f in frames])
        meta["kinds"] = {(f.datatype, float(f.sample_rate)) for f in frames}
        meta["cal_time"] = frames[-1].cal_time
    order = np.argsort(t, kind="stable")
    t, b = t[order], b[order]
    mag = np.sqrt((b ** 2).sum(axis=1))
    dpi = 100
    fig, (ax_b, ax_m) = plt.subplots(2, 1, sharex=True, figsize=(a.width / dpi, a.height / dpi), dpi=dpi,
                                     gridspec_kw={"height_ratios": [3, 1]})
    times = [datetime.fromtimestamp(v, tz=timezone.utc) for v in (t[0], t[-1])]
    bins = max(1, a.width)  # one envelope column per pixel at most
    envelope = len(t) > 2 * bins
    for ax, ys, names, colours in ((ax_b, [b[:, 0], b[:, 1], b[:, 2]], ["Bx", "By", "Bz"], ["tab:blue", "tab:green",
                                                                                            "tab:red"]),
                                   (ax_m, [mag], ["|B|"], ["black"])):
        for y, name, colour in zip(ys, names, colours):
            if envelope:
                # min/max per time bin (NaN-aware: a NaN sample does not blank its column)
                edges = np.linspace(t[0], t[-1], bins + 1)
                idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, bins - 1)
                lo = np.full(bins, np.nan)
                hi = np.full(bins, np.nan)
                ok = np.isfinite(y)
                np.fmin.at(lo, idx[ok], y[ok])
                np.fmax.at(hi, idx[ok], y[ok])
                centre = [datetime.fromtimestamp(v, tz=timezone.utc) for v in (edges[:-1] + edges[1:]) / 2]
                ax.fill_between(centre, lo, hi, color=colour, alpha=0.4, lw=0)
                # the edges as lines: a constant component (lo == hi) stays visible
                ax.plot(centre, lo, lw=0.6, color=colour, label=name)
                ax.plot(centre, hi, lw=0.6, color=colour)
            else:
                ax.plot([datetime.fromtimestamp(v, tz=timezone.utc) for v in t], y, lw=0.8, color=colour, label=name)
        ax.yaxis.set_major_formatter(mticker.ScalarFormatter(useOffset=False))
        ax.ticklabel_format(axis="y", style="plain", useOffset=False)
        ax.grid(alpha=0.3)
        ax.set_ylabel("B [nT]" if ax is ax_b else "|B| [nT]")
    ax_b.legend(loc="best", ncol=3, fontsize="small")
    ax_m.xaxis.set_major_formatter(mdates.DateFormatter("%H:%M:%S", tz=timezone.utc))
    day0, day1 = times[0].strftime("%Y-%m-%d"), times[1].strftime("%Y-%m-%d")
    ax_m.set_xlabel(f"UT on {day0}" + (f" .. {day1}" if day1 != day0 else ""))
    cal = iso(meta["cal_time"]) if meta["cal_time"] else "?"
    kinds = " + ".join(f"{dt.upper()} {rate:g} Hz" for dt, rate in sorted(meta["kinds"])) or "?"
    title = f"{a.probe.upper()} FGM {kinds}, {a.coordinates.upper()}, cal record {cal}"
    fig.suptitle(title)
    fig.savefig(a.out, dpi=dpi)
    how = f"{bins} min/max columns" if envelope else "every sample"
    print(f"fgm-quicklook: {len(t)} samples ({how}) -> {a.out}: {title}", file=sys.stderr)


if __name__ == "__main__":
    main()
