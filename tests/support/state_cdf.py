"""Synthetic THEMIS L1 state CDFs (th?_l1_state_YYYYMMDD.cdf) for the tests of fgmcal's
spin-model reader, written with cdf_py.Writer (no code shared with fgmcal).

The spin-model reference that reads these files back is spinmodel_ref.py (an independent
transcription of SPEDAS IDL at spedas/bleeding_edge 5156bfd).

FILE LAYOUT (what write_state() writes; P = "th" + probe letter, e.g. "tha")
==========================================================================

Every variable is a zVariable, 0-dimensional (one scalar a record, dims [], NumElems 1),
record-varying (but the optional P_X_epoch0), uncompressed, little-endian (CDR encoding
6) unless big_endian/cvvr_level ask otherwise. Type codes: CDF_DOUBLE 45, CDF_INT4 4 (any
variable's type can be changed with types={suffix: code}: a reader must accept every
numeric type and convert to double).

Time bases (CDF_DOUBLE, unix seconds UTC, VAR_TYPE support_data, DEPEND_0 the base's
virtual epoch, e.g. P_spin_epoch, which is NOT in the file unless virtual_epochs=True):

  P_state_time            times of P_spinras, P_spindec (only written when they are)
  P_spin_time             segment start times t1 of the standard model
  P_spin_ecl_time         segment start times t1 of the eclipse (_ecl_) model
  P_spin_corr_time        times of P_spin_correction, P_spinras_correction,
                          P_spindec_correction (the three share one time variable, per
                          the mission's processing history "Shares time variable with spin
                          phase corrections"; the NAME of this variable is not confirmed by
                          any source read: SPEDAS reaches it only through DEPEND_TIME, and so
                          must a reader; corr_time_name= renames it)
  P_spin_fgm_corr_time    start times of the FGM pseudo-DSL offsets (standard prefix)
  P_spin_ecl_fgm_corr_time  the same for the _ecl_ prefix (the one level 2 uses)

Per-segment variables of the standard model, one record per segment, DEPEND_TIME
P_spin_time, DEPEND_0 P_spin_epoch (the names SPEDAS asks for: thm_load_state.pro
L321-329, L361-370; thm_spinmodel__define.pro L60-80):

  P_spin_tend               CDF_DOUBLE  segment end time t2 (unix s)
  P_spin_spinper            CDF_DOUBLE  spin period at t1 (s): SPEDAS b = 360/spinper
  P_spin_c                  CDF_DOUBLE  phase quadratic coefficient (deg/s^2)
  P_spin_phaserr            CDF_DOUBLE  fit error
  P_spin_nspins             CDF_INT4    spins in the segment
  P_spin_npts               CDF_INT4    sun pulses used
  P_spin_maxgap             CDF_DOUBLE  largest gap between pulses (s)
  P_spin_initial_delta_phi  CDF_DOUBLE  eclipse delta-phi at t1 (deg)   } absent in files
  P_spin_idpu_spinper       CDF_DOUBLE  IDPU spin period in eclipse (s)  } before 2010-04
  P_spin_segflags           CDF_INT4    bit 0 shadow, bit 1 FGM-corrected } (delta_phi_vars=False)

The eclipse model: the same ten with the prefix P_spin_ecl_ (DEPEND_TIME P_spin_ecl_time).
Omitted with ecl=False (older files).

  P_spin_correction         CDF_DOUBLE  V03 spin phase correction (deg), DEPEND_TIME
                                        P_spin_corr_time (omitted when correction=None)
  P_spinras, P_spindec      CDF_DOUBLE  spin axis RA / Dec (deg, GEI), DEPEND_TIME P_state_time
  P_spinras_correction,     CDF_DOUBLE  their V03 corrections (deg), DEPEND_TIME
  P_spindec_correction                  P_spin_corr_time
  P_spin_fgm_corr_tend      CDF_DOUBLE  end of each eclipse's offset interval (unix s)
  P_spin_fgm_corr_offset    CDF_DOUBLE  its delta-phi offset (deg); both DEPEND_TIME
                                        P_spin_fgm_corr_time (its start)
  P_spin_ecl_fgm_corr_tend/_offset      the same with the _ecl_ prefix (level 2 reads these)

Variable attributes on every data variable: VAR_TYPE "support_data", DEPEND_TIME, DEPEND_0
(CDF_CHAR), CATDESC, FIELDNAM, UNITS (CDF_CHAR), FILLVAL (NaN, of the variable's own
type, for real variables; -2147483648 CDF_INT4 for CDF_INT4 ones; none for other integer
types). SPEDAS turns float values equal to a finite FILLVAL into NaN
(spd_cdf_info_to_tplot.pro L147-150): NaN never matches, so no value is changed.
Time variables: VAR_TYPE support_data, DEPEND_0, CATDESC, FIELDNAM, UNITS "sec".
Global attributes (CDF_CHAR): Project, Source_name, Discipline, Data_type, Descriptor,
Data_version, Logical_file_id, Logical_source (P_l1_state), Logical_source_description,
PI_name, TEXT, Generated_by.

virtual_epochs=True adds, for every time base X, P_X_epoch0 (CDF_EPOCH, not record-varying,
one record) and P_X_epoch (CDF_EPOCH, zero records, VIRTUAL "TRUE", FUNCT
"comp_themis_epoch", COMPONENT_0 P_X_epoch0, COMPONENT_1 P_X_time), as the mission's
masters declare them (HAPI/CDAWeb: thd_state_epoch, VIRTUAL, comp_themis_epoch,
components thd_state_epoch0 and thd_state_time). A reader takes times from DEPEND_TIME
(spd_cdf_info_to_tplot.pro L166-170), never from the epoch.

Which CDF types the mission's real files use for the integer variables is not confirmed by
any source read here (nspins/npts/segflags are IDL LONG fields in the SPEDAS segment
structure, thm_spinmodel__define.pro L215-217); INT4 is a choice.

Deliberately bad files: bad= one of
  "missing_spin"      P_spin_tend left out (no model: SPEDAS init returns 0, L82-88)
  "backwards"         two segments' records swapped (times go backwards: addseg case 5)
  "zero_spinper"      P_spin_spinper[0] = 0 (no model, L187-193)
  "zero_spinper_late" P_spin_spinper[1] = 0 (SPEDAS builds b = Inf for that segment)
  "mismatched_counts" P_spin_nspins one record short (IDL subscript error)
  "time_short"        P_spin_time one record short of P_spin_tend
and omit=("spin_c", ...) leaves any variables (suffixes after "P_") out.
"""
import bisect
import math
import os
import random
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cdf_py  # noqa: E402

CDF_INT2, CDF_INT4, CDF_FLOAT, CDF_DOUBLE, CDF_EPOCH, CDF_CHAR = 2, 4, 44, 45, 31, 51
SEG_FIELDS = ("tend", "spinper", "c", "phaserr", "nspins", "npts", "maxgap",
              "initial_delta_phi", "idpu_spinper", "segflags")
INT_FIELDS = ("nspins", "npts", "segflags")
UNITS = dict(tend="sec", spinper="sec", c="deg/sec^2", phaserr="sec", nspins="spins", npts="points",
             maxgap="sec", initial_delta_phi="deg", idpu_spinper="sec", segflags="unknown")
UNIX_TO_EPOCH_MS = 62167219200000.0  # CDF_EPOCH ms at 1970-01-01


# ----------------------------------------------------------------------------------------
# Synthetic segments
# ----------------------------------------------------------------------------------------

class Synth:
    """A true spin phase and the spin-model segments made from its sun pulses.

    Truth: Phi(t) = B (t - T0) + C (t - T0)^2 degrees (unwrapped; sun pulse k where
    Phi = 360 k), pulse k at pulses[k] (the double nearest the exact root, computed in the
    cancellation-free form). Segments start and end on pulses; within a segment
    b = B + 2 C (t1 - T0) (the true rate at its start, so spinper = 360/b) and c = C.

    segments     standard model (eclipse segments segflags 1, idpu_spinper 0, delta phi 0)
    ecl_segments eclipse model  (eclipse segments segflags ecl_segflags, idpu_spinper and
                 initial_delta_phi of the IDPU's free-running phase, see delta_phi())
    Each segment: dict(t1, tend, spinper, c, phaserr, nspins, npts, maxgap,
                       initial_delta_phi, idpu_spinper, segflags, k1, k2).
    """

    def phase_unwrapped(self, t):
        d = t - self.T0
        return self.B * d + self.C * d * d

    def phase_exact(self, t):
        """Phi(t) mod 360 with exact rational arithmetic on the doubles t, T0, B, C."""
        from fractions import Fraction as F
        d = F(t) - F(self.T0)
        p = F(self.B) * d + F(self.C) * d * d
        return float(p - 360 * math.floor(p / 360))

    def period(self, t):
        return 360.0 / (self.B + 2.0 * self.C * (t - self.T0))

    def last_pulse(self, t):
        """The last true pulse at or before t (None before the first)."""
        i = bisect.bisect_right(self.pulses, t) - 1
        return self.pulses[i] if i >= 0 else None

    def delta_phi(self, t, ecl_index):
        """The eclipse delta phi of the ecl model in eclipse ecl_index: delta0 +
        (Phi(t) - Phi(te)) - 360 (t - te) / idpu_spinper, te its first pulse."""
        ke, te, idpu = self.ecl_refs[ecl_index]
        return self.delta_phi0 + (self.phase_unwrapped(t) - 360.0 * ke) - 360.0 * (t - te) / idpu

    def by_day(self, correction=None):
        """[(day_start, segments, ecl_segments, correction)] by the UTC day of t1 (use with
        day_files=True, which leaves the spin across every midnight out, as consecutive
        daily files have it). correction: [(t, v)] split by day likewise."""
        days = {}
        for name in ("segments", "ecl_segments"):
            for s in getattr(self, name):
                d = math.floor(s["t1"] / 86400.0) * 86400.0
                days.setdefault(d, {"segments": [], "ecl_segments": [], "correction": []})[name].append(s)
        for t, v in correction or []:
            d = math.floor(t / 86400.0) * 86400.0
            days.setdefault(d, {"segments": [], "ecl_segments": [], "correction": []})["correction"].append((t, v))
        return [(d, x["segments"], x["ecl_segments"], x["correction"] or None) for d, x in sorted(days.items())]


def _pulse_time(T0, B, C, k):
    phi = 360.0 * k
    if k == 0:
        return T0
    return T0 + 2.0 * phi / (B + math.sqrt(B * B + 4.0 * C * phi))


def synth_segments(t0, t1, period=3.0, spin_down=1.0e-3, gaps=(), eclipse=(), seed=1,
                   min_spins=20, max_spins=400, ecl_min_spins=5, ecl_max_spins=40,
                   idpu_spinper=None, ecl_segflags=3, delta_phi0=0.5, phaserr=2.0e-5,
                   day_files=False, std_idpu=False):
    """Segments covering [t0, t1] of a true quadratic phase (a sun pulse at t0).

    period     spin period at t0 (s)
    spin_down  rate of change of the spin period, seconds per day (>0: spinning down);
               C = -180 P' / P^2 deg/s^2 (nonzero unless spin_down = 0)
    gaps       [(a, b)]: no pulses strictly inside; the segment before ends at the last
               pulse <= a, the next starts at the first pulse >= b (segments NOT contiguous:
               SPEDAS bridges them, thm_spinmodel__addseg.pro)
    eclipse    [(a, b)]: segments cut at the first pulses >= a and >= b; the ones between
               are flagged (standard: segflags 1; ecl model: ecl_segflags with idpu_spinper)
    idpu_spinper  the IDPU's spin period in eclipse (default: true period at eclipse start
               times 1 + 2e-4, so the delta phi drifts ~0.07 deg a spin)
    day_files  leave out the one spin across every UTC midnight (consecutive daily files)
    std_idpu   also give the standard model's eclipse segments idpu_spinper (their segflags
               stay 1: exercises SPEDAS's mask rules)
    """
    rng = random.Random(seed)
    s = Synth()
    s.T0, s.B = float(t0), 360.0 / period
    s.C = -180.0 * (spin_down / 86400.0) / (period * period)
    s.delta_phi0 = delta_phi0
    pulses = []
    k = 0
    while True:
        tk = _pulse_time(s.T0, s.B, s.C, k)
        if tk > t1:
            break
        pulses.append(tk)
        k += 1
    if len(pulses) < 3:
        raise ValueError("interval too short")
    s.pulses = pulses
    n = len(pulses)
    # Forced cuts: gaps (pairs of pulse indexes with nothing between), eclipse edges.
    missing = set()  # spin j (pulse j -> j+1) left out
    for a, b in gaps:
        ka = bisect.bisect_right(pulses, a) - 1
        kb = bisect.bisect_left(pulses, b)
        if ka < 0 or kb >= n or kb <= ka:
            raise ValueError("gap %r outside the pulses" % ((a, b),))
        missing.update(range(ka, kb))
    if day_files:
        d = math.floor(pulses[0] / 86400.0) * 86400.0 + 86400.0
        while d < pulses[-1]:
            j = bisect.bisect_right(pulses, d) - 1  # spin j .. j+1 holds midnight
            if pulses[j] == d:  # a pulse exactly at midnight: drop the spin before it
                j -= 1
            if 0 <= j < n - 1:
                missing.add(j)
            d += 86400.0
    ecl_ranges = []
    for a, b in eclipse:
        ka = bisect.bisect_left(pulses, a)
        kb = bisect.bisect_left(pulses, b)
        if not (0 < ka < kb < n):
            raise ValueError("eclipse %r outside the pulses" % ((a, b),))
        ecl_ranges.append((ka, kb))
    s.ecl_refs = []
    for ka, kb in ecl_ranges:
        idpu = idpu_spinper if idpu_spinper is not None else s.period(pulses[ka]) * (1.0 + 2.0e-4)
        s.ecl_refs.append((ka, pulses[ka], idpu))
    cuts = set()
    for ka, kb in ecl_ranges:
        cuts.update((ka, kb))

    def ecl_of(k1):
        for i, (ka, kb) in enumerate(ecl_ranges):
            if ka <= k1 < kb:
                return i
        return None

    # Runs of available spins.
    runs, start = [], 0
    for j in range(n - 1):
        if j in missing:
            if j > start:
                runs.append((start, j))
            start = j + 1
    if n - 1 > start:
        runs.append((start, n - 1))
    pieces = []
    for a, b in runs:
        inner = sorted(c for c in cuts if a < c < b)
        bounds = [a] + inner + [b]
        for x, y in zip(bounds, bounds[1:]):
            e = ecl_of(x)
            lo, hi = (ecl_min_spins, ecl_max_spins) if e is not None else (min_spins, max_spins)
            k1 = x
            while k1 < y:
                k2 = min(y, k1 + rng.randint(lo, hi))
                if 0 < y - k2 < lo:  # no tiny last piece
                    k2 = y
                pieces.append((k1, k2, e))
                k1 = k2
    s.segments, s.ecl_segments = [], []
    for k1, k2, e in pieces:
        ta, tb = pulses[k1], pulses[k2]
        b = s.B + 2.0 * s.C * (ta - s.T0)
        base = dict(t1=ta, tend=tb, spinper=360.0 / b, c=s.C, phaserr=phaserr * (0.5 + rng.random()),
                    nspins=k2 - k1, npts=k2 - k1 + 1,
                    maxgap=max(pulses[j + 1] - pulses[j] for j in range(k1, k2)),
                    initial_delta_phi=0.0, idpu_spinper=0.0, segflags=0, k1=k1, k2=k2)
        std, ecl = dict(base), dict(base)
        if e is not None:
            ke, te, idpu = s.ecl_refs[e]
            std["segflags"] = 1
            if std_idpu:
                std["idpu_spinper"] = idpu
            ecl["segflags"] = ecl_segflags
            ecl["idpu_spinper"] = idpu
            ecl["initial_delta_phi"] = delta_phi0 + 360.0 * (k1 - ke) - 360.0 * (ta - te) / idpu
        s.segments.append(std)
        s.ecl_segments.append(ecl)
    s.eclipse_times = [(pulses[ka], pulses[kb]) for ka, kb in ecl_ranges]
    return s


# ----------------------------------------------------------------------------------------
# Writer
# ----------------------------------------------------------------------------------------

def _epoch_ms(t):
    return t * 1000.0 + UNIX_TO_EPOCH_MS


def write_state(path, probe, segments, ecl_segments=None, correction=None,
                spinras=None, spindec=None, spinras_correction=None, spindec_correction=None,
                fgm_corr=None, ecl_fgm_corr=None, delta_phi_vars=True, ecl=True,
                virtual_epochs=False, types=None, omit=(), bad=None, corr_time_name=None,
                big_endian=False, cvvr_level=0, block_records=1000, date=None, row_major=True, extra_vars=()):
    """Writes one state CDF; returns path.

    segments        list of segment dicts (keys t1 and SEG_FIELDS), file order
    ecl_segments    the _ecl_ model (None: the same as segments; ignored when ecl=False)
    correction      [(t, deg)] for P_spin_correction, or None (variable absent)
    spinras/spindec [(t, deg)] (P_state_time must be the same times for both)
    spinras_correction / spindec_correction  [(t, deg)] on the correction times
    fgm_corr / ecl_fgm_corr  [(start, end, offset_deg)] (None: absent)
    delta_phi_vars  False: no initial_delta_phi / idpu_spinper / segflags (pre-2010 files)
    types           {suffix: CDF type code} e.g. {"spin_segflags": CDF_INT2}
    omit            suffixes (after "P_") not written
    bad             see the module docstring
    row_major       False: a column-major file (CDR flags bit 0 clear; every variable above has at most one
                    dimension, where the two orders agree)
    extra_vars      (name, type, dims, records, cdf_py.Writer.var keyword arguments) written after the rest,
                    e.g. a variable a reader cannot decode beside the ones it needs
    """
    P = "th" + probe
    types = dict(types or {})
    omit = set(omit)
    ctime = corr_time_name or (P + "_spin_corr_time")
    w = cdf_py.Writer(big_endian=big_endian, cvvr_level=cvvr_level, block_records=block_records,
                      row_major=row_major)
    day = date or (segments[0]["t1"] if segments else 0.0)
    import time as _time
    ymd = _time.strftime("%Y%m%d", _time.gmtime(math.floor(day / 86400.0) * 86400.0))
    for k, v in (("Project", "ISTP>International Solar-Terrestrial Physics"),
                 ("Source_name", "TH%s>THEMIS Probe %s" % (probe.upper(), probe.upper())),
                 ("Discipline", "Space Physics>Magnetospheric Science"),
                 ("Data_type", "L1>Level 1 Data"), ("Descriptor", "STATE>Spacecraft State"),
                 ("Data_version", "3"), ("Logical_file_id", "%s_l1_state_%s" % (P, ymd)),
                 ("Logical_source", P + "_l1_state"),
                 ("Logical_source_description", "Spacecraft state (synthetic test file)"),
                 ("PI_name", "V. Angelopoulos"), ("TEXT", "synthetic spin model for fgmcal tests"),
                 ("Generated_by", "fgmcal tests/support/state_cdf.py")):
        w.gattr(k, v)
    bases = []

    def typ(suffix, default):
        return types.get(suffix, default)

    def conv(code, x):
        if code in (1, 2, 4, 8, 11, 12, 14, 41):
            return int(x)
        if code in (21, 44):
            return struct.unpack("f", struct.pack("f", x))[0]
        return float(x)

    def add_time(name, times):
        if name[len(P) + 1:] in omit:
            return
        base = name[:-len("_time")]
        i = w.var(name, CDF_DOUBLE, [], [[float(t)] for t in times])
        w.vattr("VAR_TYPE", i, CDF_CHAR, "support_data")
        w.vattr("DEPEND_0", i, CDF_CHAR, base + "_epoch")
        w.vattr("CATDESC", i, CDF_CHAR, name + ", UT, seconds since 1970-01-01")
        w.vattr("FIELDNAM", i, CDF_CHAR, name)
        w.vattr("UNITS", i, CDF_CHAR, "sec")
        bases.append((base, times))

    def add_data(suffix, values, tname, units, default_type=CDF_DOUBLE):
        if suffix in omit:
            return
        name = P + "_" + suffix
        code = typ(suffix, default_type)
        i = w.var(name, code, [], [[conv(code, x)] for x in values])
        w.vattr("VAR_TYPE", i, CDF_CHAR, "support_data")
        w.vattr("DEPEND_TIME", i, CDF_CHAR, tname)
        w.vattr("DEPEND_0", i, CDF_CHAR, tname[:-len("_time")] + "_epoch")
        w.vattr("CATDESC", i, CDF_CHAR, name)
        w.vattr("FIELDNAM", i, CDF_CHAR, name)
        w.vattr("UNITS", i, CDF_CHAR, units)
        if code in (21, 22, 44, 45):
            w.vattr("FILLVAL", i, code, [float("nan")])
        elif code == CDF_INT4:
            w.vattr("FILLVAL", i, CDF_INT4, [-2147483648])

    def add_model(prefix, segs):
        segs = [dict(s) for s in segs]
        cols = {f: [s[f] for s in segs] for f in SEG_FIELDS}
        times = [s["t1"] for s in segs]
        if prefix == "spin_":
            if bad == "backwards" and len(segs) >= 3:
                for f in SEG_FIELDS:
                    cols[f][1], cols[f][2] = cols[f][2], cols[f][1]
                times[1], times[2] = times[2], times[1]
            if bad == "zero_spinper":
                cols["spinper"][0] = 0.0
            if bad == "zero_spinper_late" and len(segs) >= 2:
                cols["spinper"][1] = 0.0
            if bad == "mismatched_counts":
                cols["nspins"] = cols["nspins"][:-1]
            if bad == "time_short":
                times = times[:-1]
        tname = P + "_" + prefix + "time"
        add_time(tname, times)
        for f in SEG_FIELDS:
            if not delta_phi_vars and f in ("initial_delta_phi", "idpu_spinper", "segflags"):
                continue
            if prefix == "spin_" and bad == "missing_spin" and f == "tend":
                continue
            add_data(prefix + f, cols[f], tname, UNITS[f], CDF_INT4 if f in INT_FIELDS else CDF_DOUBLE)

    add_model("spin_", segments)
    if ecl:
        add_model("spin_ecl_", segments if ecl_segments is None else ecl_segments)
    ct = None
    for series in (correction, spinras_correction, spindec_correction):
        if series is not None:
            t = [x[0] for x in series]
            if ct is not None and t != ct:
                raise ValueError("the spin phase and spin axis corrections share one time variable")
            ct = t
    if ct is not None:
        add_time(ctime, ct)
        for suffix, series in (("spin_correction", correction), ("spinras_correction", spinras_correction),
                               ("spindec_correction", spindec_correction)):
            if series is not None:
                add_data(suffix, [x[1] for x in series], ctime, "deg")
    st = None
    for series in (spinras, spindec):
        if series is not None:
            t = [x[0] for x in series]
            if st is not None and t != st:
                raise ValueError("spinras and spindec share P_state_time")
            st = t
    if st is not None:
        add_time(P + "_state_time", st)
        for suffix, series in (("spinras", spinras), ("spindec", spindec)):
            if series is not None:
                add_data(suffix, [x[1] for x in series], P + "_state_time", "deg")
    for prefix, corr in (("spin_", fgm_corr), ("spin_ecl_", ecl_fgm_corr)):
        if corr is None:
            continue
        tname = P + "_" + prefix + "fgm_corr_time"
        add_time(tname, [x[0] for x in corr])
        add_data(prefix + "fgm_corr_tend", [x[1] for x in corr], tname, "sec")
        add_data(prefix + "fgm_corr_offset", [x[2] for x in corr], tname, "deg")
    if virtual_epochs:
        for base, times in bases:
            e0 = w.var(base + "_epoch0", CDF_EPOCH, [], [[_epoch_ms(0.0)]], record_varying=False)
            w.vattr("VAR_TYPE", e0, CDF_CHAR, "support_data")
            e = w.var(base + "_epoch", CDF_EPOCH, [], [])
            w.vattr("VAR_TYPE", e, CDF_CHAR, "support_data")
            w.vattr("VIRTUAL", e, CDF_CHAR, "TRUE")
            w.vattr("FUNCT", e, CDF_CHAR, "comp_themis_epoch")
            w.vattr("COMPONENT_0", e, CDF_CHAR, base + "_epoch0")
            w.vattr("COMPONENT_1", e, CDF_CHAR, base + "_time")
    for name, code, dims, records, opts in extra_vars:
        w.var(name, code, dims, records, **opts)
    d = os.path.dirname(path)
    if d:
        os.makedirs(d, exist_ok=True)
    w.write(path)
    return path


def state_path(root, probe, day_start, version=None):
    """The mission's tree: th?/l1/state/YYYY/th?_l1_state_YYYYMMDD[_vNN].cdf"""
    import time as _time
    g = _time.gmtime(day_start)
    vers = "_v%02d" % version if version is not None else ""
    name = "th%s_l1_state_%s%s.cdf" % (probe, _time.strftime("%Y%m%d", g), vers)
    return os.path.join(root, "th" + probe, "l1", "state", "%04d" % g.tm_year, name)


def write_days(root, probe, synth, correction=None, **kw):
    """One file a UTC day (synth made with day_files=True); returns the paths in date order."""
    paths = []
    for d, segs, ecl_segs, corr in synth.by_day(correction):
        p = state_path(root, probe, d)
        write_state(p, probe, segs, ecl_segments=ecl_segs, correction=corr, date=d, **kw)
        paths.append(p)
    return paths
