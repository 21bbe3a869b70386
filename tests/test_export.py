"""Exports for simulators (issue 7): a free run through the TorchScript and the ONNX export, one
``forward`` call per ROM step after ``start``, equals the PyTorch rollout (ROM.predict) to 1e-8, as
the README promises (float64 throughout; measured: at most 3.2e-13, with the paper's inputs, 4e-15
for the others), for a plain ROM, a ROM with the paper's inputs, Mach and no lead, a fused ROM, and
ROMs with input memory (plain, and fused with a secondary that has none)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from conftest import free_run

from rbfnet import cli, export, training
from rbfnet import maneuvers as mv

SPECS = [
    "harmonic-pitch:alpha0_deg=1,amp_deg=3,freq_hz=3,duration_s=0.3",
    "harmonic-pitch:amp_deg=2,freq_hz=2,duration_s=0.3+harmonic-plunge:amp_m=0.05,freq_hz=4,duration_s=0.3",
]
TRAIN = [
    {
        "model": "indicial",
        "maneuvers": [
            "chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=0.6",
            "chirp-plunge:amp_m=0.1,f0_hz=1,f1_hz=6,duration_s=0.6",
        ],
    }
]
VAL = [{"model": "indicial", "maneuvers": [{"name": "v", "spec": "harmonic-pitch:amp_deg=3,freq_hz=2,duration_s=0.4"}]}]


def _cfg(tmp, model: dict, secondary=None, level="indicial") -> dict:
    train = [{**TRAIN[0], "model": level}]
    val = [{**VAL[0], "model": level}]
    return training.cfgmod.resolve(
        {
            "name": "x",
            "data": {"dt_s": 2e-3, "cache_dir": str(tmp / "cache"), "train": train, "validation": val},
            "model": {"n_lags": 3, "n_centers": 6, **model},
            "training": {"phases": [{"kind": "teacher", "epochs": 2}]},
            "fusion": {"secondary": secondary},
            "tracking": {"tensorboard": False},
        }
    )


@pytest.fixture(scope="module")
def roms(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("export")
    plain = training.train(_cfg(tmp, {}), quiet=True).rom
    paper = training.train(_cfg(tmp, {"inputs": "paper", "with_mach": True, "lead": 0}), quiet=True).rom
    low = {k: v for k, v in _cfg(tmp, {}).items()}
    fused = training.train(_cfg(tmp, {}, secondary=low, level="beddoes-leishman"), quiet=True).rom
    assert fused.secondary is not None
    # input memory: the exports carry its lags through the state's newest input lag
    memory = training.train(_cfg(tmp, {"memory": [1.0, 6.0], "rbf_lags": 0}), quiet=True).rom
    assert memory.input_names()[3:] == ("alpha_e_mem1", "alpha_e_mem6")
    # a fused ROM whose primary has memory and whose secondary has none: the secondary reads its
    # own columns of the primary's inputs (rbfnet.fusion), the exports compute its inputs themselves
    fused_mem = training.train(
        _cfg(tmp, {"memory": [2.0], "rbf_lags": 0}, secondary=low, level="beddoes-leishman"), quiet=True
    ).rom
    assert fused_mem.secondary.memory == () and fused_mem.input_names()[3] == "alpha_e_mem2"
    # fusion.strategy residual: the exports add the secondary's loads to the network's
    cfg = _cfg(tmp, {}, secondary=low, level="beddoes-leishman")
    residual = training.train({**cfg, "fusion": {"secondary": low, "strategy": "residual"}}, quiet=True).rom
    assert residual.residual
    return {
        "plain": plain,
        "paper-inputs-mach-lead0": paper,
        "fused": fused,
        "memory-rbf0": memory,
        "fused-memory": fused_mem,
        "fused-residual": residual,
    }


def _motions(rom):
    """(B, T, 6) motion states and the ROM's own free runs (B, T, p)."""
    ms = [mv.parse(s, rom.condition).sample(rom.dt_s) for s in SPECS]
    T = min(len(m) for m in ms)
    M = np.stack([np.stack([m.theta, m.theta_dot, m.h, m.h_dot, m.theta_ddot, m.h_ddot], -1)[:T] for m in ms])
    ref = np.stack([rom.predict(s, warn=False)[list(rom.outputs)].to_numpy()[:T] for s in SPECS])
    return M, ref


NAMES = ["plain", "paper-inputs-mach-lead0", "fused", "memory-rbf0", "fused-memory", "fused-residual"]


@pytest.mark.parametrize("name", NAMES)
def test_torchscript_free_run_equals_the_rollout(roms, name, tmp_path):
    rom = roms[name]
    M, ref = _motions(rom)
    path = export.to_torchscript(rom, tmp_path / "rom.ts")
    ts = torch.jit.load(str(path))
    Mt = torch.as_tensor(M)
    got = free_run(
        lambda m: tuple(x.detach() for x in ts.start(m)), lambda m, s: tuple(x.detach() for x in ts(m, s)), Mt
    )
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", NAMES)
def test_onnx_free_run_equals_the_rollout(roms, name, tmp_path):
    ort = pytest.importorskip("onnxruntime")
    rom = roms[name]
    M, ref = _motions(rom)
    step_path, start_path = export.to_onnx(rom, tmp_path / "rom.onnx")
    step, start = ort.InferenceSession(str(step_path)), ort.InferenceSession(str(start_path))
    got = free_run(lambda m: start.run(None, {"motion": m}), lambda m, s: step.run(None, {"motion": m, "state": s}), M)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8)
    meta = step.get_modelmeta().custom_metadata_map
    assert float(meta["rbfnet_dt_s"]) == rom.dt_s and meta["rbfnet_outputs"] == "CN,Cm"


@pytest.mark.parametrize("name", NAMES)
def test_onnx_float32_free_run_stays_within_float32_rounding_of_the_rollout(roms, name, tmp_path):
    """float32 throughout (inputs, weights, outputs): the free run differs from float64's by
    rounding, amplified by the closed loop; measured on these ROMs at most 2.9e-6 of the load
    envelope, asserted at 2e-5 as the README states (float32's eps is 1.2e-7)."""
    ort = pytest.importorskip("onnxruntime")
    import onnx

    rom = roms[name]
    M, ref = _motions(rom)
    step_path, start_path = export.to_onnx(rom, tmp_path / "rom32.onnx", dtype="float32")
    step, start = ort.InferenceSession(str(step_path)), ort.InferenceSession(str(start_path))
    M32 = M.astype(np.float32)
    got = free_run(
        lambda m: start.run(None, {"motion": m}), lambda m, s: step.run(None, {"motion": m, "state": s}), M32
    )
    assert got.dtype == np.float32
    env = np.array([rom.envelope[o] for o in rom.outputs])
    err = np.abs(got - ref).max(axis=(0, 1)) / env
    assert float(err.max()) < 2e-5, err
    size = export.StepModule(rom).state_size
    for path, names in ((step_path, ("state", "next_state")), (start_path, ("state",))):
        graph = onnx.load(str(path)).graph
        for v in [*graph.input, *graph.output]:
            if v.name in names:
                dim = v.type.tensor_type.shape.dim[1]
                assert (dim.dim_value, dim.dim_param, dim.denotation) == (size, "", "state_dim"), (path.name, v.name)
            assert v.type.tensor_type.elem_type == onnx.TensorProto.FLOAT


@pytest.mark.parametrize("name", ["memory-rbf0", "fused-memory"])
def test_stepper_with_memory_equals_the_rollout(roms, name):
    rom = roms[name]
    M, ref = _motions(rom)
    for b in range(M.shape[0]):
        st = rom.stepper()
        got = np.array([st.step(*M[b, k]) for k in range(M.shape[1])])
        np.testing.assert_allclose(got, ref[b], rtol=0, atol=1e-10)


def test_a_secondary_with_memory_the_primary_lacks_is_refused(roms, tmp_path):
    low = _cfg(tmp_path, {"memory": [3.0]})
    with pytest.raises(training.cfgmod.ConfigError, match="secondary's memory must be among the primary's"):
        training.train(_cfg(tmp_path, {}, secondary=low, level="beddoes-leishman"), quiet=True)


def test_state_layout_is_the_documented_lag_buffer(roms):
    rom = roms["plain"]
    mod = export.StepModule(rom)
    n, p, lead, m = rom.net.n_lags, rom.net.n_out, rom.net.lead, rom.net.n_in
    assert mod.state_size == n * p + (n + lead) * m
    y, state = mod.start(export.motion_row(0.02, 0.0))
    # steady start: every y lag is the fixed point, every u lag the initial input
    y_std = state[0, : n * p].reshape(n, p)
    assert torch.allclose(y_std, y_std[:1].expand(n, p))
    np.testing.assert_allclose((y_std[0] * mod.y_std + mod.y_mean).numpy(), y[0].numpy(), rtol=1e-12)
    # with known trim loads the buffers hold them instead
    y1, state1 = mod.start_from(export.motion_row(0.02, 0.0), torch.tensor([[0.3, -0.01]], dtype=torch.float64))
    np.testing.assert_allclose(y1[0].numpy(), [0.3, -0.01], rtol=1e-12)
    np.testing.assert_allclose(state1[0, n * p :].numpy(), state[0, n * p :].numpy(), rtol=1e-12)
    fused = export.StepModule(roms["fused"])
    assert fused.state_size == fused.own + export.StepModule(roms["fused"].secondary).state_size


def test_atan_without_atan_is_exact():
    x = torch.cat([torch.linspace(-60, 60, 20001, dtype=torch.float64), torch.tensor([0.0, 1e-300, -1e-9, 1e9])])
    assert (export._atan(x) - torch.atan(x)).abs().max() < 4e-15


def test_cli_export_writes_a_loadable_module(roms, tmp_path, capsys):
    from rbfnet import checkpoint

    ck = checkpoint.save(roms["plain"], tmp_path / "best.pt")
    assert (
        cli.main(["export", "--checkpoint", str(ck), "--format", "torchscript", "--out", str(tmp_path / "rom.ts")]) == 0
    )
    assert "state of" in capsys.readouterr().out
    ts = torch.jit.load(str(tmp_path / "rom.ts"))
    y, _ = ts.start(export.motion_row(0.01, 0.0))
    assert y.shape == (1, 2) and torch.isfinite(y).all()
    assert cli.main(["export", "--checkpoint", str(tmp_path / "nope.pt"), "--out", str(tmp_path / "x.ts")]) == 2
    assert not (tmp_path / "x.ts").exists()


def test_exported_linear_solve_pivots_and_matches_linalg():
    from rbfnet.narx import solve as _solve

    a = torch.randn(6, 3, 3)
    a[:, 0, 0] = 0.0  # without row exchanges the first pivot is zero
    b = torch.randn(6, 3)
    torch.testing.assert_close(_solve(a, b), torch.linalg.solve(a, b), rtol=1e-10, atol=1e-10)
    torch.testing.assert_close(torch.jit.script(_solve)(a, b), torch.linalg.solve(a, b), rtol=1e-10, atol=1e-10)


def test_the_fmu_formulas_are_generated_from_the_python_lines():
    # formulas.h is the Python formulas run on symbols; its expressions are C and, being only
    # parentheses and + - * / of doubles, Python too: evaluated at random numbers they give what
    # rbfnet.inputs and rbfnet.similarity give, to the bit (the same operations in the same order)
    import re

    from rbfnet import ccode, similarity
    from rbfnet import inputs as inp

    text = ccode.formulas_header()
    rng = np.random.default_rng(3)
    env = dict(
        zip(["th", "thd", "thdd", "h", "hd", "hdd", "atan_r", "prev", "angle", "gain", "dt"], rng.normal(size=11))
    )
    env.update(V=abs(rng.normal()) + 50.0, ch=0.7, pivot=0.3, beta2=0.8)

    def body(fn: str) -> list[str]:
        block = text[text.index(f" {fn}(") :].split("}\n", 1)[0]
        return re.findall(r"(?:u\[\d\] = |return )(.+);", block)

    want_eff = inp.effective_channels(
        *(env[k] for k in ["th", "thd", "thdd", "hd", "hdd", "atan_r", "V", "ch", "pivot"])
    )
    assert [eval(e, {}, env) for e in body("rbfnet_effective")] == list(want_eff)
    want_pap = inp.paper_channels(*(env[k] for k in ["th", "thd", "h", "hd", "V", "ch"]))
    assert [eval(e, {}, env) for e in body("rbfnet_paper")] == list(want_pap)
    assert eval(body("rbfnet_memory_step")[0], {}, env) == inp.memory_step(env["prev"], env["angle"], env["gain"])
    assert eval(body("rbfnet_semichords")[0], {}, env) == inp.semichords(env["V"], env["dt"], env["ch"])
    rates = body("rbfnet_rate")
    assert len(rates) == len(similarity.TIME_BASE_CODES)
    for code, expr in enumerate(rates):
        assert eval(expr, {}, env) == similarity.rate(code, env["V"], env["ch"], env["beta2"])
    # the load scalings and a scheduled channel: C's sqrt and pow are Python's math.sqrt and math.pow
    env.update(sqrt=math.sqrt, pow=math.pow, own=env["th"], dmach=0.15, j=2.0)
    scales = body("rbfnet_scale")
    assert len(scales) == len(similarity.LOAD_SCALING_CODES)
    for code in similarity.LOAD_SCALING_CODES.values():
        assert eval(scales[code], {}, env) == similarity.scale(code, env["beta2"])
    assert eval(body("rbfnet_schedule_term")[0], {}, env) == inp.schedule_term(env["th"], 0.15, 2)
