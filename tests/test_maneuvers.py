"""Maneuvers: analytic derivatives against finite differences, spec parsing, Table 1 forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rbfnet import maneuvers as mv
from rbfnet.conditions import Condition

SPECS = [
    "harmonic-pitch:alpha0_deg=2,amp_deg=5,freq_hz=2.5,cycles=3,phase_deg=30",
    "harmonic-plunge:alpha0_deg=1,amp_m=0.5,freq_hz=1,duration_s=2",
    "chirp-pitch:alpha0_deg=-5,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3",
    "chirp-plunge:amp_m=0.5,f0_hz=1,f1_hz=6,duration_s=3",
    "spiral-pitch:rate_deg_per_s=3,freq_hz=2,duration_s=3",
    "schroeder-pitch:amp_deg=5,n_freq=6,period_s=1,duration_s=2",
    "ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=1",
    "ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=2,hold_s=1,smooth_s=0.2",
    "step-pitch:amp_deg=4,duration_s=1",
    "doublet-pitch:amp_deg=3,duration_s=2",
    "harmonic-pitch:amp_deg=5,freq_hz=1,cycles=2+harmonic-plunge:amp_m=0.2,freq_hz=1.5,cycles=3",
]


@pytest.mark.parametrize("spec", SPECS)
def test_derivatives_match_finite_differences(spec):
    m = mv.parse(spec)
    t = np.linspace(0.013, m.duration_s - 0.013, 4001)
    eps = 1e-6
    now = m.evaluate(t)
    plus = m.evaluate(t + eps)
    minus = m.evaluate(t - eps)
    for i, j in ((0, 1), (1, 2), (3, 4), (4, 5)):
        fd = (plus[i] - minus[i]) / (2 * eps)
        scale = max(1.0, np.abs(now[j]).max())
        assert np.abs(fd - now[j]).max() < 1e-5 * scale, (spec, i)


def test_chirp_instantaneous_frequency_sweeps_linearly():
    m = mv.parse("chirp-pitch:alpha0_deg=0,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3")
    t = np.linspace(0, 3, 7)
    _, d, _ = m._phase(t)
    np.testing.assert_allclose(d / (2 * math.pi), 1 + 5 * t / 3)
    th = m.evaluate(np.array([0.0]))[0]
    assert th[0] == 0.0  # starts at its initial state


def test_table1_spiral_and_schroeder_forms():
    sp = mv.parse("spiral-pitch:alpha0_deg=1,rate_deg_per_s=2,freq_hz=0.5,duration_s=4")
    t = np.array([0.3, 1.7])
    np.testing.assert_allclose(sp.evaluate(t)[0], np.radians(1 + 2 * t * np.sin(np.pi * t)))
    sc = mv.parse("schroeder-pitch:amp_deg=2,n_freq=3,period_s=1,duration_s=1")
    ref = sum(math.sqrt(1 / 6) * np.cos(2 * np.pi * j * t - np.pi * j * j / 3) for j in (1, 2, 3))
    np.testing.assert_allclose(sc.evaluate(t)[0], np.radians(2 * ref))
    # the Schroeder phases keep the sum periodic in T
    np.testing.assert_allclose(sc.evaluate(t + 1.0)[0], sc.evaluate(t)[0], atol=1e-12)


def test_reduced_frequency_needs_and_uses_condition():
    with pytest.raises(mv.ManeuverError, match="flight condition"):
        mv.parse("harmonic-pitch:amp_deg=5,k=0.1,cycles=2")
    cond = Condition(mach=0.3, chord_m=1.0)
    m = mv.parse("harmonic-pitch:amp_deg=5,k=0.1,cycles=2", cond)
    assert m.omega * cond.chord_m / (2 * cond.velocity_mps) == pytest.approx(0.1)
    assert m.duration_s == pytest.approx(2 / m.freq_hz)


@pytest.mark.parametrize(
    "spec, match",
    [
        ("harmonic-pich:amp_deg=5,freq_hz=1,cycles=1", "did you mean 'harmonic-pitch'"),
        ("harmonic-pitch:amp_dg=5,freq_hz=1,cycles=1", "did you mean 'amp_deg'"),
        ("harmonic-pitch:freq_hz=1,cycles=1", "missing required key 'amp_deg'"),
        ("harmonic-pitch:amp_deg=5,freq_hz=1,k=0.1,cycles=1", "conflicting"),
        ("harmonic-pitch:amp_deg=5,freq_hz=1", "cycles | duration_s"),
        ("harmonic-pitch:amp_deg=five,freq_hz=1,cycles=1", "not a number"),
        ("harmonic-pitch:amp_deg=5,freq_hz=1,cycles=1,amp_deg=3", "given twice"),
        ("ramp-pitch:rate_deg_per_s=10,duration_s=-1", "positive"),
        ("schroeder-pitch:amp_deg=5,n_freq=2.5,period_s=1,duration_s=1", "integer"),
        ("chirp-pitch:amp_deg=5,f0_hz=1,f1_hz=6,duration_s=inf", "finite"),
    ],
)
def test_bad_specs_get_one_clear_error(spec, match):
    with pytest.raises(mv.ManeuverError, match=match):
        mv.parse(spec)


def test_sum_adds_pitch_and_plunge_and_splits_on_kinds_only():
    m = mv.parse("harmonic-pitch:amp_deg=5,freq_hz=1,cycles=2+harmonic-plunge:amp_m=1e+0,freq_hz=1,cycles=3")
    assert isinstance(m, mv.Sum) and len(m.parts) == 2
    assert m.duration_s == pytest.approx(3.0)
    t = np.array([0.1])
    th, _, _, h, _, _ = m.evaluate(t)
    assert th[0] == pytest.approx(math.radians(5 * math.sin(2 * math.pi * 0.1)))
    assert h[0] == pytest.approx(math.sin(2 * math.pi * 0.1))


def test_ramp_hold_reaches_the_same_angle_with_and_without_smoothing():
    sharp = mv.parse("ramp-pitch:rate_deg_per_s=10,duration_s=2,hold_s=1")
    smooth = mv.parse("ramp-pitch:rate_deg_per_s=10,duration_s=2,hold_s=1,smooth_s=0.2")
    end = np.array([1.5, 2.0])
    np.testing.assert_allclose(sharp.evaluate(end)[0], math.radians(10.0))
    np.testing.assert_allclose(smooth.evaluate(end)[0], math.radians(10.0))


def test_sampling_and_stacking():
    a = mv.parse("harmonic-pitch:amp_deg=5,freq_hz=1,cycles=1").sample(0.01, name="a")
    b = mv.parse("ramp-pitch:rate_deg_per_s=10,duration_s=0.5").sample(0.01, name="b")
    assert len(a) == 101 and len(b) == 51
    kin = mv.Kinematics.stack([a, b])
    assert kin.theta.shape == (2, 101)
    np.testing.assert_array_equal(kin.lengths, [101, 51])
    np.testing.assert_allclose(np.diff(kin.t[1]), 0.01)
    with pytest.raises(mv.ManeuverError, match="time step"):
        mv.Kinematics.stack([a, mv.parse("ramp-pitch:rate_deg_per_s=1,duration_s=1").sample(0.02)])


def test_motion_from_samples_recovers_derivatives():
    m = mv.parse("harmonic-pitch:amp_deg=5,freq_hz=1,cycles=1").sample(1e-3)
    back = mv.Motion.from_samples(m.t, m.theta, m.h)
    inner = slice(5, -5)
    np.testing.assert_allclose(back.theta_dot[inner], m.theta_dot[inner], rtol=0, atol=1e-4)
    np.testing.assert_allclose(back.theta_ddot[inner], m.theta_ddot[inner], rtol=0, atol=2e-3)
