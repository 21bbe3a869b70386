"""A physics model's hidden states as inputs (rbfnet.aero.states, model.states): the channels' place and
physics (attached flow below stall, separation and a vortex above it, the published constants and
not the truth's), their step-by-step form, and what config, training, checkpoints, the stepper and the
exports do with them."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import small_config

from rbfnet import aero, checkpoint, cli, config, export, fmu, inputs, training
from rbfnet import maneuvers as mv
from rbfnet.aero import states
from rbfnet.conditions import Condition

COND = Condition(mach=0.3, chord_m=1.0)
ATTACHED = "harmonic-pitch:alpha0_deg=3,amp_deg=1,freq_hz=1,duration_s=1"
STALL = "harmonic-pitch:alpha0_deg=12,amp_deg=7,freq_hz=1.5,duration_s=1.4"
TRAIN = [{"name": "t", "spec": "harmonic-pitch:alpha0_deg=10,amp_deg=8,freq_hz=1.5,duration_s=1"}]
VAL = [{"name": "v", "spec": "harmonic-pitch:alpha0_deg=11,amp_deg=6,freq_hz=2,duration_s=0.8"}]
INSIDE = "harmonic-pitch:alpha0_deg=10,amp_deg=6,freq_hz=1.5,duration_s=1"  # within TRAIN's range


def _motion(spec: str) -> mv.Motion:
    return mv.parse(spec).sample(4e-3)


def test_state_channels_follow_the_memory_and_precede_mach():
    m = _motion(STALL)
    names = inputs.names("effective", True, (2, 8), states="beddoes-leishman")
    assert names[3:] == ("alpha_e_mem2", "alpha_e_mem8", "bl_f2", "bl_tau_v", "bl_cn_v", "mach")
    s = states.compute("beddoes-leishman", m, COND)
    u = inputs.compute("effective", m, COND, with_mach=True, memory=(2, 8), state_columns=s)
    assert u.shape == (len(m), len(names))
    plain = inputs.compute("effective", m, COND, with_mach=True, memory=(2, 8))
    np.testing.assert_array_equal(u[:, :5], plain[:, :5])  # the set and its memory untouched
    np.testing.assert_array_equal(u[:, 5:8], s)
    assert (u[:, -1] == 0.3).all()
    with pytest.raises(ValueError, match=r"state columns of shape \(3,\)"):
        inputs.compute("effective", m, COND, state_columns=s[0])
    assert inputs.n_inputs("paper", False, (), 0, "beddoes-leishman") == 7


def test_below_stall_the_flow_stays_attached_and_no_vortex_forms():
    s = states.compute("beddoes-leishman", _motion(ATTACHED), COND)
    assert s[:, 0].min() > 0.99  # f'' of a 2-4 deg angle: the separation point at the trailing edge
    assert (s[:, 1] == 0).all() and (s[:, 2] == 0).all()  # no leading-edge separation, no vortex lift


def test_above_stall_the_flow_separates_and_sheds_a_vortex_whose_lift_lives_on_its_clock():
    s = states.compute("beddoes-leishman", _motion(STALL), COND)
    f2, tau, cnv = s.T
    assert f2.min() < 0.2 and f2.max() > 0.95  # 5-19 deg: deep separation at the top, attached at the bottom
    assert cnv.max() > 0.15  # the vortex lift of a dynamic stall
    assert tau.max() == states.TAU_V_CAP_SEMICHORDS and tau.min() == 0.0
    # vortex lift builds only once the clock runs (it decays after, so it may outlive tau_v = 0 by
    # a little: here it is never built while tau_v is 0)
    building = np.diff(cnv) > 1e-12
    assert (tau[1:][building] > 0).all()


def test_the_states_are_the_published_constants_not_the_calibrated_truths():
    m = _motion(STALL)
    s = states.compute("beddoes-leishman", m, COND)
    pub = aero.get("beddoes-leishman", constants="published", causal=True).simulate([m], COND).states
    cal = aero.get("beddoes-leishman").simulate([m], COND).states
    np.testing.assert_array_equal(s[:, 0], pub["f2"][0])
    np.testing.assert_array_equal(s[:, 2], pub["cn_v"][0])
    # the data's truth separates and sheds on other time constants: the ROM is not handed its states
    assert np.abs(s[:, 0] - cal["f2"][0]).max() > 0.05
    assert np.abs(s[:, 2] - cal["cn_v"][0]).max() > 0.03


@pytest.mark.parametrize("bad", ["beddoes", ["beddoes-leishman"], 1, True])
def test_config_refuses_an_unknown_state_model(bad):
    with pytest.raises(config.ConfigError, match="model.states"):
        config.resolve({"model": {"states": bad}})
    assert config.resolve({})["model"]["states"] is None
    assert config.resolve({"model": {"states": "beddoes-leishman"}})["model"]["states"] == "beddoes-leishman"


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("states")
    cfg = small_config(tmp, TRAIN, VAL, "beddoes-leishman", memory=[1.0, 4.0], states="beddoes-leishman")
    rom = training.train(cfg, quiet=True).rom
    return tmp, cfg, rom, checkpoint.save(rom, tmp / "rom.pt")


def test_a_trained_rom_predicts_from_the_states_of_each_motion(trained):
    _, _, rom, _ = trained
    assert rom.input_names()[-3:] == inputs.STATE_CHANNELS["beddoes-leishman"] == ("bl_f2", "bl_tau_v", "bl_cn_v")
    m = _motion(INSIDE)
    s = states.compute("beddoes-leishman", m, COND)
    u = inputs.compute("effective", m, COND, memory=(1.0, 4.0), dt_s=rom.dt_s, state_columns=s)
    df = rom.predict(m)
    y = rom.predict_inputs([u])[0]  # (time, p)
    np.testing.assert_allclose(df[["CN", "Cm"]].to_numpy(), y, rtol=0, atol=1e-12)
    # the states enter: without them (their columns held at their means) the loads change
    u0 = u.copy()
    u0[:, -3:] = rom.u_norm.mean[-3:]
    assert np.abs(rom.predict_inputs([u0])[0] - y).max() > 1e-3


def test_a_checkpoint_keeps_the_states_and_older_files_load_without_them(trained):
    _, _, rom, ck = trained
    back = checkpoint.load(ck)
    assert back.states == "beddoes-leishman" and back.input_names() == rom.input_names()
    m = _motion(INSIDE)
    np.testing.assert_allclose(back.predict(m)[["CN", "Cm"]], rom.predict(m)[["CN", "Cm"]], rtol=0, atol=1e-12)
    d = checkpoint.to_dict(rom)
    d["states"] = "nope"
    with pytest.raises(checkpoint.CheckpointError, match="unknown state model 'nope'"):
        checkpoint.from_dict(d)
    # a version-2 file (before states): its map has no state channels, so dropping the key of a
    # ROM with them is an inconsistent file, refused by name
    d = checkpoint.to_dict(rom)
    d["version"] = 2
    del d["states"]
    with pytest.raises(checkpoint.CheckpointError, match="input channels"):
        checkpoint.from_dict(d)


def test_the_states_one_sample_at_a_time_equal_the_whole_motions():
    m = _motion(STALL)
    whole = states.compute("beddoes-leishman", m, COND)
    step = states.stream("beddoes-leishman", COND, m.dt)
    s = np.array([step(m.theta[k], m.theta_dot[k], m.h_dot[k]) for k in range(len(m))])  # (time, 3)
    np.testing.assert_allclose(s, whole, rtol=0, atol=1e-12)
    assert s[:, 1].max() == states.TAU_V_CAP_SEMICHORDS  # the clock capped as in compute
    with pytest.raises(ValueError, match="unknown state model 'beddoes'"):
        states.stream("beddoes", COND, m.dt)


def test_the_stepper_runs_the_physics_model_beside_the_map_and_equals_predict(trained):
    _, _, rom, ck = trained
    m = _motion(INSIDE + "+harmonic-plunge:amp_m=0.3,freq_hz=2,duration_s=1")
    y0 = np.array([1.0, -0.01])
    full = rom.predict(m, y0=y0)[["CN", "Cm"]].to_numpy()
    for r in (rom, checkpoint.load(ck)):
        sim = r.stepper(y0=y0)
        steps = np.array(
            [
                sim.step(m.theta[k], m.theta_dot[k], m.h[k], m.h_dot[k], m.theta_ddot[k], m.h_ddot[k])
                for k in range(len(m))
            ]
        )
        np.testing.assert_allclose(steps, full, rtol=1e-10, atol=1e-11)


def test_the_exports_refuse_a_rom_with_states(trained, tmp_path, capsys):
    _, _, rom, ck = trained
    with pytest.raises(ValueError, match="TorchScript and ONNX export.*beddoes-leishman.*ROM.stepper"):
        export.StepModule(rom)
    with pytest.raises(ValueError, match="FMU export"):
        fmu.model_header(rom)
    for fmt, name in (("torchscript", "rom.ts"), ("onnx", "rom.onnx"), ("fmu", "rom.fmu")):
        out = tmp_path / name
        assert cli.main(["export", "--checkpoint", str(ck), "--format", fmt, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"--out {out}" in err and "'beddoes-leishman' model" in err and "nothing was written" in err
        assert not list(tmp_path.iterdir())  # nothing half-written


def test_a_secondary_with_states_needs_a_primary_with_the_same(trained, tmp_path):
    _, _, _, ck = trained
    cfg = small_config(tmp_path, TRAIN, VAL, "beddoes-leishman", secondary=str(ck), memory=[1.0, 4.0])
    with pytest.raises(config.ConfigError, match="secondary ROM reads the states of 'beddoes-leishman'"):
        training.train(cfg, quiet=True)
