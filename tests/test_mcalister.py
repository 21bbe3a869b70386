"""McAlister (1982) frames: reading, the periodic cycle, the history round trip, and the built-in
viscous level on the calibration frames (a regression pin, and the physics of stall).

The 21 held-out validation frames are no CI gate: their scores are reported by
``python scripts/validate_hierarchy.py`` (``reports/hierarchy/mcalister_summary.csv``), not asserted
here, so that no test turns them into a tuning target."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rbfnet import aero, cycles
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
    np.testing.assert_allclose(back.frame["CN"][:n].to_numpy(), back.frame["CN"][n : 2 * n].to_numpy())
    theta = back.motion().theta
    assert math.degrees(theta[0]) == pytest.approx(fr.alpha0_deg - fr.alpha1_deg)
    k = back.motion().theta_dot.max() / math.radians(fr.alpha1_deg) * cond.chord_m / (2 * cond.velocity_mps)
    assert k == pytest.approx(fr.k, rel=1e-6)


def test_beddoes_leishman_on_the_calibration_frames(split):
    tab = cycles.compare_frames(aero.get("beddoes-leishman"), split["calibration"])
    # regression pin of the calibrated M = 0.3 constants (their tuning target): the median RMSE over
    # the 45 calibration frames as the code gives them now. A change to the model that moves them is
    # either a regression or, if intended, a new pin (and new numbers in the README and reports)
    assert tab["rmse_CL"].median() == pytest.approx(0.0992261576, rel=1e-6)
    assert tab["rmse_Cm"].median() == pytest.approx(0.0206818544, rel=1e-6)
    # physics, not a tuning target: the viscous level beats the inviscid one where the flow
    # separates (measured: median CL RMSE 0.102 against 0.435 over the 43 stall frames)
    inv = cycles.compare_frames(aero.get("indicial"), split["calibration"])
    stall = tab["regime"] != "attached"
    assert stall.sum() == 43
    assert tab["rmse_CL"][stall].median() < 0.5 * inv["rmse_CL"][stall].median()


def test_history_at_a_common_step_samples_the_measured_loop_at_its_phase(split):
    # frames at different k share one ROM step: sample i lies at omega t_i = 360 f i dt - 90 deg
    fr = split["validation"][0]
    dt = 4e-3
    h = mcalister.to_history(fr, cycles=3, dt_s=dt)
    f = fr.freq_hz()
    assert len(h.frame) == math.floor(3 / (f * dt) + 1e-9) + 1
    t = h.frame["t_s"].to_numpy()
    np.testing.assert_allclose(np.diff(t), dt, rtol=1e-12)
    wt = 360.0 * f * t - 90.0
    np.testing.assert_allclose(h.frame["theta_deg"], fr.alpha0_deg + fr.alpha1_deg * np.sin(np.radians(wt)), atol=1e-12)
    ref = mcalister.loads_at(fr, wt)
    np.testing.assert_allclose(h.frame["CL"], ref["CL"])
    np.testing.assert_allclose(h.frame["Cm"], ref["CM"])
    # the loads are those of the measured cycle, wrapped: one period later they repeat
    later = mcalister.loads_at(fr, wt + 360.0)
    np.testing.assert_allclose(later["CL"], ref["CL"], atol=1e-12)
    # and on the cycle's own grid they are the cycle's values
    cyc = mcalister.cycle(fr, n=90)
    np.testing.assert_allclose(mcalister.loads_at(fr, cyc.wt_deg.to_numpy())["CM"], cyc.CM)


def test_mcalister_source_of_a_config_reads_the_chosen_frames(tmp_path):
    from rbfnet import config
    from rbfnet.data.source import load_sources

    cfg = config.resolve(
        {
            "condition": {"mach": 0.3, "chord_m": 0.61},
            "data": {"dt_s": 4e-3, "train": [{"mcalister": "calibration", "cycles": 2, "frames": [10022, "07019"]}]},
        }
    )
    hists = load_sources(cfg["data"]["train"], None, 4e-3)
    assert [h.name for h in hists] == ["mcalister_07019", "mcalister_10022"]
    assert all(h.meta["split"] == "calibration" and h.dt == pytest.approx(4e-3) for h in hists)
    with pytest.raises(config.ConfigError, match="mcalister must be 'calibration', 'validation' or 'low-mach'"):
        config.resolve({"data": {"train": [{"mcalister": "test"}]}})
    with pytest.raises(config.ConfigError, match="cycles must be a positive integer"):
        config.resolve({"data": {"train": [{"mcalister": "validation", "cycles": 0}]}})
    with pytest.raises(hf.DataError, match=r"frames \['07021'\] are not in the 'calibration' split"):
        load_sources([{"mcalister": "calibration", "frames": [7021]}], None, 4e-3)


def test_fused_rom_learns_stall_loops_from_calibration_frames_and_predicts_from_the_motion(tmp_path, split):
    # the shipped study config (a cascade: fusion.stages ROMs of the same frames, each on the
    # previous one's prediction), initial fit only and fewer centres (the full study is
    # scripts/mcalister_study.py): trained on calibration frames, it predicts two held-out
    # calibration frames from their motion alone, far closer than the attached-flow level
    from pathlib import Path

    from rbfnet import config, training

    root = Path(__file__).resolve().parents[1] / "configs"
    phases = "phases=[{kind: teacher, epochs: 0}, {kind: free, epochs: 0}]"
    small = [f"training.{phases}", "tracking.tensorboard=false", "model.n_centers=128"]
    cfg = config.load(root / "mcalister_fusion.yaml", small)
    cfg["data"]["cache_dir"] = str(tmp_path / "cache")
    cfg["data"]["validation"][0]["frames"] = [9302, 10204]  # every stage's, as the stages copy the config
    res = training.train(cfg, None, quiet=True, tensorboard=False)
    rom = res.rom
    assert rom.fused and rom.outputs == ("CL", "Cm") and len(rom.stages()) == cfg["fusion"]["stages"] > 1
    held = [f for f in split["calibration"] if f.frame_id in ("09302", "10204")]
    tab = cycles.compare_frames(rom, held)
    ind = cycles.compare_frames(aero.get("indicial"), held)
    # measured: CL 0.103 / 0.044, Cm 0.030 / 0.016 (indicial: CL 0.69 / 0.29)
    assert (tab["rmse_CL"] < 0.13).all(), tab
    assert (tab["rmse_Cm"] < 0.035).all(), tab
    assert (tab["rmse_CL"] < 0.5 * ind["rmse_CL"]).all()
