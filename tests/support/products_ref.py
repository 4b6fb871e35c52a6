"""An independent transcription of the products of MISSION_PROCESSING.md
sections 4 (spinfit.pro as thm_spinfit calls it) and 5 (ssl2dsl, dsl2gse,
cotrans_lib's csundir_vect, cdipdir, tgsegsm_vect), in double precision,
written from the spec for the tests (no line of the C++ is reused).
"""
import math
from datetime import datetime, timezone

import numpy as np


# ---- section 5 -------------------------------------------------------------

def ut_parts(t):
    dn = math.floor(t / 86400.0)
    sod = t - dn * 86400.0
    hour = math.floor(sod / 3600.0)
    minute = math.floor((sod - 3600.0 * hour) / 60.0)
    sec = sod - 3600.0 * hour - 60.0 * minute
    whole = math.floor(sec)
    sec = whole + round((sec - whole) * 1e9) / 1e9
    day = datetime.fromtimestamp(dn * 86400, tz=timezone.utc)
    return day.year, day.timetuple().tm_yday, hour, minute, sec


def sun(t):
    """(gst deg, sra, sdec, obliq rad) of csundir_vect."""
    y, doy, h, m, s = ut_parts(t)
    fday = (h * 3600 + m * 60 + s) / 86400.0
    jj = 365 * (y - 1900) + int((y - 1901) / 4) + doy
    dj = (jj - 0.5) + fday
    gst = math.fmod(279.690983 + 0.9856473354 * dj + 360.0 * fday + 180.0, 360.0)
    vl = math.fmod(279.696678 + 0.9856473354 * dj, 360.0)
    tt = dj / 36525.0
    g = math.radians(math.fmod(358.475845 + 0.985600267 * dj, 360.0))
    slong = vl + (1.91946 - 0.004789 * tt) * math.sin(g) + 0.020094 * math.sin(2 * g)
    obliq = math.radians(23.45229 - 0.0130125 * tt)
    slp = math.radians(slong - (0.005686 - 0.025e-4 * tt))
    sind = math.sin(obliq) * math.sin(slp)
    cosd = math.sqrt(1 - sind * sind)
    sdec = math.atan(sind / cosd)
    sra = math.pi - math.atan2((math.cos(obliq) / math.sin(obliq)) * (sind / cosd), -math.cos(slp) / cosd)
    return gst, sra, sdec, obliq


IGRF = {1965: (-30334, -2119, 5776), 1970: (-30220, -2068, 5737), 1975: (-30100, -2013, 5675),
        1980: (-29992, -1956, 5604), 1985: (-29873, -1905, 5500), 1990: (-29775, -1848, 5406),
        1995: (-29692, -1784, 5306), 2000: (-29619.4, -1728.2, 5186.1), 2005: (-29554.63, -1669.05, 5077.99),
        2010: (-29496.57, -1586.42, 4944.26), 2015: (-29441.46, -1501.77, 4795.99),
        2020: (-29403.41, -1451.37, 4653.35), 2025: (-29350.00, -1410.30, 4545.50)}
SV = (12.60, 10.00, -21.50)


def dipole(year, doy):
    y = min(max(year, 1965), 2030)
    frac = y + (doy - 1) / 365.25
    if y < 2025:
        e = 1965 + 5 * ((y - 1965) // 5)
        f2 = (frac - e) / 5.0
        g = [IGRF[e][i] * (1 - f2) + IGRF[e + 5][i] * f2 for i in range(3)]
    else:
        g = [IGRF[2025][i] + SV[i] * (frac - 2025) for i in range(3)]
    g10, g11, h11 = -g[0], g[1], g[2]
    sq = g11 ** 2 + h11 ** 2
    sqq, sqr = math.sqrt(sq), math.sqrt(g10 ** 2 + sq)
    return np.array([-(sqq / sqr) * (g11 / sqq), -(sqq / sqr) * (h11 / sqq), g10 / sqr])


def interp_attitude(rows, t):
    """IDL INTERPOL with extrapolation; RA unwrapped (the project's documented choice)."""
    ts = [r[0] for r in rows]
    ra = [rows[0][1]]
    for r in rows[1:]:
        v = r[1]
        while v - ra[-1] > 180:
            v -= 360
        while v - ra[-1] < -180:
            v += 360
        ra.append(v)
    dec = [r[2] for r in rows]
    s = int(np.searchsorted(ts, t, side="right")) - 1
    s = min(max(s, 0), len(ts) - 2)
    f = (t - ts[s]) / (ts[s + 1] - ts[s])
    return ra[s] + f * (ra[s + 1] - ra[s]), dec[s] + f * (dec[s + 1] - dec[s])


def dsl_axes(t, att_rows):
    """(gst deg, gs, ge, the DSL axes x, y, z in GSE) at t (dsl2gse)."""
    gst, sra, sdec, obliq = sun(t)
    gs = np.array([math.cos(sra) * math.cos(sdec), math.sin(sra) * math.cos(sdec), math.sin(sdec)])
    ge = np.array([0.0, -math.sin(obliq), math.cos(obliq)])
    m = np.array([gs, np.cross(ge, gs), ge])
    ra, dec = interp_attitude(att_rows, t)
    spla, splo = math.radians(90 - dec), math.radians(ra)
    z = m @ np.array([math.sin(spla) * math.cos(splo), math.sin(spla) * math.sin(splo), math.cos(spla)])
    y = np.cross(z, [1.0, 0.0, 0.0])
    y = y / np.linalg.norm(y)
    return gst, gs, ge, (np.cross(y, z), y, z)


def gse_gsm(t, b_dsl, att_rows):
    gst, gs, ge, (x, y, z) = dsl_axes(t, att_rows)
    gse = b_dsl[0] * x + b_dsl[1] * y + b_dsl[2] * z
    y_, doy, *_ = ut_parts(t)
    d = dipole(y_, doy)
    cg, sg = math.cos(math.radians(gst)), math.sin(math.radians(gst))
    gm = np.array([d[0] * cg - d[1] * sg, d[0] * sg + d[1] * cg, d[2]])
    gmgs = np.cross(gm, gs)
    r = np.linalg.norm(gmgs)
    c, s = ge @ gm / r, ge @ gmgs / r
    gsm = np.array([gse[0], c * gse[1] + s * gse[2], -s * gse[1] + c * gse[2]])
    return gse, gsm


def gse_to_dsl(t, b_gse, att_rows):
    """The inverse (transpose) of DSL -> GSE, to build inputs of known GSE field."""
    _, _, _, (x, y, z) = dsl_axes(t, att_rows)
    return np.array([x @ b_gse, y @ b_gse, z @ b_gse])


def ssl_to_dsl(t, b, sun_pulse, period):
    phi = 2 * math.pi / period * (t - sun_pulse)
    c, s = math.cos(phi), math.sin(phi)
    return np.array([c * b[0] - s * b[1], s * b[0] + c * b[1], b[2]])


# ---- section 4 -------------------------------------------------------------

def _k(j):
    return float(np.float32(np.float32(1.4) + np.float32(0.4) * np.float32(j)))


def fit_one(t, x, z, p, period):
    """(a, b, c, bz, sigma, npoints) of one spin's samples, NaN where the project writes NaN."""
    nan = float("nan")
    n = len(x)
    if n < 5 or any(math.isnan(v) for v in x):
        return nan, nan, nan, nan, nan, 0
    keep = list(range(n))

    def ms(idx):
        v = np.array([x[i] for i in idx])
        return v.mean(), (math.sqrt(((v - v.mean()) ** 2).sum() / (len(v) - 1)) if len(v) > 1 else nan)

    m, s = ms(keep)
    keep = [i for i in keep if m - s * _k(0) <= x[i] <= m + s * _k(0)]
    if not keep:
        return nan, nan, nan, nan, nan, 0
    j = 0
    while True:
        j += 1
        before = len(keep)
        m, s = ms(keep)
        new = [i for i in keep if m - s * _k(j) <= x[i] <= m + s * _k(j)]
        if not new:
            return nan, nan, nan, nan, nan, 0
        keep = new
        if len(keep) == before or len(keep) <= 5:
            break
    bz = float(np.mean([z[i] for i in keep]))
    if len(keep) <= 5:
        return nan, nan, nan, bz, s, len(keep)
    wt = np.array([2 * math.pi / period * (t[i] - p) for i in keep])
    xs = np.array([x[i] for i in keep])
    a = np.column_stack([np.ones_like(wt), np.cos(wt), np.sin(wt)])
    sol = np.linalg.solve(a.T @ a, a.T @ xs)
    return sol[0], sol[1], sol[2], bz, s, len(keep)


def spin_fits(t, x, z, sun_pulse, period):
    """The spins of one series whose pulses are sun_pulse + k period (one
    reference for the whole series): pulses within [t0, t_last], each pair
    one spin (p, p+T]. Rows (time, bx, by, bz, a, sigma, npoints)."""
    t = np.asarray(t)
    k0 = math.ceil((t[0] - sun_pulse) / period)
    pulses = []
    k = k0
    while sun_pulse + k * period <= t[-1]:
        p = sun_pulse + k * period
        if p >= t[0]:
            pulses.append(p)
        k += 1
    out = []
    for p, q in zip(pulses, pulses[1:]):
        idx = [i for i in range(len(t)) if p < t[i] <= q]
        a, b, c, bz, s, n = fit_one([t[i] for i in idx], [x[i] for i in idx], [z[i] for i in idx], p, period)
        out.append(((p + q) / 2, b, c, bz, a, s, n))
    return out
