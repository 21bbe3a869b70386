"""The model hierarchy against closed forms and its own limits."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rbfnet import aero
from rbfnet import maneuvers as mv
from rbfnet.aero import beddoes, indicial, lag, theodorsen
from rbfnet.conditions import Condition


def first_harmonic(t, y, omega):
    """Complex amplitude Y of y ~ y0 + Re(Y e^{i omega t}) by least squares."""
    a = np.column_stack([np.ones_like(t), np.cos(omega * t), np.sin(omega * t)])
    c0, cc, cs = np.linalg.lstsq(a, y, rcond=None)[0]
    return cc - 1j * cs


def periodic_response(model, cond, k, kind="pitch", ds=0.01, amp=1.0):
    """First-harmonic (CL, Cm) per unit amplitude, from the last two cycles of a long run."""
    omega = 2 * k * cond.velocity_mps / cond.chord_m
    cycles = max(8, math.ceil(450 * k / (2 * math.pi)))  # >= ~450 semichords: start transients gone
    f = omega / (2 * math.pi)
    if kind == "pitch":
        spec = f"harmonic-pitch:amp_deg={math.degrees(amp)},freq_hz={f!r},cycles={cycles},phase_deg=90"
    else:
        spec = f"harmonic-plunge:amp_m={amp},freq_hz={f!r},cycles={cycles},phase_deg=90"
    m = mv.parse(spec).sample(ds * cond.semichord_time_s)
    loads = model.simulate([m], cond, start="steady")
    last = m.t >= m.t[-1] - 2 / f
    cl = first_harmonic(m.t[last], loads.CL[0, last], omega) / amp
    cm = first_harmonic(m.t[last], loads.Cm[0, last], omega) / amp
    return cl, cm


def close_in_amplitude_and_phase(got, want, rel=0.02, deg=1.5):
    assert abs(abs(got) / abs(want) - 1) < rel, (got, want)
    dphi = math.degrees(abs(np.angle(got / want)))
    assert dphi < deg, (got, want, dphi)


# ----------------------------------------------------------------------------------------------
# theodorsen: the exact-oracle level
# ----------------------------------------------------------------------------------------------


def test_theodorsen_function_matches_tabulated_values():
    for k, f, g in ((0.1, 0.8319, -0.1723), (0.5, 0.5979, -0.1507), (1.0, 0.5394, -0.1003)):
        c = theodorsen.theodorsen_function(k)
        assert c.real == pytest.approx(f, abs=2e-4) and c.imag == pytest.approx(g, abs=2e-4)


def test_closed_form_pitch_oracle_values():
    cl, cm = theodorsen.harmonic_response(0.1)
    assert cl == pytest.approx(5.3197 - 0.2457j, abs=1e-3)
    assert cm == pytest.approx(0.00589 - 0.15708j, abs=1e-4)


@pytest.mark.parametrize("k", [0.05, 0.1, 0.2, 0.5])
def test_theodorsen_pitch_about_quarter_chord_matches_closed_form(k):
    cond = Condition(mach=0.3)
    cl, cm = periodic_response(aero.get("theodorsen"), cond, k, "pitch", amp=math.radians(1.0))
    cl_ref, cm_ref = theodorsen.harmonic_response(k)
    close_in_amplitude_and_phase(cl, cl_ref)
    close_in_amplitude_and_phase(cm, cm_ref)
    # and against the Jones approximation it was built on, to discretisation accuracy
    cl_j, _ = theodorsen.harmonic_response(k, ck=theodorsen.jones_function(k))
    assert abs(cl - cl_j) / abs(cl_j) < 2e-4


@pytest.mark.parametrize("k", [0.05, 0.2, 0.5])
def test_theodorsen_plunge_matches_closed_form(k):
    cond = Condition(mach=0.3, chord_m=1.0)
    b = 0.5 * cond.chord_m
    cl, cm = periodic_response(aero.get("theodorsen"), cond, k, "plunge", amp=0.01)
    cl_ref, cm_ref = theodorsen.harmonic_response(k, pitch_rad=0.0, plunge_over_b=1.0)
    close_in_amplitude_and_phase(cl * b, cl_ref)
    close_in_amplitude_and_phase(cm * b, cm_ref)


def test_theodorsen_other_pivot_and_leading_edge_moment_reference():
    # the paper's moment reference is the leading edge; pitch about mid-chord
    cond = Condition(mach=0.3, pivot_xc=0.5, moment_ref_xc=0.0)
    k = 0.15
    cl, cm = periodic_response(aero.get("theodorsen"), cond, k, "pitch", amp=math.radians(1.0))
    cl_ref, cm_ref = theodorsen.harmonic_response(k, pivot_xc=0.5, moment_ref_xc=0.0)
    close_in_amplitude_and_phase(cl, cl_ref)
    close_in_amplitude_and_phase(cm, cm_ref)


def test_theodorsen_step_gives_wagner_function():
    # pitching about the 3/4 chord makes alpha_34 = theta exactly: a step in theta is Wagner's problem
    cond = Condition(mach=0.3, pivot_xc=0.75)
    ts = cond.semichord_time_s
    da = math.radians(1.0)
    m = mv.parse(f"step-pitch:amp_deg=1,duration_s={60 * ts!r},t_step_s={ts!r},rise_s={0.02 * ts!r}").sample(0.005 * ts)
    loads = aero.get("theodorsen").simulate([m], cond, start="steady")
    s = (m.t - (1.02 * ts)) / ts  # semichords since the end of the rise
    after = s > 0.5
    phi = 1 - 0.165 * np.exp(-0.0455 * s[after]) - 0.335 * np.exp(-0.3 * s[after])
    got = loads.states["cl_circ"][0, after] / (2 * math.pi * da)
    assert np.abs(got - phi).max() < 2e-3
    assert got[0] == pytest.approx(0.5 + 0.5 * 0.165 * 0.0455 + 0.5 * 0.335 * 0.3, abs=0.02)  # phi(0.5)


def test_quasi_steady_is_theodorsen_without_the_wake():
    cond = Condition(mach=0.3)
    m = mv.parse("harmonic-pitch:alpha0_deg=2,amp_deg=3,k=0.002,cycles=3", cond).sample(2e-3)
    qs = aero.get("quasi-steady").simulate([m], cond, start="steady")
    th = aero.get("theodorsen").simulate([m], cond, start="steady")
    # at k -> 0 the wake lag vanishes: the two agree to O(k)
    assert np.abs(qs.CN - th.CN).max() < 0.01 * np.abs(qs.CN).max()
    steady = aero.get("quasi-steady").simulate(
        [mv.parse("ramp-pitch:alpha0_deg=4,rate_deg_per_s=0,duration_s=0.1").sample(1e-3)], cond
    )
    np.testing.assert_allclose(steady.CN, 2 * math.pi * math.radians(4))
    np.testing.assert_allclose(steady.Cm, 0.0, atol=1e-15)


# ----------------------------------------------------------------------------------------------
# indicial: the compressible attached-flow level
# ----------------------------------------------------------------------------------------------


def test_indicial_recovers_prandtl_glauert_slope():
    cond = Condition(mach=0.3)
    ts = cond.semichord_time_s
    m = mv.parse(f"step-pitch:alpha0_deg=0,amp_deg=2,duration_s={400 * ts!r},t_step_s={ts!r},rise_s={5 * ts!r}").sample(
        0.02 * ts
    )
    cn = aero.get("indicial").simulate([m], cond, start="steady").CN[0, -1]
    slope = cn / math.radians(2)
    assert slope == pytest.approx(2 * math.pi / cond.beta, rel=1e-3)  # issue asks 1 %
    assert 2 * math.pi / cond.beta == pytest.approx(6.587, abs=1e-3)


def test_indicial_impulsive_start_is_piston_theory():
    # a sudden plunge velocity (a pure angle step, no pitch rate): CN(0+) = 4 alpha / M
    cond = Condition(mach=0.3)
    V = cond.velocity_mps
    tc = indicial.time_constants(cond)
    assert tc["K_alpha"] == pytest.approx(1.2324, abs=1e-4)
    assert tc["T_alpha"] / (cond.chord_m / cond.speed_of_sound_mps) == pytest.approx(0.924, abs=1e-3)
    rise = 0.01 * tc["T_alpha"]
    dt = rise / 50
    t = np.arange(0, 20 * tc["T_alpha"], dt)
    da = math.radians(0.5)
    w = -V * math.tan(da)  # h_dot after the step (m/s)
    x = (t - 2 * rise) / rise
    h_dot = w * mv.smoothstep(x)
    h = w * rise * mv.smoothstep(x, -1)
    h_ddot = w * mv.smoothstep(x, 1) / rise
    z = np.zeros_like(t)
    m = mv.Motion(t, z, z, z, h, h_dot, h_ddot)
    cn = aero.get("indicial").simulate([m], cond, start="steady").CN[0]
    end = np.searchsorted(t, 3 * rise)
    assert cn[end] == pytest.approx(4 / cond.mach * da, rel=0.02)
    # one T_alpha later: the impulsive part has decayed by 1/e, the circulatory part has built up
    later = np.searchsorted(t, 3 * rise + tc["T_alpha"])
    s = (t[later] - 2.5 * rise) * 2 * V / cond.chord_m
    b2 = cond.beta**2
    circ = 2 * math.pi / cond.beta * da * (1 - 0.3 * math.exp(-0.14 * b2 * s) - 0.7 * math.exp(-0.53 * b2 * s))
    assert cn[later] - circ == pytest.approx(
        4 / cond.mach * da * math.exp(-(t[later] - 2.5 * rise) / tc["T_alpha"]), rel=0.02
    )


@pytest.mark.parametrize("name", ["indicial", "beddoes-leishman"])
def test_results_converge_as_dt_shrinks(name):
    cond = Condition(mach=0.3)
    spec = (
        "harmonic-pitch:alpha0_deg=12,amp_deg=8,k=0.1,cycles=2"
        if name != "indicial"
        else "chirp-pitch:alpha0_deg=0,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=1"
    )
    man = mv.parse(spec, cond)
    model = aero.get(name)
    dts = [4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5]
    runs = {}
    for dt in dts:
        m = man.sample(dt)
        runs[dt] = (m.t, model.simulate([m], cond, start="steady"))
    t_ref, ref = runs[dts[-1]]
    errs = []
    for dt in dts[:-1]:
        t, lo = runs[dt]
        err = max(
            np.sqrt(np.mean((np.interp(t_ref, t, getattr(lo, ch)[0]) - getattr(ref, ch)[0]) ** 2))
            for ch in ("CN", "Cm")
        )
        errs.append(err)
    assert all(b < a for a, b in zip(errs, errs[1:])), errs
    assert errs[-1] < (2e-4 if name == "indicial" else 5e-3), errs


# ----------------------------------------------------------------------------------------------
# beddoes-leishman: the dynamic-stall level
# ----------------------------------------------------------------------------------------------


def test_beddoes_leishman_reduces_to_indicial_below_stall():
    cond = Condition(mach=0.3)
    m = mv.parse("harmonic-pitch:alpha0_deg=2,amp_deg=2,k=0.1,cycles=3", cond).sample(5e-5)
    ind = aero.get("indicial").simulate([m], cond, start="steady")
    same = aero.get("beddoes-leishman", params={"cna": 2 * math.pi / cond.beta, "alpha0": 0.0, "cm0": 0.0, "k0": 0.0})
    bl = same.simulate([m], cond, start="steady")
    span = np.ptp(ind.CN)
    assert np.abs(bl.CN - ind.CN).max() < 0.01 * span
    assert np.abs(bl.Cm - ind.Cm).max() < 2e-3
    assert bl.states["f2"].min() > 0.98 and bl.states["cn_v"].max() == 0.0
    # with its own NACA 0012 constants it stays within a few per cent of the inviscid level
    own = aero.get("beddoes-leishman").simulate([m], cond, start="steady")
    # (alpha0 = 0.17 deg shifts CN by 0.019, the measured slope is 1.7 % below 2 pi / beta)
    assert np.abs(own.CN - ind.CN).max() < 0.02 + 0.03 * np.abs(ind.CN).max()


def test_beddoes_leishman_static_curve_stalls_at_cn1():
    p = beddoes.params_at(0.3)
    a = np.radians(np.linspace(0, 25, 501))
    cn = beddoes.static_normal_force(a, p)
    amax = math.degrees(a[np.argmax(cn)])
    assert 14.0 < amax < 17.0
    # aero-models.md §1c.5 consistency check: CN(alpha1) close to CN1 = 1.45
    cn_a1 = p.cna * (p.alpha1 - p.alpha0) * ((1 + math.sqrt(0.7)) / 2) ** 2
    assert cn_a1 == pytest.approx(p.cn1, abs=0.03)
    assert p.cna == pytest.approx(math.degrees(0.113), rel=1e-9)


def test_beddoes_leishman_deep_stall_has_overshoot_hysteresis_and_moment_stall():
    cond = Condition(mach=0.3, chord_m=0.61)
    m = mv.parse("harmonic-pitch:alpha0_deg=15,amp_deg=10,k=0.1,cycles=3", cond).sample(1e-4)
    lo = aero.get("beddoes-leishman").simulate([m], cond, start="steady")
    last = m.t >= m.t[-1] - m.t[-1] / 3
    cn, cm = lo.CN[0, last], lo.Cm[0, last]
    alpha = np.degrees(m.theta[last])
    static_max = beddoes.static_normal_force(np.radians(np.linspace(0, 25, 501)), beddoes.params_at(0.3)).max()
    assert cn.max() > 1.3 * static_max  # dynamic lift overshoot from the vortex
    assert lo.states["cn_v"].max() > 0.2 and lo.states["tau_v"].max() > 0
    up = m.theta_dot[last] > 0
    near = np.abs(alpha - 15) < 1
    assert cn[up & near].mean() > cn[~up & near].mean() + 0.3  # clockwise CN loop
    assert cm.min() < -0.2  # moment stall
    assert abs(np.median(cm[alpha < 7])) < 0.05


def test_chain_kernels_agree_to_a_few_ulps(monkeypatch):
    cond = Condition(mach=0.3)
    ms = [
        mv.parse(f"harmonic-pitch:alpha0_deg={a},amp_deg=10,k={k},cycles=2", cond).sample(2e-4)
        for a, k in ((5, 0.05), (12, 0.1), (15, 0.15), (-14, 0.1))
    ]
    model = aero.get("beddoes-leishman")
    py = model.simulate(ms, cond, start="steady")
    monkeypatch.setattr(beddoes, "PYTHON_CHAIN_MAX_BATCH", 0)
    vec = model.simulate(ms, cond, start="steady")
    # two floating-point paths (per-sample Python chain, vectorised numpy): equal to a few ulps, not
    # bit-for-bit (that depends on the CPU's SIMD paths and the numpy build)
    for ch in ("CN", "Cm", "CL", "CD"):
        np.testing.assert_allclose(getattr(py, ch), getattr(vec, ch), rtol=1e-13, atol=1e-15)
    # negative stall mirrors positive stall (symmetric section, alpha0 small)
    assert vec.CN[3].min() < -1.5


@pytest.mark.parametrize("name", list(aero.BUILTIN))
def test_batch_equals_one_by_one(name):
    cond = Condition(mach=0.3)
    ms = [
        mv.parse("chirp-pitch:alpha0_deg=5,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=0.5").sample(1e-4),
        mv.parse("harmonic-plunge:alpha0_deg=3,amp_m=0.3,freq_hz=2,duration_s=0.3").sample(1e-4),
    ]
    model = aero.get(name)
    both = model.simulate(ms, cond, start="steady")
    for b, m in enumerate(ms):
        one = model.simulate([m], cond, start="steady")
        for ch, arr in one.item(0).items():
            np.testing.assert_allclose(both.item(b)[ch], arr, rtol=0, atol=1e-13)


def test_every_level_outputs_cn_cm_cl_and_declares_its_cost():
    cond = Condition(mach=0.3)
    m = mv.parse("harmonic-pitch:amp_deg=5,freq_hz=1,cycles=1").sample(1e-3)
    costs = []
    for name, cls in aero.BUILTIN.items():
        lo = aero.get(name).simulate(m, cond, start="steady")
        assert {"CN", "Cm", "CL"} <= set(lo.channels())
        assert all(np.isfinite(v).all() for v in lo.channels().values())
        costs.append(cls.relative_cost)
    assert costs == sorted(costs)
    assert aero.REGISTRY["beddoes-leishman"].relative_cost / aero.REGISTRY["indicial"].relative_cost == 5.0


def test_registry_and_mach_limits_give_clear_errors():
    with pytest.raises(KeyError, match="did you mean 'indicial'"):
        aero.get("indicail")
    m = mv.parse("harmonic-pitch:amp_deg=5,freq_hz=1,cycles=1").sample(1e-3)
    with pytest.raises(ValueError, match="theodorsen"):
        aero.get("indicial").simulate(m, Condition(mach=0.02), start="steady")
    with pytest.warns(UserWarning, match="unverified"):
        aero.get("beddoes-leishman").simulate(m, Condition(mach=0.6), start="steady")
    with pytest.raises(ValueError, match="M = 0.8"):
        beddoes.params_at(0.9)


@pytest.mark.parametrize("name", list(aero.BUILTIN))
def test_impulsive_start_is_a_rest_sample_then_the_motion(name):
    cond = Condition(mach=0.3)
    m = mv.parse("harmonic-pitch:alpha0_deg=3,amp_deg=4,freq_hz=3,cycles=1").sample(1e-4)
    model = aero.get(name)
    imp = model.simulate([m], cond, start="impulsive")  # at rest until t = 0
    assert imp.CN.shape[1] == len(m) + 1
    rest = model.simulate(
        [mv.parse("ramp-pitch:alpha0_deg=3,rate_deg_per_s=0,duration_s=0.01").sample(1e-4)], cond, start="steady"
    )
    np.testing.assert_allclose(imp.CN[0, 0], rest.CN[0, 0], rtol=1e-12)  # the rest sample: static loads at theta(0)
    same = model.simulate([m.with_rest()], cond, start="steady")
    # the same model code, but Motion.with_rest and Kinematics.with_rest build the inputs (and dt) apart
    np.testing.assert_allclose(imp.CN, same.CN, rtol=1e-13, atol=1e-15)
    # the start differs from the equilibrium start only by a decaying transient
    st = model.simulate([m], cond, start="steady")
    diff = np.abs(imp.CN[0, 1:] - st.CN[0])
    assert diff[-200:].max() <= 0.1 * diff[:50].max() + 1e-12


# the causal chain (model.states' physics model) and its step-by-step form
CAUSAL_MOTIONS = (
    "harmonic-pitch:alpha0_deg=12,amp_deg=7,freq_hz=1.5,duration_s=1.5",
    "harmonic-pitch:alpha0_deg=-12,amp_deg=8,freq_hz=2.5,duration_s=1",
    "harmonic-plunge:alpha0_deg=11,amp_m=1,freq_hz=2,duration_s=1.5",
    "harmonic-pitch:alpha0_deg=8,amp_deg=10,freq_hz=2.5,duration_s=1+harmonic-plunge:amp_m=0.2,freq_hz=3,duration_s=1",
)


@pytest.mark.parametrize("spec", CAUSAL_MOTIONS)
def test_the_causal_chain_one_sample_at_a_time_equals_the_batch(spec):
    cond, dt = Condition(mach=0.3, chord_m=1.0), 4e-3
    m = mv.parse(spec).sample(dt)
    model = aero.get("beddoes-leishman", constants="published", causal=True)
    batch = model.simulate([m], cond)
    att = indicial.attached_flow(
        mv.Kinematics.stack([m]), cond, cna=model.params(cond).cna, alpha0=model.params(cond).alpha0
    )
    a_st = indicial.AttachedStream(cond, dt, cna=model.params(cond).cna, alpha0=model.params(cond).alpha0)
    st = model.stream(cond, dt)
    got = np.array([a_st.step(m.theta[k], m.theta_dot[k], m.h_dot[k]) for k in range(len(m))])  # (time, 3)
    np.testing.assert_allclose(got[:, 0], att.frame.alpha_34[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(got[:, 1], att.alpha_e[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(got[:, 2], att.cn_pot[0], rtol=0, atol=1e-13)
    # the Duhamel recurrence alone, against lfilter's
    d = lag.Deficiency(0.3, 0.7)
    np.testing.assert_allclose([d.step(x) for x in m.theta], lag.deficiency(m.theta, 0.3, 0.7)[0], rtol=0, atol=1e-15)
    s = np.array(
        [st.step(m.theta[k], m.theta_dot[k], m.h_dot[k], m.theta_ddot[k], m.h_ddot[k]) for k in range(len(m))]
    )  # (time, 5)
    for j, key in enumerate(("f2", "tau_v", "cn_v", "f1", "cn_prime")):
        np.testing.assert_allclose(s[:, j], batch.states[key][0], rtol=0, atol=1e-12, err_msg=key)
    assert s[:, 0].min() < 0.5 and s[:, 2].__abs__().max() > 0.1  # the motions do stall


def test_the_causal_chain_reads_the_past_only_and_agrees_with_the_centred_one():
    cond = Condition(mach=0.3, chord_m=1.0)
    spec = CAUSAL_MOTIONS[0]
    causal = aero.get("beddoes-leishman", constants="published", causal=True)
    centred = aero.get("beddoes-leishman", constants="published")
    m = mv.parse(spec).sample(4e-3)
    # a motion that follows m up to sample k - 1, on the upstroke past stall, and drops 3 deg at k
    k = int(np.argmax((causal.simulate([m], cond).states["f2"][0] < 0.8) & (m.theta_dot > 0)))
    assert k > 0
    theta, theta_dot, theta_ddot = m.theta.copy(), m.theta_dot.copy(), m.theta_ddot.copy()
    theta[k:], theta_dot[k:], theta_ddot[k:] = m.theta[k - 1] - math.radians(3), 0.0, 0.0
    other = dataclasses.replace(m, theta=theta, theta_dot=theta_dot, theta_ddot=theta_ddot)
    for name, model, same in (("causal", causal, True), ("centred", centred, False)):
        a, b = model.simulate([m], cond), model.simulate([other], cond)
        # the loads before sample k, which the two motions share
        differ = np.abs(a.CN[0, :k] - b.CN[0, :k]).max()
        assert (differ == 0) == same, (name, differ)
    # the rate of alpha_34 from the motion and the centred difference differ in sign only at a
    # turning point: on the pitch cycles the two chains agree to the bit; on the plunge cycle they
    # part at one sample there, by 2.8e-4 in CN at 4 ms, at first order in the step
    for spec in (CAUSAL_MOTIONS[0], CAUSAL_MOTIONS[1]):
        m = mv.parse(spec).sample(4e-3)
        np.testing.assert_array_equal(causal.simulate([m], cond).CN, centred.simulate([m], cond).CN)
    gaps = []
    for dt in (4e-3, 1e-3, 2e-4):
        m = mv.parse(CAUSAL_MOTIONS[2]).sample(dt)
        gaps.append(np.abs(causal.simulate([m], cond).CN - centred.simulate([m], cond).CN).max())
    assert 0 < gaps[0] < 5e-4 and gaps[0] > 3 * gaps[1] > 9 * gaps[2]
    assert causal.cache_key() != centred.cache_key() and "causal" not in centred.cache_key()
    with pytest.raises(ValueError, match="causal chain"):
        centred.stream(cond, 4e-3)
