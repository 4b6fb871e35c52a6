#!/usr/bin/python3
"""CDF in and out of `fgmcal apply` (issue 23), against independent parts:
L1 files made by tests/support/cdf_py.py (a writer written from CDF.md, in the
mission's layout: plain, big-endian with GZIP CVVRs, whole-file GZIP), the
mission's header rule and default processing transcribed in
tests/support/mission_ref.py, fgmcal's CDF output read back by cdf_py's reader
(bit for bit) and by JCDF (Debian's libjcdf-java), and bad files.

usage: test_cdf.py FGMCAL_BINARY SOURCE_DIR
"""
import math
import os
import random
import re
import struct
import subprocess
import sys
import tempfile
import unittest

FGMCAL = sys.argv[1] if len(sys.argv) > 1 else "build/release/src/fgmcal"
SRC = sys.argv[2] if len(sys.argv) > 2 else "."
sys.path.insert(0, os.path.join(SRC, "tests", "support"))
import cdf_py  # noqa: E402
import mission_ref as ref  # noqa: E402
from fgm_csv import read_out, write_rows  # noqa: E402

JCDF = "/usr/share/java/jcdf.jar"
CAL = ("2020-01-01T00:00:00Z 1.5 -2.25 3.5 0.0821 0.0041 -0.9961 0.0012 -0.9999 -0.0021 -0.9962 -0.0031 0.0849 3.0\n"
       "2020-01-01T00:20:00Z -0.5 0.75 -1.25 0.02 -0.01 -1.0 0.001 -1.0 0.002 -1.0 0.003 -0.004 2.9\n")
T0 = 1577836800.0 + 600  # 2020-01-01T00:10:00Z
APID = {"fgl": 0x460, "fgh": 0x461, "fge": 0x462}


def text(path):
    with open(path) as f:
        return f.read()


def run(*args):
    return subprocess.run([FGMCAL, *args], capture_output=True, text=True, timeout=300)


def header(dt, rate_code, filt, mode, ranges):
    h = bytearray(16)
    h[0], h[1] = APID[dt] >> 8, APID[dt] & 0xFF
    h[13] = (filt << 6) | (mode << 2)
    h[14] = (ranges[0] << 4) | ranges[1]
    h[15] = (ranges[2] << 4) | rate_code
    return list(h)


def packets(dt, rng):
    """(sample times, counts, header bytes, header times) of one data type: packets
    of varying state, each header timed at its packet's first sample (the case
    where the mission's rule gives sample 0 of packet k header k, the others k+1)."""
    times, counts, heds, hed_times = [], [], [], []
    t = T0 + {"fgl": 0.0, "fgh": 1.0, "fge": 2.0}[dt]
    for k in range(24):
        if dt == "fgl":
            code = (0, 2, 1)[k % 3]  # 4, 16, 8 Hz
            rate = 2.0 ** (2 + code)
        else:
            code, rate = 0, (128.0 if dt == "fgh" else 8.0)
        filt = 2 if (dt != "fge" and k % 4 != 3) else 0
        mode = 1 if k == 7 else 0
        ranges = (8, 8, 8) if k % 5 else (7, 8, 9)
        n = {"fgl": 20, "fgh": 96, "fge": 12}[dt]
        heds.append(header(dt, code, filt, mode, ranges))
        hed_times.append(t)
        for i in range(n):
            times.append(t + i / rate)
            # A spinning ~20000 nT field in counts, with a DAC-size step now and then.
            ph = 2 * math.pi * (t + i / rate) / 3.0
            counts.append([int(132000 + 60000 * math.sin(ph + c) + rng.choice((0, 0, 0, 1600))) for c in range(3)])
        t += n / rate
    return times, counts, heds, hed_times


def mission_rows(dt, times, counts, heds, hed_times):
    """Rows with the state of the header the mission's rule picks (thm_cal_fgm.pro L596-600)."""
    rows, i = [], 0
    for t, b in zip(times, counts):
        while t > hed_times[i] and i < len(hed_times) - 1:
            i += 1
        h = heds[i]
        rate = 2.0 ** (2 + (h[15] & 7)) if dt == "fgl" else (128.0 if dt == "fgh" else 8.0)
        filt = 0 if dt == "fge" else (h[13] & 0xF0) >> 6
        mode = 0 if dt == "fge" else (h[13] & 0x0C) >> 2
        rows.append(dict(time=t, type=dt, rate=rate, range=8, ranges=(h[14] >> 4, h[14] & 15, h[15] >> 4), mode=mode,
                         filter=filt, spin=0.0, b=b, hed=i))
    return rows


def make_l1(path, data, extra=(), hed_dims=(16,), **writer_opts):
    """extra: (name, type, dims, records, Writer.var keyword arguments) written first, before the L1 variables."""
    w = cdf_py.Writer(**writer_opts)
    for name, typ, dims, records, opts in extra:
        w.var(name, typ, dims, records, **opts)
    for dt, (times, counts, heds, hed_times) in data.items():
        w.var(f"tha_{dt}", cdf_py.CDF_INT4, [3], counts)
        w.var(f"tha_{dt}_time", cdf_py.CDF_DOUBLE, [], [[t] for t in times])
        w.var(f"tha_{dt}_hed", cdf_py.CDF_UINT1, list(hed_dims), heds)
        w.var(f"tha_{dt}_hed_time", cdf_py.CDF_DOUBLE, [], [[t] for t in hed_times])
    w.gattr("Project", "THEMIS")
    w.write(path)


# Variables fgmcal's reader cannot decode (issue 37): a column-major [2,3] array
# (two varying dimensions) and a variable whose CPR names RLE.
UNDECODABLE = (("tha_fgm_matrix", cdf_py.CDF_INT4, [2, 3], [[1, 4, 2, 5, 3, 6]] * 5, {}),
               ("tha_fgm_rle", cdf_py.CDF_INT4, [3], [[0, 0, 0]] * 5, dict(cpr_type=1)))


def tt2000(t):
    """TT2000 ns of unix time t (CDF.md s.1), leap seconds through 2017."""
    leaps = [(1136073600, 33), (1230768000, 34), (1341100800, 35), (1435708800, 36), (1483228800, 37)]
    tai = 32
    for start, s in leaps:
        if t >= start:
            tai = s
    whole = math.floor(t)
    return (int(whole) - 946728000 + tai) * 1000000000 + 32184000000 + round((t - whole) * 1e9)


class L1(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-cdf-")
        cls.dir = cls.tmp.name
        cls.cal = os.path.join(cls.dir, "tha_fgmcal.txt")
        with open(cls.cal, "w") as f:
            f.write(CAL)
        rng = random.Random(23)
        cls.data = {dt: packets(dt, rng) for dt in ("fgl", "fgh", "fge")}
        cls.l1 = os.path.join(cls.dir, "tha_l1_fgm_20200101_v01.cdf")
        make_l1(cls.l1, cls.data)

    def apply(self, *args, ok=True):
        p = run("apply", "--cal", self.cal, *args)
        if ok:
            self.assertEqual(p.returncode, 0, p.stderr)
        return p

    def test_header_rule_and_calibration_equal_the_mission(self):
        """Each data type within 1e-9 nT of the transcription, flags and cal_time equal;
        the header rule is visible (sample 0 of a packet takes its own header)."""
        recs = ref.parse_cal(CAL, 0)
        for dt in ("fgl", "fgh", "fge"):
            out = os.path.join(self.dir, f"m_{dt}.csv")
            self.apply("--in", self.l1, "--datatype", dt, "--out", out, "--profile", "spedas", "--spin-tone", "off")
            rows = mission_rows(dt, *self.data[dt])
            want = ref.spedas_apply(recs, rows, 0)
            header, got = read_out(out)
            self.assertEqual(len(got), len(want), dt)
            for k, (g, w) in enumerate(zip(got, want)):
                self.assertEqual(float(g[0]), rows[k]["time"], f"{dt} row {k}: time")
                for c in range(3):
                    gv = float(g[1 + c])
                    if math.isnan(w[c]):
                        self.assertTrue(math.isnan(gv), f"{dt} row {k}")
                    else:
                        self.assertLessEqual(abs(gv - w[c]), 1e-9, f"{dt} row {k} comp {c}: {gv} vs {w[c]}")
                self.assertEqual(int(g[4]), w[3], f"{dt} row {k} flags")
                self.assertEqual(float(g[5]), w[4], f"{dt} row {k} cal_time")
            # The mission's rule: within a packet after the first, sample 0 keeps the previous header.
            idx = [r["hed"] for r in rows]
            n0 = {"fgl": 20, "fgh": 96, "fge": 12}[dt]
            self.assertEqual(idx[:2], [0, 1])
            self.assertEqual(idx[n0:n0 + 2], [1, 2])

    def test_l1_equals_the_same_rows_as_csv_in_the_seed_profile(self):
        for dt in ("fgl", "fgh"):
            rows = mission_rows(dt, *self.data[dt])
            raw = os.path.join(self.dir, f"raw_{dt}.csv")
            # The seed profile uses the header's ranges, per axis; the CSV has one range column:
            # rows whose axes share a range must be identical.
            same = [r for r in rows if len(set(r["ranges"])) == 1]
            self.assertGreater(len(same), len(rows) // 2)
            for r in rows:
                r["range"] = r["ranges"][0]
            write_rows(raw, rows)
            a, b = os.path.join(self.dir, f"l1_{dt}.csv"), os.path.join(self.dir, f"csv_{dt}.csv")
            self.apply("--in", self.l1, "--datatype", dt, "--out", a)
            self.apply("--in", raw, "--out", b)
            la, lb = text(a).splitlines(), text(b).splitlines()
            self.assertEqual(len(la), len(lb))
            for k, r in enumerate(rows):  # rows whose axes share a range are identical to the CSV path
                if len(set(r["ranges"])) == 1:
                    self.assertEqual(la[k + 1], lb[k + 1], f"{dt} row {k}")

    def test_every_encoding_and_compression_gives_the_same_bytes(self):
        outs = []
        for name, opts in (("plain", {}), ("be_cvvr", dict(big_endian=True, cvvr_level=6, block_records=37)),
                           ("whole", dict(whole_file_gzip=True, block_records=500)),
                           ("v26", dict(version=2, block_records=300)),
                           ("v26_be_gzip", dict(version=2, big_endian=True, cvvr_level=3, block_records=64)),
                           ("v26_whole", dict(version=2, whole_file_gzip=True))):
            path = os.path.join(self.dir, f"tha_l1_fgm_20200101_{name}.cdf")
            make_l1(path, self.data, **opts)
            out = os.path.join(self.dir, f"enc_{name}.csv")
            self.apply("--in", path, "--out", out, "--profile", "spedas")
            outs.append([text(out.replace(".csv", f"_{dt}.csv")) for dt in ("fgl", "fgh", "fge")])
        for k in range(1, len(outs)):
            for dt, x, y in zip(("fgl", "fgh", "fge"), outs[0], outs[k]):
                if x != y:  # (assertEqual's diff of two large texts takes minutes)
                    bad = next(i for i, (p, q) in enumerate(zip(x.splitlines(), y.splitlines())) if p != q)
                    self.fail(f"variant {k}, {dt}: line {bad} differs: {x.splitlines()[bad]!r} vs "
                              f"{y.splitlines()[bad]!r}")

    def test_cdf_out_equals_the_csv_bit_for_bit_and_jcdf_reads_it(self):
        csv = os.path.join(self.dir, "o.csv")
        cdf = os.path.join(self.dir, "o.cdf")
        self.apply("--in", self.l1, "--datatype", "fgh", "--out", csv, "--profile", "spedas")
        self.apply("--in", self.l1, "--datatype", "fgh", "--out", cdf, "--profile", "spedas")
        header, rows = read_out(csv)
        r = cdf_py.Reader(cdf)
        ssl = r.values("tha_fgh_ssl")
        self.assertEqual(len(ssl), 3 * len(rows))
        times = r.values("tha_fgh_time")
        want_t = self.data["fgh"][0]
        self.assertEqual([struct.pack("<d", x) for x in times], [struct.pack("<d", x) for x in want_t])
        for k, row in enumerate(rows):
            for c in range(3):
                a, b = float(row[1 + c]), ssl[3 * k + c]
                self.assertTrue(a == b or (math.isnan(a) and math.isnan(b)), f"row {k} comp {c}: {a} vs {b}")
        self.assertEqual(r.values("tha_fgh_flags"), [int(x[4]) for x in rows])
        self.assertEqual(r.values("tha_fgh_cal_time"), [float(x[5]) for x in rows])
        bt = r.values("tha_fgh_btotal")
        for k, row in enumerate(rows[:50]):
            x, y, z = (float(v) for v in row[1:4])
            self.assertAlmostEqual(bt[k], math.sqrt(x * x + y * y + z * z), delta=1e-9 * max(1.0, bt[k]))
        self.assertEqual(r.values("tha_fgh_epoch"), [tt2000(t) for t in want_t])
        self.assertEqual(r.values("tha_fgh_labl"), ["bx", "by", "bz"])
        num = r.vars["tha_fgh_ssl"]["num"]
        va = r.vattrs
        self.assertEqual(va["DEPEND_0"][num], "tha_fgh_epoch")
        self.assertEqual(va["DEPEND_TIME"][num], "tha_fgh_time")
        self.assertEqual(va["LABL_PTR_1"][num], "tha_fgh_labl")
        self.assertEqual(va["VAR_TYPE"][num], "data")
        self.assertEqual(va["UNITS"][num], "nT")
        self.assertEqual(va["FILLVAL"][num], [-1e31])
        self.assertEqual(va["COORDINATE_SYSTEM"][num], "SSL")
        self.assertEqual(va["VAR_TYPE"][r.vars["tha_fgh_labl"]["num"]], "metadata")
        for g in ("Project", "Source_name", "Discipline", "Data_type", "Descriptor", "Data_version",
                  "Logical_file_id", "Logical_source", "Logical_source_description", "PI_name", "PI_affiliation",
                  "Mission_group", "Instrument_type", "TEXT", "Generated_by", "Generation_date"):
            self.assertIn(g, r.gattrs, g)
        self.assertEqual(r.gattrs["Logical_source"][0], "tha_l2_fgm")
        # ISTP: Logical_file_id starts with Logical_source whatever the file is called (issue 37).
        self.assertEqual(r.gattrs["Logical_file_id"][0], "tha_l2_fgm_20200101_v01")
        for v in ("tha_fgh_flags", "tha_fgh_cal_time"):
            self.assertIn(r.vars[v]["num"], va["VALIDMIN"], v)
            self.assertIn(r.vars[v]["num"], va["VALIDMAX"], v)
        self.jcdf_agrees(cdf, rows)

    def jcdf_agrees(self, cdf, rows):
        p = subprocess.run(["java", "-cp", JCDF, "uk.ac.bristol.star.cdf.util.CdfList", "-data", cdf],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        text = p.stdout
        block = text.split("tha_fgh_ssl")[1].split("Variable ")[0]
        for attr in ("VAR_TYPE:\tdata", "DEPEND_0:\ttha_fgh_epoch", "DEPEND_TIME:\ttha_fgh_time",
                     "LABL_PTR_1:\ttha_fgh_labl", "UNITS:\tnT", "FILLVAL:\t-1.0E31"):
            self.assertIn(attr, block)
        vals = re.findall(r"^\s*(\d+):\t(.*)$", block, re.M)
        self.assertEqual(len(vals), len(rows))
        for (k, line), row in zip(vals, rows):
            for a, b in zip(line.split(", "), row[1:4]):
                x, y = float(a), float(b)
                if math.isnan(y):
                    self.assertTrue(math.isnan(x))
                else:  # JCDF's printing is not always the shortest form: 2 ulp
                    self.assertLessEqual(abs(x - y), 2 * math.ulp(y), f"record {k}: {a} vs {b}")
        epochs = text.split("tha_fgh_epoch")[1].split("Variable ")[0]
        self.assertIn("2020-01-01T00:10:01.000000000", epochs)

    def test_cdf_2_5_reads_exactly_as_2_6(self):
        """issue 37: a CDF 2.5 file (magic 0000FFFF, CDR release 5) was refused ("a CDF older than 2.6"); its
        records are 2.6's, so every output equals the v3 and the v2.6 file's, byte for byte."""
        outs = {}
        for name, opts in (("v3", {}), ("v26", dict(version=2, block_records=300)),
                           ("v25", dict(version=2.5, block_records=300)),
                           ("v25_be", dict(version=2.5, big_endian=True, block_records=64))):
            path = os.path.join(self.dir, f"tha_l1_fgm_20200101_{name}_spedas.cdf")
            make_l1(path, self.data, **opts)
            if name == "v25":
                with open(path, "rb") as f:
                    head = f.read(8 + 20)
                self.assertEqual(head[:8], b"\x00\x00\xff\xff\x00\x00\xff\xff")
                self.assertEqual(struct.unpack(">ii", head[8 + 12:8 + 20]), (2, 5))  # CDR version, release
            out = os.path.join(self.dir, f"v25_{name}.csv")
            self.apply("--in", path, "--out", out, "--profile", "spedas")
            outs[name] = [text(out.replace(".csv", f"_{dt}.csv")) for dt in ("fgl", "fgh", "fge")]
        for name in ("v26", "v25", "v25_be"):
            self.assertTrue(outs[name] == outs["v3"], name)  # (assertEqual's diff of large texts takes minutes)
        # The times are the written ones, exactly.
        _, got = read_out(os.path.join(self.dir, "v25_v25_fgh.csv"))
        self.assertEqual([float(g[0]) for g in got], self.data["fgh"][0])

    def test_a_variable_it_cannot_decode_stops_only_what_needs_it(self):
        """issue 37: a column-major variable with two varying dimensions made the whole file unreadable at open.
        Now it is refused when read, naming it, and the file's other variables read normally."""
        ref_out = os.path.join(self.dir, "undec_ref.csv")
        self.apply("--in", self.l1, "--out", ref_out, "--profile", "spedas")
        want = [text(ref_out.replace(".csv", f"_{dt}.csv")) for dt in ("fgl", "fgh", "fge")]
        for name, opts in (("v3", {}), ("v26", dict(version=2)), ("v25", dict(version=2.5))):
            path = os.path.join(self.dir, f"tha_l1_fgm_20200101_undec_{name}.cdf")
            make_l1(path, self.data, extra=UNDECODABLE, row_major=False, **opts)
            out = os.path.join(self.dir, f"undec_{name}.csv")
            self.apply("--in", path, "--out", out, "--profile", "spedas")
            got = [text(out.replace(".csv", f"_{dt}.csv")) for dt in ("fgl", "fgh", "fge")]
            self.assertTrue(got == want, name)
        # A variable the L1 layout needs: its read fails, naming the file, the variable and why.
        path = os.path.join(self.dir, "tha_l1_fgm_20200101_cmhed.cdf")
        make_l1(path, self.data, hed_dims=(2, 8), row_major=False)
        p = self.apply("--in", path, "--datatype", "fgh", "--out", os.path.join(self.dir, "cmhed.csv"), ok=False)
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn(path + ": tha_fgh_hed: column-major with 2 varying dimensions: not supported", p.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.dir, "cmhed.csv")))

    def test_the_tests_own_writer_is_read_by_jcdf_in_every_variant(self):
        """cdf_py makes the L1 files: JCDF, an independent reader, must read them as meant."""
        times = self.data["fgh"][0]
        for name, opts in (("v3", {}), ("v3_be_cvvr", dict(big_endian=True, cvvr_level=6, block_records=37)),
                           ("v26_whole", dict(version=2, whole_file_gzip=True)), ("v25", dict(version=2.5)),
                           ("v25_column_major", dict(version=2.5, row_major=False, extra=UNDECODABLE))):
            path = os.path.join(self.dir, f"tha_l1_fgm_jcdf_{name}.cdf")
            make_l1(path, self.data, **opts)
            p = subprocess.run(["java", "-cp", JCDF, "uk.ac.bristol.star.cdf.util.CdfList", "-data", path],
                               capture_output=True, text=True, timeout=120)
            self.assertEqual(p.returncode, 0, p.stderr)
            block = p.stdout.split("tha_fgh_time ")[1].split("Variable ")[0]
            vals = [float(v) for _, v in re.findall(r"^\s*(\d+):\t(.*)$", block, re.M)]
            self.assertEqual(len(vals), len(times), name)
            for a, b in zip(vals, times):
                self.assertLessEqual(abs(a - b), 2 * math.ulp(b), name)
            counts = p.stdout.split("tha_fgh ")[1].split("Variable ")[0]
            first = re.findall(r"^\s*0:\t(.*)$", counts, re.M)[0]
            self.assertEqual([int(x) for x in first.split(", ")], self.data["fgh"][1][0], name)

    def test_without_datatype_each_type_goes_to_its_own_file(self):
        out = os.path.join(self.dir, "each.cdf")
        self.apply("--in", self.l1, "--out", out)
        for dt in ("fgl", "fgh", "fge"):
            r = cdf_py.Reader(os.path.join(self.dir, f"each_{dt}.cdf"))
            self.assertEqual(len(r.values(f"tha_{dt}_time")), len(self.data[dt][0]))
        self.assertFalse(os.path.exists(out))


class SpinFitsCdf(unittest.TestCase):
    def test_spin_fits_and_dsl_as_cdf_equal_the_csv_bit_for_bit(self):
        tmp = tempfile.TemporaryDirectory(prefix="fgmcal-fgscdf-")
        cal = os.path.join(tmp.name, "thb_fgmcal.txt")
        with open(cal, "w") as f:
            f.write(CAL)
        raw = os.path.join(tmp.name, "raw.csv")
        rng = random.Random(5)
        with open(raw, "w") as f:
            f.write("time,b1,b2,b3,datatype,rate_hz,range,mode,filter,spin_period,sun_pulse_time\n")
            for i in range(16 * 60):
                t = T0 + i / 16.0
                sun = T0 + 3.0 * math.floor(i / 48.0)
                ph = 2 * math.pi * (t - sun) / 3.0
                b = [int(8000 * math.cos(ph) + rng.randint(-3, 3)), int(-8000 * math.sin(ph)), 1200 + rng.randint(-3, 3)]
                f.write(f"{t!r},{b[0]},{b[1]},{b[2]},fgl,16,8,0,2,3.0,{sun!r}\n")
        outs = {}
        for ext in ("csv", "cdf"):
            o, fits = os.path.join(tmp.name, f"o.{ext}"), os.path.join(tmp.name, f"fits.{ext}")
            p = run("apply", "--cal", cal, "--in", raw, "--out", o, "--coordinates", "dsl", "--spin-fits", fits)
            self.assertEqual(p.returncode, 0, p.stderr)
            outs[ext] = (o, fits)
        _, rows = read_out(outs["csv"][0])
        r = cdf_py.Reader(outs["cdf"][0])
        dsl = r.values("thb_fgl_dsl")
        self.assertEqual(len(dsl), 3 * len(rows))
        for k, row in enumerate(rows):
            for c in range(3):
                a, b = float(row[6 + c]), dsl[3 * k + c]
                self.assertTrue(a == b or (math.isnan(a) and math.isnan(b)), f"row {k}: {a} vs {b}")
        self.assertEqual(r.vattrs["COORDINATE_SYSTEM"][r.vars["thb_fgl_dsl"]["num"]], "DSL")
        header, fits = read_out(outs["csv"][1])
        self.assertEqual(header, ["time", "bx", "by", "bz", "a", "sigma", "npoints"])
        self.assertGreater(len(fits), 15)
        f = cdf_py.Reader(outs["cdf"][1])
        self.assertEqual(f.values("thb_fgs_time"), [float(x[0]) for x in fits])
        got = f.values("thb_fgs_dsl")
        for k, row in enumerate(fits):
            for c in range(3):
                a, b = float(row[1 + c]), got[3 * k + c]
                self.assertTrue(a == b or (math.isnan(a) and math.isnan(b)), f"fit {k}: {a} vs {b}")
        self.assertEqual(f.values("thb_fgs_a"), [float(x[4]) for x in fits])
        self.assertEqual(f.values("thb_fgs_npoints"), [int(x[6]) for x in fits])
        self.assertEqual(f.vattrs["DEPEND_TIME"][f.vars["thb_fgs_dsl"]["num"]], "thb_fgs_time")
        tmp.cleanup()


class StateAttitude(unittest.TestCase):
    def test_a_state_cdf_and_the_same_attitude_as_csv_give_the_same_bytes(self):
        tmp = tempfile.TemporaryDirectory(prefix="fgmcal-state-")
        cal = os.path.join(tmp.name, "tha_fgmcal.txt")
        with open(cal, "w") as f:
            f.write(CAL)
        att = [(T0 - 120 + 60 * k, 40.0 + 0.05 * k + (360.0 if k == 3 else 0.0), 63.0 - 0.02 * k) for k in range(8)]
        csv_att = os.path.join(tmp.name, "att.csv")
        with open(csv_att, "w") as f:
            f.write("time,spinras,spindec\n" + "".join(f"{t!r},{ra!r},{d!r}\n" for t, ra, d in att))
        state = os.path.join(tmp.name, "tha_l1_state_20200101_v01.cdf")
        w = cdf_py.Writer(cvvr_level=4, block_records=3)
        w.var("tha_state_time", cdf_py.CDF_DOUBLE, [], [[t] for t, _, _ in att])
        for name, col in (("tha_spinras", 1), ("tha_spindec", 2)):
            v = w.var(name, cdf_py.CDF_DOUBLE, [], [[r[col]] for r in att])
            w.vattr("DEPEND_TIME", v, cdf_py.CDF_CHAR, "tha_state_time")
        w.write(state)
        raw = os.path.join(tmp.name, "raw.csv")
        with open(raw, "w") as f:
            f.write("time,b1,b2,b3,datatype,rate_hz,sun_pulse_time\n")
            for i in range(400):
                t = T0 + i / 4.0
                f.write(f"{t!r},{1000 + i},{-2000 + 3 * i},{500 - i},fgl,4,{T0 + 3.0 * math.floor(i / 12.0)!r}\n")
        outs = []
        for a in (csv_att, state):
            o = os.path.join(tmp.name, f"o{len(outs)}.csv")
            p = run("apply", "--cal", cal, "--in", raw, "--out", o, "--coordinates", "dsl,gse,gsm", "--attitude", a)
            self.assertEqual(p.returncode, 0, p.stderr)
            outs.append(text(o))
        self.assertEqual(outs[0], outs[1])
        self.assertNotIn(",nan,nan,nan\n", outs[0].splitlines()[5] + "\n")
        # A state file without the declination: the file and the variable named.
        w = cdf_py.Writer()
        w.var("tha_state_time", cdf_py.CDF_DOUBLE, [], [[t] for t, _, _ in att])
        w.var("tha_spinras", cdf_py.CDF_DOUBLE, [], [[r[1]] for r in att])
        bad = os.path.join(tmp.name, "tha_l1_state_bad.cdf")
        w.write(bad)
        p = run("apply", "--cal", cal, "--in", raw, "--out", os.path.join(tmp.name, "x.csv"), "--coordinates", "gse",
                "--attitude", bad)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn(bad + ": th?_spindec: missing", p.stderr)
        tmp.cleanup()


class UndecodableInState(unittest.TestCase):
    def test_a_state_cdf_with_a_variable_it_cannot_decode_serves_its_model_and_attitude(self):
        """issue 37: the spin model and the attitude of a column-major state file with an extra [2,3] array and
        an RLE variable equal those of the plain file (only the variables they need are read)."""
        import state_cdf
        tmp = tempfile.TemporaryDirectory(prefix="fgmcal-stateundec-")
        t0 = T0 - 600.0
        syn = state_cdf.synth_segments(t0, t0 + 3600.0, period=3.0, seed=11)
        att = [(t0 + 60.0 * k, 40.0 + 0.05 * k, 63.0 - 0.02 * k) for k in range(62)]
        kw = dict(spinras=[(t, ra) for t, ra, _ in att], spindec=[(t, d) for t, _, d in att])
        plain = state_cdf.write_state(os.path.join(tmp.name, "p", "tha_l1_state_20200101.cdf"), "a", syn.segments,
                                      **kw)
        odd = state_cdf.write_state(os.path.join(tmp.name, "u", "tha_l1_state_20200101.cdf"), "a", syn.segments,
                                    row_major=False, extra_vars=UNDECODABLE, **kw)
        cal = os.path.join(tmp.name, "tha_fgmcal.txt")
        with open(cal, "w") as f:
            f.write(CAL)
        raw = os.path.join(tmp.name, "raw.csv")
        with open(raw, "w") as f:
            f.write("time,b1,b2,b3,datatype,rate_hz\n")
            f.write("".join(f"{T0 + i / 4.0!r},{1000 + i},{-2000 + 3 * i},{500 - i},fgl,4\n" for i in range(400)))
        outs = []
        for state in (plain, odd):
            p = run("spin-model", "--state", state, "--at", str(t0 + 100.5), str(t0 + 1800.25), str(t0 + 3000.0))
            self.assertEqual(p.returncode, 0, p.stderr)
            o = os.path.join(tmp.name, f"o{len(outs)}.csv")
            q = run("apply", "--cal", cal, "--in", raw, "--out", o, "--state", state, "--attitude", state,
                    "--coordinates", "dsl,gse")
            self.assertEqual(q.returncode, 0, q.stderr)
            outs.append((p.stdout, text(o)))
        self.assertEqual(outs[0], outs[1])
        self.assertEqual(len(outs[0][0].splitlines()), 4)
        tmp.cleanup()


class BadFiles(unittest.TestCase):
    """Each bad file: exit non-zero, one message naming the file, the variable and the problem, no output."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="fgmcal-cdfbad-")
        cls.dir = cls.tmp.name
        cls.cal = os.path.join(cls.dir, "tha_fgmcal.txt")
        with open(cls.cal, "w") as f:
            f.write(CAL)
        cls.data = {"fgl": packets("fgl", random.Random(3))}

    def test_a_file_named_cdf_that_is_not_one_is_said_so(self):
        """issue 37: it was parsed as CSV ("--datatype is for L1 CDF input", "lacks required column 'time'")."""
        path = os.path.join(self.dir, "tha_l1_fgm_20200101_v01.cdf")
        with open(path, "wb") as f:
            f.write(b"time,b1,b2,b3\n1,2,3,4\n")
        for extra in (("--datatype", "fgl"), ()):
            out = os.path.join(self.dir, "broken_out.csv")
            p = run("apply", "--cal", self.cal, "--in", path, *extra, "--out", out)
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn(path + ": not a CDF file", p.stderr)
            self.assertFalse(os.path.exists(out))
        p = run("apply", "--cal", self.cal, "--in", path, "--out", os.path.join(self.dir, "x.csv"), "--coordinates",
                "gse", "--attitude", path)
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("not a CDF file", p.stderr)
        # The same for every command that reads L1 or state CDFs.
        state = os.path.join(self.dir, "tha_l1_state_20200101.cdf")
        with open(state, "wb") as f:
            f.write(b"not a CDF either\n")
        replay = os.path.join(os.path.dirname(os.path.dirname(FGMCAL)), "tools", "fgm-replay")
        for cmd in ([FGMCAL, "spin-model", "--state", state, "--at", "1"],
                    [FGMCAL, "l2", "--cal", self.cal, "--in", path, "--state", state, "--out-tree",
                     os.path.join(self.dir, "l2x")],
                    [replay, path, "--output", "ipc://" + os.path.join(self.dir, "replay.ipc")]):
            q = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
            self.assertEqual(q.returncode, 1, (cmd, q.stderr))
            self.assertIn(": not a CDF file", q.stderr, cmd)

    def expect_error(self, path, *words):
        out = os.path.join(self.dir, "bad_out.csv")
        p = run("apply", "--cal", self.cal, "--in", path, "--datatype", "fgl", "--out", out)
        self.assertNotEqual(p.returncode, 0)
        self.assertNotIn("Traceback", p.stderr)
        self.assertLess(p.returncode, 128, "killed by a signal")
        for w in words:
            self.assertIn(w, p.stderr)
        self.assertFalse(os.path.exists(out))
        self.assertFalse(os.path.exists(out + ".part"))
        return p.stderr

    def good_bytes(self, **opts):
        w = cdf_py.Writer(**opts)
        times, counts, heds, hed_times = self.data["fgl"]
        return w, times, counts, heds, hed_times

    def write(self, name, fn):
        w, times, counts, heds, hed_times = self.good_bytes()
        fn(w, times, counts, heds, hed_times)
        path = os.path.join(self.dir, name)
        w.write(path)
        return path

    def test_truncated(self):
        path = os.path.join(self.dir, "tha_l1_fgm_trunc.cdf")
        make_l1(path, self.data)
        b = open(path, "rb").read()
        with open(path, "wb") as f:
            f.write(b[: len(b) - 900])
        self.expect_error(path, path)

    def test_wrong_magic(self):
        path = os.path.join(self.dir, "tha_l1_fgm_magic.cdf")
        make_l1(path, self.data)
        b = bytearray(open(path, "rb").read())
        b[2] = 0x26  # CDF26001...: no longer a CDF magic: read as CSV, which it is not
        with open(path, "wb") as f:
            f.write(b)
        p = run("apply", "--cal", self.cal, "--in", path, "--out", os.path.join(self.dir, "m.csv"))
        self.assertNotEqual(p.returncode, 0)
        self.assertIn(path, p.stderr)

    def test_missing_variable(self):
        def fn(w, times, counts, heds, hed_times):
            w.var("tha_fgl", cdf_py.CDF_INT4, [3], counts)
            w.var("tha_fgl_time", cdf_py.CDF_DOUBLE, [], [[t] for t in times])
        self.expect_error(self.write("tha_l1_fgm_nohed.cdf", fn), "tha_fgl_hed", "missing")

    def test_wrong_shape(self):
        def fn(w, times, counts, heds, hed_times):
            w.var("tha_fgl", cdf_py.CDF_INT4, [2], [c[:2] for c in counts])
            w.var("tha_fgl_time", cdf_py.CDF_DOUBLE, [], [[t] for t in times])
        self.expect_error(self.write("tha_l1_fgm_shape.cdf", fn), "tha_fgl:", "2 values per record, not 3")

    def test_counts_disagree(self):
        def fn(w, times, counts, heds, hed_times):
            w.var("tha_fgl", cdf_py.CDF_INT4, [3], counts)
            w.var("tha_fgl_time", cdf_py.CDF_DOUBLE, [], [[t] for t in times[:-5]])
            w.var("tha_fgl_hed", cdf_py.CDF_UINT1, [16], heds)
            w.var("tha_fgl_hed_time", cdf_py.CDF_DOUBLE, [], [[t] for t in hed_times])
        self.expect_error(self.write("tha_l1_fgm_count.cdf", fn), "tha_fgl_time", "records for")

    def test_unsupported_compression(self):
        path = os.path.join(self.dir, "tha_l1_fgm_rle.cdf")
        make_l1(path, self.data, cvvr_level=6)
        b = bytearray(open(path, "rb").read())
        i = b.find(struct.pack(">qi", 28, 11))  # the first CPR: GZIP (5) -> RLE (1)
        b[i + 12:i + 16] = struct.pack(">i", 1)
        with open(path, "wb") as f:
            f.write(b)
        self.expect_error(path, "compression type 1 not supported")

    def test_a_cdf_before_2_5_is_refused_at_open(self):
        """Magic 0000FFFF with CDR release 4: 2.4's VDR is not 2.6's, so the file is refused, naming the version."""
        path = os.path.join(self.dir, "tha_l1_fgm_v24.cdf")
        make_l1(path, self.data, version=2.5)
        b = bytearray(open(path, "rb").read())
        self.assertEqual(struct.unpack(">ii", b[8 + 12:8 + 20]), (2, 5))
        b[8 + 16:8 + 20] = struct.pack(">i", 4)
        with open(path, "wb") as f:
            f.write(b)
        self.expect_error(path, path + ": a CDF 2.4 (magic 0000FFFF, before 2.5): not supported")

    def test_unsupported_encoding(self):
        path = os.path.join(self.dir, "tha_l1_fgm_vax.cdf")
        make_l1(path, self.data)
        b = bytearray(open(path, "rb").read())
        b[8 + 28:8 + 32] = struct.pack(">i", 3)  # VAX
        with open(path, "wb") as f:
            f.write(b)
        self.expect_error(path, "encoding 3")


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]], verbosity=2)
