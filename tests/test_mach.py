"""One ROM across flight conditions (issue 17): datasets at several Mach numbers, the similarity laws
of :mod:`rbfnet.similarity` (time base, load scaling), the Mach-scheduled inputs, and one checkpoint,
stepper and export for the whole trained Mach range."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import torch
from conftest import free_run

from rbfnet import checkpoint, cli, config, export, similarity, training
from rbfnet import maneuvers as mv
from rbfnet.conditions import Condition
from rbfnet.data import history, mcalister
from rbfnet.data.source import load_sources

TRAIN = [
    "chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=0.6",
    "chirp-plunge:amp_m=0.1,f0_hz=1,f1_hz=6,duration_s=0.6",
]
VAL = [{"name": "v", "spec": "harmonic-pitch:amp_deg=3,freq_hz=2,duration_s=0.4"}]
TEST = "harmonic-pitch:alpha0_deg=1,amp_deg=3,freq_hz=3,duration_s=0.3"
MULTI = {"with_mach": True, "time_base": "compressible", "load_scaling": "prandtl-glauert", "mach_order": 2}


def _cfg(tmp, model: dict, machs=(0.2, 0.3, 0.4), val_machs=(0.25,), level: str = "indicial", n_centers: int = 8):
    return config.resolve(
        {
            "name": "x",
            "data": {
                "dt_s": 2e-3,
                "cache_dir": str(tmp / "cache"),
                "train": [{"model": level, "maneuvers": TRAIN, "mach": list(machs)}],
                "validation": [{"model": level, "maneuvers": VAL, "mach": list(val_machs)}],
            },
            "model": {"n_lags": 3, "n_centers": n_centers, **model},
            "training": {"phases": [{"kind": "teacher", "epochs": 2}]},
            "tracking": {"tensorboard": False},
        }
    )


@pytest.fixture(scope="module")
def roms(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mach")
    multi = training.train(_cfg(tmp, {**MULTI, "memory": [1.0, 4.0]}), quiet=True).rom
    plain = training.train(_cfg(tmp, {"with_mach": True, "memory": [1.0, 4.0]}), quiet=True).rom
    single = training.train(_cfg(tmp, {}, machs=(0.3,), val_machs=(0.3,)), quiet=True).rom
    sched = training.train(_cfg(tmp, {**MULTI, "memory": [1.0, 4.0], "head_order": 2}), quiet=True).rom
    # Gaussians blind to M: the head's schedule, the scheduled inputs and the linear term (with
    # its feedback, scheduled too: poles that move with M) carry it
    blind = training.train(
        _cfg(tmp, {**MULTI, "memory": [1.0, 4.0], "head_order": 1, "linear_order": 2, "mach_rbf": False}), quiet=True
    ).rom
    assert not single.across_mach and multi.across_mach and plain.across_mach and sched.net.head_order == 2
    assert not sched.net.blind_inputs and not sched.net.rbf.masked
    # blind to M and to the channels scheduled in it: the Gaussians see the motion and its memory
    names = blind.u_norm.names
    assert [names[i] for i in blind.net.blind_inputs] == [c for c in names if c == "mach" or "*dM" in c]
    assert len(blind.net.blind_inputs) == 1 + 2 * 3  # M, and the 3 channels of the set times dM and dM^2
    return {"multi": multi, "plain-mach": plain, "single": single, "sched": sched, "blind": blind, "tmp": tmp}


def _truth(rom, spec: str, mach: float) -> history.History:
    """The indicial level's history of ``spec`` at Mach ``mach``, sampled at the ROM's step there."""
    src = [{"model": "indicial", "maneuvers": [{"name": "t", "spec": spec}], "mach": [mach]}]
    return load_sources(src, rom.condition, rom.dt_s, None, "test", rom.time_base)[0]


# -- the similarity laws: closed forms ----------------------------------------------------------
def test_steps_of_the_time_bases_are_their_closed_forms():
    ref, c = Condition(mach=0.3), Condition(mach=0.5)
    assert similarity.step("physical", 1e-3, ref, c) == 1e-3
    # the same semichords 2 V dt / c: dt scales with 1 / M at one chord and speed of sound
    assert similarity.step("convective", 1e-3, ref, c) == pytest.approx(1e-3 * 0.3 / 0.5, rel=1e-15)
    # the same beta^2 semichords
    want = 1e-3 * 0.3 * (1 - 0.09) / (0.5 * (1 - 0.25))
    assert similarity.step("compressible", 1e-3, ref, c) == pytest.approx(want, rel=1e-15)
    ds = lambda dt, k: 2 * k.velocity_mps * dt * k.beta**2 / k.chord_m  # noqa: E731
    assert ds(similarity.step("compressible", 1e-3, ref, c), c) == pytest.approx(ds(1e-3, ref), rel=1e-14)
    assert similarity.load_factor("prandtl-glauert", 0.5, 0.3) == pytest.approx(math.sqrt(0.75 / 0.91), rel=1e-15)
    assert similarity.load_factor("none", 0.5, 0.3) == 1.0
    with pytest.raises(ValueError, match="did you mean 'compressible'"):
        similarity.step("compresible", 1e-3, ref, c)


def test_prandtl_glauert_scaling_makes_the_indicial_steady_slope_one_slope():
    """The indicial level's steady CN slope is 2 pi / beta: beta CN / alpha is the same at every M."""
    from rbfnet import aero

    slopes = []
    for m in (0.2, 0.35, 0.5):
        c = Condition(mach=m)
        man = mv.parse("ramp-pitch:alpha0_deg=2,rate_deg_per_s=0,duration_s=0.05", c)
        mo = man.sample(1e-4)
        loads = aero.get("indicial").simulate([mo], c, start="steady").item(0)
        slopes.append(similarity.load_factor("prandtl-glauert", m, 0.3) * loads["CN"][-1] / math.radians(2))
    np.testing.assert_allclose(slopes, slopes[0], rtol=1e-6)
    assert slopes[0] == pytest.approx(2 * math.pi / math.sqrt(1 - 0.09), rel=1e-6)


# -- data at several Mach numbers ---------------------------------------------------------------
def test_a_source_at_several_mach_numbers_gives_each_maneuver_at_each_with_its_step(tmp_path):
    ref = Condition(mach=0.3)
    src = [{"model": "indicial", "maneuvers": VAL, "mach": [0.2, 0.5]}]
    hs = load_sources(src, ref, 2e-3, tmp_path, "data.train", "compressible")
    assert [h.name for h in hs] == ["v_M0.2", "v_M0.5"]
    for h, m in zip(hs, (0.2, 0.5)):
        assert h.condition().mach == m
        assert h.dt == pytest.approx(similarity.step("compressible", 2e-3, ref, Condition(mach=m)), rel=1e-9)
    # the same maneuver in SI at both: the same duration
    assert hs[0].frame["t_s"].iloc[-1] == pytest.approx(hs[1].frame["t_s"].iloc[-1], abs=max(h.dt for h in hs))


@pytest.mark.parametrize(
    "model, data, match",
    [
        ({}, {"mach": [0.2, 1.2]}, "mach must be a Mach number in"),
        ({}, {"mach": [0.2, 0.2]}, "lists a Mach number twice"),
        ({}, {"mach": "fast"}, "mach must be a Mach number in"),
        ({"load_scaling": "prandtl-glauert"}, {}, "needs model.with_mach"),
        ({"mach_order": 1}, {}, "needs model.with_mach"),
        ({"with_mach": True, "time_base": "compresible"}, {}, "did you mean 'compressible'"),
        ({"with_mach": True, "load_scaling": "glauert"}, {}, "did you mean 'prandtl-glauert'"),
        ({"with_mach": True, "mach_order": 4}, {}, "mach_order must be an integer in"),
        ({"head_order": 1}, {}, "needs model.with_mach"),
        ({"with_mach": True, "head_order": 1.5}, {}, "head_order must be an integer in"),
        ({"mach_rbf": False}, {}, "model.mach_rbf False is for a ROM across Mach numbers"),
        ({"linear_order": 1}, {}, "needs model.with_mach"),
        ({"with_mach": True, "linear": False, "linear_order": 1}, {}, "it needs model.linear: true"),
        ({"with_mach": True, "mach_rbf": "no"}, {}, "mach_rbf must be true or false"),
    ],
)
def test_bad_multi_condition_settings_get_one_clear_error(model, data, match):
    with pytest.raises(config.ConfigError, match=match):
        config.resolve(
            {
                "data": {"train": [{"model": "indicial", "maneuvers": TRAIN, **data}]},
                "model": model,
            }
        )


def test_the_low_mach_mcalister_frames_are_a_source_at_each_frames_own_step():
    ref = Condition(mach=0.3, chord_m=0.61)
    hs = load_sources(
        [{"mcalister": "low-mach", "cycles": 1, "frames": ["09110", "08019"]}], ref, 4e-3, None, "x", "compressible"
    )
    for h in hs:
        c = h.condition()
        assert c.mach < 0.28
        assert h.dt == pytest.approx(similarity.step("compressible", 4e-3, ref, c), rel=1e-9)
    assert {round(h.condition().mach, 3) for h in hs} == {0.184, 0.035}
    assert mcalister.frames("low-mach")


# -- the ROM across Mach numbers ---------------------------------------------------------------
def test_the_similarity_laws_and_scheduled_inputs_learn_the_mach_dependence(roms):
    """At a Mach number between the trained ones the multi-condition ROM (compressible time,
    Prandtl-Glauert loads, scheduled inputs) is at least 5x closer to the indicial level than the
    same network with M as a plain input on a physical time base (measured: 123x in CN, 20x in Cm)."""
    errs = {}
    for name in ("multi", "plain-mach"):
        rom = roms[name]
        h = _truth(rom, TEST, 0.35)
        p = rom.predict(h, warn=False)
        errs[name] = [float(np.sqrt(np.mean((p[o] - h.frame[o]) ** 2))) for o in ("CN", "Cm")]
    for j in range(2):
        assert errs["multi"][j] * 5 < errs["plain-mach"][j], errs


def test_a_rom_of_one_condition_in_convective_time_predicts_in_reduced_frequency(tmp_path):
    """Without a Mach input, a convective time base makes a ROM of one condition a map of the
    nondimensional motion: the same reduced-frequency maneuver at another Mach number has the same
    inputs on the same semichord grid, so the same loads sample for sample (and a warning that the
    Mach number is not the trained one)."""
    rom = training.train(_cfg(tmp_path, {"time_base": "convective"}, machs=(0.3,), val_machs=(0.3,)), quiet=True).rom
    assert not rom.with_mach and rom.across_mach
    spec = "harmonic-pitch:alpha0_deg=1,amp_deg=3,k=0.08,cycles=2"
    a = rom.predict(spec, mach=0.3)
    with pytest.warns(UserWarning, match="without a Mach input"):
        b = rom.predict(spec, mach=0.45)
    assert b["t_s"].iloc[1] == pytest.approx(a["t_s"].iloc[1] * 0.3 / 0.45, rel=1e-12)
    n = min(len(a), len(b))
    np.testing.assert_allclose(b[["CN", "Cm"]].to_numpy()[:n], a[["CN", "Cm"]].to_numpy()[:n], rtol=0, atol=1e-12)


def test_predict_at_a_mach_number_equals_predict_at_that_condition(roms):
    rom = roms["multi"]
    a = rom.predict(TEST, mach=0.33, warn=False)
    b = rom.predict(TEST, condition=rom.at_mach(0.33), warn=False)
    assert a.equals(b)
    assert a["t_s"].iloc[1] == pytest.approx(rom.dt_at(rom.at_mach(0.33)), rel=1e-12)
    with pytest.raises(ValueError, match="not both"):
        rom.predict(TEST, condition=rom.condition, mach=0.3)


@pytest.mark.parametrize("name", ["multi", "sched", "blind"])
@pytest.mark.parametrize("mach", [0.25, 0.38])
def test_the_stepper_at_a_mach_number_equals_predict(roms, mach, name):
    rom = roms[name]
    st = rom.stepper(mach=mach)
    m = mv.parse(TEST, rom.at_mach(mach)).sample(st.dt)
    got = np.array(
        [st.step(m.theta[k], m.theta_dot[k], m.h[k], m.h_dot[k], m.theta_ddot[k], m.h_ddot[k]) for k in range(len(m))]
    )
    ref = rom.predict(TEST, mach=mach, warn=False)[["CN", "Cm"]].to_numpy()
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    # with trim loads: the network starts from the scaled loads, the stepper returns the physical ones
    st = rom.stepper(mach=mach, y0=ref[0] + [0.01, -0.002])
    assert st.step(m.theta[0], m.theta_dot[0]) == pytest.approx(ref[0] + [0.01, -0.002], abs=1e-14)


def test_outside_the_trained_mach_range_predict_and_the_stepper_warn(roms):
    rom = roms["multi"]
    assert rom.mach_range() == (0.2, 0.4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rom.predict(TEST, mach=0.41)  # inside 5 % of the span
        rom.stepper(mach=0.25)
    with pytest.warns(UserWarning, match=r"M = 0.5 is outside the trained Mach range \[0.2, 0.4\]") as rec:
        df = rom.predict(TEST, mach=0.5)
    assert df["out_of_range"].eq(1).all()
    assert "*dM" not in str(rec[0].message)  # the scheduled channels are not reported on their own
    with pytest.warns(UserWarning, match="M = 0.1 is outside the trained Mach range"):
        rom.stepper(mach=0.1)


@pytest.mark.parametrize("name", ["multi", "sched", "blind"])
def test_a_checkpoint_keeps_the_similarity_laws(roms, name, tmp_path):
    rom = roms[name]
    back = checkpoint.load(checkpoint.save(rom, tmp_path / "m.pt"))
    assert (back.time_base, back.load_scaling, back.mach_order) == ("compressible", "prandtl-glauert", 2)
    assert back.net.head_order == rom.net.head_order and back.net.rbf.blind == rom.net.rbf.blind
    assert back.net.linear_order == rom.net.linear_order
    a, b = rom.predict(TEST, mach=0.35, warn=False), back.predict(TEST, mach=0.35, warn=False)
    np.testing.assert_allclose(a[["CN", "Cm"]].to_numpy(), b[["CN", "Cm"]].to_numpy(), rtol=0, atol=1e-14)


def test_a_mach_scheduled_head_is_one_head_per_mach_number(roms, tmp_path):
    """At each Mach number the scheduled ROM is the plain map with its head at that M (between the
    trained Mach numbers too); a polynomial of order q needs data at more than q Mach numbers."""
    rom = roms["sched"]
    assert float(rom.net.head_s.abs().max()) > 0  # the training used the schedule
    preds = {m: rom.predict(TEST, mach=m, warn=False)[["CN", "Cm"]].to_numpy() for m in (0.25, 0.35)}
    assert np.abs(preds[0.25][-50:] - preds[0.35][-50:]).max() > 1e-3  # the loads change with M
    with pytest.raises(config.ConfigError, match="head_order 3 needs training data at more than 3 Mach numbers"):
        training.train(_cfg(tmp_path, {**MULTI, "head_order": 3}), quiet=True)
    with pytest.raises(config.ConfigError, match="linear_order 3 needs training data at more than 3 Mach numbers"):
        training.train(_cfg(tmp_path, {**MULTI, "linear_order": 3}), quiet=True)
    poles = roms["blind"].net
    assert float(poles.lin_s[:, :, : poles.n_lags * poles.n_out].abs().max()) > 0  # the feedback follows M


def _mach_motions(rom, machs):
    """(B, T, 7) motion states with M last, one row per Mach number, each at its own ROM step,
    and the ROM's own predictions (B, T, p) there."""
    rows, refs = [], []
    for m in machs:
        mo = mv.parse(TEST, rom.at_mach(m)).sample(rom.dt_at(rom.at_mach(m)))
        st = np.stack([mo.theta, mo.theta_dot, mo.h, mo.h_dot, mo.theta_ddot, mo.h_ddot, np.full(len(mo), m)], -1)
        rows.append(st)
        refs.append(rom.predict(TEST, mach=m, warn=False)[["CN", "Cm"]].to_numpy())
    T = min(len(r) for r in rows)
    return np.stack([r[:T] for r in rows]), np.stack([r[:T] for r in refs])


@pytest.mark.parametrize("name", ["multi", "plain-mach", "sched", "blind"])
def test_one_torchscript_export_serves_the_mach_range(roms, name, tmp_path):
    rom = roms[name]
    M, ref = _mach_motions(rom, (0.22, 0.3, 0.37))
    ts = torch.jit.load(str(export.to_torchscript(rom, tmp_path / "rom.ts")))
    got = free_run(lambda m: ts.start(torch.as_tensor(m)), lambda m, s: ts.forward(torch.as_tensor(m), s), M)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10)
    # known trim loads in, the same loads out (the load scaling undone)
    y, _ = ts.start_from(torch.as_tensor(M[:, 0]), torch.as_tensor(ref[:, 0] + 0.01))
    np.testing.assert_allclose(y.numpy(), ref[:, 0] + 0.01, rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", ["multi", "sched", "blind"])
def test_one_onnx_export_serves_the_mach_range(roms, name, tmp_path):
    ort = pytest.importorskip("onnxruntime")
    rom = roms[name]
    M, ref = _mach_motions(rom, (0.22, 0.3, 0.37))
    step_path, start_path = export.to_onnx(rom, tmp_path / "rom.onnx")
    step, start = ort.InferenceSession(str(step_path)), ort.InferenceSession(str(start_path))
    got = free_run(lambda m: start.run(None, {"motion": m}), lambda m, s: step.run(None, {"motion": m, "state": s}), M)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10)
    meta = step.get_modelmeta().custom_metadata_map
    assert meta["rbfnet_motion"].startswith("motion (B, 7)") and meta["rbfnet_time_base"] == "compressible"


def test_cli_predict_at_a_mach_number(roms, tmp_path, capsys):
    rom = roms["multi"]
    ck = checkpoint.save(rom, tmp_path / "best.pt")
    args = ["predict", "--checkpoint", str(ck), "--maneuver", TEST, "--out", str(tmp_path / "p"), "--mach", "0.35"]
    assert cli.main(args) == 0
    (f,) = (tmp_path / "p").glob("*.csv")
    h = history.read(f)
    assert h.condition().mach == 0.35
    assert h.meta["dt_s"] == pytest.approx(rom.dt_at(rom.at_mach(0.35)), rel=1e-12)
    ref = rom.predict(TEST, mach=0.35, warn=False)
    np.testing.assert_allclose(h.frame["CN"], ref["CN"], rtol=1e-6, atol=1e-9)  # as written: 7 digits
    bad = ["predict", "--checkpoint", str(ck), "--maneuver", TEST, "--out", str(tmp_path / "q"), "--mach", "1.3"]
    assert cli.main(bad) == 2
    assert "--mach 1.3" in capsys.readouterr().err and not (tmp_path / "q").exists()
    # outside the trained range: written, with the warning on stderr
    out = ["predict", "--checkpoint", str(ck), "--maneuver", TEST, "--out", str(tmp_path / "r"), "--mach", "0.55"]
    assert cli.main(out) == 0
    assert "outside the trained Mach range" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["multi", "plain-mach", "sched", "blind"])
def test_one_fmu_serves_the_mach_range(roms, name, tmp_path):
    """The FMU's parameter ``mach`` sets the condition (the step rom_step, the memory gains, the
    load scaling, the scheduled inputs): a free run through FMPy's FMI API equals rom.predict there."""
    pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu

    from rbfnet import fmu

    rom = roms[name]
    path = fmu.to_fmu(rom, tmp_path / "rom.fmu")
    assert not validate_fmu(str(path))
    for mach in (0.22, 0.37):
        dt = rom.dt_at(rom.at_mach(mach))
        mo = mv.parse(TEST, rom.at_mach(mach)).sample(dt)
        states = np.stack([mo.theta, mo.theta_dot, mo.h, mo.h_dot, mo.theta_ddot, mo.h_ddot], -1)
        slave, ins, loads, refs = fmu.fmpy_instance(path, states[0], mach=mach)
        assert slave.getReal([refs["rom_step"]])[0] == pytest.approx(dt, rel=1e-14)
        got = []
        for k in range(len(mo)):
            slave.setReal(ins, list(states[k]))
            got.append(slave.getReal(loads))
            slave.doStep(k * dt, dt)
        slave.terminate()
        slave.freeInstance()
        ref = rom.predict(TEST, mach=mach, warn=False)[["CN", "Cm"]].to_numpy()
        np.testing.assert_allclose(np.array(got), ref, rtol=0, atol=1e-10)


def test_the_fmu_refuses_a_step_of_the_reference_mach_at_another(roms, tmp_path):
    pytest.importorskip("fmpy")
    from fmpy.fmi1 import FMICallException

    from rbfnet import fmu

    rom = roms["multi"]
    path = fmu.to_fmu(rom, tmp_path / "rom.fmu")
    slave, ins, loads, refs = fmu.fmpy_instance(path, np.zeros(6), mach=0.37)
    with pytest.raises(FMICallException):
        slave.doStep(0.0, rom.dt_s)  # the step at M_ref = 0.3 is not one at 0.37
    with pytest.raises(ValueError, match="holds one flight condition"):
        fmu.fmpy_instance(fmu.to_fmu(roms["single"], tmp_path / "one.fmu"), np.zeros(6), mach=0.3)


@pytest.mark.parametrize("name", ["mach_sweep", "mach_sweep_euler", "mcalister_mach"])
def test_the_shipped_multi_condition_configs_resolve_to_data_at_their_mach_numbers(name):
    from pathlib import Path

    cfg = config.load(Path(__file__).resolve().parents[1] / "configs" / f"{name}.yaml")
    assert cfg["model"]["with_mach"] and cfg["model"]["time_base"] != "physical"
    if name.startswith("mach_sweep"):
        assert cfg["data"]["train"][0]["mach"] == [0.2, 0.3, 0.4, 0.5]
        assert cfg["data"]["test"][0]["mach"] == [0.35, 0.45, 0.55]  # never trained on
        for split in ("train", "validation", "test"):
            assert mv.parse_list(config.read_yaml(Path(cfg["data"][split][0]["maneuvers"]), "maneuvers"))
    else:
        ref = Condition(**cfg["condition"])
        test = load_sources(cfg["data"]["test"], ref, cfg["data"]["dt_s"], None, "test", cfg["model"]["time_base"])
        train = load_sources(cfg["data"]["train"], ref, cfg["data"]["dt_s"], None, "train", cfg["model"]["time_base"])
        trained = {round(h.condition().mach, 3) for h in train}
        assert not trained & {round(h.condition().mach, 3) for h in test}
        assert all(h.meta["split"] == "low-mach" for h in test)


def test_the_settings_across_mach_numbers_are_off_by_default():
    """config.ACROSS_MACH (what scripts/mach_study.py turns off for M as a plain input and for the
    single-Mach ROMs) lists every key that needs with_mach, each at its default."""
    model = config.defaults()["model"]
    for key, off in config.ACROSS_MACH.items():
        assert model[key] == off, key
        on = {"load_scaling": "prandtl-glauert", "mach_rbf": False}.get(key, 1)
        with pytest.raises(config.ConfigError, match="needs model.with_mach"):
            config.resolve({"data": {"train": [{"model": "indicial", "maneuvers": TRAIN}]}, "model": {key: on}})
