"""Fusion strategies by name (issue 16): ``inputs`` (Eq. 7), ``residual`` (the primary learns y - y~)
and ``warm-start`` (the primary starts from the secondary's network), checked on a system whose
answer is known, through every prediction path, and in the checkpoint."""

from __future__ import annotations

import copy
import importlib.util

import numpy as np
import pytest
import torch
from conftest import small_config

from rbfnet import checkpoint, export, fmu, fusion, training
from rbfnet import maneuvers as mv
from rbfnet.config import ConfigError
from rbfnet.data.history import History
from rbfnet.data.source import load_sources
from rbfnet.training import Trainer

TRAIN = [
    "chirp-pitch:alpha0_deg=0,amp_deg=4,f0_hz=0.5,f1_hz=5,duration_s=1",
    "chirp-plunge:amp_m=0.3,f0_hz=0.5,f1_hz=5,duration_s=1",
]
VAL = [{"name": "v", "spec": "harmonic-pitch:amp_deg=3,freq_hz=2,duration_s=0.6"}]
TEST = "harmonic-pitch:alpha0_deg=1,amp_deg=3,freq_hz=3,duration_s=0.6"
OFFSET = np.array([0.02, -0.005])  # the known discrepancy: high = the secondary's own loads + OFFSET


def _cfg(tmp, level="indicial", secondary=None, strategy="inputs", **model) -> dict:
    return small_config(tmp, TRAIN, VAL, level, secondary, strategy, **model)


@pytest.fixture(scope="module")
def low(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fusion")
    return tmp, training.train(_cfg(tmp), quiet=True).rom


def test_the_strategy_is_checked_by_name_and_needs_a_secondary(tmp_path):
    with pytest.raises(ConfigError, match="did you mean 'residual'"):
        _cfg(tmp_path, secondary=str(tmp_path / "low.pt"), strategy="residuals")
    with pytest.raises(ConfigError, match="needs a secondary ROM"):
        _cfg(tmp_path, strategy="warm-start")
    assert _cfg(tmp_path)["fusion"]["strategy"] == "inputs"
    assert set(fusion.STRATEGIES) == {"inputs", "residual", "warm-start"}


def _shifted(rom, hists):
    """Histories whose loads are ``rom``'s own free run plus OFFSET: the residual is OFFSET, exactly."""
    out = []
    for h in hists:
        pred = rom.predict(h, warn=False)
        f = h.frame.copy()
        for j, o in enumerate(rom.outputs):
            f[o] = pred[o].to_numpy() + OFFSET[j]
        out.append(History(frame=f, meta=dict(h.meta)))
    return out


def test_a_residual_rom_recovers_a_constant_discrepancy_where_the_inputs_rom_does_not_exactly(low):
    tmp, sec = low
    cfg = _cfg(tmp, secondary="unused.pt", strategy="residual")
    cond, dt = sec.condition, sec.dt_s
    tr = _shifted(sec, load_sources(cfg["data"]["train"], cond, dt, tmp / "cache", "t"))
    va = _shifted(sec, load_sources(cfg["data"]["validation"], cond, dt, tmp / "cache", "v"))
    errs = {}
    for strategy in ("residual", "inputs"):
        c = copy.deepcopy(cfg)
        c["fusion"]["strategy"] = strategy
        t = Trainer(c, tr, va, None, sec)
        rom = t.fit().rom
        assert rom.strategy == strategy and rom.residual == (strategy == "residual")
        want = sec.predict(TEST, warn=False)[list(sec.outputs)].to_numpy() + OFFSET
        got = rom.predict(TEST, warn=False)[list(rom.outputs)].to_numpy()
        errs[strategy] = np.abs(got - want).max(axis=0) / np.array([sec.envelope[o] for o in sec.outputs])
    # d = OFFSET is a fixed point of a linear map with a bias: learnt to rounding (measured 4e-16 of
    # the envelope), where the inputs ROM rebuilds y~ + OFFSET from y~ among its inputs (5e-6)
    assert errs["residual"].max() < 1e-10, errs
    assert errs["residual"].max() < errs["inputs"].max(), errs


@pytest.fixture(scope="module")
def residual(low):
    tmp, sec = low
    ck = checkpoint.save(sec, tmp / "low.pt")
    cfg = _cfg(tmp, level="beddoes-leishman", secondary=str(ck), strategy="residual")
    return training.train(cfg, quiet=True).rom


def test_a_residual_rom_predicts_y_low_plus_its_network_and_every_path_agrees(residual, tmp_path):
    rom = residual
    assert rom.residual and rom.secondary is not None
    ref = rom.predict(TEST, warn=False)[list(rom.outputs)].to_numpy()
    # the loads are the secondary's prediction plus the network's d
    m = mv.parse(TEST, rom.condition).sample(rom.dt_s)
    ub = rom.base_inputs(m, rom.condition)
    low = fusion.low_fidelity(rom.secondary, [ub], names=rom.base_names())[0]
    d = rom.y_norm.inverse(rom.net.rollout_fast(rom.u_norm(fusion.augment([ub], [low])[0][None]), None))[0]
    np.testing.assert_allclose(ref, low + d, rtol=0, atol=1e-12)
    assert _every_path(rom, TEST, tmp_path) <= 1e-10


def test_a_residual_rom_starts_from_given_trim_loads_in_every_path(residual, tmp_path):
    rom = residual
    y0 = np.array([0.05, -0.01])
    ref = rom.predict(TEST, y0=y0, warn=False)[list(rom.outputs)].to_numpy()
    np.testing.assert_allclose(ref[0], y0, rtol=0, atol=1e-14)
    assert _every_path(rom, TEST, tmp_path, y0) <= 1e-10


def _every_path(rom, spec: str, tmp_path, y0=None) -> float:
    """The largest difference from ROM.predict of the stepper, the TorchScript export and (with a
    C compiler and FMPy) the FMU, over the free run of ``spec`` from steady flow (trim loads y0)."""
    ref = rom.predict(spec, y0=y0, warn=False)[list(rom.outputs)].to_numpy()
    m = mv.parse(spec, rom.condition).sample(rom.dt_s)
    M = np.stack([m.theta, m.theta_dot, m.h, m.h_dot, m.theta_ddot, m.h_ddot], -1)
    sim = rom.stepper(y0=y0)
    worst = np.abs(np.array([sim.step(*row) for row in M]) - ref).max()
    module = torch.jit.load(str(export.to_torchscript(rom, tmp_path / "rom.ts")))
    with torch.no_grad():
        rows = torch.as_tensor(M)
        y, state = module.start(rows[:1]) if y0 is None else module.start_from(rows[:1], torch.as_tensor(y0[None]))
        ts = [y[0].numpy()]
        for k in range(1, len(M)):
            y, state = module(rows[k : k + 1], state)
            ts.append(y[0].numpy())
    worst = max(worst, np.abs(np.array(ts) - ref).max())
    if fmu.compiler() is not None and importlib.util.find_spec("fmpy") is not None:
        from test_fmu import _run

        got, _ = _run(fmu.to_fmu(rom, tmp_path / "rom.fmu"), rom, M, trim=y0)
        worst = max(worst, np.abs(got - ref).max())
    return float(worst)


def test_a_cascade_of_three_stages_reads_its_fused_secondary_through_every_path(residual, tmp_path):
    # the third stage's secondary is itself fused: it takes the base inputs and rolls out its own
    # secondary (before the fix, fusion looked for the secondary's CN_low among the base inputs)
    ck = checkpoint.save(residual, tmp_path / "two.pt")
    rom = training.train(
        _cfg(tmp_path, level="beddoes-leishman", secondary=str(ck), strategy="residual"), quiet=True
    ).rom
    assert rom.secondary.secondary is not None and "CN_low" not in rom.base_names()
    m = mv.parse(TEST, rom.condition).sample(rom.dt_s)
    ub = rom.base_inputs(m, rom.condition)
    two = residual.predict(TEST, warn=False)[list(rom.outputs)].to_numpy()
    np.testing.assert_array_equal(fusion.low_fidelity(rom.secondary, [ub], names=rom.base_names())[0], two)
    ref = rom.predict(TEST, warn=False)[list(rom.outputs)].to_numpy()
    d = rom.y_norm.inverse(rom.net.rollout_fast(rom.u_norm(fusion.augment([ub], [two])[0][None]), None))[0]
    np.testing.assert_allclose(ref, two + d, rtol=0, atol=1e-12)
    assert _every_path(rom, TEST, tmp_path) <= 1e-10


def test_the_strategy_survives_the_checkpoint_and_old_checkpoints_fuse_by_inputs(residual, tmp_path):
    back = checkpoint.load(checkpoint.save(residual, tmp_path / "r.pt"))
    assert back.strategy == "residual"
    np.testing.assert_array_equal(
        back.predict(TEST, warn=False)[["CN", "Cm"]].to_numpy(),
        residual.predict(TEST, warn=False)[["CN", "Cm"]].to_numpy(),
    )
    d = checkpoint.to_dict(residual)
    del d["strategy"]  # a checkpoint written before fusion strategies
    assert checkpoint.from_dict(d).strategy == "inputs"


def test_warm_start_begins_as_the_secondary_and_ends_a_plain_rom(low):
    tmp, sec = low
    ck = checkpoint.save(sec, tmp / "low_ws.pt")
    cfg = _cfg(tmp, level="beddoes-leishman", secondary=str(ck), strategy="warm-start", n_centers=20, n_lags=2)
    cond, dt = sec.condition, sec.dt_s
    tr = load_sources(cfg["data"]["train"], cond, dt, tmp / "cache", "t")
    va = load_sources(cfg["data"]["validation"], cond, dt, tmp / "cache", "v")
    t = Trainer(cfg, tr, va, None, sec)
    # the secondary's architecture and normalisers, whatever the config asked for
    assert (t.net.n_centers, t.net.n_lags) == (sec.net.n_centers, sec.net.n_lags)
    np.testing.assert_array_equal(t.rom.u_norm.mean, sec.u_norm.mean)
    as_is, _, _ = t.validate()  # the copied network, on the expensive level's validation motion
    t.initialise()
    torch.testing.assert_close(t.net.rbf.centers, sec.net.rbf.centers, rtol=0, atol=0)
    t2 = Trainer(cfg, tr, va, None, sec)
    rom = t2.fit().rom
    assert rom.secondary is None and not rom.fused  # nothing of the cheap level runs at prediction
    # fine-tuned on the expensive data: far better there than the copy (measured: 0.0467 -> 0.00068)
    assert t2.best_score < 0.1 * as_is
    # a primary that sees other channels than the secondary cannot start as its copy
    other = _cfg(tmp, level="beddoes-leishman", secondary=str(ck), strategy="warm-start", memory=[2.0], rbf_lags=0)
    with pytest.raises(ConfigError, match="same inputs and outputs"):
        Trainer(other, tr, va, None, sec)


def test_fusion_stages_chain_roms_of_the_config_as_checkpoints_chained_by_hand(tmp_path):
    # fusion.stages: 3 is the config's ROM with, as its secondary, the same config of 2 stages,
    # whose secondary is the ROM of the data alone; trained one by one through checkpoints the
    # same three ROMs give the same loads
    cfg = _cfg(tmp_path, level="beddoes-leishman")
    cfg["fusion"]["stages"] = 3
    rom = training.train(cfg, tmp_path / "run", quiet=True).rom
    assert rom.secondary.secondary is not None and rom.secondary.secondary.secondary is None
    assert (tmp_path / "run" / "secondary" / "secondary" / "best.pt").is_file()
    assert checkpoint.load(tmp_path / "run" / "best.pt").secondary.secondary is not None
    prev = None
    for k in (1, 2, 3):
        step = _cfg(tmp_path, level="beddoes-leishman", secondary=prev)
        prev = str(checkpoint.save(training.train(step, quiet=True).rom, tmp_path / f"stage{k}.pt"))
    by_hand = checkpoint.load(prev)
    np.testing.assert_allclose(
        rom.predict(TEST, warn=False)[["CN", "Cm"]].to_numpy(),
        by_hand.predict(TEST, warn=False)[["CN", "Cm"]].to_numpy(),
        rtol=0,
        atol=1e-10,
    )
    two = training.previous_stage(cfg)
    assert (two["name"], two["fusion"]["stages"]) == ("x_stage2", 2)
    assert training.previous_stage(two)["name"] == "x_stage1"


@pytest.mark.parametrize("bad", [0, 17, 2.5, True, "two"])
def test_fusion_stages_is_a_whole_number_of_roms(tmp_path, bad):
    from rbfnet import config

    with pytest.raises(ConfigError, match="fusion.stages"):
        config.resolve({"fusion": {"stages": bad}})
    # a cascade needs no secondary: its first stage fuses by inputs with nothing, the later ones as asked
    assert config.resolve({"fusion": {"stages": 2, "strategy": "residual"}})["fusion"]["stages"] == 2
