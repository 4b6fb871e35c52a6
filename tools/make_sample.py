#!/usr/bin/python3
"""Regenerates deploy/sample/tha_raw_sample.csv: raw counts of a known field.

A constant field B_dsl on a probe spinning with period T is seen in SSL as
B_ssl(t) = Rz(-2 pi (t - t0) / T) B_dsl. Counts are produced by the inverse
chain of the cal record (Mcal kr)^-1 (B + Ocal) and rounded; samples tagged
filter mode 2 are first averaged over their window [t, t + 1/f_s] (the
on-board filter), so a correct calibration returns |B| = |B_dsl| throughout.

usage: make_sample.py CAL_FILE OUT_CSV
"""
import math
import sys

import numpy as np

B_DSL = np.array([-18.25, 42.5, -27.125])


def main(cal_path, out_path):
    tok = [l.split() for l in open(cal_path) if l.strip() and not l.startswith("#")][0]
    v = [float(x) for x in tok[1:]]
    ocal, mcal, T = np.array(v[0:3]), np.array(v[3:12]).reshape(3, 3), v[12]
    t0 = 1172655600.0  # 2007-02-28T09:40:00Z, after the record
    kr = 50000.0 / 2 ** (16 + 8)
    inv = np.linalg.inv(mcal * kr)

    def ssl(t, fs=None):
        phi = -2 * math.pi * (t - t0) / T
        if fs is not None:  # on-board boxcar average over [t, t + 1/fs]
            x = math.pi / (fs * T)
            phi -= x
            d = math.sin(x) / x
        c, s = math.cos(phi), math.sin(phi)
        b = np.array([c * B_DSL[0] - s * B_DSL[1], s * B_DSL[0] + c * B_DSL[1], B_DSL[2]])
        if fs is not None:
            b[:2] *= d
        return b

    segments = [("fgl", 4, 2, 0, 60), ("fgh", 128, 0, 0, 5), ("fge", 8, 0, 0, 10), ("fgl", 16, 2, 0, 15),
                ("fgl", 4, 2, 1, 5)]
    t = t0
    with open(out_path, "w") as f:
        f.write("time,b1,b2,b3,datatype,rate_hz,range,mode,filter,spin_period\n")
        for typ, fs, filt, mode, secs in segments:
            for i in range(int(fs * secs)):
                ti = t + i / fs
                b = ssl(ti, fs if filt == 2 else None)
                c = np.rint(inv @ (b + ocal)).astype(int)
                f.write(f"{ti!r},{c[0]},{c[1]},{c[2]},{typ},{fs},8,{mode},{filt},\n")
            t += secs


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
