"""The SPEDAS spin model (THEMIS L1 state CDF) in double precision: an independent
transcription, for tests, of IDL SPEDAS at spedas/bleeding_edge commit 5156bfd (the source
of truth), with the differences of the pyspedas port (spedas/pyspedas) noted. Plain Python
floats in the order of operations IDL uses, so that a C++ port evaluating the same
expressions in IEEE double (no FMA contraction, no x87) agrees to the last bit, and in any
case to 1e-7 deg / 1e-9 s / 1e-7 s.

Sources, cited as FILE:LINE (all under idl/projects/themis/ unless a path is given):
  DEF   spin/thm_spinmodel__define.pro         (constructor, thm_spinmodel::init)
  ADD   spin/thm_spinmodel__addseg.pro
  FST   spin/thm_spinmodel__findseg_t.pro
  ITP   spin/thm_spinmodel__interp_t.pro        (interp_t and adjust_spinphase)
  SIT   spin/segment_interp_t.pro
  SIN   spin/segment_interp_n.pro
  ADP   spin/thm_spinmodel__adjust_delta_phi.pro
  GI    spin/thm_spinmodel__get_info.pro
  PP    spin/spinmodel_post_process.pro
  GP    spin/spinmodel_get_ptr.pro
  LS    state/thm_load_state.pro
  ASC   state/apply_spinaxis_corrections.pro
  XXX   common/thm_load_xxx.pro
  MLV   idl/general/CDF/spd_mms_cdf_load_vars.pro
  C2T   idl/general/CDF/spd_cdf_info_to_tplot.pro
  FGM   spacecraft/fields/thm_cal_fgm.pro
  PY    pyspedas/projects/themis/state_tools/spinmodel/spinmodel.py (pyspedas)
  PYS   .../spinmodel/spinmodel_segment.py, PYA .../state_tools/apply_spinaxis_corrections.py

API
  build_model(tstart, tend, spinper, c, phaserr, nspins, npts, maxgap,
              initial_delta_phi=None, idpu_spinper=None, segflags=None,
              spincorr=None, fgm_corr=None, eclipse=0) -> SpinModel
  SpinModel.interp_t(times, use_spinphase_correction=True) -> InterpResult
      fields (lists, one entry per time; a scalar time gives scalars):
      spinphase (deg), spinper (s), t_last (s), spincount (float, as IDL), segflag (int),
      eclipse_delta_phi (deg), seg_index (int); and warnings (list of str)
  SpinModel.get_info() -> (start_time, end_time);  SpinModel.shadows() -> [(start, end)]
  SpinModel.segments: list of Segment (t1 t2 c1 c2 b c npts maxgap phaserr
      initial_delta_phi idpu_spinper segflags)
  load_state(paths, probe, level=0, use_correction=True) -> SpinModel, with .level (the
      model SPEDAS actually built after its fall-backs), .use_correction, .attitude
      ({'spinras': (t, v), 'spinras_corrected': (t, v), ... as present}), .warnings
  interp_correction(corr_times, corr_vals, times) -> list  (ITP L91-119 / ASC L25-53 rule)
  apply_spinaxis_correction(times, raw, corr_times, corr_vals) -> list
  read_tplot_vars(paths, names) -> {name: (x, y)}  (the multi-file load)

Errors: SpedasError where IDL SPEDAS stops with an error (message / subscript out of
range), NoModel (a SpedasError) where the constructor returns 0 (no model), SpedasUndefined
where IDL's result is not defined by its code (documented at the raise).
"""
import bisect
import math
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cdf_py  # noqa: E402

# ADD L16: "tolerance = 1.0e-06" is an IDL single-precision literal; compared with a
# double (ADD L17, "LE") it is promoted: 9.99999997475242708e-07.
TOLERANCE = struct.unpack("f", struct.pack("f", 1.0e-6))[0]
INF = float("inf")
NAN = float("nan")


class SpedasError(Exception):
    """IDL SPEDAS stops here with an error."""


class NoModel(SpedasError):
    """thm_spinmodel::init returns 0: no model object (DEF L82-130, L187-193)."""


class SpedasUndefined(SpedasError):
    """IDL's behaviour is not defined by its code here."""


# --- IEEE helpers (Python raises where IDL/IEEE gives Inf/NaN) ------------------------------

def _div(a, b):
    try:
        return a / b
    except ZeroDivisionError:
        if a != a or a == 0.0:
            return NAN
        return math.copysign(INF, a) * math.copysign(1.0, b)


def _sqrt(x):
    if x != x or x < 0.0:
        return NAN
    return math.sqrt(x)


def _fmod(a, b):
    if a != a or b != b or math.isinf(a) or b == 0.0:
        return NAN
    return math.fmod(a, b)


def _floor(x):
    return float(math.floor(x)) if math.isfinite(x) else x


def _ceil(x):
    return float(math.ceil(x)) if math.isfinite(x) else x


def _idl_long(x):
    """IDL LONG() of a number (a struct LONG field assignment): truncation toward zero."""
    if isinstance(x, int):
        return x
    if not math.isfinite(x):
        raise SpedasUndefined("LONG of %r" % x)
    return int(x)


def value_locate(v, x):
    """IDL VALUE_LOCATE for a monotonically increasing v: the largest i with v[i] <= x,
    -1 when x < v[0]."""
    return bisect.bisect_right(v, x) - 1


# --- the segment --------------------------------------------------------------------------

class Segment:
    """The {spinmodel_segment} structure, DEF L215-217: t1 t2 (D), c1 c2 (L), b c (D),
    npts (L), maxgap phaserr initial_delta_phi idpu_spinper (D), segflags (L)."""
    __slots__ = ("t1", "t2", "c1", "c2", "b", "c", "npts", "maxgap", "phaserr",
                 "initial_delta_phi", "idpu_spinper", "segflags")

    def __init__(self, t1=0.0, t2=0.0, c1=0, c2=0, b=120.0, c=0.0, npts=0, maxgap=0.0, phaserr=0.0,
                 initial_delta_phi=0.0, idpu_spinper=0.0, segflags=0):
        # The defaults are the prototype's (DEF L215-217: b 120.0D), which fill unused slots.
        self.t1, self.t2 = float(t1), float(t2)
        self.c1, self.c2 = _idl_long(c1), _idl_long(c2)
        self.b, self.c = float(b), float(c)
        self.npts = _idl_long(npts)
        self.maxgap, self.phaserr = float(maxgap), float(phaserr)
        self.initial_delta_phi, self.idpu_spinper = float(initial_delta_phi), float(idpu_spinper)
        self.segflags = _idl_long(segflags)

    def copy(self):
        s = Segment.__new__(Segment)
        for k in Segment.__slots__:
            setattr(s, k, getattr(self, k))
        return s

    def as_dict(self):
        return {k: getattr(self, k) for k in Segment.__slots__}

    def __repr__(self):
        return "Segment(%s)" % ", ".join("%s=%r" % (k, getattr(self, k)) for k in Segment.__slots__)


def segment_interp_t(s, t, mask=None):
    """SIT L38-148 for one segment and one time: (spincount, t_last, spinphase, spinper,
    segflag, eclipse_delta_phi).

    The branches run in the order IDL runs them, each overwriting what it sets:
      t <  t1 (SIT L71, L81-91): extrapolate back at the start rate b: dt = t1 - t,
          spinper = 360/b, fracspins = dt/spinper, n = ceil(fracspins),
          phase = (n - fracspins) 360, count = c1 - n, t_last = t1 - n spinper;
          eclipse delta phi stays 0 (SIT L90).
      t >  t2 (SIT L72, L93-112): extrapolate forward at the end rate bp = b + 2c(t2 - t1):
          dt = t - t2, spinper = 360/bp, fracspins = dt/spinper, n = floor(fracspins),
          phase = (fracspins - n) 360, count = c2 + n, t_last = t2 + n spinper;
          delta phi = initial_delta_phi + (fracspins 360 - dt 360/idpu_spinper) when the
          mask rule holds (SIT L99-106: note it starts from initial_delta_phi, not from the
          value at t2).
      t1 <= t <= t2 (SIT L78, L114-146): dt = t - t1, phi = b dt + c dt dt,
          spinper = 360/(b + 2c dt), phase = phi mod 360 (IDL MOD = C fmod),
          count = floor(phi/360) + c1, last pulse at phi_l = floor(phi/360) 360:
          |c| < 1e-12: dt_l = phi_l / b, else dt_l = (-b + sqrt(b^2 - 4.0 c (-phi_l)))/(2.0 c)
          (SIT L124-132), t_last = t1 + dt_l; delta phi as above with dt from t1.
    Mask rule (SIT L76): (segflags AND mask) EQ mask AND idpu_spinper GT 1.0D. mask is 1
    when not given (SIT L62: ~keyword_set(mask)); interp_t passes mask=3 (ITP L157).
    A NaN t takes no branch: zeros (SIT L46-51).
    """
    if not mask:
        mask = 1
    spincount = t_last = spinphase = spinper = edp = 0.0
    segflag = s.segflags
    branch1 = abs(s.c) < 1.0e-12
    branch2 = ((s.segflags & mask) == mask) and (s.idpu_spinper > 1.0)
    if t < s.t1:
        dt = s.t1 - t
        spinper = _div(360.0, s.b)
        fracspins = _div(dt, spinper)
        intspins = _ceil(fracspins)
        spinphase = (intspins - fracspins) * 360.0
        spincount = s.c1 - intspins
        t_last = s.t1 - intspins * spinper
    if t > s.t2:
        dt = t - s.t2
        bp = s.b + 2.0 * s.c * (s.t2 - s.t1)
        spinper = _div(360.0, bp)
        fracspins = _div(dt, spinper)
        if branch2:
            model_phi = fracspins * 360.0
            idpu_bp = 360.0 / s.idpu_spinper
            idpu_phi = dt * idpu_bp
            edp = s.initial_delta_phi + (model_phi - idpu_phi)
        intspins = _floor(fracspins)
        spinphase = (fracspins - intspins) * 360.0
        spincount = s.c2 + intspins
        t_last = s.t2 + intspins * spinper
    if s.t1 <= t <= s.t2:
        dt = t - s.t1
        phi = s.b * dt + s.c * dt * dt
        bp = s.b + 2.0 * s.c * dt
        spinper = _div(360.0, bp)
        spinphase = _fmod(phi, 360.0)
        fracspins = phi / 360.0
        spincount = _floor(fracspins)
        phi_lastpulse = spincount * 360.0
        if branch1:
            tlast_dt = _div(phi_lastpulse, s.b)
        else:
            tlast_dt = (-s.b + _sqrt(s.b * s.b - 4.0 * s.c * (-phi_lastpulse))) / (2.0 * s.c)
        if branch2:
            model_phi = fracspins * 360.0
            idpu_bp = 360.0 / s.idpu_spinper
            idpu_phi = dt * idpu_bp
            edp = s.initial_delta_phi + (model_phi - idpu_phi)
        t_last = s.t1 + tlast_dt
        spincount = spincount + s.c1
    return spincount, t_last, spinphase, spinper, segflag, edp


def segment_interp_n(s, n):
    """SIN L1-25: (t_last, spinper) of spin count n (used by addseg cases 2 and 3)."""
    if n < s.c1:
        spinper = _div(360.0, s.b)
        nspins = s.c1 - n
        return s.t1 - nspins * spinper, spinper
    if n > s.c2:
        bp = s.b + 2.0 * s.c * (s.t2 - s.t1)
        nspins = n - s.c2
        spinper = _div(360.0, bp)
        return s.t2 + spinper * nspins, spinper
    nspins = n - s.c1
    phi = 360.0 * nspins
    if abs(s.c) < 1.0e-12:
        dt = _div(phi, s.b)
    else:
        dt = (-s.b + _sqrt(s.b * s.b - 4.0 * s.c * (-phi))) / (2.0 * s.c)
    bp = s.b + 2.0 * s.c * dt
    return s.t1 + dt, _div(360.0, bp)


# --- the correction rule (adjust_spinphase, apply_oneaxis_correction) ------------------------

def idl_interpol(v, x, u):
    """IDL INTERPOL(V, X, U), linear on an irregular grid (the 3-argument form ITP L109 and
    ASC L43 use): s = VALUE_LOCATE(X, U) clipped to [0, m-2],
    p = (u - x[s]) (v[s+1] - v[s]) / (x[s+1] - x[s]) + v[s] (extrapolates outside; the
    callers then clamp). Needs m >= 2 and as many v as x (else IDL stops)."""
    m = len(v)
    if len(x) != m:
        raise SpedasError("INTERPOL: V and X arrays must have same # of elements")
    if m < 2:
        raise SpedasError("INTERPOL needs two points")
    out = []
    for t in u:
        s = min(max(value_locate(x, t), 0), m - 2)
        out.append(_div((t - x[s]) * (v[s + 1] - v[s]), x[s + 1] - x[s]) + v[s])
    return out


def interp_correction(corr_times, corr_vals, times):
    """The correction at each time (ITP L91-119; the same rule ASC L25-53):
    one correction: that value everywhere (L106-107); else linear interpolation (L109);
    then times < first correction time take the first value (L115-116) and times >= the
    last correction time the last value (L118-119): held constant outside, never
    extrapolated. (pyspedas: np.interp, PY L334 / PYA L41: the same values.)"""
    n = len(corr_times)
    if n < 2:
        corr = [corr_vals[0]] * len(times)
    else:
        corr = idl_interpol(corr_vals, corr_times, times)
    first_t, first_v = corr_times[0], corr_vals[0]
    last_t, last_v = corr_times[n - 1], corr_vals[n - 1]
    for i, t in enumerate(times):
        if t < first_t:
            corr[i] = first_v
    for i, t in enumerate(times):
        if t >= last_t:
            corr[i] = last_v
    return corr


def apply_spinaxis_correction(times, raw, corr_times, corr_vals):
    """ASC L13-71: corrected = raw - interpolated correction (the rule of
    interp_correction; no wrapping of RA). Without a correction variable SPEDAS copies the
    raw values (ASC L61-64): call with corr_times None."""
    if corr_times is None:
        return list(raw)
    corr = interp_correction(corr_times, corr_vals, times)
    return [r - c for r, c in zip(raw, corr)]


# --- the model ----------------------------------------------------------------------------

class InterpResult:
    __slots__ = ("spinphase", "spinper", "t_last", "spincount", "segflag", "eclipse_delta_phi",
                 "seg_index", "warnings")

    def __init__(self, **kw):
        for k in InterpResult.__slots__:
            setattr(self, k, kw.get(k))


class SpinModel:
    """thm_spinmodel (DEF L252-261): segments, capacity, spin phase correction."""

    def __init__(self):
        self.segments = []
        self.capacity = 0
        self.spincorr_times = [0.0, 1.0]
        self.spincorr_vals = [0.0, 0.0]
        self.level = 0
        self.use_correction = True
        self.trailing_defaults = 0
        self.warnings = []
        self.attitude = {}

    # ADD L1-189
    def addseg(self, newseg):
        sp = self.segments
        if not sp:  # ADD L4-6
            sp.append(newseg)
            return
        lseg = sp[-1]  # ADD L14
        tdiff = abs(newseg.t1 - lseg.t2)  # ADD L15
        if tdiff <= TOLERANCE:  # ADD L17 (LE; pyspedas PY: "<")
            # Contiguous (ADD L18-24): the spin count carries on.
            newseg.c1 = lseg.c2
            newseg.c2 = lseg.c2 + newseg.c2
            sp.append(newseg)
            return
        spinper = _div(360.0, lseg.b)  # ADD L55: the previous segment's START rate
        gap_spin_count = _div(newseg.t1 - lseg.t2, spinper)  # ADD L56
        gap_time = newseg.t1 - lseg.t2  # ADD L57
        if gap_spin_count > 0.5:
            # Case 1 (ADD L58-83): a fill segment of gap_nspins = floor(count + 0.5) spins,
            # linear (c = 0), b = 360/(gap/gap_nspins); idpu_spinper the mean of the two,
            # segflags their AND, initial_delta_phi the previous segment's delta phi at its
            # end, computed by segment_interp_t WITHOUT mask (ADD L68-69 -> mask 1, SIT L62;
            # pyspedas uses the 3-bit rule there, PYS L106).
            gap_nspins = int(math.floor(gap_spin_count + 0.5))
            gap_spinper = _div(newseg.t1 - lseg.t2, 1.0 * gap_nspins)
            gap_idpu_spinper = (newseg.idpu_spinper + lseg.idpu_spinper) / 2.0
            gap_segflags = newseg.segflags & lseg.segflags
            gap_idp = segment_interp_t(lseg, lseg.t2)[5]
            fill = Segment(t1=lseg.t2, t2=newseg.t1, c1=lseg.c2, c2=lseg.c2 + gap_nspins,
                           b=_div(360.0, gap_spinper), c=0.0, npts=0, maxgap=gap_time, phaserr=0.0,
                           initial_delta_phi=gap_idp, idpu_spinper=gap_idpu_spinper,
                           segflags=gap_segflags)
            sp.append(fill)
            newseg.c1 = fill.c2
            newseg.c2 = newseg.c1 + newseg.c2
            sp.append(newseg)
            return
        if gap_spin_count > -0.5:
            # Cases 2-4 (ADD L84-168). "none of these cases seem to occur any more" (ADD
            # L86-88); pyspedas raises RuntimeError for all three (PY addseg). IDL, followed
            # here, calls segment_interp_t with 7 positional arguments in cases 2 and 3
            # (ADD L101-102, L139-140, L143-144): the "delta phi" it receives is the 7th
            # output, segflag, so those initial_delta_phi values are the segflags value.
            gap_idpu_spinper = (newseg.idpu_spinper + lseg.idpu_spinper) / 2.0
            gap_segflags = newseg.segflags & lseg.segflags
            if (lseg.c2 - lseg.c1) >= 2:
                # Case 2 (ADD L89-122): take the last spin of the previous segment.
                c2_new = lseg.c2 - 1
                t_last = segment_interp_n(lseg, c2_new)[0]
                gap_idp = float(segment_interp_t(lseg, t_last)[4])  # segflag (IDL bug)
                lseg.c2 = c2_new
                lseg.t2 = t_last
                dt = newseg.t1 - t_last
                fill = Segment(t1=t_last, t2=newseg.t1, c1=c2_new, c2=c2_new + 1, b=_div(360.0, dt),
                               c=0.0, npts=0, maxgap=dt, phaserr=0.0, initial_delta_phi=gap_idp,
                               idpu_spinper=gap_idpu_spinper, segflags=gap_segflags)
                sp.append(fill)
                newseg.c1 = fill.c2
                newseg.c2 = newseg.c2 + newseg.c1
                sp.append(newseg)
                return
            if newseg.c2 >= 2:
                # Case 3 (ADD L123-163): take the first spin of the new segment.
                t_last = segment_interp_n(newseg, 1)[0]
                gap_idp = float(segment_interp_t(lseg, lseg.t2)[4])  # segflag (IDL bug)
                new_idp = float(segment_interp_t(newseg, t_last)[4])  # segflag (IDL bug)
                dt = t_last - newseg.t1
                bp = newseg.b + 2.0 * newseg.c * dt
                newseg.b = bp
                newseg.t1 = newseg.t1 + dt
                newseg.c1 = lseg.c2 + 1
                newseg.c2 = newseg.c2 + newseg.c1
                newseg.initial_delta_phi = new_idp
                fill_spinper = newseg.t1 - lseg.t2
                fill = Segment(t1=lseg.t2, t2=newseg.t1, c1=lseg.c2, c2=lseg.c2 + 1,
                               b=_div(360.0, fill_spinper), c=0.0, npts=0, maxgap=fill_spinper,
                               phaserr=0.0, initial_delta_phi=gap_idp, idpu_spinper=gap_idpu_spinper,
                               segflags=gap_segflags)
                sp.append(fill)
                sp.append(newseg)
                return
            # Case 4 (ADD L164-167)
            raise SpedasError("<1 spin gap, but neither segment has enough spins to steal.  "
                              "This should not happen!")
        # Case 5 (ADD L169-181)
        raise SpedasError("Unexpected (out of order) sun pulse time sequence...this should not happen! "
                          "(segment at %.6f starts %.6f s before the previous one ends)"
                          % (newseg.t1, lseg.t2 - newseg.t1))

    # ADP L2-26
    def adjust_delta_phi(self, t_start, t_end, offset):
        """Every segment whose midpoint (t1 + t2)/2.0 lies in [t_start, t_end] (both
        inclusive) gets initial_delta_phi += offset and segflags |= 4. Fill segments too."""
        n = 0
        for s in self.segments:
            mid = (s.t1 + s.t2) / 2.0
            if mid >= t_start and mid <= t_end:
                s.initial_delta_phi += offset
                s.segflags = s.segflags | 4
                n += 1
        return n

    # FST L37-58
    def findseg_t(self, times):
        """The segment of each time: i1 = VALUE_LOCATE(t1s, t) clipped to [0, n-1] (L47);
        consistency check i1 == clip(VALUE_LOCATE(t2s, t), -1, n-2) + 1 (L48-54), else IDL
        stops ('Internal error: Time does not match spinmodel segments.'; pyspedas only warns
        when the mismatch is <= 1e-5 s, PY findseg_t). One segment: all 0 (L45).
        So: before the first segment -> segment 0, after the last -> the last, a time equal
        to a seam -> the later segment."""
        segs = self.segments
        n = len(segs)
        if n == 1:
            return [0] * len(times)
        if self.trailing_defaults:
            # DEF L205-207 sized the array by exact inequality of tstart[i+1] and tend[i];
            # addseg (L17) joins within 1e-6 s, so slots stayed at the prototype (t1 = t2 = 0)
            # and VALUE_LOCATE gets a non-monotonic vector: IDL's result is undefined.
            raise SpedasUndefined("%d unused segment slot(s) at the end of the model (a seam within "
                                  "1e-6 s but not exact): VALUE_LOCATE on a non-monotonic array"
                                  % self.trailing_defaults)
        t1s = [s.t1 for s in segs]
        t2s = [s.t2 for s in segs]
        out = []
        for t in times:
            i1 = min(max(value_locate(t1s, t), 0), n - 1)
            i2 = min(max(value_locate(t2s, t), -1), n - 2)
            if i1 != i2 + 1:
                raise SpedasError("Internal error: Time does not match spinmodel segments. (t = %.9f)" % t)
            out.append(i1)
        return out

    # GI L52-150
    def get_info(self):
        """(start_time, end_time) = (first segment's t1, last slot's t2) (GI L75-78)."""
        return self.segments[0].t1, self.segments[-1].t2

    def shadows(self):
        """GI L90-142: runs of consecutive segments with segflags bit 0 set (fill segments
        included: their segflags are the AND of their neighbours', ADD L65) merge into one
        (start = first's t1, end = last's t2); a run at the end is closed too (L130-142).
        min_shadow_duration is accepted but unused (L56, L86-88). This is what thm_cal_fgm
        takes as the eclipse intervals (FGM L362)."""
        out, inside = [], False
        start = end = 0.0
        for s in self.segments:
            flag = s.segflags & 1
            if flag == 0 and inside:
                inside = False
                out.append((start, end))
            elif flag == 1 and not inside:
                inside = True
                start, end = s.t1, s.t2
            elif flag == 1 and inside:
                end = s.t2
        if inside:
            out.append((start, end))
        return out

    # ITP L81-136
    def adjust_spinphase(self, times, phases):
        """The V03 correction, applied to the PHASE ONLY (ITP L159-164 passes spinphase
        alone; t_last, spinper, spincount and eclipse_delta_phi are the uncorrected model's):
        phase - correction (interp_correction), then < 0.0 -> +360 (L127-128), then >= 360
        -> -360 (L130-131), in that order. pyspedas wraps > 360 (not >=) and subtracts
        before adding (PY L334-339).
        The warning (L83-89): "NON-FATAL-ERROR: spinmodel(from state file) failed to
        overlap for time greater than 1 hour. Data may have significant interpolation
        errors." when start_time - min(time) > 3600 or max(time) - end_time > 3600 (strict,
        min/max ignore NaN); SPEDAS carries on with the extrapolation of segment_interp_t.
        It is issued only here, i.e. only when the correction is used (pyspedas never
        issues it). Returns (phases, warnings)."""
        warnings = []
        start, end = self.get_info()
        finite = [t for t in times if t == t]
        if finite:
            mn, mx = min(finite), max(finite)
            if start - mn > 60 * 60 or mx - end > 60 * 60:
                warnings.append("NON-FATAL-ERROR: spinmodel(from state file) failed to overlap for time "
                                "greater than 1 hour. Data may have significant interpolation errors.")
        corr = interp_correction(self.spincorr_times, self.spincorr_vals, times)
        out = []
        for p, c in zip(phases, corr):
            q = p - c
            if q < 0.0:
                q = q + 360.0
            if q >= 360.0:
                q = q - 360.0
            out.append(q)
        return out, warnings

    # ITP L138-174
    def interp_t(self, times, use_spinphase_correction=None):
        """Spin phase (deg, [0, 360)), spin period, last sun pulse, spin count, segflags and
        eclipse delta phi at each time: findseg_t, then segment_interp_t with mask=3
        (ITP L156-157), then the correction (default on, ITP L151-154; the model's
        use_correction when None here).
        Level 2 changes nothing here but eclipse_delta_phi and segflag (bit 2), through the
        segments' initial_delta_phi and segflags (DEF L230-245): phase, period and last pulse
        are the level-1 model's. Segment flags bit 2 is outside mask 3, so it does not gate
        the delta phi (SIT L76)."""
        scalar = not hasattr(times, "__len__")
        ts = [float(times)] if scalar else [float(t) for t in times]
        if any(t != t for t in ts):
            raise ValueError("NaN time: outside the reference's contract")
        if use_spinphase_correction is None:
            use_spinphase_correction = self.use_correction
        idx = self.findseg_t(ts)
        res = [segment_interp_t(self.segments[i], t, mask=3) for i, t in zip(idx, ts)]
        phase = [r[2] for r in res]
        warnings = []
        if use_spinphase_correction:
            phase, warnings = self.adjust_spinphase(ts, phase)
        cols = dict(spincount=[r[0] for r in res], t_last=[r[1] for r in res], spinphase=phase,
                    spinper=[r[3] for r in res], segflag=[r[4] for r in res],
                    eclipse_delta_phi=[r[5] for r in res], seg_index=idx)
        if scalar:
            cols = {k: v[0] for k, v in cols.items()}
        return InterpResult(warnings=warnings, **cols)


def build_model(tstart, tend, spinper, c, phaserr, nspins, npts, maxgap,
                initial_delta_phi=None, idpu_spinper=None, segflags=None,
                spincorr=None, fgm_corr=None, eclipse=0):
    """thm_spinmodel::init (DEF L17-250) from the tplot arrays.

    tstart   the times of the tend variable (DEF L82: get_data,tend_var,tstart,tend): the
             segment start times, i.e. tend's DEPEND_TIME (th?_spin_time)
    tend, spinper, c, phaserr, nspins, npts, maxgap: required (None: NoModel, L82-130)
    initial_delta_phi, idpu_spinper, segflags: if ANY is None all three are zeros (L154-165)
    spincorr (times, vals) or None: None -> the dummy [0,1] / [0,0] (L136-141): no correction
    fgm_corr (tend_times, tend_vals, offset_vals) or None; applied only when eclipse == 2
             (L230-245): for each i, segments with midpoint in [tend_times[i], tend_vals[i]]
             get offset_vals[i] (by index, not by time; pyspedas takes the start times from
             the offset variable's times, PY L672, L693)
    Rules: spinper[0] == 0 -> NoModel (L187-193); a later zero spin period gives b = Inf
    (IDL divides); segment i: b = 360.0D/spinper[i], c1 = 0, c2 = nspins[i] (L222-228),
    then addseg. Capacity = records + count(tstart[i+1] NE tend[i]) (L198-207): when a seam
    joins within the 1e-6 s tolerance without being exact, unused prototype slots stay at the
    end (trailing_defaults; findseg_t then raises SpedasUndefined). Arrays shorter than tstart
    stop IDL (subscript out of range), longer ones are ignored (only tstart's count is used).
    """
    required = dict(tend=tend, spinper=spinper, c=c, nspins=nspins, npts=npts, maxgap=maxgap, phaserr=phaserr)
    for k, v in required.items():
        if v is None:
            raise NoModel("tplot variable not found: " + k)
    if tstart is None:
        raise NoModel("tplot variable not found: tend")
    m = SpinModel()
    m.level = eclipse
    if spincorr is not None:
        m.spincorr_times, m.spincorr_vals = list(spincorr[0]), list(spincorr[1])
    n = len(tstart)
    if initial_delta_phi is None or idpu_spinper is None or segflags is None:
        initial_delta_phi, idpu_spinper, segflags = [0.0] * n, [0.0] * n, [0] * n
    if spinper[0] == 0:
        raise NoModel("spinper[0] = 0, probably due to empty tplot variable.")
    seamcount = 0
    if n > 1:
        seamcount = sum(1 for a, b in zip(tstart[1:], tend) if a != b)
    m.capacity = n + seamcount
    try:
        for i in range(n):
            seg = Segment(t1=tstart[i], t2=tend[i], c1=0, c2=nspins[i], b=_div(360.0, float(spinper[i])),
                          c=c[i], npts=npts[i], maxgap=maxgap[i], phaserr=phaserr[i],
                          initial_delta_phi=initial_delta_phi[i], idpu_spinper=idpu_spinper[i],
                          segflags=segflags[i])
            m.addseg(seg)
    except IndexError:
        raise SpedasError("Attempt to subscript a spin model array out of range (record counts differ)")
    if len(m.segments) < m.capacity:
        m.trailing_defaults = m.capacity - len(m.segments)
        m.segments.extend(Segment() for _ in range(m.trailing_defaults))
    if fgm_corr is not None and eclipse == 2:
        tx, ty, off = fgm_corr
        for i in range(len(tx)):
            if i >= len(ty) or i >= len(off):
                raise SpedasError("fgm_corr arrays out of range")
            m.adjust_delta_phi(tx[i], ty[i], off[i])
    return m


# --- loading state CDFs as thm_load_state does ----------------------------------------------

def _idl_numeric_is_float(code):
    return code in (21, 22, 44, 45)


def read_tplot_vars(paths, names):
    """The tplot variables thm_load_state makes of `names` from several daily files:
    {name: (x, y)} for each name that gets a tplot variable.

    Files: thm_load_xxx finds them with file_search (XXX L231), which sorts: date order for
    daily names. spd_mms_cdf_load_vars (MLV L163-317) then, per file in that order, appends
    each variable's records to what earlier files gave ("*vi.dataptr = [*vi.dataptr, value]",
    MLV L306): plain concatenation. NOTHING is sorted or de-duplicated (neither does
    spd_cdf_info_to_tplot nor store_data; pyspedas also only concatenates after sorting the
    file names, cdf_to_tplot.py L174, L898-899): a segment present in two files is there
    twice and the model's addseg then stops (case 5). The variable list and attributes come
    from the FIRST file only (MLV L170-171 "if not keyword_set(info)"): a variable missing
    there is not loaded from later files; one missing in a later file just adds nothing;
    a non-record-varying one is taken from the first file only (MLV L307-308).
    Times (C2T L62-63, L166-175): DEPEND_TIME (default 'time'), else DEPEND_0 (default
    'Epoch'), matched case-insensitively among the first file's variables; no time data ->
    no tplot variable (C2T L224). Float/double values equal to a finite FILLVAL become NaN
    (C2T L147-150). CDF_EPOCH values become unix seconds (C2T L141-145).
    """
    paths = sorted(paths, key=lambda p: (os.path.basename(p), p))
    readers = [cdf_py.Reader(p) for p in paths]
    if not readers:
        return {}
    first = readers[0]

    def vattr(r, attr, name):
        ents = r.vattrs.get(attr)
        if not ents:
            return None
        v = ents.get(r.vars[name]["num"])
        return v

    wanted = [n for n in names if n in first.vars]
    deps = set()
    for n in wanted:
        for a in ("DEPEND_TIME", "DEPEND_0"):
            d = vattr(first, a, n)
            if isinstance(d, str) and d:
                deps.add(d)
    data = {}
    for n in set(wanted) | deps:
        if n not in first.vars:
            continue
        info = first.vars[n]
        vals = []
        for r in readers:
            if n not in r.vars:
                continue
            v = r.values(n)
            if not info["rv"]:
                if not vals:
                    vals = v[:1]
                continue
            vals.extend(v)
        if not vals:
            continue
        code = info["type"]
        if code == 31:
            vals = [x / 1000.0 - 62167219200.0 for x in vals]
        elif _idl_numeric_is_float(code):
            fv = vattr(first, "FILLVAL", n)
            if isinstance(fv, list) and fv and math.isfinite(fv[0]):
                vals = [NAN if x == fv[0] else x for x in vals]
        data[n] = vals
    lower = {k.lower(): k for k in first.vars}
    out = {}
    for n in wanted:
        if n not in data:
            continue
        dt = vattr(first, "DEPEND_TIME", n) or "time"
        d0 = vattr(first, "DEPEND_0", n) or "Epoch"
        tname = lower.get(dt.lower()) if isinstance(dt, str) else None
        if tname is None:
            tname = lower.get(d0.lower()) if isinstance(d0, str) else None
        if tname is None or tname not in data:
            continue
        out[n] = (data[tname], data[n])
    return out


SEG_QUANTITIES = ("tend", "spinper", "c", "phaserr", "nspins", "npts", "maxgap",
                  "initial_delta_phi", "idpu_spinper", "segflags")


def state_var_names(probe):
    P = "th" + probe
    names = [P + "_spin_" + q for q in SEG_QUANTITIES] + [P + "_spin_ecl_" + q for q in SEG_QUANTITIES]
    names += [P + "_spin_correction", P + "_spin_fgm_corr_tend", P + "_spin_fgm_corr_offset",
              P + "_spin_ecl_fgm_corr_tend", P + "_spin_ecl_fgm_corr_offset",
              P + "_spinras", P + "_spindec", P + "_spinras_correction", P + "_spindec_correction"]
    return names


def model_from_vars(tv, probe, eclipse):
    """thm_spinmodel::init with eclipse = 0/1/2 (DEF L48-80): prefix th?_spin_ (0) or
    th?_spin_ecl_ (1, 2); th?_spin_correction always without ecl_ (DEF L71-74); the FGM
    offsets from the prefixed th?_spin_ecl_fgm_corr_tend/_offset (DEF L79-80, L167-168)."""
    P = "th" + probe
    pre = P + "_spin_" + ("ecl_" if eclipse else "")

    def y(q):
        v = tv.get(pre + q)
        return None if v is None else v[1]
    tend = tv.get(pre + "tend")
    spincorr = tv.get(P + "_spin_correction")
    fgm = None
    ft, fo = tv.get(pre + "fgm_corr_tend"), tv.get(pre + "fgm_corr_offset")
    if ft is not None and fo is not None:
        fgm = (ft[0], ft[1], fo[1])
    return build_model(None if tend is None else tend[0], y("tend"), y("spinper"), y("c"), y("phaserr"),
                       y("nspins"), y("npts"), y("maxgap"), y("initial_delta_phi"), y("idpu_spinper"),
                       y("segflags"), spincorr=spincorr, fgm_corr=fgm, eclipse=eclipse)


def load_state(paths, probe, level=0, use_correction=True):
    """thm_load_state, probe=probe, /get_support_data over the given daily files, then the
    model spinmodel_get_ptr(probe, use_eclipse_corrections=level) returns.

    spinmodel_post_process (PP L79-118) builds all three models: the standard one first,
    and if it cannot be built (NoModel) SPEDAS stops (PP L83-86, message OBJ_INVALID);
    level 1: the _ecl_ model, else (NoModel) a standard one (PP L92-103); level 2: the _ecl_
    model with the FGM offsets, else level 1's, else the standard (PP L109-118). Errors other
    than NoModel inside a constructor (addseg cases 4-5, subscripts) stop SPEDAS.
    (pyspedas builds no model at all unless all ten quantities exist with and without ecl_,
    spinmodel_postprocess.py L23-34.) spinmodel_get_ptr's default level is 0 (GP L47-49);
    thm_cal_fgm passes its use_eclipse_corrections (FGM L356) and asks for the correction
    (FGM L361: use_spinphase_correction=1).

    The returned model has .level (0/1/2: which constructor succeeded), .use_correction
    (interp_t's default), .attitude: spinras, spindec (raw, (t, v)) and spinras_corrected,
    spindec_corrected (LS L110-133, ASC), .warnings.
    """
    if level not in (0, 1, 2):
        raise ValueError("level must be 0, 1 or 2")
    tv = read_tplot_vars(list(paths), state_var_names(probe))
    warnings = []
    # PP L81-86: the standard model; NoModel here stops SPEDAS (message OBJ_INVALID).
    models = {0: model_from_vars(tv, probe, 0)}
    # PP L92-103 and L109-118: all three are built whatever level is asked for, so an
    # error (not a NoModel) in the _ecl_ model stops SPEDAS even for level 0.
    for want, chain in ((1, (1, 0)), (2, (2, 1, 0))):
        for ecl in chain:
            try:
                models[want] = model_from_vars(tv, probe, ecl)
                break
            except NoModel as e:
                if want == level:
                    warnings.append("level %d model not built (%s): falling back" % (ecl, e))
    model = models[level]
    model.use_correction = use_correction
    model.warnings = warnings
    P = "th" + probe
    att = {}
    for q in ("spinras", "spindec"):
        raw = tv.get(P + "_" + q)
        if raw is None:
            continue  # ASC L66-69: nothing done
        att[q] = raw
        corr = tv.get(P + "_" + q + "_correction")
        if corr is None:
            att[q + "_corrected"] = raw  # ASC L61-64: copy
        else:
            att[q + "_corrected"] = (raw[0], apply_spinaxis_correction(raw[0], raw[1], corr[0], corr[1]))
    model.attitude = att
    return model
