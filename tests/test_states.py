"""A physics model's hidden states as inputs (rbfnet.aero.states, model.states): the channels' place and
physics (attached flow below stall, separation and a vortex above it, the published constants and
not the truth's), their step-by-step form, and what config, training, checkpoints, the stepper and the
exports do with them."""

from __future__ import annotations

import functools
import importlib.util

import numpy as np
import pytest
import torch
from conftest import free_run, small_config

from rbfnet import aero, chain, checkpoint, cli, config, export, fmu, inputs, native, training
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


def test_the_compiled_chain_gives_the_python_chains_states(monkeypatch):
    # rom.predict's states come from chain.c where it compiles: the Python chain's to round-off on
    # a pitch through stall, a plunge and a pitch + plunge mix (both measured equal to the bit here)
    if chain.native("beddoes-leishman", _motion(STALL), COND) is None:  # pragma: no cover - CI has gcc
        pytest.skip("no C compiler for the compiled chain")
    for spec in (
        STALL,
        "harmonic-plunge:alpha0_deg=12,amp_m=0.3,freq_hz=2,duration_s=1",
        "chirp-pitch:alpha0_deg=10,amp_deg=6,f0_hz=1,f1_hz=5,duration_s=1+chirp-plunge:amp_m=0.25,f0_hz=5,f1_hz=1,duration_s=1",
    ):
        m = _motion(spec)
        want = states.compute("beddoes-leishman", m, COND)
        np.testing.assert_allclose(chain.native("beddoes-leishman", m, COND), want, rtol=0, atol=1e-12)
        # and one sample a call, as the stepper runs it
        step = chain.native_stream("beddoes-leishman", COND, 4e-3)
        # arrays of the chain state's size, written between the calls: one that took over a buffer
        # the stream let go would change the states
        junk = [np.zeros(chain.STATE_SIZE) for _ in range(50)]
        got = []
        for k in range(len(m)):
            got.append(step(m.theta[k], m.theta_dot[k], m.h_dot[k], m.theta_ddot[k], m.h_ddot[k]))
            for j in junk:
                j[:] = 7.0
        np.testing.assert_allclose(np.array(got), want, rtol=0, atol=1e-12)
    # unevenly spaced samples, or the kernels disabled: no compiled run (the caller runs Python's)
    m = _motion(STALL)
    uneven = mv.Motion(**{**m.__dict__, "t": m.t * (1 + 1e-3 * np.arange(len(m)) / len(m))})
    assert chain.native("beddoes-leishman", uneven, COND) is None
    monkeypatch.setenv("RBFNET_KERNEL", "0")
    assert chain.native("beddoes-leishman", m, COND) is None
    assert chain.native_stream("beddoes-leishman", COND, 4e-3) is None


@pytest.mark.parametrize("name", [n for n in inputs.STATE_CHANNELS if n != "beddoes-leishman"])
def test_the_longer_state_models_add_channels_to_the_same_chain(name):
    # beddoes-leishman-sep and -sep-cn read the chain's f'' tau_v CN_v as beddoes-leishman does,
    # then f' (and CN'): every path (whole motion in Python and C, one sample at a time in Python
    # and C, the torch step of the exports) gives the same columns
    m = _motion(STALL + "+harmonic-plunge:amp_m=0.5,freq_hz=2.5,duration_s=1.4")
    n = len(inputs.STATE_CHANNELS[name])
    s = states.compute(name, m, COND)
    assert s.shape == (len(m), n) and inputs.STATE_CHANNELS[name][:3] == inputs.STATE_CHANNELS["beddoes-leishman"]
    np.testing.assert_array_equal(s[:, :3], states.compute("beddoes-leishman", m, COND))
    pub = aero.get("beddoes-leishman", constants="published", causal=True).simulate([m], COND).states
    np.testing.assert_array_equal(s[:, 3], pub["f1"][0])
    if n > 4:
        np.testing.assert_array_equal(s[:, 4], pub["cn_prime"][0])
    # f'' is f' through the boundary-layer lag: equal in the steady start; in the first cycle of
    # the 1.5 Hz pitch (167 samples) f' passes 0.7 first on the way down and on the way back up
    f2, fp = s[:, 0], s[:, 3]
    assert fp[0] == f2[0]
    first = lambda x: int(np.argmax(x))  # noqa: E731  (the first True)
    down_p, down_2 = first(fp[:167] < 0.7), first(f2[:167] < 0.7)
    up_p, up_2 = down_p + first(fp[down_p:167] > 0.7), down_2 + first(f2[down_2:167] > 0.7)
    assert 0 < down_p < down_2 < up_p < up_2
    step = states.stream(name, COND, m.dt)
    rows = [step(m.theta[k], m.theta_dot[k], m.h_dot[k], m.theta_ddot[k], m.h_ddot[k]) for k in range(len(m))]
    np.testing.assert_allclose(np.array(rows), s, rtol=0, atol=1e-12)
    mod = torch.jit.script(chain.step_module(name, COND, m.dt))
    M = torch.as_tensor(np.stack([m.theta, m.theta_dot, m.h, m.h_dot, m.theta_ddot, m.h_ddot], -1))  # (T, 6)
    atan = torch.as_tensor(np.arctan(m.h_dot / COND.velocity_mps))
    out, st = mod.start(M[:1], atan[:1])
    rows = [out[0].numpy()]
    for k in range(1, len(m)):
        out, st = mod(M[k : k + 1], atan[k : k + 1], st)
        rows.append(out[0].numpy())
    np.testing.assert_allclose(np.array(rows), s, rtol=0, atol=1e-12)
    if chain.native(name, m, COND) is None:  # pragma: no cover - CI has gcc
        pytest.skip("no C compiler for the compiled chain")
    np.testing.assert_allclose(chain.native(name, m, COND), s, rtol=0, atol=1e-12)
    step = chain.native_stream(name, COND, m.dt)
    rows = [step(m.theta[k], m.theta_dot[k], m.h_dot[k], m.theta_ddot[k], m.h_ddot[k]) for k in range(len(m))]
    np.testing.assert_allclose(np.array(rows), s, rtol=0, atol=1e-12)


def test_a_rom_of_five_state_channels_steps_and_exports_as_it_predicts(tmp_path):
    # the stepper, the TorchScript step and the FMU read the chain's first n channels, here all five
    name = "beddoes-leishman-sep-cn"
    cfg = small_config(tmp_path, TRAIN, VAL, "beddoes-leishman", memory=[1.0, 4.0], states=name)
    rom = training.train(cfg, quiet=True).rom
    assert rom.input_names()[-5:] == inputs.STATE_CHANNELS[name]
    M, ref = _stall_motions(rom)
    m = _motion(INSIDE)
    np.testing.assert_allclose(_stepped(rom.stepper(), m), rom.predict(m)[["CN", "Cm"]], rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(_torchscript_free_run(rom, M, tmp_path / "rom.ts"), ref, rtol=0, atol=1e-8)
    if fmu.compiler() is None or importlib.util.find_spec("fmpy") is None:  # pragma: no cover - CI has both
        pytest.skip("no C compiler or no FMPy for the FMU")
    ck = checkpoint.save(rom, tmp_path / "rom.pt")
    path = tmp_path / "rom.fmu"
    assert cli.main(["export", "--checkpoint", str(ck), "--format", "fmu", "--out", str(path)]) == 0
    s, ins, outs, _ = fmu.fmpy_instance(path, M[0, 0])
    got = _advance(s, ins, outs, M[0], rom.dt_s, 0, M.shape[1])
    s.freeInstance()
    np.testing.assert_allclose(got, ref[0], rtol=0, atol=1e-10)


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
    s = np.array(
        [step(m.theta[k], m.theta_dot[k], m.h_dot[k], m.theta_ddot[k], m.h_ddot[k]) for k in range(len(m))]
    )  # (time, 3)
    np.testing.assert_allclose(s, whole, rtol=0, atol=1e-12)
    assert s[:, 1].max() == states.TAU_V_CAP_SEMICHORDS  # the clock capped as in compute
    with pytest.raises(ValueError, match="unknown state model 'beddoes'"):
        states.stream("beddoes", COND, m.dt)


def _stepped(sim, m: mv.Motion) -> np.ndarray:
    """(time, p) loads of ``sim`` (a ``rom.stepper()``) stepped through the motion one sample a call."""
    return np.array(
        [sim.step(m.theta[k], m.theta_dot[k], m.h[k], m.h_dot[k], m.theta_ddot[k], m.h_ddot[k]) for k in range(len(m))]
    )


def _advance(s, ins, outs, motion: np.ndarray, dt_s: float, k0: int, k1: int) -> np.ndarray:
    """(k1 - k0, p) loads an FMPy instance gives from step k0 to k1 of ``motion`` (T, 6), one doStep a sample."""
    ys = []
    for k in range(k0, k1):
        if k:
            s.setReal(ins, list(motion[k]))
        ys.append(s.getReal(outs))
        s.doStep(currentCommunicationPoint=k * dt_s, communicationStepSize=dt_s)
    return np.array(ys)


def test_the_stepper_runs_the_physics_model_beside_the_map_and_equals_predict(trained, monkeypatch):
    _, _, rom, ck = trained
    m = _motion(INSIDE + "+harmonic-plunge:amp_m=0.3,freq_hz=2,duration_s=1")
    y0 = np.array([1.0, -0.01])
    full = rom.predict(m, y0=y0)[["CN", "Cm"]].to_numpy()
    for r in (rom, checkpoint.load(ck)):
        sim = r.stepper(y0=y0)
        assert (sim._c is not None) == (fmu.compiler() is not None)  # the compiled step where it builds
        np.testing.assert_allclose(_stepped(sim, m), full, rtol=1e-10, atol=1e-11)
    # the Python chains, where nothing is compiled: the same loads
    monkeypatch.setenv("RBFNET_KERNEL", "0")
    np.testing.assert_allclose(_stepped(rom.stepper(y0=y0), m), full, rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(rom.predict(m, y0=y0)[["CN", "Cm"]].to_numpy(), full, rtol=1e-10, atol=1e-11)


def _stall_motions(rom):
    """(B, T, 6) motion states of two stall motions and the ROM's own free runs (B, T, p)."""
    # within the training motion's range (where the tiny ROM's steady start is one the exports'
    # fixed number of Newton steps reaches), with a small plunge so that h_dot enters the chain
    specs = [
        INSIDE,
        "harmonic-pitch:alpha0_deg=9,amp_deg=7,freq_hz=1.6,duration_s=1+harmonic-plunge:amp_m=0.02,freq_hz=1.6,duration_s=1",
    ]
    ms = [_motion(s) for s in specs]
    T = min(len(m) for m in ms)
    M = np.stack([np.stack([m.theta, m.theta_dot, m.h, m.h_dot, m.theta_ddot, m.h_ddot], -1)[:T] for m in ms])
    ref = np.stack([rom.predict(m, warn=False)[list(rom.outputs)].to_numpy()[:T] for m in ms])
    # the motions stall: the physics model separates and sheds a vortex on each
    for m in ms:
        s = states.compute("beddoes-leishman", m, COND)
        assert s[:, 0].min() < 0.3 and s[:, 1].max() > 10 and s[:, 2].max() > 0.05
    return M, ref


def _torchscript_free_run(rom, M: np.ndarray, path) -> np.ndarray:
    """(B, T, p) free runs of the motions M (B, T, 6) through the ROM's TorchScript export at ``path``."""
    ts = torch.jit.load(str(export.to_torchscript(rom, path)))
    return free_run(
        lambda m: tuple(x.detach() for x in ts.start(m)),
        lambda m, s: tuple(x.detach() for x in ts(m, s)),
        torch.as_tensor(M),
    )


def test_the_torchscript_and_onnx_exports_carry_the_physics_model(trained, tmp_path):
    _, _, rom, _ = trained
    M, ref = _stall_motions(rom)
    np.testing.assert_allclose(_torchscript_free_run(rom, M, tmp_path / "rom.ts"), ref, rtol=0, atol=1e-8)
    size = export.StepModule(rom).state_size
    assert size == rom.net.n_lags * 2 + (rom.net.n_lags + rom.net.lead) * rom.net.n_in + chain.STATE_SIZE
    ort = pytest.importorskip("onnxruntime")
    step_path, start_path = export.to_onnx(rom, tmp_path / "rom.onnx")
    step, start = ort.InferenceSession(str(step_path)), ort.InferenceSession(str(start_path))
    got = free_run(lambda m: start.run(None, {"motion": m}), lambda m, s: step.run(None, {"motion": m, "state": s}), M)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8)
    # in float32 the chain's thresholds see rounded angles: still within the README's 2e-5 of the
    # load envelope (3.9e-6 measured here)
    step_path, start_path = export.to_onnx(rom, tmp_path / "rom32.onnx", dtype="float32")
    step, start = ort.InferenceSession(str(step_path)), ort.InferenceSession(str(start_path))
    got = free_run(
        lambda m: start.run(None, {"motion": m}),
        lambda m, s: step.run(None, {"motion": m, "state": s}),
        M.astype(np.float32),
    )
    env = np.array([rom.envelope[o] for o in rom.outputs])
    assert float((np.abs(got - ref).max(axis=(0, 1)) / env).max()) < 2e-5


def test_the_torch_chain_equals_the_states_of_whole_motions():
    m = _motion(STALL + "+harmonic-plunge:amp_m=0.5,freq_hz=2.5,duration_s=1.4")
    mod = torch.jit.script(chain.step_module("beddoes-leishman", COND, m.dt))
    atan = np.arctan(m.h_dot / COND.velocity_mps)

    M = torch.as_tensor(np.stack([m.theta, m.theta_dot, m.h, m.h_dot, m.theta_ddot, m.h_ddot], -1))  # (T, 6)
    out, st = mod.start(M[:1], torch.tensor(atan[:1]))
    rows = [out[0].numpy()]
    for k in range(1, len(m)):
        out, st = mod(M[k : k + 1], torch.tensor(atan[k : k + 1]), st)
        rows.append(out[0].numpy())
    np.testing.assert_allclose(np.array(rows), states.compute("beddoes-leishman", m, COND), rtol=0, atol=1e-12)


def test_the_fmu_carries_the_physics_model_and_its_state(trained, tmp_path):
    pytest.importorskip("fmpy", reason="the FMU runs in FMPy (the dev extra)")
    if fmu.compiler() is None:  # pragma: no cover - CI has gcc
        pytest.skip("no C compiler to build the FMU's binary")
    _, _, rom, ck = trained
    M, ref = _stall_motions(rom)
    path = tmp_path / "rom.fmu"
    assert cli.main(["export", "--checkpoint", str(ck), "--format", "fmu", "--out", str(path)]) == 0

    for b in range(len(M)):
        s, ins, outs, _ = fmu.fmpy_instance(path, M[b, 0])
        head = _advance(s, ins, outs, M[b], rom.dt_s, 0, 120)  # into the first stall
        saved = s.getFMUstate()  # the chain's state travels with the lag buffers
        tail = _advance(s, ins, outs, M[b], rom.dt_s, 120, M.shape[1])
        s.setFMUstate(saved)
        again = _advance(s, ins, outs, M[b], rom.dt_s, 120, M.shape[1])
        s.freeFMUstate(saved)
        s.freeInstance()
        got = np.concatenate([head, tail])
        np.testing.assert_allclose(got, ref[b], rtol=0, atol=1e-10)
        assert np.array_equal(tail, again)


def test_a_secondary_with_states_needs_a_primary_with_the_same(trained, tmp_path):
    _, _, _, ck = trained
    cfg = small_config(tmp_path, TRAIN, VAL, "beddoes-leishman", secondary=str(ck), memory=[1.0, 4.0])
    with pytest.raises(config.ConfigError, match="secondary ROM reads the states of 'beddoes-leishman'"):
        training.train(cfg, quiet=True)


def test_a_cascade_with_states_steps_and_exports_as_it_predicts(tmp_path, monkeypatch):
    # configs/stall_physics.yaml is two stages that both read the states: the second stage's y~ is
    # the first one's free run (rom.predict, the stepper and the TorchScript/ONNX step compute the
    # inputs and the states once for both stages; the FMU once per stage), with its anisotropic widths
    cfg = small_config(
        tmp_path,
        TRAIN,
        VAL,
        "beddoes-leishman",
        memory=[1.0, 4.0],
        rbf_lags=0,
        states="beddoes-leishman",
        width="dim",
    )
    cfg = config.resolve({**cfg, "fusion": {**cfg["fusion"], "stages": 2}})
    rom = training.train(cfg, quiet=True).rom
    assert len(rom.stages()) == 2 and all(s.states == "beddoes-leishman" for s in rom.stages())
    # one width per centre and input channel (a stage whose initial fit validated best keeps its
    # widths alike along the channels; here one stage's teacher phase moved its own apart)
    assert all(s.net.rbf.log_beta.shape == s.net.rbf.centers.shape for s in rom.stages())
    assert any(s.net.rbf.inv_width2().detach().std(dim=1).min() > 0 for s in rom.stages())
    M, ref = _stall_motions(rom)
    # the second stage's loads are not the first one's, so the checks below see both stages
    m = _motion(INSIDE)
    alone = rom.secondary.predict(m, warn=False)[["CN", "Cm"]].to_numpy()
    assert np.abs(alone - rom.predict(m, warn=False)[["CN", "Cm"]].to_numpy()).max() > 1e-4
    want = rom.predict(m)[["CN", "Cm"]].to_numpy()
    # the compiled step (rbfnet.native): fmu.c runs the whole cascade in one call a step
    sim = rom.stepper()
    assert (sim._c is not None) == (fmu.compiler() is not None)
    np.testing.assert_allclose(_stepped(sim, m), want, rtol=1e-10, atol=1e-11)
    streams = []  # the B-L chains the NumPy stepper runs: compiled (chain.native_stream) or Python's

    def counted(*a, real):
        out = real(*a)
        if out is not None:  # native_stream's None: the Python stream follows
            streams.append(a)
        return out

    for owner, name in ((states, "stream"), (chain, "native_stream")):
        monkeypatch.setattr(owner, name, functools.partial(counted, real=getattr(owner, name)))
    monkeypatch.setattr(native, "step_library", lambda rom: None)  # the NumPy step
    np.testing.assert_allclose(_stepped(rom.stepper(), m), want, rtol=1e-10, atol=1e-11)
    assert len(streams) == 1  # one B-L chain feeds both stages (the compiled one where it builds)
    np.testing.assert_allclose(_torchscript_free_run(rom, M, tmp_path / "rom.ts"), ref, rtol=0, atol=1e-8)
    # the exported state: each stage's lags, one physics chain
    lags = sum(r.net.n_lags * r.net.n_out + (r.net.n_lags + r.net.lead) * r.net.n_in for r in rom.stages())
    assert export.StepModule(rom).state_size == lags + chain.STATE_SIZE
    pytest.importorskip("fmpy", reason="the FMU runs in FMPy (the dev extra)")
    if fmu.compiler() is None:  # pragma: no cover - CI has gcc
        pytest.skip("no C compiler to build the FMU's binary")
    path = fmu.to_fmu(rom, tmp_path / "rom.fmu")
    for b in range(len(M)):
        s, ins, outs, _ = fmu.fmpy_instance(path, M[b, 0])
        ys = _advance(s, ins, outs, M[b], rom.dt_s, 0, M.shape[1])
        s.freeInstance()
        np.testing.assert_allclose(ys, ref[b], rtol=0, atol=1e-10)


def test_a_cascade_with_fitted_state_constants_keeps_them_in_every_path(tmp_path, monkeypatch):
    # model.states_fit: the state model's T_f and T_vl fitted on the training loads (the data's
    # truth is not the published table), shared by both stages, kept by the checkpoint and carried
    # by the stepper, the NumPy stepper, the TorchScript step and the FMU
    name = "beddoes-leishman"
    cfg = small_config(
        tmp_path, TRAIN, VAL, "beddoes-leishman", memory=[1.0, 4.0], rbf_lags=0, states=name, states_fit=["tf", "tvl"]
    )
    cfg = config.resolve({**cfg, "fusion": {**cfg["fusion"], "stages": 2}})
    rom = training.train(cfg, quiet=True).rom
    k = rom.state_constants
    assert set(k) == {"tf", "tvl"} and rom.secondary.state_constants == k
    published = aero.beddoes.params_at(0.3, "published")
    assert abs(k["tf"] - published.tf) > 0.1 and abs(k["tvl"] - published.tvl) > 0.1
    m = _motion(INSIDE)
    # the ROM's states are the fitted model's, not the table's
    fitted = states.compute(name, m, COND, k)
    np.testing.assert_allclose(rom.state_columns(m, COND), fitted, rtol=0, atol=1e-12)
    assert np.abs(fitted - states.compute(name, m, COND)).max() > 0.05
    want = rom.predict(m)[["CN", "Cm"]].to_numpy()
    ck = checkpoint.save(rom, tmp_path / "rom.pt")
    back = checkpoint.load(ck)
    assert back.state_constants == k and back.secondary.state_constants == k
    np.testing.assert_allclose(back.predict(m)[["CN", "Cm"]].to_numpy(), want, rtol=0, atol=1e-12)
    for sim in (rom.stepper(), back.stepper()):
        np.testing.assert_allclose(_stepped(sim, m), want, rtol=1e-10, atol=1e-11)
    M, ref = _stall_motions(rom)
    np.testing.assert_allclose(_torchscript_free_run(rom, M, tmp_path / "rom.ts"), ref, rtol=0, atol=1e-8)
    # a stage that read other constants than the next one's would see other state channels
    d = checkpoint.to_dict(rom)
    d["secondary"]["state_constants"] = {}
    with pytest.raises(checkpoint.CheckpointError, match="state constants"):
        checkpoint.from_dict(d)
    # a version-3 file (before fitted constants) reads the published table
    d = checkpoint.to_dict(rom)
    d["version"] = 3
    for part in (d, d["secondary"]):
        del part["state_constants"]
    assert checkpoint.from_dict(d).state_constants == {}
    if fmu.compiler() is not None and importlib.util.find_spec("fmpy") is not None:
        path = fmu.to_fmu(rom, tmp_path / "rom.fmu")
        s, ins, outs, _ = fmu.fmpy_instance(path, M[0, 0])
        got = _advance(s, ins, outs, M[0], rom.dt_s, 0, M.shape[1])
        s.freeInstance()
        np.testing.assert_allclose(got, ref[0], rtol=0, atol=1e-10)
    # the Python chains, where nothing is compiled: the same loads
    monkeypatch.setenv("RBFNET_KERNEL", "0")
    np.testing.assert_allclose(_stepped(rom.stepper(), m), want, rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(rom.predict(m)[["CN", "Cm"]].to_numpy(), want, rtol=1e-10, atol=1e-11)


def test_a_fitted_primary_refuses_a_secondary_whose_states_read_the_table(trained, tmp_path):
    _, _, _, ck = trained
    cfg = small_config(
        tmp_path,
        TRAIN,
        VAL,
        "beddoes-leishman",
        secondary=str(ck),
        memory=[1.0, 4.0],
        states="beddoes-leishman",
        states_fit=["tf"],
    )
    with pytest.raises(config.ConfigError, match="secondary ROM's state model has no fitted constants"):
        training.train(cfg, quiet=True)
    cfg["model"]["states_fit"] = ["t_f"]
    with pytest.raises(config.ConfigError, match=r"model.states_fit: unknown constants \['t_f'\]"):
        training.train(cfg, quiet=True)
