"""The time-history format: round trips, validation with file/column/line, resampling."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from rbfnet import aero
from rbfnet import maneuvers as mv
from rbfnet.conditions import Condition
from rbfnet.data import history as hf
from rbfnet.data import source


@pytest.fixture
def sim_history(m03):
    m = mv.parse("chirp-pitch:alpha0_deg=2,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=0.5").sample(1e-3, name="chirp")
    loads = aero.get("indicial").simulate([m], m03)
    return m, hf.from_simulation(m, loads.item(0), m03, {"fidelity": "low", "source": "test"})


def test_round_trip_keeps_motion_loads_and_condition(tmp_path, sim_history, m03):
    m, h = sim_history
    p = hf.write(tmp_path / "chirp.csv", h)
    back = hf.read(p)
    assert back.name == "chirp" and back.meta["fidelity"] == "low"
    assert back.condition() == m03
    np.testing.assert_allclose(back.motion().theta, m.theta, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(back.motion().theta_dot, m.theta_dot, rtol=1e-9, atol=1e-9)
    for c, v in h.loads().items():
        np.testing.assert_allclose(back.loads()[c], v, rtol=1e-9, atol=1e-12)
    assert back.meta["maneuver"] == m.spec
    # the maneuver rebuilt from the header gives the same motion
    again = mv.parse(back.meta["maneuver"]).sample(back.dt)
    np.testing.assert_allclose(again.theta, m.theta)


def _write(tmp_path, text, name="f.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD_HEAD = "# mach = 0.3\n# chord_m = 1\nt_s,theta_deg,h_m,CN,Cm\n"
ROWS = "".join(f"{0.01 * i:.2f},{i * 0.1:.3f},0,{0.011 * i:.4f},0\n" for i in range(6))


@pytest.mark.parametrize(
    "text, column, line, match",
    [
        ("", None, None, "empty file"),
        (GOOD_HEAD, None, 3, "header only"),
        ("# mach = 0.3\nt_s,theta_deg,h_m,CN\n" + "0,0,0,0\n" * 3, "Cm", 2, "missing required column"),
        ("t_s,theta_deg,hm,CN,Cm\n0,0,0,0,0\n", "h_m", 1, "did you mean 'h_m'"),
        (GOOD_HEAD + "0,0,0,0,0\n0.01,abc,0,0,0\n0.02,0,0,0,0\n", "theta_deg", 5, "not a number: 'abc'"),
        (GOOD_HEAD + "0,0,0,0,0\n0.01,0,0,nan,0\n0.02,0,0,0,0\n", "CN", 5, "not finite"),
        (GOOD_HEAD + "0,0,0,0,0\n0.01,0,0,inf,0\n0.02,0,0,0,0\n", "CN", 5, "not finite"),
        (GOOD_HEAD + "0,0,0,0,0\n0.01,0,0,0,0\n0.01,0,0,0,0\n0.02,0,0,0,0\n", "t_s", 6, "duplicate time"),
        (GOOD_HEAD + "0,0,0,0,0\n0.02,0,0,0,0\n0.01,0,0,0,0\n", "t_s", 6, "time decreases"),
        (GOOD_HEAD + "0,0,0,0,0\n0.01,0,0,0,0\n0.02,0,0,0,0\n0.05,0,0,0,0\n0.06,0,0,0,0\n", "t_s", 7, "non-uniform"),
        (GOOD_HEAD + "0,0,0,0,0\n0.01,120,0,0,0\n0.02,0,0,0,0\n", "theta_deg", 5, "exceeds 90"),
        (GOOD_HEAD + "0,0,0,0,0\n0.01,1,0,55,0\n0.02,0,0,0,0\n", "CN", 5, "not an airfoil load"),
        (GOOD_HEAD + "0,0,0,0,0\n\n0.02,0,0,0,0\n", None, 5, "blank line inside"),
        ("# mach = fast\nt_s,theta_deg,h_m,CN,Cm\n", None, 1, "not a number"),
        ("t_s,theta_deg,h_m,CN,Cm,CN\n0,0,0,0,0,0\n", "CN", 1, "appears twice"),
    ],
)
def test_bad_files_name_file_column_and_line(tmp_path, text, column, line, match):
    p = _write(tmp_path, text)
    with pytest.raises(hf.DataError, match=match) as info:
        hf.read(p)
    err = info.value
    assert err.path == str(p) and str(p) in str(err)
    assert err.column == column
    assert err.line == line


def test_radians_in_a_degree_column_are_refused(tmp_path):
    a = np.linspace(0, 0.1, 20)  # radians
    df = pd.DataFrame({"t_s": np.arange(20) * 0.01, "theta_deg": a, "h_m": 0.0, "CN": 6.5 * a, "Cm": 0.0})
    p = tmp_path / "rad.csv"
    p.write_text("# mach = 0.3\n" + df.to_csv(index=False))
    with pytest.raises(hf.DataError, match="radians") as info:
        hf.read(p)
    assert info.value.column == "theta_deg"
    # the same numbers in degrees with a physical slope load fine
    df["theta_deg"] = np.degrees(a)
    p.write_text("# mach = 0.3\n" + df.to_csv(index=False))
    hf.read(p)


def test_rate_column_inconsistent_with_angle_is_refused(tmp_path, sim_history):
    _, h = sim_history
    h.frame["theta_dot_degps"] = np.radians(h.frame["theta_dot_degps"])
    p = hf.write(tmp_path / "x.csv", h)
    with pytest.raises(hf.DataError, match="not in degrees"):
        hf.read(p)


def test_motion_file_is_not_a_load_file(tmp_path):
    p = _write(tmp_path, "t_s,theta_deg,h_m\n0,0,0\n0.1,1,0\n0.2,2,0\n")
    with pytest.raises(hf.DataError, match="motion file"):
        hf.read(p, kind="loads")
    h = hf.read(p, kind="motion")
    assert not h.has_loads and len(h.motion()) == 3


def test_resample_on_request_recovers_a_smooth_signal(tmp_path):
    t = np.sort(np.concatenate([np.linspace(0, 1, 200), [0.5013]]))
    df = pd.DataFrame(
        {"t_s": t, "theta_deg": 5 * np.sin(2 * np.pi * t), "h_m": 0.0, "CN": 0.5 * np.sin(2 * np.pi * t), "Cm": 0.0}
    )
    p = tmp_path / "nu.csv"
    p.write_text(df.to_csv(index=False))
    with pytest.raises(hf.DataError, match="non-uniform"):
        hf.read(p)
    h = hf.read(p, resample_dt=0.01)
    assert len(h.frame) == 101 and h.dt == pytest.approx(0.01)
    tn = h.frame["t_s"].to_numpy()
    np.testing.assert_allclose(h.frame["theta_deg"], 5 * np.sin(2 * np.pi * tn), atol=1e-4)


def test_dataset_refuses_mixed_mach(tmp_path, sim_history):
    _, h = sim_history
    hf.write(tmp_path / "a.csv", h)
    h2 = hf.History(h.frame.copy(), {**h.meta, "mach": 0.6, "velocity_mps": 0.6 * 340.3, "name": "b"})
    hf.write(tmp_path / "b.csv", h2)
    with pytest.raises(hf.DataError, match="mixed mach"):
        hf.read_dataset(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(hf.DataError, match="no .csv"):
        hf.read_dataset(empty)


def test_dataset_files_select_by_pattern(tmp_path, sim_history):
    _, h = sim_history
    for name in ("chirp_a", "chirp_b", "test_c"):
        hf.write(tmp_path / f"{name}.csv", hf.History(h.frame.copy(), {**h.meta, "name": name}))
    assert [x.name for x in hf.read_dataset(tmp_path, files=["chirp_*.csv"])] == ["chirp_a", "chirp_b"]
    assert [x.name for x in hf.read_dataset(tmp_path, files=["test_c.csv", "chirp_b.csv"])] == ["chirp_b", "test_c"]
    with pytest.raises(hf.DataError, match="'chrip_\\*.csv' matches no .csv file"):
        hf.read_dataset(tmp_path, files=["chrip_*.csv"])


def test_header_velocity_must_agree_with_mach(tmp_path, sim_history):
    _, h = sim_history
    h.meta["velocity_mps"] = 50.0
    p = hf.write(tmp_path / "v.csv", h)
    with pytest.raises(hf.DataError, match="disagrees"):
        hf.read(p).condition()


def test_atomic_write_leaves_no_temp_files(tmp_path, sim_history):
    _, h = sim_history
    hf.write(tmp_path / "a.csv", h)
    hf.write(tmp_path / "a.csv", h)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]


def test_condition_from_header_defaults(tmp_path):
    p = _write(
        tmp_path, "# mach = 0.3\n# chord_m = 0.61\nt_s,theta_deg,h_m,CN,Cm\n0,0,0,0,0\n0.1,0,0,0,0\n0.2,0,0,0,0\n"
    )
    c = hf.read(p).condition()
    assert c.chord_m == 0.61 and c.pivot_xc == 0.25 and math.isclose(c.velocity_mps, 0.3 * 340.3)
    p2 = _write(tmp_path, "t_s,theta_deg,h_m,CN,Cm\n0,0,0,0,0\n0.1,0,0,0,0\n0.2,0,0,0,0\n", "g.csv")
    with pytest.raises(hf.DataError, match="mach"):
        hf.read(p2).condition()
    assert hf.read(p2).condition(mach=0.5).mach == 0.5


def test_condition_from_header_matches_condition(m03):
    assert Condition(**m03.to_dict()) == m03


def test_atomic_writes_get_the_usual_file_mode(tmp_path):
    import os

    from rbfnet import atomic

    p = atomic.write_text(tmp_path / "x.txt", "hello")
    plain = tmp_path / "y.txt"
    plain.write_text("hello")
    assert (p.stat().st_mode & 0o777) == (plain.stat().st_mode & 0o777)
    assert os.access(p, os.R_OK)


@pytest.mark.parametrize("start", ["steady", "impulsive"])
def test_simulated_histories_are_each_motions_own_simulation_in_order(start):
    # rbfnet.data.source.simulate_histories (the `rbfnet simulate` command's): motions of two
    # lengths, batched by length, come back in the given order, each equal to its own simulation
    cond = Condition(mach=0.3)
    specs = {
        "a": "harmonic-pitch:alpha0_deg=2,amp_deg=3,freq_hz=4,duration_s=0.1",
        "b": "chirp-plunge:amp_m=0.05,f0_hz=1,f1_hz=5,duration_s=0.15",
        "c": "harmonic-pitch:alpha0_deg=-1,amp_deg=2,freq_hz=6,duration_s=0.1",
    }
    motions = [mv.parse(s).sample(1e-3, name=n) for n, s in specs.items()]
    model = aero.get("indicial")
    got = source.simulate_histories(model, motions, cond, start=start)
    assert [h.name for h in got] == list(specs)
    for m, h in zip(motions, got):
        alone = model.simulate([m], cond, start=start).item(0)
        want = hf.from_simulation(m.with_rest() if start == "impulsive" else m, alone, cond, {})
        assert len(h.frame) == len(m) + (start == "impulsive")
        np.testing.assert_allclose(
            h.frame[["CN", "Cm"]].to_numpy(), want.frame[["CN", "Cm"]].to_numpy(), rtol=0, atol=1e-12
        )
        assert h.meta["model"] == "indicial" and h.meta["start"] == start
