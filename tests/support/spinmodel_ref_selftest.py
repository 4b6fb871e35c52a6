#!/usr/bin/python3
"""Self-test of spinmodel_ref.py against the true phase state_cdf.synth_segments generated
the segments from, through synthetic state CDFs written by state_cdf.write_state and read
back by spinmodel_ref.load_state. Exits nonzero on failure.

  /usr/bin/python3 tests/support/spinmodel_ref_selftest.py
"""
import math
import os
import random
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import spinmodel_ref as ref  # noqa: E402
import state_cdf  # noqa: E402

FAILS = []


def check(cond, what):
    if not cond:
        FAILS.append(what)
        print("FAIL:", what)


def angdiff(a, b):
    d = (a - b) % 360.0
    return min(d, 360.0 - d)


def inside_times(seg, rng, n=5):
    """t1 and n random times in (t1, t2): t2 itself belongs to the next segment (a seam)
    or to a bridging one (a gap)."""
    out = [seg["t1"]]
    for _ in range(n):
        out.append(seg["t1"] + rng.random() * (seg["tend"] - seg["t1"]))
    return out


def test_single_file(tmp):
    # An epoch near 1e6 s, where a double resolves 1.2e-10 s: the truth is then resolvable
    # to 1e-6 deg (at 1.7e9 s a time's ulp alone is 2.4e-7 s, 3e-5 deg at 120 deg/s).
    t0 = 1.0e6 + 0.123
    t1 = t0 + 6 * 3600.0
    gaps = [(t0 + 3600.0, t0 + 3600.0 + 47.0), (t0 + 9000.0, t0 + 9000.0 + 400.0)]
    ecl = [(t0 + 14000.0, t0 + 16000.0)]
    syn = state_cdf.synth_segments(t0, t1, period=3.05, spin_down=0.02, gaps=gaps, eclipse=ecl, seed=7)
    check(syn.C != 0.0, "nonzero c")
    corr = [(t0 + 1000.0, 0.25), (t0 + 12000.0, -0.4), (t0 + 20000.0, 359.9 - 360.0)]
    ras = [(t0 + 60.0 * i, 280.0 + 0.001 * i) for i in range(0, 360)]
    dec = [(t, -60.0 - 0.0005 * i) for i, (t, _) in enumerate(ras)]
    rc = [(t, 0.1 + 0.01 * i) for i, (t, _) in enumerate(corr)]
    dc = [(t, -0.2) for t, _ in corr]
    fgm = [(syn.eclipse_times[0][0] - 1.0, syn.eclipse_times[0][1] + 1.0, 1.75)]
    path = os.path.join(tmp, "tha_l1_state_19700112.cdf")
    state_cdf.write_state(path, "a", syn.segments, ecl_segments=syn.ecl_segments, correction=corr,
                          spinras=ras, spindec=dec, spinras_correction=rc, spindec_correction=dc,
                          ecl_fgm_corr=fgm, virtual_epochs=True)
    m0 = ref.load_state([path], "a", level=0)
    check(m0.level == 0, "level 0 built")
    rng = random.Random(3)
    worst = dict(phase=0.0, per=0.0, tlast=0.0)
    # Inside segments: phase, period, last pulse and count against the truth.
    for seg in syn.segments:
        for t in inside_times(seg, rng):
            r = m0.interp_t([t], use_spinphase_correction=False)
            ph, sp, tl, cnt = r.spinphase[0], r.spinper[0], r.t_last[0], r.spincount[0]
            worst["phase"] = max(worst["phase"], angdiff(ph, syn.phase_exact(t)))
            worst["per"] = max(worst["per"], abs(sp - syn.period(t)))
            k = int(math.floor(syn.phase_unwrapped(t) / 360.0 + 1e-12))
            tp = syn.pulses[k] if k < len(syn.pulses) else None
            if tp is not None and abs(syn.phase_exact(t)) > 1e-5 and abs(syn.phase_exact(t) - 360) > 1e-5:
                worst["tlast"] = max(worst["tlast"], abs(tl - tp))
                check(cnt == k, "spin count %r == true %r at %.6f" % (cnt, k, t))
            check(0.0 <= ph < 360.0, "phase in [0, 360)")
    print("single file: worst |phase - truth| %.3g deg, |spinper - truth| %.3g s, |t_last - truth| %.3g s"
          % (worst["phase"], worst["per"], worst["tlast"]))
    check(worst["phase"] < 1e-6, "phase within 1e-6 deg of the truth inside segments")
    check(worst["per"] < 1e-9, "spin period within 1e-9 s of the truth")
    check(worst["tlast"] < 1e-6, "last pulse within 1e-6 s of the truth")

    # A seam time belongs to the later segment: phase 0, last pulse = the seam.
    for a, b in zip(syn.segments, syn.segments[1:]):
        if a["tend"] == b["t1"]:
            r = m0.interp_t(b["t1"], use_spinphase_correction=False)
            check(r.spinphase == 0.0 and r.t_last == b["t1"], "seam -> later segment")
            break

    # Gaps: a linear fill segment of floor(gap/spinper + 0.5) spins, the count carried on.
    fills = [s for s in m0.segments if s.npts == 0]
    check(len(fills) == len(gaps), "one fill segment per gap (%d)" % len(fills))
    for f in fills:
        check(f.c == 0.0, "fill is linear")
        ka = syn.pulses.index(f.t1)
        kb = syn.pulses.index(f.t2)
        check(f.c2 - f.c1 == kb - ka, "fill spins = true spins across the gap")
        check(f.c1 == ka, "count carried into the fill")
        for t in (f.t1 + 0.3 * (f.t2 - f.t1), f.t1 + 0.77 * (f.t2 - f.t1)):
            r = m0.interp_t(t, use_spinphase_correction=False)
            dt = t - f.t1
            check(r.spinphase == math.fmod(f.b * dt, 360.0), "fill phase b dt")
            check(r.spinper == 360.0 / f.b, "fill period")
            dev = angdiff(r.spinphase, syn.phase_exact(t))
            check(dev < abs(syn.C) * (f.t2 - f.t1) ** 2 / 4 + 1e-6, "fill deviates from truth by <= |C| (gap/2)^2")

    # Before the first / after the last segment: extrapolation at the end segments' rates.
    s0, sl = m0.segments[0], m0.segments[-1]
    for t in (s0.t1 - 10.3, s0.t1 - 1234.5678):
        r = m0.interp_t(t, use_spinphase_correction=False)
        per = 360.0 / s0.b
        f = (s0.t1 - t) / per
        check(r.spinphase == (math.ceil(f) - f) * 360.0, "before: phase")
        check(r.t_last == s0.t1 - math.ceil(f) * per and r.t_last <= t, "before: last pulse")
        check(r.spincount == s0.c1 - math.ceil(f), "before: count")
        check(r.seg_index == 0, "before: segment 0")
    bp = sl.b + 2.0 * sl.c * (sl.t2 - sl.t1)
    for t in (sl.t2 + 0.5, sl.t2 + 7200.0):
        r = m0.interp_t(t, use_spinphase_correction=False)
        f = (t - sl.t2) / (360.0 / bp)
        check(r.spinphase == (f - math.floor(f)) * 360.0, "after: phase")
        check(r.spincount == sl.c2 + math.floor(f), "after: count")
        check(r.spinper == 360.0 / bp, "after: end rate")
    # The 1 h warning: only with the correction, strictly more than 3600 s outside.
    check(m0.interp_t([sl.t2 + 3601.0]).warnings, "warning > 1 h after")
    check(not m0.interp_t([sl.t2 + 3599.0]).warnings, "no warning < 1 h")
    check(not m0.interp_t([s0.t1 - 7200.0], use_spinphase_correction=False).warnings, "no warning without correction")
    check(m0.interp_t([s0.t1 - 3600.5]).warnings, "warning > 1 h before")

    # The V03 correction: phase only, linear between, held outside, wrapped.
    ts = [t0 + 10.0, t0 + 1000.0, t0 + 5000.0, t0 + 12000.0, t0 + 15000.0, t1 - 1.0]
    a = m0.interp_t(ts, use_spinphase_correction=False)
    b = m0.interp_t(ts)
    ct = [x[0] for x in corr]
    cv = [x[1] for x in corr]
    for i, t in enumerate(ts):
        if t <= ct[0]:
            c = cv[0]
        elif t >= ct[-1]:
            c = cv[-1]
        else:
            j = max(k for k in range(len(ct)) if ct[k] <= t)
            c = cv[j] + (t - ct[j]) * (cv[j + 1] - cv[j]) / (ct[j + 1] - ct[j])
        check(angdiff(b.spinphase[i], a.spinphase[i] - c) < 1e-12, "corrected phase = phase - corr")
        check(0.0 <= b.spinphase[i] < 360.0, "corrected phase wrapped")
        check(b.t_last[i] == a.t_last[i] and b.spinper[i] == a.spinper[i], "correction leaves t_last, spinper")

    # Eclipse: level 0 flags only; level 1 delta phi; level 2 adds the FGM offset.
    m1 = ref.load_state([path], "a", level=1)
    m2 = ref.load_state([path], "a", level=2)
    check(m1.level == 1 and m2.level == 2, "levels 1, 2 built")
    check(m0.shadows() == syn.eclipse_times and m1.shadows() == syn.eclipse_times, "shadows = eclipse pulses")
    worst_edp = 0.0
    for seg in syn.ecl_segments:
        for t in inside_times(seg, rng, 3)[1:]:
            r0, r1, r2 = m0.interp_t(t), m1.interp_t(t), m2.interp_t(t)
            if seg["segflags"] & 1:
                check(r0.segflag == 1 and r0.eclipse_delta_phi == 0.0, "level 0 in eclipse: flag 1, no delta")
                check(r1.segflag == 3, "level 1 flag 3")
                check(r2.segflag == 7, "level 2 flag 7")
                worst_edp = max(worst_edp, abs(r1.eclipse_delta_phi - syn.delta_phi(t, 0)))
                check(abs(r2.eclipse_delta_phi - r1.eclipse_delta_phi - 1.75) < 1e-9, "level 2 offset")
            else:
                check(r1.eclipse_delta_phi == 0.0 and r2.eclipse_delta_phi == 0.0, "no delta in sunlight")
            check(r1.spinphase == r2.spinphase and r1.t_last == r2.t_last and r1.spinper == r2.spinper,
                  "level 2 = level 1 but for delta phi and flags")
    print("eclipse delta phi worst |model - truth| %.3g deg" % worst_edp)
    check(worst_edp < 1e-6, "eclipse delta phi within 1e-6 deg")

    # Spin axis: corrected = raw - interpolated correction, held outside.
    rt, rv = m0.attitude["spinras_corrected"]
    exp = ref.interp_correction([x[0] for x in rc], [x[1] for x in rc], rt)
    check(all(abs(v - (r - e)) < 1e-12 for v, r, e in zip(rv, [x[1] for x in ras], exp)), "spinras corrected")
    check(m0.attitude["spindec_corrected"][1][0] == dec[0][1] + 0.2, "spindec corrected (constant)")
    check(exp[0] == rc[0][1] and exp[-1] == rc[-1][1], "spin axis correction held outside")


def test_days(tmp):
    # 2008-03-09 06:00 .. 2008-03-11 18:00, one file a day, the spin across each midnight
    # missing (as consecutive daily files have it).
    t0 = 1205042400.0 + 0.0371
    t1 = t0 + 60 * 3600.0
    syn = state_cdf.synth_segments(t0, t1, period=2.98, spin_down=-0.004, seed=11, day_files=True,
                                   eclipse=[(t0 + 30 * 3600.0, t0 + 30.6 * 3600.0)])
    corr = [(math.floor(t0 / 86400.0) * 86400.0 + 86400.0 * d + 43200.0, 0.1 * d - 0.05) for d in range(3)]
    paths = state_cdf.write_days(os.path.join(tmp, "data"), "b", syn, correction=corr)
    check(len(paths) == 3, "three daily files")
    shuffled = [paths[2], paths[0], paths[1]]
    m = ref.load_state(shuffled, "b", level=1)
    fills = [s for s in m.segments if s.npts == 0]
    check(len(fills) == 2, "one bridging segment at each midnight (%d)" % len(fills))
    for f in fills:
        check(f.c2 - f.c1 == 1, "bridging segment: one spin")
        check(f.t1 < math.floor(f.t2 / 86400.0) * 86400.0 <= f.t2, "bridging segment holds midnight")
    # The count runs on across the days: equal to the true pulse index everywhere.
    rng = random.Random(5)
    worst = 0.0
    for seg in syn.segments:
        t = seg["t1"] + rng.random() * (seg["tend"] - seg["t1"])
        r = m.interp_t(t, use_spinphase_correction=False)
        k = int(math.floor(syn.phase_unwrapped(t) / 360.0))
        check(r.spincount == k, "count across days")
        worst = max(worst, angdiff(r.spinphase, syn.phase_exact(t)))
    # At 1.2e9 s a time's ulp is 2.4e-7 s: the truth is resolvable to ~3e-5 deg only.
    print("daily files: worst |phase - truth| %.3g deg (time ulp limited)" % worst)
    check(worst < 5e-5, "phase within 5e-5 deg across daily files")
    # Correction interpolated across the days' single samples, held before/after.
    ts = [corr[0][0] - 5000.0, corr[0][0] + 3600.0, corr[2][0] + 100.0]
    a = m.interp_t(ts, use_spinphase_correction=False)
    b = m.interp_t(ts)
    exp = [corr[0][1], corr[0][1] + 3600.0 * (corr[1][1] - corr[0][1]) / 86400.0, corr[2][1]]
    for i in range(3):
        check(angdiff(b.spinphase[i], a.spinphase[i] - exp[i]) < 1e-9, "multi-day correction %d" % i)
    # A day loaded twice: no de-duplication in SPEDAS -> addseg case 5 stops it.
    try:
        ref.load_state(paths + [paths[1]], "b")
        check(False, "a duplicated day stops SPEDAS")
    except ref.SpedasError:
        pass


def test_bad_and_old(tmp):
    t0 = 1.0e6
    syn = state_cdf.synth_segments(t0, t0 + 3600.0, seed=2)
    for bad, exc in (("missing_spin", ref.NoModel), ("zero_spinper", ref.NoModel),
                     ("backwards", ref.SpedasError), ("mismatched_counts", ref.SpedasError)):
        p = os.path.join(tmp, "bad_%s.cdf" % bad)
        state_cdf.write_state(p, "c", syn.segments, bad=bad)
        try:
            ref.load_state([p], "c")
            check(False, "%s must fail" % bad)
        except exc:
            pass
    p = os.path.join(tmp, "time_short.cdf")
    state_cdf.write_state(p, "c", syn.segments, bad="time_short")
    m = ref.load_state([p], "c")  # IDL uses tstart's count: the last tend is ignored
    check(len(m.segments) == len(syn.segments) - 1, "time_short: one segment fewer")
    p = os.path.join(tmp, "zero_late.cdf")
    state_cdf.write_state(p, "c", syn.segments, bad="zero_spinper_late")
    m = ref.load_state([p], "c")
    check(math.isinf(m.segments[1].b), "a later zero spin period: b = Inf")
    # Old files: no delta-phi trio, no _ecl_ model, no correction.
    p = os.path.join(tmp, "old.cdf")
    state_cdf.write_state(p, "c", syn.segments, delta_phi_vars=False, ecl=False)
    m = ref.load_state([p], "c", level=2)
    check(m.level == 0 and m.warnings, "level 2 falls back to the standard model")
    s = syn.segments[3]
    t = 0.5 * (s["t1"] + s["tend"])
    r1, r2 = m.interp_t(t), m.interp_t(t, use_spinphase_correction=False)
    check(r1.spinphase == r2.spinphase, "no correction variable: no correction")
    check(all(x.segflags == 0 and x.idpu_spinper == 0.0 for x in m.segments), "missing trio -> zeros")
    check(angdiff(r2.spinphase, syn.phase_exact(t)) < 1e-6, "old file phase")


def test_addseg_cases():
    # Case 2: a gap of 0.3 spin after a 10-spin segment; case 3: after a 1-spin segment.
    P = 3.0
    for nprev, case in ((10, 2), (1, 3)):
        t2 = 1000.0 + nprev * P
        m = ref.build_model([1000.0, t2 + 0.9], [t2, t2 + 0.9 + 30.0], [P, P], [0.0, 1e-6], [0, 0],
                            [nprev, 10], [nprev + 1, 11], [P, P],
                            initial_delta_phi=[0.0, 0.0], idpu_spinper=[0.0, 0.0], segflags=[1, 1])
        s = m.segments
        check(len(s) == 3, "case %d: three segments" % case)
        check(s[0].t2 == s[1].t1 and s[1].t2 == s[2].t1, "case %d: contiguous" % case)
        check(s[1].c2 - s[1].c1 == 1, "case %d: one-spin fill" % case)
        check(s[1].initial_delta_phi == 1.0, "case %d: IDL's 7-argument call: delta phi = segflags" % case)
        if case == 2:
            check(s[0].c2 == nprev - 1 and s[0].t2 == 1000.0 + (nprev - 1) * P, "case 2: last spin taken")
        else:
            check(s[2].c1 == s[0].c2 + 1 and s[2].t1 > t2 + 0.9, "case 3: first spin taken")
    # Case 4 and 5 stop SPEDAS.
    for t1b in (1003.1, 990.0):
        try:
            ref.build_model([1000.0, t1b], [1003.0, t1b + 3.0], [P, P], [0.0, 0.0], [0, 0], [1, 1], [2, 2], [P, P])
            check(False, "cases 4/5 must stop")
        except ref.SpedasError:
            pass
    # A seam within the tolerance but not exact: unused slots (IDL undefined).
    m = ref.build_model([1000.0, 1030.0000005], [1030.0, 1060.0], [P, P], [0.0, 0.0], [0, 0], [10, 10],
                        [11, 11], [P, P])
    check(m.trailing_defaults == 1 and m.get_info()[1] == 0.0, "tolerance seam leaves a default slot")
    try:
        m.interp_t(1010.0)
        check(False, "undefined")
    except ref.SpedasUndefined:
        pass
    # Exactly contiguous, within tolerance of nothing: count carried, no fill.
    m = ref.build_model([1000.0, 1030.0], [1030.0, 1060.0], [P, P], [0.0, 0.0], [0, 0], [10, 10], [11, 11], [P, P])
    check(len(m.segments) == 2 and m.segments[1].c1 == 10 and m.segments[1].c2 == 20, "contiguous: counts carried")
    # Gap delta phi uses mask 1 (segflags bit 0 only) in IDL.
    m = ref.build_model([1000.0, 1060.0], [1030.0, 1090.0], [P, P], [0.0, 0.0], [0, 0], [10, 10], [11, 11], [P, P],
                        initial_delta_phi=[0.5, 0.0], idpu_spinper=[3.001, 3.001], segflags=[1, 1])
    fill = m.segments[1]
    exp = 0.5 + (10.0 * 360.0 / 360.0 * 360.0 - 30.0 * (360.0 / 3.001))
    check(abs(fill.initial_delta_phi - exp) < 1e-9, "gap delta phi with mask 1")
    r = m.interp_t(1045.0)
    check(r.eclipse_delta_phi == 0.0, "interp_t mask 3: segflags 1 gives no delta")


def main():
    with tempfile.TemporaryDirectory(prefix="spinmodel-ref-") as tmp:
        test_single_file(tmp)
        test_days(tmp)
        test_bad_and_old(tmp)
    test_addseg_cases()
    if FAILS:
        print("%d failure(s)" % len(FAILS))
        sys.exit(1)
    print("spinmodel_ref self-test: OK")


if __name__ == "__main__":
    main()
