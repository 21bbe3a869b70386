"""Probes of the stall ROM (issue 15): changes measured before they enter the package.

Each probe starts from the ROM of ``configs/stall.yaml`` (Gaussians of the motion's history, a
linear feedback of the past loads, the head solved for the free-run error of whole training
maneuvers: ``rbfnet.response``) and changes one thing, scored as ``scripts/stall_study.py`` scores
its variants: the validation score that chooses (mean envelope NRMSE of the free runs on the
validation maneuvers), the free run on the training maneuvers, and on the ten held-out stall
motions. The probes:

- ``filtered``: the output-error head over the Gaussians *and* first-order lags of them,
  phi_f[r] = e phi_f[r - 1] + (1 - e) phi[r], e = exp(-ds / tau): every feature gets dynamics of
  its own (the B-L vortex lift is a lag of a nonlinear function of the flow), and the free run
  stays linear in the head, so the solve stays exact.
- ``varpro``: the centres and widths moved by Adam on the training free-run error with the head
  re-solved exactly at every step (variable projection; by the envelope theorem the gradient is
  the loss's at the solved head). The teacher phase does the same on the one-step error.
- ``broad``: twelve more training maneuvers (harmonic pitch and plunge, Schroeder sweeps and a mix
  at angles, amplitudes and frequencies none of the held-out motions has).
- ``differences``: the memory channels given to the Gaussians as differences of successive lags
  (alpha_e - a_0.5, a_0.5 - a_1, ...), each standardised: the shape of the recent past at the
  scale of the angle itself, where the lags alone differ from alpha_e by a fraction of its spread.
- ``weighted``: more centres where the residual is largest. The k-means that places the centres
  (before the teacher phase moves them) weighs each training sample by the one-step residual of a
  linear fit of the loads on the regressor (the part the Gaussians are there to explain):
  w = (1 - beta) + beta e / mean(e), e = (sum_o (r_o / std r_o)^2)^power.
- ``gated``: memory channels that say how long the angle has stood above a threshold: first-order
  lags (time constant tau, semichords) of s = sigmoid((|alpha_e| - alpha_c) / w), beside the six
  lags of alpha_e, in the Gaussians' inputs and the linear term. A step of |alpha_e| across alpha_c
  gives 1 - exp(-t / tau): a clock of the time since stall onset, as the B-L vortex clock starts
  when the lagged normal force crosses its critical value, known from the motion alone.
- ``oracle``: the head given what no user's data carry, the truth's hidden B-L states at each
  step (f'', the vortex clock tau_v capped at 15 semichords, the vortex lift CN_v): Gaussians of
  them (ORACLE_CENTRES k-means centres, widths as section 3's), the states themselves and, in
  ``oracle-alpha``, those Gaussians times alpha_e, beside the chosen model's features. How close a
  ROM of this kind gets once it knows the state of the flow: what a state estimate would be worth.
  ``physics`` and ``physics-alpha``: the same with the states of the B-L model of the printed
  table (``constants: published``: T_vl, T_f, T_p, T_v 13-43 % off the truth's calibrated ones): a
  state estimate a user could compute beside the ROM, for milliseconds a maneuver.
- ``physics-inputs``: those states of the B-L model of the printed table as three more input
  channels (after the memory), simulated on each motion at the ROM step: the Gaussians see them
  and the package's trainer fits the ROM as configured (teacher phase, output-error phase), the
  trainer's own head scored. Since measured here it is a setting of the package (``model.states:
  beddoes-leishman``, :mod:`rbfnet.aero.states`), which this probe now trains; ``stall-physics``
  is ``configs/stall_physics.yaml``: the same with the config's state model (f' and CN' too), in two stages, the
  centres chosen on validation with the states (``benchmarks/stall_peers.py --states``), trained
  with six validation maneuvers across the stall envelope and scored here on the probes' three.
- ``ensemble``: the free runs of the chosen model trained from three seeds, averaged: what of the
  error is the seed's (variance), and what every seed makes alike (the model class and the data);
  the cascade's ensemble is section 5's.

The free run of a head over any features z is y = y_hom + H * (z Theta), H the feedback loop's
impulse response (computed once per maneuver) and * a convolution (FFT), so the design matrix of
the output-error solve, and its gradient, cost one FFT per maneuver. ``--out`` rewrites the
section between the markers of ``reports/stall.md`` (``scripts/stall_study.py`` keeps it). About
11 minutes on 2 idle cores (the report says how long it took).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import stall_study  # noqa: E402  (the held-out motions, as the study loads them)

from rbfnet import config, inputs, rbf, response, trainer, training  # noqa: E402
from rbfnet.aero.states import TAU_V_CAP_SEMICHORDS  # noqa: E402
from rbfnet.atomic import write_section  # noqa: E402
from rbfnet.conditions import Condition  # noqa: E402
from rbfnet.data.source import load_sources  # noqa: E402

BEGIN, END = stall_study.PROBES_BEGIN, stall_study.PROBES_END
RIDGES = (1e-7, 1e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3)
FILTERS = ((2.0,), (1.0, 4.0), (2.0, 8.0))
#: the probe ``weighted``: (beta, power) of the sample weights
WEIGHTINGS = ((0.9, 1.0), (0.99, 0.5))
#: the probe ``gated``: per set, (threshold alpha_c (deg), time constant tau (semichords)) of each
#: channel; the sigmoid's width is GATE_WIDTH_DEG. The taus differ from the six plain lags' (a
#: memory list may not repeat one)
GATES = (
    ((13.0, 2.5), (13.0, 6.0)),
    ((11.0, 3.0), (15.0, 5.0)),
    ((11.0, 1.5), (11.0, 5.0), (13.0, 2.5), (13.0, 6.0), (15.0, 3.0), (15.0, 10.0)),
)
GATE_WIDTH_DEG = 1.0
#: the probe ``oracle``: Gaussians of the truth's hidden states
ORACLE_CENTRES = 300
#: the probe ``ensemble``: the seeds of its members
ENSEMBLE_SEEDS = (0, 1, 2)
#: the probe ``broad``: none of these (angle, amplitude, frequency) is a held-out motion's
BROAD = [
    ("stall_harm_pitch_9_0p8", "harmonic-pitch:alpha0_deg=9,amp_deg=9,freq_hz=0.8,duration_s=3"),
    ("stall_harm_pitch_13_2", "harmonic-pitch:alpha0_deg=13,amp_deg=5,freq_hz=2,duration_s=2"),
    ("stall_harm_pitch_11_4", "harmonic-pitch:alpha0_deg=11,amp_deg=8,freq_hz=4,duration_s=1.5"),
    ("stall_harm_pitch_7_1p2", "harmonic-pitch:alpha0_deg=7,amp_deg=11,freq_hz=1.2,duration_s=2.5"),
    ("stall_harm_pitch_12_6", "harmonic-pitch:alpha0_deg=12,amp_deg=6,freq_hz=6,duration_s=1"),
    ("stall_harm_pitch_14_1", "harmonic-pitch:alpha0_deg=14,amp_deg=5,freq_hz=1,duration_s=2"),
    ("stall_harm_plunge_10_1p5", "harmonic-plunge:alpha0_deg=10,amp_m=0.35,freq_hz=1.5,duration_s=2"),
    ("stall_harm_plunge_13_2p5", "harmonic-plunge:alpha0_deg=13,amp_m=0.25,freq_hz=2.5,duration_s=1.5"),
    ("stall_harm_plunge_9_5", "harmonic-plunge:alpha0_deg=9,amp_m=0.3,freq_hz=5,duration_s=1"),
    ("stall_schroeder_12_slow", "schroeder-pitch:alpha0_deg=12,amp_deg=6,n_freq=8,period_s=2,duration_s=3"),
    ("stall_schroeder_8_fast", "schroeder-pitch:alpha0_deg=8,amp_deg=9,n_freq=6,period_s=1,duration_s=2"),
    (
        "stall_mix_harm",
        "harmonic-pitch:alpha0_deg=11,amp_deg=5,freq_hz=1.2,duration_s=2+harmonic-plunge:amp_m=0.2,freq_hz=2.5,duration_s=2",
    ),
]


class Probe:
    """One trained ROM with its maneuvers prepared for exact output-error solves.

    Per maneuver: the network's input part ``ui`` (T - 1, (n + lead) m) and the Gaussians' share of
    it, the feedback loop's impulse response H[j] (p, p) (y[r + 1 + j] from a unit drive at r, in
    the FFT domain), the steady start's response and the loads.
    """

    def __init__(self, rom, hists: dict[str, list], ds: float):
        self.rom, self.net, self.ds = rom, rom.net, ds  # ds: semichords a ROM step
        self.n, self.p, self.K = self.net.n_lags, self.net.n_out, self.net.n_centers
        self.env = np.array([rom.envelope[o] for o in rom.outputs])
        # each output's error in envelope units, as the validation score counts it
        self.cw = torch.as_tensor(rom.y_norm.std / self.env)
        self.ly = response._feedback(self.net, self.cw).detach()
        self.runs = {k: [self._prepare(u, y) for u, y in zip(*_uy(rom, h))] for k, h in hists.items()}
        # the held-out pitch oscillations: the motions of the target's peak CN error
        self.pitch = np.array([stall_study._pitch_oscillation(str(h.meta.get("maneuver", ""))) for h in hists["held"]])
        #: run -> (T - 1, E) more feature columns (the probe ``oracle``), or None
        self.extra = None

    def _prepare(self, u: np.ndarray, y: np.ndarray) -> dict:
        n = self.n
        u_t, yn = torch.as_tensor(self.rom.u_norm(u)), torch.as_tensor(self.rom.y_norm(y))
        # the steady past: n - 1 copies of u[0] in front, as the rollout pads; row r drives y[r + 1]
        up = torch.cat([u_t[:1].expand(n - 1, -1), u_t])[None]  # (1, T + n - 1, m)
        with torch.no_grad():
            ui = self.net._input_part(up)[0]  # (T - 1, (n + lead) m)
        T = len(yn)
        unit = torch.zeros(T, 1)
        unit[0] = 1.0
        # [j, o, i]: output o, j + 1 steps after a unit drive of output i (the loop from rest)
        H = response.loop_responses(self.ly, unit, n)[1:].transpose(1, 2)  # (T, p, p)
        hom = response.steady_response(self.ly, yn[0], T, n)
        target = ((yn[1:] - hom[1:]) * self.cw).reshape(-1)  # ((T - 1) p,)
        return dict(
            ui=ui, ur=ui[:, : self.net._ru], Hf=torch.fft.rfft(H, n=2 * T, dim=0), T=T, hom=hom, y=y, target=target
        )

    def features(self, run: dict, taus=()) -> torch.Tensor:
        """(T - 1, F) z: the Gaussians, their lags at ``taus`` (semichords), the input lags, 1."""
        phi = self.net.rbf(run["ur"])  # (T - 1, K)
        parts = [phi]
        if taus:
            # the lags as inputs.lag makes them (a steady start: each holds phi[0]); no gradient
            # flows through them (only the centres' probe, without lags, differentiates)
            parts += [torch.as_tensor(_lag(phi.detach().numpy(), math.exp(-self.ds / tau))) for tau in taus]
        if self.extra is not None:
            parts.append(self.extra(run))
        return torch.cat([*parts, run["ui"], torch.ones_like(run["ui"][:, :1])], dim=1)

    def design(self, run: dict, z: torch.Tensor) -> torch.Tensor:
        """((T - 1) p, p F) the free run's response to each feature driving each output, weighted."""
        T, p = run["T"], self.p
        Zf = torch.fft.rfft(z, n=2 * T, dim=0)  # (nf, F)
        # y[r + 1] = sum_j H[j] g[r - j]: a causal convolution, the first T - 1 rows of the circular one
        R = torch.fft.irfft(run["Hf"][:, :, :, None] * Zf[:, None, None, :], n=2 * T, dim=0)[: T - 1]
        return (R * self.cw[None, :, None, None]).reshape((T - 1) * p, -1)  # rows (r, out), columns (in, F)

    def normal(self, taus=()) -> tuple[torch.Tensor, torch.Tensor]:
        G = b = None
        with torch.no_grad():
            for run in self.runs["train"]:
                A = self.design(run, self.features(run, taus))
                g, r = A.T @ A, A.T @ run["target"]
                G, b = (g, r) if G is None else (G + g, b + r)
        return G, b

    def errors(self, split: str, theta: torch.Tensor, taus=()) -> np.ndarray:
        """(runs, 3) envelope NRMSE of CN, Cm and the peak |CN error| of each free run."""
        out = []
        with torch.no_grad():
            for run in self.runs[split]:
                g = self.design(run, self.features(run, taus)) @ theta.T.reshape(-1)
                yn = torch.cat([run["hom"][:1], g.reshape(-1, self.p) / self.cw + run["hom"][1:]])
                pred, y = self.rom.y_norm.inverse(yn.numpy()), run["y"]
                e = pred - y
                out.append([*(np.sqrt((e**2).mean(0)) / self.env), np.abs(e[:, 0]).max()])
        return np.asarray(out)

    def head(self, taus=()) -> tuple[torch.Tensor, float]:
        """The output-error head over the features, its ridge chosen on validation: (Theta, ridge)."""
        G, b = self.normal(taus)
        best = (math.inf, None, None)
        for lam in RIDGES:
            th = response.solve(G, b, lam, G.shape[0] // self.p)
            score = float(self.errors("validation", th, taus)[:, :2].mean())
            if score < best[0]:
                best = (score, th, lam)
        return best[1], best[2]

    def row(self, name: str, what: str, theta: torch.Tensor, fit_s: float, taus=()) -> dict:
        v, t, h = (self.errors(s, theta, taus) for s in ("validation", "train", "held"))
        return {
            "variant": name,
            "change": what,
            "validation": float(v[:, :2].mean()),
            "train_CN": t[:, 0].mean(),
            "train_Cm": t[:, 1].mean(),
            "mean_CN": h[:, 0].mean(),
            "mean_Cm": h[:, 1].mean(),
            "max_CN": h[:, 0].max(),
            "max_Cm": h[:, 1].max(),
            "peak_CN": h[:, 2].max(),
            "peak_pitch": h[self.pitch, 2].max(),
            "fit_s": fit_s,
        }


def _lag(x: np.ndarray, e: float) -> np.ndarray:
    """(T, K) -> (T, K) first-order lags f[r] = e f[r - 1] + (1 - e) x[r], f[0] = x[0], per column."""
    from scipy.signal import lfilter

    return lfilter([1.0 - e], [1.0, -e], x, axis=0, zi=e * x[:1])[0]


def _uy(rom, hists):
    s = rom.sequences(hists)
    return s.u, s.y


def _train(cfg_path: str, over: list[str]):
    cfg = config.load(cfg_path, over)
    t0 = time.perf_counter()
    res = training.train(cfg, quiet=True)
    return cfg, res, time.perf_counter() - t0


def _hists(cfg: dict, cache: str) -> dict[str, list]:
    cond, dt = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"])
    test, gen = stall_study._histories(cfg)
    return {
        "train": load_sources(cfg["data"]["train"], cond, dt, cache, "data.train"),
        "validation": load_sources(cfg["data"]["validation"], cond, dt, cache, "data.validation"),
        "held": test + gen,
    }


def _probe(cfg, res, cache: str) -> Probe:
    c = Condition(**cfg["condition"])
    return Probe(res.rom, _hists(cfg, cache), 2 * c.velocity_mps * float(cfg["data"]["dt_s"]) / c.chord_m)


def varpro(pr: Probe, steps: int, lr: float, ridge: float, every: int):
    """Adam on the centres and widths for the training free-run error, the head solved at each step.

    Yields (step, head, seconds) every ``every`` steps, the network's centres (moved in place) at
    that step while the caller scores them.
    """
    net = pr.net
    params = [net.rbf.centers, net.rbf.log_beta]
    for q in params:
        q.requires_grad_(True)
    opt = torch.optim.Adam(params, lr=lr)
    t0 = time.perf_counter()
    for step in range(1, steps + 1):
        G, b = pr.normal()
        th = response.solve(G, b, ridge, G.shape[0] // pr.p).T.reshape(-1)
        opt.zero_grad()
        for run in pr.runs["train"]:
            # the loss at the solved head: its gradient in the centres is the projected loss's
            r = pr.design(run, pr.features(run)) @ th - run["target"]
            (r**2).sum().backward()
        opt.step()
        if step % every == 0:
            for q in params:
                q.requires_grad_(False)
            G, b = pr.normal()
            yield step, response.solve(G, b, ridge, G.shape[0] // pr.p), time.perf_counter() - t0
            for q in params:
                q.requires_grad_(True)
    for q in params:
        q.requires_grad_(False)


_LAG = inputs.lag


def _differences(angle: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """The probe ``differences``: (T, J) angle - a_1, a_1 - a_2, ... of the memory lags (rad)."""
    a = _LAG(angle, gains)
    return np.concatenate([angle[:, None], a[:, :-1]], axis=1) - a


def gate(angle: np.ndarray, threshold: float, width: float) -> np.ndarray:
    """The probe ``gated``'s nonlinearity: (T,) angle (rad) -> (T,) sigmoid((|angle| - threshold) / width)
    in (0, 1), threshold and width in rad."""
    # the two branches of the logistic keep exp's argument <= 0 (no overflow far from the threshold)
    z = (np.abs(angle) - threshold) / width
    ez = np.exp(-np.abs(z))
    return np.where(z >= 0, 1.0 / (1.0 + ez), ez / (1.0 + ez))


@contextlib.contextmanager
def gated_memory(n_plain: int, gates):
    """While open, :func:`rbfnet.inputs.lag` makes the first ``n_plain`` memory channels as it does
    (lags of the angle) and the rest lags of :func:`gate` (angle): ``gates`` a sequence of
    (threshold (deg), tau (semichords)), one a channel past the plain ones, in the order of the
    config's memory list (whose gains carry the taus)."""

    def lag(angle: np.ndarray, gains: np.ndarray) -> np.ndarray:
        if len(gains) != n_plain + len(gates):
            raise ValueError(f"gated_memory: {len(gains)} memory gains for {n_plain} + {len(gates)} channels")
        g = [
            _LAG(gate(angle, math.radians(c), math.radians(GATE_WIDTH_DEG)), gains[n_plain + j : n_plain + j + 1])
            for j, (c, _) in enumerate(gates)
        ]
        return np.concatenate([_LAG(angle, gains[:n_plain]), *g], axis=1)  # (T, n_plain + len(gates))

    inputs.lag = lag
    try:
        yield
    finally:
        inputs.lag = _LAG


def averaged(runs: list[list[np.ndarray]]) -> list[np.ndarray]:
    """The probe ``ensemble``: per motion, the mean of the members' free runs; ``runs[i][j]`` member
    i's (time, p) free run of motion j."""
    return [np.mean([member[j] for member in runs], axis=0) for j in range(len(runs[0]))]


def free_run_row(name: str, what: str, roms: list, hists: dict[str, list], fit_s: float) -> dict:
    """A row of the probes' table for the mean of the free runs of ``roms``, each with its trainer's
    head (one ROM: its own free runs)."""
    s = {}
    for split, h in hists.items():
        preds = averaged([stall_study.free_runs(r, h) for r in roms])
        s[split] = stall_study.free_run_errors(roms[0], h, preds)
    v, t, held = s["validation"], s["train"], s["held"]
    return {
        "variant": name,
        "change": what,
        "validation": float((v["nrmse_CN"].mean() + v["nrmse_Cm"].mean()) / 2),
        "train_CN": t["nrmse_CN"].mean(),
        "train_Cm": t["nrmse_Cm"].mean(),
        "mean_CN": held["nrmse_CN"].mean(),
        "mean_Cm": held["nrmse_Cm"].mean(),
        "max_CN": held["nrmse_CN"].max(),
        "max_Cm": held["nrmse_Cm"].max(),
        "peak_CN": held["peak_CN"].max(),
        "peak_pitch": held.loc[held["pitch"], "peak_CN"].max(),
        "fit_s": fit_s,
    }


def hidden_states(
    pr: Probe, hists: dict[str, list], cond: Condition, sim_dt: float, dt: float, constants: str = "calibrated"
) -> None:
    """Store in each of ``pr``'s runs, as ``S`` (T - 1, 3), the B-L truth's f'', min(tau_v, 15) and
    CN_v at r + 1 (row r drives y[r + 1]), re-simulated from the maneuver (checked against the data);
    with ``constants`` "published", the states of the B-L model of the printed table instead (a
    physics model a user can run beside the ROM, whose time constants are not the truth's)."""
    for split, hs in hists.items():
        for run, h in zip(pr.runs[split], hs):
            st = stall_study.bl_states(str(h.meta["maneuver"]), cond, sim_dt, dt, constants)
            T = run["T"]
            if len(st["CN"]) < T:
                raise SystemExit(f"{h.meta['maneuver']}: the re-simulated run is shorter than the data")
            if constants == "calibrated" and not np.allclose(st["CN"][:T], run["y"][:, 0], atol=1e-9):
                raise SystemExit(f"{h.meta['maneuver']}: the re-simulated truth does not match the data")
            S = np.stack(
                [st["f2"][:T], np.minimum(st["tau_v"][:T], TAU_V_CAP_SEMICHORDS), st["cn_v"][:T]], -1
            )  # (T, 3)
            run["S"] = S[1:]


def oracle_basis(S: np.ndarray, k: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """(mu, sd, centres (k, 3), widths (k,)) of Gaussians of the states S (N, 3), standardised:
    k-means++ centres, each width twice its mean distance to the three nearest others (section 3's)."""
    mu, sd = S.mean(0), S.std(0) + 1e-12
    c = rbf.kmeans_pp((S - mu) / sd, k, seed=seed)
    d2 = ((c[:, None] - c[None]) ** 2).sum(-1)  # (k, k)
    np.fill_diagonal(d2, np.inf)
    return mu, sd, c, 2.0 * np.sqrt(np.sort(d2, 1)[:, :3].mean(1))


def oracle_columns(S: np.ndarray, basis, angle: torch.Tensor | None = None) -> torch.Tensor:
    """(T - 1, k + 3 [+ k]): the Gaussians of the states S (T - 1, 3), the standardised states, and
    with ``angle`` (T - 1, 1) the Gaussians times it."""
    mu, sd, c, w = basis
    Z = (S - mu) / sd
    D = (Z * Z).sum(1)[:, None] - 2 * Z @ c.T + (c * c).sum(1)  # (T - 1, k) squared distances
    psi = torch.as_tensor(np.exp(-np.maximum(D, 0.0) / w**2))
    parts = [psi, torch.as_tensor(Z)] + ([psi * angle] if angle is not None else [])
    return torch.cat(parts, dim=1)


def weighted_kmeans(x: np.ndarray, w: np.ndarray, k: int, seed: int = 0, lloyd_steps: int = 10) -> np.ndarray:
    """k-means++ seeding with P(pick j) proportional to w_j d_j^2, then Lloyd steps to the weighted
    means of the clusters: (N, D) points, (N,) weights > 0 -> (k, D) centres. With equal weights it
    is the seeding and the steps of :func:`rbfnet.rbf.kmeans_pp` (drawn from other random numbers)."""
    x, w = np.asarray(x, dtype=float), np.asarray(w, dtype=float)
    if w.shape != (len(x),) or not np.all(w > 0):
        raise ValueError(f"weighted_kmeans: need {len(x)} positive weights, got shape {w.shape}")
    rng = np.random.default_rng(seed)
    c = np.empty((k, x.shape[1]))
    c[0] = x[rng.choice(len(x), p=w / w.sum())]
    d2 = ((x - c[0]) ** 2).sum(1)
    for i in range(1, k):
        q = w * d2
        c[i] = x[rng.choice(len(x), p=q / q.sum())] if q.sum() > 0 else x[rng.integers(len(x))]
        d2 = np.minimum(d2, ((x - c[i]) ** 2).sum(1))
    for _ in range(lloyd_steps):
        lab = ((x * x).sum(1)[:, None] - 2 * x @ c.T + (c * c).sum(1)[None, :]).argmin(1)
        mass = np.bincount(lab, weights=w, minlength=k)
        sums = np.zeros_like(c)
        np.add.at(sums, lab, x * w[:, None])
        nz = mass > 0  # an empty cluster keeps its centre
        c[nz] = sums[nz] / mass[nz, None]
    return c


def residual_weights(x: np.ndarray, y: np.ndarray, beta: float, power: float) -> np.ndarray:
    """(N,) sample weights w = (1 - beta) + beta e / mean(e) from the regressors x (N, D) and loads
    y (N, p): e = (sum_o (r_o / std r_o)^2)^power, r the residual of the least-squares fit of y on
    [x, 1] (the linear part of the map)."""
    X = np.concatenate([x, np.ones((len(x), 1))], axis=1)
    r = y - X @ np.linalg.lstsq(X, y, rcond=None)[0]
    sd = r.std(0)
    # an output the linear fit holds to round-off has nothing to weigh by; if every output is so
    # held, every sample weighs the same
    held = sd <= 1e-10 * np.abs(y).max(0)
    if held.all():
        return np.ones(len(x))
    e = (((r[:, ~held] / sd[~held]) ** 2).sum(1)) ** power
    return (1.0 - beta) + beta * e / e.mean()


@contextlib.contextmanager
def residual_placement(beta: float, power: float):
    """While open, every trainer places its centres by :func:`weighted_kmeans` with the weights of
    :func:`residual_weights` on its own teacher data (the same rows its k-means sees)."""
    original, kmeans = trainer.Trainer.initialise, rbf.kmeans_pp

    def initialise(self):
        x, y = self.teacher_data()  # (N, D), (N, p)
        w = residual_weights(x.numpy(), y.numpy(), beta, power)

        def placed(xs, k, seed=0, lloyd_steps=10, max_points=20000):
            if len(xs) != len(w):  # kmeans_pp would subsample these rows: the weights would not match
                raise ValueError(f"residual_placement: {len(xs)} rows for {len(w)} weights")
            return weighted_kmeans(xs, w, k, seed, lloyd_steps)

        rbf.kmeans_pp = placed
        try:
            return original(self)
        finally:
            rbf.kmeans_pp = kmeans

    trainer.Trainer.initialise = initialise
    try:
        yield
    finally:
        trainer.Trainer.initialise = original


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def _met(row: dict) -> list[str]:
    """The targets of issue 15 (``stall_study.TARGET``) that a probe's row meets; the peak CN error
    on the held-out pitch oscillations."""
    met = [k for k in ("mean_CN", "mean_Cm", "max_CN", "max_Cm") if row[k] <= stall_study.TARGET[k]]
    return met + (["peak_CN"] if row["peak_pitch"] <= stall_study.TARGET["peak_CN"] else [])


def _span(rows: list[dict], key: str, fmt) -> str:
    """'lo–hi' of ``key`` over ``rows``, each end formatted by ``fmt``."""
    return f"{fmt(min(r[key] for r in rows))}–{fmt(max(r[key] for r in rows))}"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/stall.yaml")
    ap.add_argument("--physics-config", default="configs/stall_physics.yaml", help="the probe stall-physics")
    ap.add_argument("--out", default="reports/stall.md", help="report whose probes section is rewritten")
    ap.add_argument("--varpro-steps", type=int, default=10)
    ap.add_argument("--cache", default=None, help="simulation cache folder (default: a temporary one)")
    args = ap.parse_args(argv)
    torch.set_default_dtype(torch.float64)
    t_start = time.perf_counter()
    tmp = tempfile.TemporaryDirectory()
    cache = args.cache or tmp.name
    base = ["tracking.tensorboard=false", f"data.cache_dir={cache}"]
    rows = []

    cfg, res, fit_s = _train(args.config, base)
    fit_s_chosen = fit_s
    pr = _probe(cfg, res, cache)
    th, ref_lam = pr.head()
    ref = pr.row("chosen", f"the ROM of {args.config}, its head re-solved here (ridge {ref_lam:.0e})", th, fit_s)
    rows.append(ref)
    print(f"chosen: validation {ref['validation']:.4g} (the trainer's: {res.best_score:.4g})", flush=True)
    for taus in FILTERS:
        t0 = time.perf_counter()
        th, lam = pr.head(taus)
        what = f"+ the Gaussians lagged by {', '.join(f'{t:g}' for t in taus)} semichords ({len(taus) + 1} x {pr.K} features; ridge {lam:.0e})"
        rows.append(
            pr.row(f"filtered-{'-'.join(f'{t:g}' for t in taus)}", what, th, fit_s + time.perf_counter() - t0, taus)
        )
        print(rows[-1]["variant"], f"{rows[-1]['validation']:.4g}", flush=True)
    vp = copy.deepcopy(pr)  # its centres move
    for step, th, s in varpro(vp, args.varpro_steps, 3e-3, ref_lam, max(1, args.varpro_steps // 2)):
        what = (
            f"centres and widths by {step} Adam steps (lr 3e-3) on the training free-run error, the head solved at each"
        )
        rows.append(vp.row(f"varpro-{step}", what, th, fit_s + s))
        print(rows[-1]["variant"], f"{rows[-1]['validation']:.4g}", flush=True)

    # more training maneuvers: the config's file and BROAD in one file of the run's folder
    src = ROOT / "configs" / cfg["data"]["train"][0]["maneuvers"]
    man = yaml.safe_load(src.read_text())["maneuvers"] + [{"name": n, "spec": s} for n, s in BROAD]
    broad = Path(tmp.name) / "broad.yaml"
    broad.write_text(yaml.safe_dump({"maneuvers": man}))
    bcfg, bres, fit_s = _train(args.config, base + [f"data.train.0.maneuvers={broad}"])
    bpr = _probe(bcfg, bres, cache)
    th, lam = bpr.head()
    rows.append(bpr.row("broad", f"+ {len(BROAD)} training maneuvers ({len(man)} in all; ridge {lam:.0e})", th, fit_s))
    print("broad", f"{rows[-1]['validation']:.4g}", flush=True)

    inputs.lag = _differences
    try:
        dcfg, dres, fit_s = _train(args.config, base)
        dpr = _probe(dcfg, dres, cache)
        th, lam = dpr.head()
    finally:
        inputs.lag = _LAG
    rows.append(
        dpr.row("differences", f"memory channels as differences of successive lags (ridge {lam:.0e})", th, fit_s)
    )
    print("differences", f"{rows[-1]['validation']:.4g}", flush=True)

    # the first weighting from three seeds: where the centres go moves more with the seed here
    seeded = []  # its rows, one a seed
    for (beta, power), seed in [(WEIGHTINGS[0], s) for s in (0, 1, 2)] + [(w, 0) for w in WEIGHTINGS[1:]]:
        with residual_placement(beta, power):
            wcfg, wres, fit_s = _train(args.config, base + [f"seed={seed}"])
        wpr = _probe(wcfg, wres, cache)
        th, lam = wpr.head()
        e = "squared residual" if power == 1 else f"squared residual to the power {power:g}"
        what = (
            f"centres by k-means with each sample weighted by a linear fit's {e} ({100 * beta:g} % of the "
            f"weight; ridge {lam:.0e})" + (f", seed {seed}" if seed else "")
        )
        rows.append(wpr.row(f"weighted-{beta:g}-{power:g}" + (f"-seed{seed}" if seed else ""), what, th, fit_s))
        if (beta, power) == WEIGHTINGS[0]:
            seeded.append(rows[-1])
        print(rows[-1]["variant"], f"{rows[-1]['validation']:.4g}", flush=True)

    plain = list(cfg["model"]["memory"])
    for gates in GATES:
        taus = plain + [t for _, t in gates]
        with gated_memory(len(plain), gates):
            gcfg, gres, fit_s = _train(args.config, base + [f"model.memory=[{','.join(f'{t:g}' for t in taus)}]"])
            gpr = _probe(gcfg, gres, cache)  # its histories' inputs are made while the patch is open
            th, lam = gpr.head()
        chans = ", ".join(f"{c:g} deg / {t:g}" for c, t in gates)
        what = (
            f"+ {len(gates)} memory channels of sigmoid((abs(alpha_e) - alpha_c) / {GATE_WIDTH_DEG:g} deg) "
            f"lagged by tau (alpha_c / tau: {chans} semichords; ridge {lam:.0e})"
        )
        name = "gated-" + "-".join(sorted({f"{c:g}" for c, _ in gates}, key=float))
        rows.append(gpr.row(name + (f"-x{len(gates)}" if len(gates) > 2 else ""), what, th, fit_s))
        print(rows[-1]["variant"], f"{rows[-1]['validation']:.4g}", flush=True)

    # the oracle: the chosen model's features and the truth's hidden states
    from rbfnet.aero.model import default_step

    cond, dt = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"])
    hists = _hists(cfg, cache)
    sim_dt = float(cfg["data"]["test"][0].get("sim_dt_s") or default_step(cond))
    oracles = []
    for constants, stem, whose in (
        ("calibrated", "oracle", "the truth's hidden states f'', tau_v, CN_v"),
        ("published", "physics", "the hidden states f'', tau_v, CN_v of the B-L model of the printed table"),
    ):
        t0 = time.perf_counter()
        hidden_states(pr, hists, cond, sim_dt, dt, constants)
        basis = oracle_basis(np.concatenate([r["S"] for r in pr.runs["train"]]), ORACLE_CENTRES, int(cfg["seed"]))
        for with_angle in (False, True):
            # run["ui"][:, :1]: u[k + 1]'s first channel, alpha_e (standardised), of the row's step
            pr.extra = lambda run, a=with_angle, b=basis: oracle_columns(run["S"], b, run["ui"][:, :1] if a else None)
            th, lam = pr.head()
            what = (
                f"+ {ORACLE_CENTRES} Gaussians of {whose} and the states"
                + (" and those Gaussians times alpha_e" if with_angle else "")
                + (
                    " (an oracle: no user's data carry them"
                    if constants == "calibrated"
                    else " (no oracle: its time constants are not the truth's"
                )
                + f"; ridge {lam:.0e})"
            )
            rows.append(
                pr.row(stem + ("-alpha" if with_angle else ""), what, th, fit_s_chosen + time.perf_counter() - t0)
            )
            oracles.append(rows[-1])
            print(rows[-1]["variant"], f"{rows[-1]['validation']:.4g}", flush=True)
    pr.extra = None

    # the published B-L model's states as inputs the Gaussians see: the package's setting
    # model.states (configs/stall_physics.yaml is this config with it, or a longer run of its channels)
    _, pres, pfit = _train(args.config, base + ["model.states=beddoes-leishman"])
    what = (
        "+ the hidden states f'', tau_v, CN_v of the B-L model of the printed table as 3 input channels "
        "(the Gaussians see them; model.states), trained as configured; the trainer's head"
    )
    rows.append(free_run_row("physics-inputs", what, [pres.rom], hists, pfit))
    oracles.append(rows[-1])
    print(rows[-1]["variant"], f"{rows[-1]['validation']:.4g}", flush=True)
    # and the package's configuration of it, its centres chosen on validation with the states
    scfg, sres, sfit = _train(args.physics_config, base)
    n_stages, k = len(sres.rom.stages()), sres.rom.net.n_centers
    vfiles = ", ".join(Path(str(v.get("maneuvers", "?"))).name for v in scfg["data"]["validation"])
    st = sres.rom.states
    what = (
        f"{args.physics_config}: the same with the states of {st} ({', '.join(inputs.STATE_CHANNELS[st])}) "
        f"in {n_stages} stage(s) of {k} centres (chosen on validation), "
        f"{'one width per centre and input channel' if sres.rom.net.rbf.width == 'dim' else 'one width per centre'}, trained "
        f"with the validation maneuvers of {vfiles} (scored here on the probes' own)"
    )
    rows.append(free_run_row("stall-physics", what, [sres.rom], hists, sfit))
    oracles.append(rows[-1])
    print(rows[-1]["variant"], f"{rows[-1]['validation']:.4g}", flush=True)

    # the seeds' ensemble of the chosen model (seed 0 is the one above; the cascade's: section 5)
    members, fit_s = [res.rom], fit_s_chosen
    for seed in ENSEMBLE_SEEDS[1:]:
        _, mres, s = _train(args.config, base + [f"seed={seed}"])
        members.append(mres.rom)
        fit_s += s
    seeds = ", ".join(str(s) for s in ENSEMBLE_SEEDS)
    what = f"the free runs of the chosen model from seeds {seeds} averaged (each its trainer's head)"
    rows.append(free_run_row(f"ensemble-{len(members)}", what, members, hists, fit_s))
    ensembles = [(rows[-1], [free_run_row("", "", [m], hists, 0.0) for m in members])]
    print(rows[-1]["variant"], f"{rows[-1]['validation']:.4g}", flush=True)

    lines = [
        BEGIN,
        "## 6. Probes: changes measured before they enter the package",
        "",
        f"Generated by `python scripts/stall_probes.py` ({time.perf_counter() - t_start:.0f} s on this machine); "
        "each probe changes one thing of the chosen model, scored as the variants above (the held-out "
        "motions are the ten of section 1; the validation score chooses).",
        "",
        "| probe | change | validation score | train CN | train Cm | mean CN | mean Cm | max CN | max Cm | peak CN | fit s |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['variant']} | {r['change']} | {r['validation']:.4g} | "
            + " | ".join(_pct(r[k]) for k in ("train_CN", "train_Cm", "mean_CN", "mean_Cm", "max_CN", "max_Cm"))
            + f" | {r['peak_CN']:.3f} | {r['fit_s']:.0f} |"
        )
    better = [r for r in rows[1:] if r["validation"] < ref["validation"]]
    lower = [r for r in rows[1:] if r["train_CN"] < ref["train_CN"]]
    closer = [r for r in lower if r not in better]
    lines += [
        "",
        f"Better than the chosen model on validation ({ref['validation']:.4g}): "
        + (", ".join(f"`{r['variant']}` ({r['validation']:.4g})" for r in better) if better else "none")
        + f". Lower free-run CN error on the training maneuvers than the chosen model's {ref['train_CN'] * 100:.3f} %: "
        + (", ".join(f"`{r['variant']}` ({r['train_CN'] * 100:.3f} %)" for r in lower) if lower else "none")
        + "."
        + (
            f" {len(closer)} of the {len(rows) - 1} probes fit their training maneuvers closer and score no better on "
            "validation: capacity the training maneuvers do not pin down."
            if closer
            else ""
        ),
    ]
    ws, w0 = seeded, seeded[0]["variant"]
    if len(ws) > 1:
        rng = lambda k, f: f"{f(min(r[k] for r in ws))}–{f(max(r[k] for r in ws))}"  # noqa: E731
        lines[-1] += (
            f" `{w0}` from {len(ws)} seeds: validation score {rng('validation', lambda v: f'{v:.4g}')}, held-out "
            f"mean CN {rng('mean_CN', _pct)}, Cm {rng('mean_Cm', _pct)}, peak CN error {rng('peak_CN', lambda v: f'{v:.3f}')} "
            f"(the chosen model's {_pct(ref['mean_CN'])} / {_pct(ref['mean_Cm'])}, {ref['peak_CN']:.3f}; its seeds in section 5)."
        )
    lines[-1] += (
        f" Against issue 15's targets (the chosen model: held-out mean {_pct(ref['mean_CN'])} / "
        f"{_pct(ref['mean_Cm'])}, worst motion {_pct(ref['max_CN'])} / {_pct(ref['max_Cm'])}, peak CN error on "
        f"the pitch oscillations {ref['peak_pitch']:.3f}, {len(_met(ref))} of 5 targets):"
    )
    for o in oracles:
        lines[-1] += (
            f" `{o['variant']}` holds the held-out mean at {_pct(o['mean_CN'])} / "
            f"{_pct(o['mean_Cm'])}, the worst motion at {_pct(o['max_CN'])} / {_pct(o['max_Cm'])}, the peak CN "
            f"error on the pitch oscillations at {o['peak_pitch']:.3f}: {len(_met(o))} of 5 targets"
            + (";" if o is not oracles[-1] else ".")
        )
    for ens, alone in ensembles:
        lines[-1] += (
            f" `{ens['variant']}`: validation score {ens['validation']:.4g}, held-out mean CN {_pct(ens['mean_CN'])}, "
            f"Cm {_pct(ens['mean_Cm'])}, worst motion {_pct(ens['max_CN'])} / {_pct(ens['max_Cm'])}; its "
            f"{len(alone)} members alone {_span(alone, 'validation', lambda v: f'{v:.4g}')}, "
            f"{_span(alone, 'mean_CN', _pct)}, {_span(alone, 'mean_Cm', _pct)}, "
            f"{_span(alone, 'max_CN', _pct)} / {_span(alone, 'max_Cm', _pct)}."
        )
    lines.append(END)
    section = "\n".join(lines)
    print(section)
    write_section(args.out, section, BEGIN, END)


if __name__ == "__main__":
    main()
