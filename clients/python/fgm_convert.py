#!/usr/bin/python3
"""fgm-convert: SSL recording -> CSV (time,bx,by,bz,flags,cal_time,probe,sequence,topic),
and SSL CSV (as written by fgmcal/fgm-sub) -> SSL recording.

usage: fgm_convert.py IN OUT      (direction from the input: recording or CSV)
"""
import csv
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fgmclient.frames import frame_from_ssl  # noqa: E402
from fgmclient.recording import MAGIC, KIND_SSL, RecordingReader, RecordingWriter  # noqa: E402
from fgmclient._proto import pb  # noqa: E402


def recording_to_csv(src, dst):
    r = RecordingReader(src)
    if r.kind != KIND_SSL:
        # Raw counts are not calibrated data: `fgmcal apply --in RAW.fgmrec` calibrates them.
        raise SystemExit(f"fgm_convert: {src} is a recording of raw frames (counts), not SSL; "
                         f"calibrate it first: fgmcal apply --cal-dir DIR --in {src} --out OUT.csv")
    n = 0
    with open(dst, "w") as out:
        out.write("time,bx,by,bz,flags,cal_time,probe,sequence,topic\n")
        for _, topic, payload in r:
            if topic.startswith("fgs/"):  # a spin fit, not a frame: not a row of this CSV
                continue
            f = frame_from_ssl(payload, topic)
            for i in range(len(f.t)):
                out.write(f"{f.t[i]!r},{f.bx[i]!r},{f.by[i]!r},{f.bz[i]!r},{f.flags},{f.cal_time!r},{f.probe},{f.sequence},{f.topic}\n")
            n += 1
    if r.torn:
        print(r.tail_message, file=sys.stderr)
    return n


def csv_to_recording(src, dst):
    """Groups consecutive rows of one (topic, probe, sequence) into one SslFrame."""
    w = RecordingWriter(dst, KIND_SSL)
    n = 0
    with open(src) as f:
        rows = list(csv.DictReader(f))
    i = 0
    while i < len(rows):
        j = i
        def key_of(r):
            return (r.get("probe", "tha"), r.get("sequence", "0"), r.get("topic") or r.get("probe", "tha"))
        key = key_of(rows[i])
        while j < len(rows) and key_of(rows[j]) == key:
            j += 1
        seg = rows[i:j]
        t = [float(r["time"]) for r in seg]
        rate = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 1.0
        fr = pb.SslFrame(probe=key[0], sequence=int(key[1]), start_time=t[0], sample_rate=rate,
                         flags=int(seg[0].get("flags") or 0), cal_time=float(seg[0].get("cal_time") or 0),
                         coordinates=pb.DSL if key[2].startswith("dsl/") else pb.SSL)
        fr.bx.extend(float(r["bx"]) for r in seg)
        fr.by.extend(float(r["by"]) for r in seg)
        fr.bz.extend(float(r["bz"]) for r in seg)
        w.append(t[0], key[2], fr.SerializeToString())
        n += 1
        i = j
    w.close()
    return n


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    src, dst = sys.argv[1], sys.argv[2]
    with open(src, "rb") as f:
        is_rec = f.read(8) == MAGIC
    n = recording_to_csv(src, dst) if is_rec else csv_to_recording(src, dst)
    print(f"fgm-convert: {n} frames {src} -> {dst}", file=sys.stderr)


if __name__ == "__main__":
    main()
