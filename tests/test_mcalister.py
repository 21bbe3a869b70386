"""McAlister (1982) frames: reading, the periodic cycle, the history round trip, and the
validation targets of the built-in viscous level on the held-out frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rbfnet import aero, validation
from rbfnet.data import history as hf
from rbfnet.data import mcalister


@pytest.fixture(scope="module")
def split():
    return {s: mcalister.frames(s) for s in ("calibration", "validation")}


def test_split_has_45_calibration_and_21_validation_frames_at_m03(split):
    assert len(split["calibration"]) == 45 and len(split["validation"]) == 21
    ids = [f.frame_id for f in split["calibration"]] + [f.frame_id for f in split["validation"]]
    assert len(set(ids)) == 66
    assert all(0.27 < f.mach < 0.31 for fs in split.values() for f in fs)
    assert {f.regime for f in split["validation"]} == {"attached", "light stall", "deep stall"}


def test_cycle_interpolates_the_digitized_points_and_converts_to_normal_force(split):
    fr = split["validation"][0]
    cyc = mcalister.cycle(fr, n=720)
    x, y = fr.curves["CL_vs_wt_deg"]
    inside = (x > cyc.wt_deg.min()) & (x < cyc.wt_deg.max())
    # the uniform grid passes within the digitized polyline: interpolating back is close
    back = np.interp(x[inside], cyc.wt_deg, cyc.CL)
    assert np.abs(back - y[inside]).max() < 0.03
    a = np.radians(cyc.alpha_deg)
    np.testing.assert_allclose(cyc.alpha_deg, fr.alpha0_deg + fr.alpha1_deg * np.sin(np.radians(cyc.wt_deg)))
    np.testing.assert_allclose(np.hypot(cyc.CN, cyc.CC), np.hypot(cyc.CL, cyc.CD))  # a rotation
    np.testing.assert_allclose(cyc.CN * np.cos(a) + cyc.CC * np.sin(a), cyc.CL, atol=1e-12)


def test_frame_history_is_a_valid_periodic_time_history(tmp_path, split):
    fr = split["calibration"][3]
    h = mcalister.to_history(fr, cycles=3)
    p = hf.write(tmp_path / "f.csv", h)
    back = hf.read(p)
    cond = back.condition()
    assert cond.chord_m == mcalister.CHORD_M and cond.mach == pytest.approx(fr.mach)
    n = 360
    np.testing.assert_allclose(back.frame["CN"][:n].to_numpy(), back.frame["CN"][n: 2 * n].to_numpy())
    theta = back.motion().theta
    assert math.degrees(theta[0]) == pytest.approx(fr.alpha0_deg - fr.alpha1_deg)
    k = back.motion().theta_dot.max() / math.radians(fr.alpha1_deg) * cond.chord_m / (2 * cond.velocity_mps)
    assert k == pytest.approx(fr.k, rel=1e-6)


def test_beddoes_leishman_meets_the_targets_on_held_out_frames(split):
    tab = validation.compare_frames(aero.get("beddoes-leishman"), split["validation"])
    assert tab["rmse_CL"].median() <= 0.10
    assert tab["rmse_Cm"].median() <= 0.03
    # the viscous level must beat the inviscid one where the flow separates
    inv = validation.compare_frames(aero.get("indicial"), split["validation"])
    stall = tab["regime"] != "attached"
    assert tab["rmse_CL"][stall].median() < 0.5 * inv["rmse_CL"][stall].median()
