"""Probe (issues 15 and 17): is the fixed linear loop on the past loads what limits the ROM?

An LPV NARX schedules the output-lag part of the linear term by one input channel s
(standardised), so that the loop's poles move with it:

    y[k+1] = F(x[k]) + sum_{j=1..q} s[k+1]^j L_j y_hist[k],   y_hist[k] = (y[k], ..., y[k-n+1]),

with s[k+1] the channel in the newest input lag (the regressor's u[k + lead]). The L_j join the
head: the ridge fits of the initialisation and of variable projection solve them with the rest,
and the free-run phase moves them by gradient. The probe patches ``rbfnet.problem.NARX`` with a
subclass whose free runs are a plain torch loop, so it trains and predicts more slowly. Scheduling
by M has since become the package's ``model.linear_order`` (the whole linear term, input lags
too, in the C kernel, ``rbfnet.response`` and the exports); scheduling by any other channel is
only here.

Two studies, each against ``--order 0`` (the package's NARX) run the same way:

- ``--study mach``: ``configs/mach_sweep_euler.yaml`` (indicial, trained at M = 0.2-0.5), s = M,
  scored as ``scripts/mach_study.py`` scores the Mach-sweep ROM: mean free-run RMSE per test Mach
  number and regime. The loop of the compressible indicial model has Mach-dependent poles (the
  non-circulatory lags), which the fixed loop cannot follow.
- ``--study stall``: ``configs/stall.yaml`` with ``--channel`` (alpha_e or one of its memory
  channels) as s, its output-error phase replaced by a free L-BFGS phase (the exact solve
  assumes the fixed loop), scored as ``scripts/stall_study.py`` scores its variants: the
  validation score that would choose, and the envelope NRMSE of the held-out stall motions. The
  separation and vortex states of Beddoes-Leishman have time constants that change with the flow.

Each run takes 2-6 minutes on one core; the figures print. ``--all --out reports/lpv_probe.md``
runs every probe of :data:`ALL`, two at a time (``make lpv``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch
from torch import nn

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import stall_study  # noqa: E402  (the held-out stall motions and their scores)

from rbfnet import config, inputs, narx, problem, training  # noqa: E402
from rbfnet.atomic import write_text  # noqa: E402
from rbfnet.conditions import Condition  # noqa: E402
from rbfnet.data.source import load_sources  # noqa: E402
from rbfnet.rom import PredictionDiverged  # noqa: E402


def lpv_class(order: int, col: int) -> type:
    """A NARX subclass whose output-lag linear term is scheduled by input channel ``col`` to ``order``."""

    class LPV(narx.NARX):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self.order, self.col, self.ny = order, col, self.n_lags * self.n_out
            self.lpv = nn.Parameter(torch.zeros(self.n_out, order * self.ny))  # (p, q n p): [L_1 ... L_q]

        def _scheduled(self, x: torch.Tensor) -> torch.Tensor:
            """(..., D) regressors -> (..., q n p): y_hist s^j, j = 1 ... q."""
            s = x[..., self.ny + self.col : self.ny + self.col + 1]  # (..., 1): u[k + lead]'s channel
            return torch.cat([x[..., : self.ny] * s**j for j in range(1, self.order + 1)], dim=-1)

        def features(self, x):
            base = super().features(x)  # (..., K + D + 1)
            return torch.cat([base[..., :-1], self._scheduled(x), base[..., -1:]], dim=-1)

        def forward(self, x):
            return super().forward(x) + self._scheduled(x) @ self.lpv.T

        @torch.no_grad()
        def set_head(self, coef):
            k = self.n_centers + (self.dim if self.linear else 0)
            super().set_head(torch.cat([coef[:k], coef[-1:]]))
            self.lpv.copy_(coef[k:-1].T)

        def steady_state(self, u0, iterations=50, tol=1e-12):
            with torch.no_grad():
                u_hist = u0.repeat(1, self.n_lags + self.lead)  # (B, (n + lead) m): a steady past
                return narx.FixedPoint(self, self.n_lags, self.n_out, iterations, tol)(u_hist)

        def _steady_numpy(self, u0, iterations=50, tol=1e-12, arrays=None):
            dtype = next(self.parameters()).dtype
            return self.steady_state(torch.as_tensor(u0, dtype=dtype), iterations, tol).double().numpy()

        def rollout(self, u, y_init=None, bound=None, y0=None):
            B, T, m = u.shape
            n, p = self.n_lags, self.n_out
            if y_init is None:  # steady past: n - 1 copies of u[0] in front, every lag at the start
                start = self.steady_state(u[:, 0]) if y0 is None else y0
                u = torch.cat([u[:, :1].expand(B, n - 1, m), u], dim=1)
                return self.rollout(u, start.unsqueeze(1).expand(B, n, p), bound)[:, n - 1 :]
            ui = self._input_part(u)  # (B, T - n, (n + lead) m)
            y_hist = y_init.flip(1).reshape(B, n * p)  # newest first
            outs = [y_init[:, j] for j in range(n)]
            for r in range(T - n):  # predicts y[r + n]
                y = self(torch.cat([y_hist, ui[:, r]], dim=-1))
                if bound is not None and not bool(torch.isfinite(y).all() and y.abs().max() <= bound):
                    raise narx.RolloutDiverged(r + n, f"free run diverged at step {r + n} of {T}")
                outs.append(y)
                y_hist = torch.cat([y, y_hist[:, :-p]], dim=-1)
            return torch.stack(outs, dim=1)

        @torch.no_grad()
        def rollout_fast(self, u, y0=None, bound=None):
            dtype = next(self.parameters()).dtype
            y0 = None if y0 is None else torch.as_tensor(np.asarray(y0), dtype=dtype)
            return self.rollout(torch.as_tensor(u, dtype=dtype), None, bound, y0=y0).double().numpy()

    return LPV


def _train(cfg: dict, order: int, channel: str) -> tuple:
    names = inputs.names(
        cfg["model"]["inputs"], cfg["model"]["with_mach"], cfg["model"]["memory"], cfg["model"]["mach_order"]
    )
    if channel not in names:
        raise SystemExit(f"--channel {channel!r}: the inputs are {', '.join(names)}")
    # set for every run: a pool worker keeps the patch of the run before
    problem.NARX = lpv_class(order, names.index(channel)) if order > 0 else narx.NARX
    t0 = time.perf_counter()
    res = training.train(cfg, None, quiet=True)
    return res, time.perf_counter() - t0


def mach(order: int, cache: str) -> list[str]:
    cfg = config.load(
        ROOT / "configs" / "mach_sweep_euler.yaml", [f"data.cache_dir={cache!r}", "tracking.tensorboard=false"]
    )
    res, secs = _train(cfg, order, "mach")
    rom, ref = res.rom, Condition(**cfg["condition"])
    hists = load_sources(cfg["data"]["test"], ref, float(cfg["data"]["dt_s"]), cache, "test", rom.time_base)
    rows: dict = {}
    for h in hists:
        try:
            pr = rom.predict(h, warn=False)
            e = [float(np.sqrt(np.mean((pr[o] - h.frame[o]) ** 2))) for o in rom.outputs]
        except PredictionDiverged:
            e = [math.inf] * len(rom.outputs)
        regime = "light stall" if h.name.startswith("light_") else "attached"
        rows.setdefault((float(h.name.rsplit("_M", 1)[1]), regime), []).append(e)
    lines = [f"mach, order {order} on the Mach number: validation score {res.best_score:.4g} ({secs:.0f} s)"]
    for (m, regime), e in sorted(rows.items()):
        a = np.asarray(e)
        lines.append(f"  M = {m:.2f} {regime:11s} RMSE CN {a[:, 0].mean():.3g}  Cm {a[:, 1].mean():.3g}")
    return lines


def stall(order: int, channel: str, cache: str) -> list[str]:
    free = "{kind: free, optimizer: lbfgs, epochs: 8, horizons: [64, 256], windows: 16, steps_per_epoch: 8}"
    over = [f"data.cache_dir={cache!r}", "tracking.tensorboard=false", f"training.phases=[{{kind: teacher}}, {free}]"]
    cfg = config.load(ROOT / "configs" / "stall.yaml", over)
    res, secs = _train(cfg, order, channel)
    test, gen = stall_study._histories(cfg)
    s = stall_study._summary(stall_study.free_run_errors(res.rom, test + gen))
    return [
        f"stall, order {order} on {channel}: validation score {res.best_score:.4g} ({secs:.0f} s); held-out envelope "
        f"NRMSE CN mean {100 * s['mean_CN']:.2f} % (worst {100 * s['max_CN']:.2f} %), Cm mean {100 * s['mean_Cm']:.2f} % "
        f"(worst {100 * s['max_Cm']:.2f} %), peak CN error on the pitch oscillations {s['peak_CN']:.3g}"
    ]


#: what ``--all`` runs: each study's baseline (order 0) and the scheduled loops
ALL = [("mach", 0, "mach"), ("mach", 1, "mach"), ("mach", 2, "mach")] + [
    ("stall", 0, "alpha_e"),
    ("stall", 1, "alpha_e"),
    ("stall", 1, "alpha_e_mem2"),
    ("stall", 2, "alpha_e_mem4"),
]


def _run(job: tuple) -> list[str]:
    study, order, channel, cache = job
    torch.set_num_threads(1)  # two probes side by side on two cores
    return mach(order, cache) if study == "mach" else stall(order, channel, cache)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--study", choices=("mach", "stall"), help="one probe (else --all)")
    ap.add_argument("--order", type=int, default=1, help="q: powers of s scheduling the loop (0: the package's NARX)")
    ap.add_argument("--channel", default="alpha_e_mem2", help="stall: the scheduling input channel")
    ap.add_argument("--all", action="store_true", help="every probe of ALL, two at a time, into --out")
    ap.add_argument("--out", help="with --all: write the results here (e.g. reports/lpv_probe.md)")
    ap.add_argument("--cache", default=str(Path.home() / ".cache" / "rbfnet" / "lpv_probe"), help="simulated histories")
    a = ap.parse_args(argv)
    if not a.all:
        if a.study is None:
            ap.error("give --study (one probe) or --all")
        print("\n".join(_run((a.study, a.order, a.channel if a.study == "stall" else "mach", a.cache))))
        return
    t0 = time.perf_counter()
    # the histories once, so that the parallel probes only read the cache
    for name in ("mach_sweep_euler", "stall"):
        cfg = config.load(ROOT / "configs" / f"{name}.yaml", [f"data.cache_dir={a.cache!r}"])
        ref, dt, tb = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"]), cfg["model"]["time_base"]
        for split in ("train", "validation", "test"):
            load_sources(cfg["data"][split], ref, dt, a.cache, split, tb)
        if name == "stall":
            stall_study._histories(cfg)  # the generalisation motions
    with ProcessPoolExecutor(2) as pool:
        results = list(pool.map(_run, [(*job, a.cache) for job in ALL]))
    text = "\n".join(
        [
            "# Probe: a loop on the past loads scheduled by an input (issues 15 and 17)",
            "",
            f"Written by `python scripts/lpv_probe.py --all --out {a.out}` ({time.perf_counter() - t0:.0f} s on 2 "
            "cores). What each probe is: the script's docstring. Order 0 is the package's NARX, trained and "
            "scored the same way.",
            "",
            "```",
            *[line for r in results for line in r],
            "```",
            "",
        ]
    )
    print(text)
    if a.out:
        write_text(a.out, text)


if __name__ == "__main__":
    main()
