"""The committed real-CFD dataset (data/openfoam, scripts/openfoam_dataset.py): provenance,
alignment of the motion with its maneuver, and the physics of the loads against closed forms."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rbfnet import aero
from rbfnet import maneuvers as mv
from rbfnet.conditions import Condition
from rbfnet.data.history import read_dataset

DATA = Path(__file__).resolve().parents[1] / "data" / "openfoam"
FIDELITIES = {"euler": "openfoam-euler", "rans": "openfoam-rans"}
#: folder -> level: the two fidelities, and the RANS designs of the fusion study (scripts/fusion_curves.py)
FOLDERS = {**FIDELITIES, "rans-designs": "openfoam-rans"}
EXPECTED = {
    "euler": {"chirp_pitch", "chirp_plunge", "test_pitch_k015", "test_plunge_k018"},
    "rans": {"chirp_pitch", "chirp_plunge", "short_pitch", "short_plunge", "test_pitch_k015", "test_plunge_k018"},
    "rans-designs": {"design_schroeder", "design_pitch_k012", "design_plunge_k012"},
}


@pytest.fixture(scope="module")
def data():
    return {fid: {h.name: h for h in read_dataset(DATA / fid)} for fid in FOLDERS}


def _condition(h) -> Condition:
    m = h.meta
    return Condition(
        mach=float(m["mach"]),
        chord_m=float(m["chord_m"]),
        speed_of_sound_mps=float(m["speed_of_sound_mps"]),
        pivot_xc=float(m["pivot_xc"]),
        moment_ref_xc=float(m["moment_ref_xc"]),
    )


def test_every_file_is_there_with_its_provenance(data):
    for fid, level in FOLDERS.items():
        assert set(data[fid]) == EXPECTED[fid]
        for h in data[fid].values():
            m = h.meta
            assert m["model"] == level and m["start"] == "impulsive" and float(m["cpu_s"]) > 60
            assert m["solver"].startswith("OpenFOAM") and "openfoam_dataset.py" in m["command"]
            assert m["case"].startswith(f"{level}-{h.name}-")
            assert json.loads(m["settings"])["dt_cv"] > 0 and json.loads(m["mesh"])["kind"] == "ogrid"
            assert np.isfinite(h.frame[["CN", "Cm", "CL", "CD"]].to_numpy()).all()


def test_the_motion_in_each_file_is_its_maneuver_sampled_on_the_files_clock(data):
    for fid in FOLDERS:
        for h in data[fid].values():
            cond = _condition(h)
            t = h.frame["t_s"].to_numpy()
            dt = float(h.meta["dt_s"])
            assert t[0] == pytest.approx(-dt) and np.allclose(np.diff(t), dt, rtol=0, atol=1e-9)
            m = mv.parse(h.meta["maneuver"], cond).sample(dt, name=h.name)
            # the first row is the rest sample at t = -dt, at the initial pose
            np.testing.assert_allclose(h.frame["theta_deg"].to_numpy()[1:], np.degrees(m.theta), atol=1e-7)
            np.testing.assert_allclose(h.frame["h_m"].to_numpy()[1:], m.h, atol=1e-9)
            np.testing.assert_allclose(h.frame["theta_dot_degps"].to_numpy()[1:], np.degrees(m.theta_dot), atol=1e-5)
    for name in EXPECTED["euler"]:  # both fidelities on one clock
        np.testing.assert_array_equal(data["euler"][name].frame["t_s"], data["rans"][name].frame["t_s"])


def test_a_symmetric_section_at_rest_at_zero_incidence_carries_no_lift(data):
    for fid in FOLDERS:
        for h in data[fid].values():
            rest = h.frame.iloc[0]
            if rest["theta_deg"] != 0.0:  # a Schroeder sweep starts at its own angle
                assert fid == "rans-designs" and abs(rest["CL"]) > 0.05, (fid, h.name)
                continue
            assert abs(rest["CL"]) < 2e-3 and abs(rest["Cm"]) < 1e-3, (fid, h.name)


def _harmonic(t, y, omega):
    M = np.stack([np.ones_like(t), np.sin(omega * t), np.cos(omega * t)], axis=1)
    _, a, b = np.linalg.lstsq(M, y, rcond=None)[0]
    return math.hypot(a, b), math.degrees(math.atan2(b, a))


@pytest.mark.parametrize("name", ["test_pitch_k015", "test_plunge_k018"])
def test_the_test_harmonics_follow_theodorsen(data, name):
    """The last cycle of CL against the ``theodorsen`` level (thin airfoil, flat wake, Jones's fit of
    Wagner's function, x 1/beta as the files are): the amplitude within the README's 4 % at both
    fidelities (measured: pitch Euler +3.3 %, RANS -2.6 %; plunge +1.9 %, -3.5 %), a phase lag of
    2-5 deg behind it (measured: Euler 4.1 deg on both, RANS 3.4 and 3.0 deg), and the inviscid level above
    the viscous one (its lift slope is higher)."""
    amps = {}
    for fid in FIDELITIES:
        h = data[fid][name]
        cond = _condition(h)
        spec = h.meta["maneuver"]
        k = float(spec.split("k=")[1].split(",")[0])
        omega = 2 * k * cond.velocity_mps / cond.chord_m
        t = h.frame["t_s"].to_numpy()[1:]
        last = t >= t[-1] - 2 * math.pi / omega
        A, ph = _harmonic(t[last], h.frame["CL"].to_numpy()[1:][last], omega)
        m = mv.parse(spec, cond).sample(float(h.meta["dt_s"]))
        ref = aero.get("theodorsen").simulate([m], cond, start="steady")
        At, pt = _harmonic(t[last], ref.CL[0][last] / math.sqrt(1 - cond.mach**2), omega)
        assert A == pytest.approx(At, rel=0.04), (fid, A, At)
        assert 2.0 < pt - ph < 5.0, (fid, ph, pt)
        amps[fid] = A
    assert amps["euler"] > amps["rans"]
