"""CSV and time helpers shared by the offline tests (the raw CSV that
`fgmcal apply` reads, the SSL CSV it writes, ISO times)."""
from datetime import datetime, timezone


def iso_to_unix(s):
    """ISO 8601 UTC (YYYY-MM-DDThh:mm:ss[.fff]Z) to unix seconds, by the standard library."""
    s = s.rstrip("Z")
    frac = 0.0
    if "." in s:
        s, f = s.split(".")
        frac = float("0." + f)
    dt = datetime.strptime(s, "%Y-%m-%dT%H:%M:%S").replace(tzinfo=timezone.utc)
    return int(dt.timestamp()) + frac


def write_rows(path, rows, give_rate=True):
    """Rows of dicts (time, b, type, rate, range, mode, filter, spin) as the raw CSV."""
    with open(path, "w") as f:
        f.write("time,b1,b2,b3,datatype,rate_hz,range,mode,filter,spin_period\n")
        for r in rows:
            rate = repr(float(r["rate"])) if give_rate or r["type"] == "fgl" else ""
            spin = "" if r["spin"] == 0 else repr(r["spin"])
            f.write(f"{r['time']!r},{r['b'][0]},{r['b'][1]},{r['b'][2]},{r['type']},{rate},"
                    f"{r['range']},{r['mode']},{r['filter']},{spin}\n")


def read_out(path):
    """The SSL CSV: (header fields, rows of fields)."""
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [line.strip().split(",") for line in f if line.strip()]
    return header, rows
