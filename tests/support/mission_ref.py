"""An independent transcription of the mission's default processing
(../shared/spec/MISSION_PROCESSING.md sections 1-2 and CALIBRATION.md), for
tests of `fgmcal apply --profile spedas` and of fgmcald under that profile.

Written from the documents, sharing no code with fgmcal: plain Python loops,
numpy for the 3x3 algebra. Also a model of the hardware's DAC jumps to
simulate a perigee pass.
"""
import math

import numpy as np

from fgm_csv import iso_to_unix  # noqa: F401  (re-exported: the tests use ref.iso_to_unix)

KR = 25000.0 / 2**23
BZ_UNUSABLE_FROM = 1716595200.0  # 2024-05-25T00:00:00Z
PROBES = ["tha", "thb", "thc", "thd", "the"]

# MISSION_PROCESSING.md section 2, [component][probe]
THRESHOLD = [[132000] * 5, [132675, 132575, 132650, 132400, 132500], [131450, 131100, 131450, 131950, 131625]]
JUMP = [[1600] * 5, [1745, 1420, 1568, 1602, 1727], [1756, 1280, 1512, 1535, 1700]]
SLOPE = [[1.250] * 5, [1.234, 1.247, 1.255, 1.242, 1.243], [1.255, 1.305, 1.270, 1.252, 1.252]]

FLAG_MODE, FLAG_FILTER, FLAG_BEFORE, FLAG_BZ_DRIFT, FLAG_DAC, FLAG_BZ_UNAVAILABLE = 1, 2, 4, 16, 32, 64


def idl_round(x):
    """IDL's round(): halves away from zero."""
    return math.floor(x + 0.5) if x >= 0 else -math.floor(-x + 0.5)


def dac_series(b, datatype, probe, comp, f):
    """The whole-series correction s[i] for one component (section 2)."""
    T, J, S = THRESHOLD[comp][probe], JUMP[comp][probe], SLOPE[comp][probe]
    n = len(b)
    s = [0] * n
    corr = 0
    for i in range(2, n - 1):
        db1 = abs(b[i] - b[i - 1])
        db2 = abs(b[i - 1] - b[i - 2])
        db = abs(db1 - db2)
        if datatype == "fgh":
            up, down = T + S * db2, T - S * db2
            if corr == 0 and b[i] >= up and b[i] >= b[i - 1] and db <= 1e6 and db >= 2 * J / 3:
                corr = -J
            if corr != 0 and b[i] <= down and b[i] <= b[i - 1] and db <= 1e6 and db >= 2 * J / 3:
                corr = 0
        elif datatype == "fge":
            up, down = T + S * db2 / 16, T - S * db2 / 16
            if corr == 0 and b[i] >= up and b[i] >= b[i - 1]:
                corr = -J
            if corr != 0 and b[i] <= down:
                corr = 0
        else:
            g = S * (abs(b[i + 1] - b[i - 1]) / 2) * (f / 128)
            up, down = T + g, T - g
            m1, m2 = (b[i - 1] + b[i]) / 2, (b[i] + b[i + 1]) / 2
            if m1 < down and m2 < down:
                corr = 0
            if m1 < up and b[i] > up and m2 < up:
                if m2 > down:
                    w = 0.5 + (b[i] - up) / (b[i] - b[i - 1])
                else:
                    w = (b[i] - up) / (b[i] - b[i - 1]) + (b[i] - down) / (b[i] - b[i + 1])
                corr = -idl_round(w * J)
            if m1 < up and up < m2:
                if up < b[i]:
                    w = 0.5 + (b[i] - up) / (b[i] - b[i - 1])
                elif b[i] == b[i + 1]:
                    w = 0.5
                else:
                    w = 0.5 - (up - b[i]) / (b[i + 1] - b[i])
                corr = -idl_round(w * J)
            if m1 > up and m2 > up:
                corr = -J
            if m1 > down and down > m2:
                if down > b[i]:
                    w = 0.5 - (down - b[i]) / (b[i - 1] - b[i])
                elif b[i] == b[i + 1]:
                    w = 0.5
                else:
                    w = 0.5 + (b[i] - down) / (b[i] - b[i + 1])
                corr = -idl_round(w * J)
        s[i] = corr
    return s


def dac_rows(rows, probe):
    """Corrections per row (list of 3-lists), each data type a series in row order."""
    out = [[0, 0, 0] for _ in rows]
    for dt in ("fgl", "fgh", "fge"):
        idx = [k for k, r in enumerate(rows) if r["type"] == dt]
        if not idx:
            continue
        f = rows[idx[0]]["rate"]
        for c in range(3):
            s = dac_series([rows[k]["b"][c] for k in idx], dt, probe, c, f)
            for k, v in zip(idx, s):
                out[k][c] = v
    return out


def parse_cal(text, probe):
    recs = []
    for line in text.splitlines():
        tok = line.split()
        if not tok or tok[0].startswith("#"):
            continue
        v = [float(x.replace("\u2013", "-")) for x in tok[1:]]
        drift = len(v) == 15 and probe == 4  # tokens 14-15 for probe E only
        recs.append(dict(t=iso_to_unix(tok[0]), O=np.array(v[0:3]), M=np.array(v[3:12]).reshape(3, 3), T=v[12],
                         bi=v[13] if drift else 0.0, bs=v[14] if drift else 0.0, drift=drift))
    return recs


def calibrate(recs, row, probe, counts):
    """One row under the spedas profile; returns (bx, by, bz, flags, cal_time) without the DAC bit."""
    t = row["time"]
    idx = 0
    for i, r in enumerate(recs):
        if r["t"] <= t:
            idx = i
    r = recs[idx]
    flags = FLAG_BEFORE if t < recs[0]["t"] else 0
    mode = 0 if row["type"] == "fge" else row["mode"]  # FGE: no mode bits
    filt = 0 if row["type"] == "fge" else row["filter"]
    if mode != 0:
        return [math.nan] * 3 + [flags | FLAG_MODE, r["t"]]
    O = r["O"].copy()
    if r["drift"]:
        flags |= FLAG_BZ_DRIFT
        if idx == len(recs) - 1 and t > r["t"]:
            O[2] -= r["bi"]
        else:  # also before the first record: the first record's formula
            O[2] -= r["bi"] + r["bs"] * (t - r["t"]) / 3600.0
    b = r["M"] @ (KR * np.array(counts, dtype=float)) - O
    if filt == 2:  # dfilt at every rate (exactly 1 at 128 Hz)
        fs = row["rate"]
        T = row["spin"] if row["spin"] > 0 else r["T"]
        k = 128.0 / fs * math.sin(math.pi / 128.0 / T) / math.sin(math.pi / fs / T)
        b = np.array([b[0] * k, b[1] * k, b[2]])
        flags |= FLAG_FILTER
    b = list(b)
    if probe == 4 and t >= BZ_UNUSABLE_FROM:
        b[2] = math.nan
        flags |= FLAG_BZ_UNAVAILABLE
    return b + [flags, r["t"]]


def spedas_apply(recs, rows, probe, dac=True):
    """Every row: (bx, by, bz, flags, cal_time) as the mission's default processing gives them."""
    corr = dac_rows(rows, probe) if dac else [[0, 0, 0] for _ in rows]
    out = []
    for row, s in zip(rows, corr):
        c = [row["b"][k] + s[k] for k in range(3)]
        v = calibrate(recs, row, probe, c)
        if any(s):
            v[3] |= FLAG_DAC
        out.append(v)
    return out


# ------------------------------------------------------------ the hardware
def perigee_ticks(seconds, probe, amp_nt=(3500.0, 3200.0, 900.0), offset_nt=(300.0, -200.0, 100.0), spin=3.0,
                  t0=0.0):
    """128 Hz ticks of a spinning perigee field in counts: (smooth, measured) per component.

    The DAC model of thm_fgm_find_shift_1p1c.pro's header: a component jumps by
    J when it rises above T + S*d and back when it falls below T - S*d, d the
    change over the previous 128 Hz tick."""
    n = int(seconds * 128)
    smooth = [[0.0] * n for _ in range(3)]
    meas = [[0.0] * n for _ in range(3)]
    for c in range(3):
        T, J, S = THRESHOLD[c][probe], JUMP[c][probe], SLOPE[c][probe]
        on = False
        prev = prev2 = None
        for k in range(n):
            t = t0 + k / 128.0
            # Each component starts near its minimum, below the threshold: the
            # algorithm, like the hardware, begins a series uncorrected.
            x = (amp_nt[c] * math.sin(2 * math.pi * t / spin - math.pi / 2 + 0.3 * c) + offset_nt[c]) / KR
            d = abs(prev - prev2) if prev2 is not None else 0.0
            if not on and x >= T + S * d:
                on = True
            elif on and x <= T - S * d:
                on = False
            smooth[c][k] = x
            meas[c][k] = x + (J if on else 0)
            prev2, prev = prev, x
    return smooth, meas


def sample(ticks, datatype, rate):
    """FGH: every tick; FGE: every 16th tick; FGL: the average of 128/rate ticks (on-board filter)."""
    if datatype == "fgh" or rate >= 128:  # FGL at 256/512 Hz: the ticks themselves (enough for equality tests)
        return [list(map(round, comp)) for comp in ticks]
    step = int(128 // rate)
    if datatype == "fge":
        return [[round(v) for v in comp[::step]] for comp in ticks]
    out = []
    for comp in ticks:
        m = len(comp) // step
        out.append([round(sum(comp[i * step:(i + 1) * step]) / step) for i in range(m)])
    return out
