"""The stall range, measured: where and why the ROM's free runs miss, and what each change does.

Writes ``reports/stall.md`` (and ``reports/stall/*.png``, ``reports/stall/variants.csv``):

0. The stall ROM now, ``configs/stall_physics.yaml`` (``--physics``; the ROM of section 1 with the
   hidden states of the printed-table B-L model among its inputs, in two stages): the same held-out
   motions and targets, where its error lives (as section 2), and timing or amplitude: around each
   passage of the truth's vortex past the trailing edge, the time shift of the free run that best
   matches the truth and the share of the error it removes (:func:`vortex_timing`).
1. The ROM of ``configs/stall.yaml``, free-run from steady flow with the initial loads, on the
   config's test motions and on the stall generalisation set
   (``configs/maneuvers/stall_generalisation.yaml``): envelope NRMSE (RMSE / training range) and the
   peak CN error per motion, against the targets of issue 15 (its peak-CN target is on the stall
   pitch oscillations, the single harmonic-pitch motions; the peak over all motions is given beside it).
2. Where the error lives. The truth's own state (the B-L vortex clock tau_v and separation point
   f'', re-simulated at the data's simulation step and decimated to the ROM step, checked against
   the loads) splits every sample into attached / trailing-edge flow (tau_v = 0), a leading-edge
   vortex on the chord (0 < tau_v <= T_vl) and after it (tau_v > T_vl); the table gives each
   class's share of the samples and of the squared one-step (teacher-forced) and free-run error.
3. What the sampled data allow. A fixed-centre Gaussian RBF of 600 centres plus a linear term,
   fitted by ridge least squares to the one-step map with every lag in the RBF, for several lag
   orders and with the truth's hidden states (f'', tau_v, the vortex lift) added as if they were
   measurable: the one-step error floor on the training and the held-out motions.
4. The variants tried: the first round's model (``configs/stall_paper.yaml``) rebuilt, this
   round's changes added one at a time, then taken back out of the chosen model one at a time;
   validation score (what the choice is made on), the held-out one-step (teacher-forced) error,
   and the free-run errors on the training and the held-out motions; among them the cascade
   (``configs/stall_cascade.yaml``: a second ROM of the same data with the first one's prediction
   among its inputs).
5. What the seed moves, where the targets stand, and the cascade against the chosen model.
6. Kept as it is: ``scripts/stall_probes.py``'s section (changes measured before they enter the
   package), between its markers.

    python scripts/stall_study.py [--config configs/stall.yaml] [--out reports/stall.md]
                                  [--only round1 chosen ...] [--skip-info] [--physics CONFIG | none]

About 30 minutes on 2 idle cores (most of it the variants; the report says how long it took).
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from rbfnet import aero, config, evaluation, fusion, training
from rbfnet import maneuvers as mv
from rbfnet.conditions import Condition
from rbfnet.data.source import load_sources
from rbfnet.rbf import kmeans_pp
from rbfnet.windowing import regressors

ROOT = Path(__file__).resolve().parents[1]
GENERALISATION = ROOT / "configs" / "maneuvers" / "stall_generalisation.yaml"
#: issue 15's targets (envelope NRMSE, free run from steady flow)
TARGET = {"mean_CN": 0.010, "mean_Cm": 0.015, "max_CN": 0.02, "max_Cm": 0.03, "peak_CN": 0.10}

EIGHT = str(ROOT / "configs" / "maneuvers" / "stall_training.yaml")
CASCADE = str(ROOT / "configs" / "stall_cascade.yaml")
#: the markers of section 6, which scripts/stall_probes.py writes and this script keeps
PROBES_BEGIN, PROBES_END = "<!-- probes:begin -->", "<!-- probes:end -->"
#: this round's changes to the stall ROM, in the order they were made, each as the overrides of
#: configs/stall.yaml that take it back out (the first round's setting)
CHANGES = {
    "14": [f"data.train.0.maneuvers={EIGHT}"],  # the fourteen training maneuvers (the first round had eight)
    "memory": ["model.memory=[]"],  # input memory channels
    "rbf0": ["model.rbf_lags=1"],  # the RBF sees no loads
    "centres": ["model.n_centers=96", "training.width_scale=3.0"],  # more, narrower centres
    "start": ["training.start_weight=30.0"],  # starts weighted as other samples
    "oe": ['training.phases=[{"kind": "teacher"}, {"kind": "free"}]'],  # the output-error phase
}


def _without(*changes: str) -> list[str]:
    """Overrides of configs/stall.yaml that take ``changes`` back out."""
    return [o for c in changes for o in CHANGES[c]]


ROUND1 = _without(*CHANGES)
#: overrides of configs/stall_cascade.yaml for three stages of 200 centres: its second stage, then
#: the whole cascade (two stages) as the secondary of a third
THREE_200 = [
    "model.n_centers=200",
    f"fusion.secondary={CASCADE}",
    "fusion.secondary.model.n_centers=200",
    "fusion.secondary.fusion.secondary.model.n_centers=200",
]

#: the phases of the variants trained through free runs: teacher forcing, then Adam on the free-run
#: error of ``windows`` rollouts of ``horizon`` steps (0: whole maneuvers) from their true first lags
BPTT = (
    "training.phases=[{{kind: teacher}}, {{kind: free, optimizer: adam, epochs: {epochs}, lr: 3.0e-3, "
    "horizons: [{horizon}], windows: {windows}, steps_per_epoch: {steps}}}]"
)

#: name -> (what it changes, overrides of --config); each variant is trained on the same
#: validation motions and scored on the same held-out ones. The first rows rebuild the first
#: round's model and add this round's changes one at a time; the last rows take one change back
#: out of the chosen model (the config as it is) or try what did not help.
VARIANTS = {
    "round1": ("the first round's stall ROM (8 maneuvers; the RBF sees y[k], u[k+1], u[k]; 96 centres)", ROUND1),
    "round1-lags8": ("the same with n = 8 lags (32 ms of memory)", ROUND1 + ["model.n_lags=8"]),
    "round1-dt8ms": ("the same at an 8 ms step (the 4 lags span 32 ms)", ROUND1 + ["data.dt_s=8.0e-3"]),
    "round1-dim": ("the same with anisotropic widths", ROUND1 + ["model.width=dim"]),
    "+14": ("+ the fourteen training maneuvers", _without("memory", "rbf0", "centres", "start", "oe")),
    "+memory": (
        "+ input memory: alpha_e lagged by 0.5, 1, 2, 4, 8, 16 semichords",
        _without("rbf0", "centres", "start", "oe"),
    ),
    "+rbf0": ("+ the RBF sees no loads (rbf_lags = 0: u[k+1] with its memory)", _without("centres", "start", "oe")),
    "+centres": ("+ 600 centres, narrower (width scale 1.5)", _without("start", "oe")),
    "+start": ("+ starts weighted as other samples", _without("oe")),
    "chosen": (
        "+ the output-error phase in place of the L-BFGS free phase: configs/stall.yaml as it is",
        [],
    ),
    "chosen+free": (
        "the chosen model with the L-BFGS free phase (8 epochs) after the output-error phase",
        ['training.phases=[{"kind": "teacher"}, {"kind": "output-error"}, {"kind": "free"}]'],
    ),
    "chosen-1000": ("the chosen model with 1000 centres", ["model.n_centers=1000"]),
    "chosen-8": ("the chosen model on the eight maneuvers", _without("14")),
    "chosen-no-memory": ("the chosen model without memory", _without("memory")),
    "chosen-rbf1": (
        "the chosen model with y[k] in the RBF (rbf_lags = 1; then the L-BFGS free phase)",
        _without("rbf0", "oe"),
    ),
    # a nonlinear state in the loop that the free-run fit trains: y[k] among the Gaussians' inputs,
    # then Adam on the free-run error through whole training maneuvers (backpropagation through time)
    "chosen-bptt": (
        "the chosen model with y[k] in the RBF (rbf_lags = 1), centres, widths and head then trained by Adam "
        "through free runs of whole training maneuvers (300 epochs, lr 3e-3) in place of the output-error solve",
        ["model.rbf_lags=1", BPTT.format(epochs=300, horizon=0, windows=0, steps=1), "training.patience=40"],
    ),
    "chosen-bptt-256": (
        "the same through free runs of 256-step windows (32 a step, 4 steps an epoch, 100 epochs)",
        ["model.rbf_lags=1", BPTT.format(epochs=100, horizon=256, windows=32, steps=4)],
    ),
    "chosen-memory3": ("the chosen model with three memory lags (1, 3, 10 semichords)", ["model.memory=[1,3,10]"]),
    "chosen-lags6": ("the chosen model with n = 6 output and input lags", ["model.n_lags=6"]),
    "chosen-dim": ("the chosen model with anisotropic widths", ["model.width=dim"]),
    "chosen-seeding": (
        "the chosen model with the centres of the k-means++ seeding alone (no Lloyd steps towards the dense attached flow)",
        ["training.lloyd_steps=0"],
    ),
    "chosen-2ms": (
        "the chosen model at a 2 ms step (the memory in semichords, so the same time constants)",
        ["data.dt_s=2.0e-3"],
    ),
    # the same model from other seeds (k-means++, batches): how far the seed alone moves each column
    "chosen-seed1": ("the chosen model, seed 1", ["seed=1"]),
    "chosen-seed2": ("the chosen model, seed 2", ["seed=2"]),
    # two stages (configs/stall_cascade.yaml): the overrides apply to it, each stage's on its own
    "cascade": (
        "two stages of 300 centres: a second ROM of the same data with the first one's prediction among its "
        "inputs, its Gaussians seeing it beside the motion (fusion inputs, Eq. 7): configs/stall_cascade.yaml",
        [],
        CASCADE,
    ),
    "cascade-residual": (
        "the cascade with the second stage learning the first one's error y - y~ (fusion residual)",
        ["fusion.strategy=residual"],
        CASCADE,
    ),
    "cascade-200": (
        "the cascade of two stages of 200 centres",
        ["model.n_centers=200", "fusion.secondary.model.n_centers=200"],
        CASCADE,
    ),
    "cascade-600": (
        "the cascade of two stages of 600 centres",
        ["model.n_centers=600", "fusion.secondary.model.n_centers=600"],
        CASCADE,
    ),
    "cascade-three": (
        "three stages of 300 centres: a third with the cascade's prediction among its inputs",
        [f"fusion.secondary={CASCADE}"],
        CASCADE,
    ),
    # deeper cascades: the config's ROM (300 centres) as the last of N, each stage's Gaussians seeing
    # the previous one's prediction (fusion.stages; two stages of it are `cascade` exactly)
    "cascade-four": (
        "four stages of 300 centres (fusion.stages: 4 on configs/stall.yaml), each with the previous one's prediction "
        "among its inputs",
        ["model.n_centers=300", "fusion.stages=4"],
    ),
    "cascade-five": (
        "five stages of 300 centres (fusion.stages: 5)",
        ["model.n_centers=300", "fusion.stages=5"],
    ),
    "cascade-bptt": (
        "the cascade with y[k] in the second stage's RBF, that stage trained by Adam through free runs of whole "
        "training maneuvers (120 epochs, lr 3e-3)",
        ["model.rbf_lags=1", BPTT.format(epochs=120, horizon=0, windows=0, steps=1)],
        CASCADE,
    ),
    "cascade-equal": (
        "the cascade with every training maneuver weighing the same in total (history_weight equal, both stages)",
        ["training.history_weight=equal", "fusion.secondary.training.history_weight=equal"],
        CASCADE,
    ),
    "cascade-seed1": ("the cascade, seed 1 (both stages)", ["seed=1", "fusion.secondary.seed=1"], CASCADE),
    "cascade-seed2": ("the cascade, seed 2 (both stages)", ["seed=2", "fusion.secondary.seed=2"], CASCADE),
    "cascade-narrow": (
        "the cascade with narrower Gaussians in the second stage (width scale 1.0; the first stage's 1.5)",
        ["training.width_scale=1.0"],
        CASCADE,
    ),
    # three stages at the cascade's cost a step: 3 x 200 Gaussians, as 2 x 300
    "cascade-three-200": ("three stages of 200 centres (as many Gaussians a step as two of 300)", THREE_200, CASCADE),
    "cascade-three-200-seed1": (
        "three stages of 200 centres, seed 1 (every stage)",
        THREE_200 + ["seed=1", "fusion.secondary.seed=1", "fusion.secondary.fusion.secondary.seed=1"],
        CASCADE,
    ),
}
#: the variants that add capacity, data resolution or training to ``chosen``
ADDITIONS = ("chosen+free", "chosen-1000", "chosen-lags6", "chosen-dim", "chosen-seeding", "chosen-2ms")
#: the variants that differ from ``chosen`` only in the seed
SEEDS = ("chosen", "chosen-seed1", "chosen-seed2")
#: the cascade from three seeds, and its sizes
CASCADE_SEEDS = ("cascade", "cascade-seed1", "cascade-seed2")
CASCADE_SIZES = ("cascade-200", "cascade", "cascade-600")
#: cascades of 2, 3, 4, 5 stages of 300 centres
CASCADE_DEPTHS = {"cascade": 2, "cascade-three": 3, "cascade-four": 4, "cascade-five": 5}


def _histories(cfg: dict) -> tuple[list, list]:
    cond, dt = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"])
    cache = cfg["data"]["cache_dir"]
    test = load_sources(cfg["data"]["test"], cond, dt, cache, "data.test")
    gen = load_sources([{"model": "beddoes-leishman", "maneuvers": str(GENERALISATION)}], cond, dt, cache, "gen")
    return test, gen


def _specs(cfg: dict) -> dict[str, str]:
    """name -> maneuver spec of the test and generalisation motions."""
    import yaml

    out = {}
    for path in [ROOT / "configs" / s["maneuvers"] for s in cfg["data"]["test"]] + [GENERALISATION]:
        for m in yaml.safe_load(path.read_text())["maneuvers"]:
            out[m["name"]] = m["spec"]
    return out


def _pitch_oscillation(spec: str) -> bool:
    """A single harmonic pitch oscillation (issue 15's "stall pitch motions" of the peak-CN target)."""
    return spec.startswith("harmonic-pitch:") and "+" not in spec


def free_runs(rom, hists) -> list[np.ndarray]:
    """(time, p) free run of every history from steady flow with its initial loads (inf where it diverges)."""
    seqs = rom.sequences(hists)
    try:
        return rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y])
    except Exception:  # a diverging free run scores as infinitely wrong
        return [np.full_like(y, np.inf) for y in seqs.y]


def free_run_errors(rom, hists, preds: list[np.ndarray] | None = None) -> pd.DataFrame:
    """Per motion: envelope NRMSE of CN and Cm, peak |CN error|, of the free runs ``preds`` (default:
    :func:`free_runs`), and whether the motion is a pitch oscillation (its maneuver spec, from the
    history's header)."""
    seqs = rom.sequences(hists)
    preds = free_runs(rom, hists) if preds is None else preds
    rows = []
    for h, name, p, y in zip(hists, seqs.names, preds, seqs.y):
        r = {"motion": name, "pitch": _pitch_oscillation(str(h.meta.get("maneuver", "")))}
        for j, o in enumerate(rom.outputs):
            r[f"nrmse_{o}"] = evaluation.rmse(p[:, j], y[:, j]) / rom.envelope[o]
        r["peak_CN"] = float(np.abs(p[:, 0] - y[:, 0]).max())
        rows.append(r)
    return pd.DataFrame(rows)


def one_step(rom, seqs) -> list[np.ndarray]:
    """Per motion, (T - n, p) physical teacher-forced errors (every prediction from the true past
    loads); row r is the step k -> k + 1 with k = r + n - 1."""
    net, out, us, ys = rom.net, [], seqs.u, seqs.y
    if rom.fused:
        # a cascade's last stage from the true past of what it learns (y, or y - y~), with the
        # previous stage's free-run prediction y~ among its inputs, as in its free run
        low = fusion.low_fidelity(rom.secondary, seqs.u, names=rom.base_names())
        us, ys = fusion.augment(seqs.u, low), fusion.target(seqs.y, low, rom.residual)
    for u, y in zip(us, ys):
        U = torch.as_tensor(rom.u_norm(u), dtype=rom.dtype)[None]
        Y = torch.as_tensor(rom.y_norm(y), dtype=rom.dtype)[None]
        x, target = regressors(Y, U, net.n_lags, net.lead)  # row r predicts y[r + n]
        with torch.no_grad():
            out.append((net(x) - target)[0].numpy() * rom.y_norm.std)  # (T - n, p) physical
    return out


def one_step_errors(rom, hists) -> np.ndarray:
    """(2,) mean over motions of the teacher-forced (one-step, true lags) envelope NRMSE of CN, Cm."""
    env = np.array([rom.envelope[o] for o in rom.outputs])
    return np.mean([np.sqrt((e**2).mean(0)) / env for e in one_step(rom, rom.sequences(hists))], axis=0)


def bl_states(
    spec: str, cond: Condition, sim_dt: float, dt: float, constants: str = "calibrated"
) -> dict[str, np.ndarray]:
    """The B-L truth's CN, Cm and hidden states at the ROM step (decimated, as the data are); with
    ``constants`` "published", those of the B-L model of the printed table (not the truth)."""
    r = round(dt / sim_dt)
    if not math.isclose(dt / sim_dt, r, rel_tol=1e-9):
        raise SystemExit(f"the ROM step {dt:g} s is not a multiple of the simulation step {sim_dt:g} s")
    m = mv.parse(spec, cond).sample(sim_dt)
    loads = aero.get("beddoes-leishman", constants=constants).simulate([m], cond)
    out = {k: loads.states[k][0, ::r] for k in ("f2", "tau_v", "cn_v")}
    out["CN"], out["Cm"] = loads.CN[0, ::r], loads.Cm[0, ::r]
    return out


def _classes(tau: np.ndarray, tvl: float) -> dict[str, np.ndarray]:
    return {
        "no LE vortex (tau_v = 0)": tau <= 0,
        "vortex on the chord (0 < tau_v <= T_vl)": (tau > 0) & (tau <= tvl),
        "vortex past the trailing edge (tau_v > T_vl)": tau > tvl,
    }


def where_the_error_lives(rom, hists, specs: dict, cond: Condition, sim_dt: float) -> pd.DataFrame:
    """Share of samples and of squared one-step and free-run CN and Cm error per vortex-state class."""
    net, dt = rom.net, rom.dt_s
    tvl = aero.get("beddoes-leishman").params(cond).tvl
    seqs = rom.sequences(hists)
    preds = rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y])
    cls_all, one_all, free_all = [], [], []
    for name, y, p, one in zip(seqs.names, seqs.y, preds, one_step(rom, seqs)):
        st = bl_states(specs[name], cond, sim_dt, dt)
        T = min(len(y), len(st["CN"]))
        if not np.allclose(st["CN"][:T], y[:T, 0], atol=1e-9):
            raise SystemExit(f"{name}: the re-simulated truth does not match the data; cannot align the states")
        n = net.n_lags
        # the state at the predicting instant k = r + n - 1 classifies the step k -> k + 1
        cls_all.append(st["tau_v"][n - 1 : T - 1])
        one_all.append(one[: T - n])
        free_all.append((p - y)[n:T])
    tau = np.concatenate(cls_all)
    one, free = np.concatenate(one_all), np.concatenate(free_all)
    env = np.array([rom.envelope[o] for o in rom.outputs])
    rows = []
    for label, mask in _classes(tau, tvl).items():
        r = {"flow state of the truth": label, "share of samples": mask.mean()}
        for j, o in enumerate(rom.outputs):
            r[f"one-step RMSE {o} (% env)"] = 100 * np.sqrt(np.mean(one[mask, j] ** 2)) / env[j] if mask.any() else 0
            r[f"share of one-step SSE {o}"] = (one[mask, j] ** 2).sum() / (one[:, j] ** 2).sum()
            r[f"share of free-run SSE {o}"] = (free[mask, j] ** 2).sum() / (free[:, j] ** 2).sum()
        rows.append(r)
    return pd.DataFrame(rows)


def vortex_timing(
    y: np.ndarray, p: np.ndarray, tau: np.ndarray, tvl: float, dt: float, shift_s: float = 0.04
) -> pd.DataFrame:
    """The free run ``p`` (T, p) against the truth ``y`` (T, p) around each passage of the truth's
    leading-edge vortex past the trailing edge (its clock ``tau`` (T,) crossing ``tvl``, semichords):
    in the window from 100 ms before to 60 ms after the passage, per channel, the time shift of the
    free run (within +-``shift_s``) that best matches the truth there (ms: negative, the ROM is early:
    p(t + s) matches y(t)), and the share of the window's squared error that shift removes (what
    is timing rather than amplitude). One row per passage and channel."""
    before, after, most = round(0.10 / dt), round(0.06 / dt), round(shift_s / dt)
    events = [k for k in range(1, len(tau)) if tau[k - 1] <= tvl < tau[k]]
    rows = []
    for k in events:
        lo, hi = k - before, k + after + 1
        if lo - most < 0 or hi + most > len(y):  # the shifted window must stay inside the motion
            continue
        for j in range(y.shape[1]):
            err = {s: float(((p[lo + s : hi + s, j] - y[lo:hi, j]) ** 2).sum()) for s in range(-most, most + 1)}
            best = min(err, key=err.get)
            rows.append(
                {
                    "k": k,
                    "channel": j,
                    "shift_ms": 1e3 * best * dt,
                    "timing_share": 1.0 - err[best] / err[0] if err[0] > 0 else 0.0,
                    "sse": err[0],
                }
            )
    return pd.DataFrame(rows, columns=["k", "channel", "shift_ms", "timing_share", "sse"])


def vortex_timing_table(rom, hists, preds, specs: dict, cond: Condition, sim_dt: float) -> pd.DataFrame:
    """Per held-out motion (:func:`vortex_timing`): the passages, per channel the median best shift
    (ms; negative: early) and the share of the windows' squared error the shifts remove, and the
    windows' share of the motion's squared free-run error."""
    seqs = rom.sequences(hists)
    tvl = aero.get("beddoes-leishman").params(cond).tvl
    before, after = round(0.10 / rom.dt_s), round(0.06 / rom.dt_s)
    rows = []
    for name, y, p in zip(seqs.names, seqs.y, preds):
        st = bl_states(specs[name], cond, sim_dt, rom.dt_s)
        T = min(len(y), len(st["tau_v"]))
        ev = vortex_timing(y[:T], p[:T], st["tau_v"][:T], tvl, rom.dt_s)
        near = np.zeros(T, dtype=bool)
        for k in ev["k"].unique():
            near[k - before : k + after + 1] = True
        r = {"motion": name, "passages": ev["k"].nunique(), "samples in the windows": float(near.mean())}
        for j, o in enumerate(rom.outputs):
            e = ev[ev["channel"] == j]
            e2 = (p[:T, j] - y[:T, j]) ** 2
            r[f"{o} shift (ms)"] = float(np.median(e["shift_ms"])) if len(e) else np.nan
            r[f"{o} error removed by it"] = (
                float(1.0 - (e["sse"] * (1 - e["timing_share"])).sum() / e["sse"].sum()) if len(e) else np.nan
            )
            r[f"{o} error in the windows"] = float(e2[near].sum() / e2.sum()) if len(e) else np.nan
        rows.append(r)
    return pd.DataFrame(rows)


def _info_rows(train_specs, held_specs, cond, sim_dt, dt, seed: int) -> pd.DataFrame:
    """One-step error floor of a 600-centre fixed RBF + linear term, by regressor set."""
    from rbfnet import inputs as inp

    def data(spec):
        st = bl_states(spec, cond, sim_dt, dt)
        m = mv.parse(spec, cond).sample(dt)
        T = min(len(m), len(st["CN"]))
        u = inp.compute("effective", m, cond)[:T]
        y = np.stack([st["CN"][:T], st["Cm"][:T]], -1)
        hidden = np.stack([st["f2"][:T], np.minimum(st["tau_v"][:T], 15.0), st["cn_v"][:T]], -1)
        return u, y, hidden

    def rows(u, y, hidden, n, oracle):
        X = []
        for k in range(n - 1, len(u) - 1):  # x_k = [y[k .. k-n+1], u[k+1 .. k-n+1], (hidden[k])]
            parts = [y[k - j] for j in range(n)] + [u[k + 1 - j] for j in range(n + 1)]
            if oracle:
                parts.append(hidden[k])
            X.append(np.concatenate(parts))
        return np.array(X), y[n:]

    tr = [data(s) for s in train_specs]
    te = [data(s) for s in held_specs]
    ytr = np.concatenate([t[1] for t in tr])
    env = ytr.max(0) - ytr.min(0)
    out = []
    for label, n, oracle in (
        ("lags n = 4", 4, False),
        ("lags n = 8", 8, False),
        ("lags n = 16", 16, False),
        ("n = 4 + the truth's f'', tau_v, CN_v", 4, True),
    ):
        Xtr, Ytr = map(np.concatenate, zip(*[rows(*t, n, oracle) for t in tr]))
        mu, sd = Xtr.mean(0), Xtr.std(0) + 1e-12
        Z = (Xtr - mu) / sd
        c = kmeans_pp(Z, 600, seed=seed)
        d2 = ((c[:, None] - c[None]) ** 2).sum(-1)
        np.fill_diagonal(d2, np.inf)
        w = 2.0 * np.sqrt(np.sort(d2, 1)[:, :3].mean(1))

        def feats(Zs, c=c, w=w):
            D = (Zs * Zs).sum(1)[:, None] - 2 * Zs @ c.T + (c * c).sum(1)
            return np.concatenate([np.exp(-np.maximum(D, 0) / w**2), Zs, np.ones((len(Zs), 1))], 1)

        P = feats(Z)
        G = P.T @ P
        W = np.linalg.solve(G + 1e-8 * np.trace(G) / len(G) * np.eye(len(G)), P.T @ Ytr)
        e_tr = np.sqrt(((P @ W - Ytr) ** 2).mean(0)) / env
        e_te = np.array(
            [np.sqrt(((feats((X - mu) / sd) @ W - Y) ** 2).mean(0)) / env for X, Y in (rows(*t, n, oracle) for t in te)]
        )
        out.append(
            {
                "regressor": label,
                "dimension": Z.shape[1],
                "train CN (% env)": 100 * e_tr[0],
                "train Cm (% env)": 100 * e_tr[1],
                "held-out mean CN (% env)": 100 * e_te[:, 0].mean(),
                "held-out mean Cm (% env)": 100 * e_te[:, 1].mean(),
            }
        )
    return pd.DataFrame(out)


def _figure(rom, hists, specs, cond, sim_dt, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seqs = rom.sequences(hists)
    preds = rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y])
    k = len(seqs.names)
    fig, axes = plt.subplots((k + 1) // 2, 2, figsize=(13, 2.6 * ((k + 1) // 2)), squeeze=False)
    for ax, name, y, p in zip(axes.flat, seqs.names, seqs.y, preds):
        st = bl_states(specs[name], cond, sim_dt, rom.dt_s)
        t = np.arange(len(y)) * rom.dt_s
        ax.plot(t, y[:, 0], "k", lw=1.2, label="CN, B-L truth")
        ax.plot(t, p[:, 0], "r--", lw=1.0, label="CN, ROM free run")
        ax.plot(t, p[:, 0] - y[:, 0] + y[:, 0].min() - 0.1, "r", lw=0.6, label="error (offset)")
        ax2 = ax.twinx()
        T = min(len(t), len(st["f2"]))
        ax2.plot(t[:T], st["f2"][:T], "b", alpha=0.35, label="f'' (right)")
        ax2.plot(t[:T], np.minimum(st["tau_v"][:T], 20) / 20, "g", alpha=0.35, label="tau_v / 20 (right)")
        ax2.set_ylim(-0.05, 1.05)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("t (s)", fontsize=8)
    axes.flat[0].legend(loc="upper right", fontsize=7)
    for ax in list(axes.flat)[k:]:
        ax.axis("off")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _motion_table(df: pd.DataFrame) -> list[str]:
    rows = ["| motion | set | CN | Cm | peak CN error |", "|---|---|---|---|---|"]
    rows += [
        f"| {r.motion} | {r.set} | {_pct(r.nrmse_CN)} | {_pct(r.nrmse_Cm)} | {r.peak_CN:.3f} |" for r in df.itertuples()
    ]
    return [*rows, ""]


def _rom_section(title: str, intro: str, df: pd.DataFrame) -> list[str]:
    """A section's head: its title, a sentence, the ROM's held-out motions and its targets line."""
    return [title, "", intro, "", *_motion_table(df), _targets_line(_summary(df)), ""]


def _targets_line(s: dict) -> str:
    met = sum(s[k] <= TARGET[k] for k in TARGET)
    return (
        f"Mean CN {_pct(s['mean_CN'])} (target {_pct(TARGET['mean_CN'])}), Cm {_pct(s['mean_Cm'])} "
        f"(target {_pct(TARGET['mean_Cm'])}); worst motion CN {_pct(s['max_CN'])} (target "
        f"{_pct(TARGET['max_CN'])}), Cm {_pct(s['max_Cm'])} (target {_pct(TARGET['max_Cm'])}); peak CN error "
        f"on the pitch oscillations {s['peak_CN']:.3f} (target {TARGET['peak_CN']:.2f}; on all motions "
        f"{s['peak_CN_all']:.3f}). Targets met: {met} of {len(TARGET)}."
    )


def _fit_sentence(var: pd.DataFrame) -> str:
    """What the one-step and training columns say (computed, per variant)."""
    v = var.set_index("variant")
    amp = v["mean CN"] / v["one-step CN"]
    chain = [k for k in ("round1", "+14", "+memory", "+rbf0", "+centres", "+start", "chosen") if k in v.index]
    parts = (
        [
            "Step by step, held-out mean CN / Cm: "
            + ", ".join(f"`{k}` {_pct(v.loc[k, 'mean CN'])} / {_pct(v.loc[k, 'mean Cm'])}" for k in chain)
            + "."
        ]
        if chain
        else []
    )
    parts += [
        f"A free run multiplies the one-step CN error by {amp.min():.1f} to {amp.max():.1f} "
        f"(held-out means; Cm {(v['mean Cm'] / v['one-step Cm']).min():.1f} to "
        f"{(v['mean Cm'] / v['one-step Cm']).max():.1f})."
    ]
    for a, b in (
        ("round1", "chosen"),
        ("+14", "+memory"),
        ("+memory", "+rbf0"),
        ("+start", "chosen"),
        ("chosen-rbf1", "chosen"),
    ):
        if a in v.index and b in v.index:
            parts.append(
                f"`{a}` -> `{b}`: one-step CN {_pct(v.loc[a, 'one-step CN'])} -> {_pct(v.loc[b, 'one-step CN'])}, "
                f"free run {_pct(v.loc[a, 'mean CN'])} -> {_pct(v.loc[b, 'mean CN'])} "
                f"(x{amp[a]:.1f} -> x{amp[b]:.1f})."
            )
    under = int((var["train CN"] >= 0.8 * var["mean CN"]).sum())
    parts.append(
        f"In {under} of {len(var)} variants the free run on the training motions is at least 80 % of the held-out "
        f"one (train CN {_pct(var['train CN'].min())}–{_pct(var['train CN'].max())} against "
        f"{_pct(var['mean CN'].min())}–{_pct(var['mean CN'].max())} held out)."
    )
    return " ".join(parts)


def _seed_lines(var: pd.DataFrame, results: dict) -> list[str]:
    """The spread of the chosen model over seeds, and the variants that beat it on validation by
    more than that spread (computed)."""
    v = var.set_index("variant")
    sv = v.loc[list(SEEDS)]
    val_lo, val_hi = sv["validation score"].min(), sv["validation score"].max()
    per = pd.concat([results[k][2].set_index("motion")["nrmse_Cm"].rename(k) for k in SEEDS], axis=1)
    spread = per.max(axis=1) - per.min(axis=1)
    wide = spread.idxmax()
    out = [
        f"The chosen model from seeds 0, 1 and 2 (`{'`, `'.join(SEEDS)}`): validation score "
        f"{val_lo:.4g}–{val_hi:.4g}, held-out mean CN {_pct(sv['mean CN'].min())}–{_pct(sv['mean CN'].max())}, "
        f"mean Cm {_pct(sv['mean Cm'].min())}–{_pct(sv['mean Cm'].max())}, worst motion Cm "
        f"{_pct(sv['max Cm'].min())}–{_pct(sv['max Cm'].max())}. The seed moves `{wide}` most: its Cm "
        f"{_pct(per.loc[wide].min())}–{_pct(per.loc[wide].max())}"
        + (
            " (10 Hz, above the training maneuvers' 8 Hz: there the Gaussians extrapolate)"
            if wide == "stall_gen_pitch_10hz"
            else ""
        )
        + "; a held-out difference between two variants smaller than these ranges is what the seed alone does.",
        "",
    ]
    others = v.drop(index=list(SEEDS))
    better = others[others["validation score"] < val_lo]
    if len(better):
        out.append(
            "Better on validation than every seed of the chosen model: "
            + "; ".join(
                f"`{k}` ({r['validation score']:.4g}; held-out mean {_pct(r['mean CN'])} / {_pct(r['mean Cm'])}, "
                f"worst {_pct(r['max CN'])} / {_pct(r['max Cm'])})"
                for k, r in better.iterrows()
            )
            + "."
        )
    fit = v.loc["chosen"]
    adds = [k for k in ADDITIONS if k in v.index]
    cm_range = sv["mean Cm"].max() - sv["mean Cm"].min()
    within = [k for k in adds if abs(v.loc[k, "mean Cm"] - fit["mean Cm"]) <= cm_range]
    low = v["train Cm"].idxmin()
    out += [
        "",
        f"The chosen model's free run misses on the very maneuvers it was fitted to (train CN {_pct(fit['train CN'])}, "
        f"Cm {_pct(fit['train Cm'])}, against {_pct(fit['mean CN'])} / {_pct(fit['mean Cm'])} held out); the lowest "
        f"training Cm of the table is {_pct(v.loc[low, 'train Cm'])} (`{low}`). Of the {len(adds)} variants that add "
        f"to the chosen model ({', '.join(f'`{k}`' for k in adds)}), {len(within)} move its held-out mean Cm by no "
        f"more than the seed does ({_pct(cm_range)}). What limits it is the "
        "model class the output-error solve needs: the Gaussians see the motion's history alone and the loads "
        "enter through a fixed linear loop, so the vortex moment (the vortex lift, a state, times a centre of "
        "pressure set by the vortex clock) must be a static function of the input memory."
        + (
            " The cascade (below) gives the Gaussians of a second stage a state of the flow, the first stage's "
            "prediction, which the first stage computes from the motion alone, so each stage's head is still one "
            "exact output-error solve."
            if "cascade" in v.index
            else ""
        )
        + _bptt_sentence(v, results),
    ]
    return out


#: the variants with a nonlinear state in the loop trained through free runs
BPTT_VARIANTS = ("chosen-bptt", "chosen-bptt-256", "cascade-bptt")


def _bptt_sentence(v: pd.DataFrame, results: dict) -> str:
    """What a nonlinear state in the loop trained through free runs does (computed), or that it is untried."""
    runs = [k for k in BPTT_VARIANTS if k in v.index]
    if not runs:
        return (
            " Untried here: a nonlinear state in the loop that the free-run fit trains (the Gaussians seeing the "
            "fed-back loads, trained through whole free runs: variants "
            + ", ".join(f"`{k}`" for k in BPTT_VARIANTS)
            + ")."
        )
    ref = "cascade" if "cascade" in v.index else "chosen"

    def one(k: str) -> str:
        r, df = v.loc[k], results[k][2]
        worst = df.loc[df["nrmse_CN"].idxmax()]
        return (
            f"`{k}` {r['validation score']:.4g} (held-out mean {_pct(r['mean CN'])} / {_pct(r['mean Cm'])}, worst CN "
            f"{_pct(worst['nrmse_CN'])} on `{worst['motion']}`; {r['fit s']:.0f} s)"
        )

    better = [k for k in runs if v.loc[k, "validation score"] < v.loc[ref, "validation score"]]
    return (
        " A nonlinear state in the loop that the free-run fit trains: the Gaussians see y[k] (`rbf_lags: 1`) and "
        "Adam trains the centres, widths and head by backpropagation through free runs. Validation score "
        + "; ".join(one(k) for k in runs)
        + f", against `{ref}`'s {v.loc[ref, 'validation score']:.4g} ({_pct(v.loc[ref, 'mean CN'])} / "
        f"{_pct(v.loc[ref, 'mean Cm'])}, {v.loc[ref, 'fit s']:.0f} s): "
        + (
            f"none scores better than `{ref}`."
            if not better
            else "better than it: " + ", ".join(f"`{k}`" for k in better) + "."
        )
    )


def _cascade_lines(var: pd.DataFrame, results: dict, hists=None, held_runs=None) -> list[str]:
    """The cascade against the chosen model: its seeds, sizes, strategies, a third stage and the mean
    of its seeds' free runs ``held_runs[name]`` on ``hists`` (the held-out histories; computed)."""
    v = var.set_index("variant")
    if not {"cascade", "chosen"} <= set(v.index):
        return []
    c, ch = v.loc["cascade"], v.loc["chosen"]
    s = _summary(results["cascade"][2])
    met = sum(s[k] <= TARGET[k] for k in TARGET)
    per_c = results["cascade"][2].set_index("motion")
    per_ch = results["chosen"][2].set_index("motion")
    wins = {o: int((per_c[f"nrmse_{o}"] < per_ch[f"nrmse_{o}"]).sum()) for o in ("CN", "Cm")}

    def arrow(col: str, pct: bool = True) -> str:
        f = _pct if pct else (lambda x: f"{x:.4g}")
        return f"{f(ch[col])} -> {f(c[col])}"

    out = [
        f"`cascade` (`configs/stall_cascade.yaml`) against `chosen`: validation score {arrow('validation score', False)}; "
        f"held-out mean CN {arrow('mean CN')}, Cm {arrow('mean Cm')}; worst motion CN {arrow('max CN')}, "
        f"Cm {arrow('max Cm')}; peak CN error (pitch oscillations) {ch['peak CN']:.3f} -> {c['peak CN']:.3f}; free run on the training "
        f"motions CN {arrow('train CN')}, Cm {arrow('train Cm')}; trained in {c['fit s']:.0f} s (both stages). Its CN "
        f"error is lower than the chosen model's on {wins['CN']} of {len(per_c)} held-out motions, its Cm error on "
        f"{wins['Cm']}. Targets met: {met} of {len(TARGET)}.",
    ]
    seeds = [k for k in CASCADE_SEEDS if k in v.index]
    if len(seeds) > 1:
        sv, cv = v.loc[seeds], v.loc[[k for k in SEEDS if k in v.index]]
        out.append(
            f"From {len(seeds)} seeds (`{'`, `'.join(seeds)}`): validation score {sv['validation score'].min():.4g}–"
            f"{sv['validation score'].max():.4g}, held-out mean CN {_pct(sv['mean CN'].min())}–{_pct(sv['mean CN'].max())}, "
            f"Cm {_pct(sv['mean Cm'].min())}–{_pct(sv['mean Cm'].max())} (the chosen model's seeds: "
            f"{cv['validation score'].min():.4g}–{cv['validation score'].max():.4g}, "
            f"{_pct(cv['mean CN'].min())}–{_pct(cv['mean CN'].max())}, {_pct(cv['mean Cm'].min())}–{_pct(cv['mean Cm'].max())})."
        )
    sizes = [k for k in CASCADE_SIZES if k in v.index]
    if len(sizes) > 1:
        out.append(
            "Two stages of "
            + ", ".join(
                f"{k.split('-')[1] if '-' in k else 300} centres score {v.loc[k, 'validation score']:.4g}"
                for k in sizes
            )
            + " on validation (held-out mean Cm "
            + ", ".join(_pct(v.loc[k, "mean Cm"]) for k in sizes)
            + ")."
        )
    depths = [k for k in CASCADE_DEPTHS if k in v.index]
    if len(depths) > 2:
        d = v.loc[depths]
        out.append(
            "By depth (stages of 300 centres): "
            + ", ".join(f"{CASCADE_DEPTHS[k]} stages (`{k}`) score {d.loc[k, 'validation score']:.4g}" for k in depths)
            + " on validation; held-out mean CN "
            + ", ".join(_pct(x) for x in d["mean CN"])
            + ", Cm "
            + ", ".join(_pct(x) for x in d["mean Cm"])
            + "; worst motion CN "
            + ", ".join(_pct(x) for x in d["max CN"])
            + "; peak CN error on the pitch oscillations "
            + ", ".join(f"{x:.3f}" for x in d["peak CN"])
            + f"; free run on the training motions CN {_pct(d['train CN'].iloc[0])} -> {_pct(d['train CN'].iloc[-1])}, "
            f"Cm {_pct(d['train Cm'].iloc[0])} -> {_pct(d['train Cm'].iloc[-1])}."
        )
    for k, what in (
        ("cascade-residual", "The second stage learning the first one's error (`cascade-residual`)"),
        *([] if len(depths) > 2 else [("cascade-three", "A third stage (`cascade-three`)")]),
        ("cascade-narrow", "The second stage with narrower Gaussians (`cascade-narrow`)"),
        ("cascade-three-200", "The cascade of three stages of 200 centres (`cascade-three-200`)"),
        ("cascade-three-200-seed1", "Its seed 1 (`cascade-three-200-seed1`)"),
        ("cascade-equal", "Every training maneuver weighing the same in total (`cascade-equal`)"),
    ):
        if k in v.index:
            out.append(
                f"{what} scores {v.loc[k, 'validation score']:.4g} on validation, held-out mean "
                f"{_pct(v.loc[k, 'mean CN'])} / {_pct(v.loc[k, 'mean Cm'])}."
            )
    if hists is not None and all(k in results for k in CASCADE_SEEDS):
        # the mean of the seeds' free runs: what of the error the seed alone puts there averages out
        mean_run = [np.mean(r, axis=0) for r in zip(*(held_runs[k] for k in CASCADE_SEEDS))]
        a = _summary(free_run_errors(results["cascade"][1].rom, hists, mean_run))
        sv = v.loc[list(CASCADE_SEEDS)]
        out.append(
            f"The mean of the {len(CASCADE_SEEDS)} seeds' free runs (an ensemble, at {len(CASCADE_SEEDS)} times the "
            f"cost a step) is off by a held-out mean of {_pct(a['mean_CN'])} in CN and {_pct(a['mean_Cm'])} in Cm "
            f"(worst motion {_pct(a['max_CN'])} / {_pct(a['max_Cm'])}, peak CN error on the pitch oscillations "
            f"{a['peak_CN']:.3f}), against the seeds' {_pct(sv['mean CN'].min())}–{_pct(sv['mean CN'].max())} and "
            f"{_pct(sv['mean Cm'].min())}–{_pct(sv['mean Cm'].max())}: "
            + (
                "the error the cascade leaves is the same from every seed, not what the seed puts there."
                if a["mean_CN"] > 0.9 * sv["mean CN"].min() and a["mean_Cm"] > 0.9 * sv["mean Cm"].min()
                else "averaging removes a share of it."
            )
        )
    return [" ".join(out), "", *_would_lines(v)]


def _would_lines(v: pd.DataFrame) -> list[str]:
    """Where the mean targets stand against the fit of the training maneuvers (computed): how the
    held-out error follows the training free run across the variants, and what training free run
    the targets would need at the held-out / training ratio of the variant best on validation."""
    if len(v) < 3:
        return []
    rho = {o: v[f"train {o}"].corr(v[f"mean {o}"], method="spearman") for o in ("CN", "Cm")}
    best = v["validation score"].idxmin()
    ratio = {o: v.loc[best, f"mean {o}"] / v.loc[best, f"train {o}"] for o in ("CN", "Cm")}
    need = {o: TARGET[f"mean_{o}"] / ratio[o] for o in ("CN", "Cm")}
    low = {o: v[f"train {o}"].idxmin() for o in ("CN", "Cm")}
    short = [o for o in ("CN", "Cm") if v.loc[low[o], f"train {o}"] > need[o]]
    return [
        "### What would reach the mean targets",
        "",
        f"Across the {len(v)} variants the held-out mean error follows the free run on each variant's own training "
        f"maneuvers (Spearman rank correlation CN {rho['CN']:.2f}, Cm {rho['Cm']:.2f}). The best on validation, "
        f"`{best}`, is off by {ratio['CN']:.2f} times (CN) and {ratio['Cm']:.2f} times (Cm) as much on the held-out "
        f"motions as on its training maneuvers; at those ratios the mean targets ({_pct(TARGET['mean_CN'])} / "
        f"{_pct(TARGET['mean_Cm'])}) need a training free run of {_pct(need['CN'])} / {_pct(need['Cm'])}. The lowest of "
        f"any variant: CN {_pct(v.loc[low['CN'], 'train CN'])} (`{low['CN']}`), Cm {_pct(v.loc[low['Cm'], 'train Cm'])} "
        f"(`{low['Cm']}`). "
        + (
            "No variant fits its training maneuvers that closely in "
            + " or ".join(short)
            + f": reaching the targets needs a model that fits the training maneuvers closer than any here while "
            f"generalising as `{best}` does."
            if short
            else "Some variant fits its training maneuvers that closely in both: the gap is its generalisation."
        ),
        "",
    ]


def _ms(x: float) -> str:
    return f"{x:+.0f} ms" if np.isfinite(x) else "-"


def _physics_lines(path, physics, results, held_runs, specs, cond, sim_dt, figdir, out) -> list[str]:
    """Section 0: the stall ROM with a physics model's states on the same held-out motions, where
    its error lives, and when its moment stalls come against the truth's (the ROM of section 1 beside it)."""
    res, df, fit_s, runs, hists, pcfg = physics
    rom = res.rom
    s = _summary(df)
    val = ", ".join(f"`{Path(v['maneuvers']).name}`" for v in pcfg["data"]["validation"])
    lines = _rom_section(
        f"## 0. The stall ROM now: {path}",
        f"{len(rom.stages())} stage(s) reading the hidden states of the B-L model "
        + (
            f"with its constants fitted on the training loads (`model.states_fit`: {', '.join(rom.state_constants)}) "
            if rom.state_constants
            else "of the printed table "
        )
        + f"(`model.states: {rom.states}`); fit in {fit_s:.0f} s, validation score {res.best_score:.4g} on its "
        f"own validation set ({val}; the variants of section 4 are scored on `configs/stall.yaml`'s).",
        df,
    )
    if "chosen" in results:
        c = _summary(results["chosen"][2])
        lines += [
            f"The ROM of section 1 (`configs/stall.yaml`, no states) on the same motions: mean CN "
            f"{_pct(c['mean_CN'])} -> {_pct(s['mean_CN'])}, Cm {_pct(c['mean_Cm'])} -> {_pct(s['mean_Cm'])}; worst motion "
            f"CN {_pct(c['max_CN'])} -> {_pct(s['max_CN'])}, Cm {_pct(c['max_Cm'])} -> {_pct(s['max_Cm'])}; peak CN "
            f"error on the pitch oscillations {c['peak_CN']:.3f} -> {s['peak_CN']:.3f}.",
            "",
        ]
    fig = figdir / "free_runs_physics.png"
    _figure(rom, hists, specs, cond, sim_dt, fig)
    tab = where_the_error_lives(rom, hists, specs, cond, sim_dt)
    on = tab.iloc[1:]
    lines += [
        f"![free runs, with states]({fig.relative_to(out.parent)})",
        "",
        "Where its error lives (as section 2 classifies the samples):",
        "",
        evaluation.to_markdown(tab.set_index("flow state of the truth"), floatfmt=".3g"),
        "",
        f"While a leading-edge vortex is active ({_pct(on['share of samples'].sum())} of the samples) it makes "
        f"{_pct(on['share of free-run SSE CN'].sum())} of its squared free-run CN error and "
        f"{_pct(on['share of free-run SSE Cm'].sum())} of its Cm error.",
        "",
    ]
    vt = vortex_timing_table(rom, hists, runs, specs, cond, sim_dt)
    lines += [
        "Timing or amplitude: around each passage of the truth's leading-edge vortex past the trailing "
        "edge (its clock crossing T_vl; the moment stall), from 100 ms before to 60 ms after, the time "
        "shift of the free run within +-40 ms that best matches the truth there (median over the "
        "motion's passages; negative: the ROM is early), the share of the windows' squared error that "
        "the shifts remove (what is timing, not amplitude) and the windows' share of the motion's "
        "squared free-run error (beside their share of its samples):",
        "",
        evaluation.to_markdown(vt.set_index("motion"), floatfmt=".3g"),
        "",
    ]
    ok = vt[vt["passages"] > 0]
    if len(ok):
        parts = []
        for o in rom.outputs:
            early = ok[ok[f"{o} shift (ms)"] < 0]
            parts.append(
                f"{o} early on {len(early)} of {len(ok)} motions (median shift {_ms(float(ok[f'{o} shift (ms)'].median()))}), "
                f"the shifts removing {_pct(float(ok[f'{o} error removed by it'].median()))} of the windows' error "
                f"(median), the windows holding {_pct(float(ok[f'{o} error in the windows'].median()))} of it"
            )
        sentence = f"Over the {len(ok)} motions with passages: " + "; ".join(parts) + "."
        if "chosen" in results:
            ct = vortex_timing_table(results["chosen"][1].rom, hists, held_runs["chosen"], specs, cond, sim_dt)
            ct = ct[ct["passages"] > 0]
            sentence += (
                " The ROM of section 1 on the same passages: "
                + "; ".join(
                    f"{o} median shift {_ms(float(ct[f'{o} shift (ms)'].median()))}, "
                    f"{_pct(float(ct[f'{o} error removed by it'].median()))} of the windows' error removed"
                    for o in rom.outputs
                )
                + "."
            )
        lines += [sentence, ""]
    return lines


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def _summary(df: pd.DataFrame) -> dict[str, float]:
    return {
        "mean_CN": df["nrmse_CN"].mean(),
        "mean_Cm": df["nrmse_Cm"].mean(),
        "max_CN": df["nrmse_CN"].max(),
        "max_Cm": df["nrmse_Cm"].max(),
        # issue 15's target is on the stall pitch motions; the peak over every motion beside it
        "peak_CN": df.loc[df["pitch"], "peak_CN"].max(),
        "peak_CN_all": df["peak_CN"].max(),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/stall.yaml")
    ap.add_argument("--out", default="reports/stall.md")
    ap.add_argument("--only", nargs="+", choices=list(VARIANTS), help="variants to train (default: all)")
    ap.add_argument("--skip-info", action="store_true", help="leave out the one-step floor study (section 3)")
    ap.add_argument("--cache", default=None, help="simulation cache folder (default: a temporary one)")
    ap.add_argument(
        "--physics",
        default="configs/stall_physics.yaml",
        help="the stall ROM with a physics model's states, section 0 ('none' leaves it out)",
    )
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    import tempfile

    tmp = tempfile.TemporaryDirectory()
    cache = args.cache or tmp.name
    base = ["tracking.tensorboard=false", f"data.cache_dir={cache}"]
    cfg = config.load(args.config, base)
    cond = Condition(**cfg["condition"])
    from rbfnet.aero.model import default_step

    sim_dt = float(cfg["data"]["test"][0].get("sim_dt_s") or default_step(cond))
    specs = _specs(cfg)
    out = Path(args.out)
    figdir = out.with_suffix("")

    results = {}
    held_runs = {}  # name -> its free runs of the held-out motions (the seed mean of section 5 reads them)
    for name in args.only or list(VARIANTS):
        what, over, *own = VARIANTS[name]  # a third item: the variant's own config file
        vcfg = config.load(own[0] if own else args.config, base + over)
        t0 = time.perf_counter()
        res = training.train(vcfg, quiet=True)
        fit_s = time.perf_counter() - t0
        test, gen = _histories(vcfg)
        held_runs[name] = free_runs(res.rom, test + gen)
        df = free_run_errors(res.rom, test + gen, held_runs[name])
        df["set"] = ["test"] * len(test) + ["generalisation"] * len(gen)
        # the same free runs on the motions it was trained on: an under-fitted model misses these too
        train_h = load_sources(vcfg["data"]["train"], cond, float(vcfg["data"]["dt_s"]), cache, "data.train")
        fit_df = free_run_errors(res.rom, train_h)
        one = one_step_errors(res.rom, test + gen)
        results[name] = (what, res, df, fit_s, fit_df, one)
        s = _summary(df)
        print(
            f"{name:10s} val {res.best_score:.4g}  train CN {_pct(fit_df['nrmse_CN'].mean())}  "
            f"mean CN {_pct(s['mean_CN'])} Cm {_pct(s['mean_Cm'])}  "
            f"max CN {_pct(s['max_CN'])} Cm {_pct(s['max_Cm'])}  peak CN {s['peak_CN']:.3f}  ({fit_s:.0f} s)",
            flush=True,
        )

    physics = None
    if args.physics != "none":
        pcfg = config.load(args.physics, base)
        t0 = time.perf_counter()
        res = training.train(pcfg, quiet=True)
        fit_s = time.perf_counter() - t0
        test, gen = _histories(pcfg)
        runs = free_runs(res.rom, test + gen)
        df = free_run_errors(res.rom, test + gen, runs)
        df["set"] = ["test"] * len(test) + ["generalisation"] * len(gen)
        physics = (res, df, fit_s, runs, test + gen, pcfg)
        print(f"physics    val {res.best_score:.4g}  ({fit_s:.0f} s)", flush=True)

    lines = [
        "# The stall range: where the ROM misses, and why",
        "",
        f"Generated by `python scripts/stall_study.py` ({time.perf_counter() - t_start:.0f} s on this machine; "
        f"{platform.machine()}, torch {torch.__version__}). Config `{args.config}` (B-L level, M = "
        f"{cond.mach:g}, {cfg['data']['dt_s'] * 1e3:g} ms step); held-out motions: the config's test set and "
        f"`{GENERALISATION.relative_to(ROOT)}`. Errors are free runs from steady flow with the initial loads, "
        "as envelope NRMSE (RMSE / range of the training loads).",
        "",
    ]
    if physics is not None:
        lines += _physics_lines(args.physics, physics, results, held_runs, specs, cond, sim_dt, figdir, out)
    if "chosen" in results:
        what, res, df, fit_s, _, _ = results["chosen"]
        lines += _rom_section(
            "## 1. The ROM of configs/stall.yaml",
            f"Trained in {fit_s:.0f} s; validation score {res.best_score:.4g}.",
            df,
        )
        if "round1" in results:
            r1 = _summary(results["round1"][2])
            lines += [
                f"The first round's stall ROM (`round1` below) on the same motions: mean CN {_pct(r1['mean_CN'])}, "
                f"Cm {_pct(r1['mean_Cm'])}; worst motion {_pct(r1['max_CN'])} / {_pct(r1['max_Cm'])}; peak CN error "
                f"{r1['peak_CN']:.3f} on the pitch oscillations ({r1['peak_CN_all']:.3f} on all motions).",
                "",
            ]
        test, gen = _histories(cfg)
        fig = figdir / "free_runs.png"
        _figure(res.rom, test + gen, specs, cond, sim_dt, fig)
        lines += [f"![free runs]({fig.relative_to(out.parent)})", ""]
        tab = where_the_error_lives(res.rom, test + gen, specs, cond, sim_dt)
        on = tab.iloc[1:]
        lines += [
            "## 2. Where the error lives",
            "",
            "Every held-out sample classified by the truth's leading-edge vortex clock tau_v "
            f"(T_vl = {aero.get('beddoes-leishman').params(cond).tvl:g} semichords):",
            "",
            evaluation.to_markdown(tab.set_index("flow state of the truth"), floatfmt=".3g"),
            "",
            f"While a leading-edge vortex is active ({_pct(on['share of samples'].sum())} of the samples) the ROM "
            f"makes {_pct(on['share of one-step SSE CN'].sum())} of its squared one-step CN error and "
            f"{_pct(on['share of free-run SSE CN'].sum())} of its squared free-run CN error "
            f"(Cm: {_pct(on['share of one-step SSE Cm'].sum())} and {_pct(on['share of free-run SSE Cm'].sum())}).",
            "",
        ]
    if not args.skip_info:
        import yaml

        def spec_list(path):
            return [m["spec"] for m in yaml.safe_load(Path(path).read_text())["maneuvers"]]

        train_specs = [s for src in cfg["data"]["train"] for s in spec_list(ROOT / "configs" / src["maneuvers"])]
        info = _info_rows(train_specs, list(specs.values()), cond, sim_dt, float(cfg["data"]["dt_s"]), cfg["seed"])
        lines += [
            "## 3. What the sampled data allow",
            "",
            "A fixed-centre RBF of 600 k-means centres (every lag in the RBF) plus a linear term, fitted by ridge "
            "to the one-step map; error of the one-step prediction from true lags:",
            "",
            evaluation.to_markdown(info.set_index("regressor"), floatfmt=".3g"),
            "",
        ]
        best_tr = info["train CN (% env)"].min()
        worst_tr = info["train CN (% env)"].max()
        plain4 = info.iloc[0]
        held = info["held-out mean CN (% env)"].to_numpy()
        oracle = info.iloc[-1]
        lines += [
            f"The training one-step CN error stays between {best_tr:.3g} % and {worst_tr:.3g} % of the envelope "
            f"whatever the memory; given the truth's hidden states as inputs it moves from {plain4['train CN (% env)']:.3g} % "
            f"to {oracle['train CN (% env)']:.3g} %. What limits the one-step map (from the true past loads) is not missing "
            "memory but its sharpness at the vortex events (onset, shedding, the jump of the vortex moment when the "
            "clock restarts), which fall between samples. In a free run the past loads are the ROM's own: there the "
            "input memory pays (section 4)."
            + (
                " More lags add dimensions and lose on the held-out motions "
                f"({', '.join(f'{v:.3g} %' for v in held[:3])} for n = 4, 8, 16)."
                if all(np.diff(held[:3]) > 0)
                else ""
            ),
            "",
        ]
    if results:
        rows = []
        for name, (what, res, df, fit_s, fit_df, one) in results.items():
            s = _summary(df)
            rows.append(
                {
                    "variant": name,
                    "change": what,
                    "validation score": res.best_score,
                    "one-step CN": one[0],
                    "one-step Cm": one[1],
                    "train CN": fit_df["nrmse_CN"].mean(),
                    "train Cm": fit_df["nrmse_Cm"].mean(),
                    "mean CN": s["mean_CN"],
                    "mean Cm": s["mean_Cm"],
                    "max CN": s["max_CN"],
                    "max Cm": s["max_Cm"],
                    "peak CN": s["peak_CN"],
                    "fit s": fit_s,
                }
            )
        var = pd.DataFrame(rows)
        figdir.mkdir(parents=True, exist_ok=True)
        var.to_csv(figdir / "variants.csv", index=False)
        best = var.loc[var["validation score"].idxmin()]
        lines += [
            "## 4. What each change does",
            "",
            'Same validation and held-out motions; the choice is made on the validation score. "one-step" is the '
            'teacher-forced error on the held-out motions (every prediction from the true past loads), "train" the '
            'free run on the variant\'s own training motions, "mean" and "max" the free runs on the held-out ones, '
            '"peak CN" the largest |CN error| on the held-out pitch oscillations (the target\'s motions).',
            "",
            evaluation.to_markdown(var.set_index("variant"), floatfmt=".3g"),
            "",
            *(
                [
                    f"Not run for this report (`--only`): {', '.join(f'`{v}`' for v in VARIANTS if v not in results)}.",
                    "",
                ]
                if len(results) < len(VARIANTS)
                else []
            ),
            _fit_sentence(var),
            "",
            f"Best on validation: `{best['variant']}` ({best['validation score']:.4g}, "
            f"{best['fit s']:.0f} s to train). On the held-out motions:",
            "",
            *_motion_table(results[best["variant"]][2]),
            _targets_line(_summary(results[best["variant"]][2])),
            "",
        ]
        if all(k in results for k in SEEDS):
            lines += ["## 5. What the seed moves, and where the targets stand", "", *_seed_lines(var, results), ""]
        if "cascade" in results:
            test, gen = _histories(cfg)
            lines += ["### The cascade", "", *_cascade_lines(var, results, test + gen, held_runs)]
    # section 6 is scripts/stall_probes.py's: kept as it is, between its markers
    old = out.read_text() if out.is_file() else ""
    if PROBES_BEGIN in old and PROBES_END in old:
        lines += ["", old[old.index(PROBES_BEGIN) : old.index(PROBES_END) + len(PROBES_END)]]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out} ({time.perf_counter() - t_start:.0f} s)")
    tmp.cleanup()


if __name__ == "__main__":
    sys.exit(main())
