"""What the peer benchmarks share: the same data as rbfnet, and the side-by-side table they print."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np


@dataclass
class PeerData:
    """A config's training, validation and test sets, seen through rbfnet's inputs and normalisers.

    ``trainer`` is rbfnet's :class:`rbfnet.training.Trainer` (its ROM's ``u_norm``/``y_norm``
    standardise); ``seqs[split]`` holds physical inputs and outputs per maneuver, ``U``/``Y`` the same
    standardised, for split in train / val / test.
    """

    cfg: dict
    trainer: object
    seqs: dict
    U: dict = field(default_factory=dict)
    Y: dict = field(default_factory=dict)

    @property
    def rom(self):
        return self.trainer.rom


def load(config_path: str, overrides: list[str] | None = None) -> PeerData:
    """Load a config's data sets the way ``rbfnet train`` does (cached levels)."""
    from rbfnet import config, training
    from rbfnet.conditions import Condition
    from rbfnet.data.source import load_sources

    cfg = config.load(config_path, overrides or [])
    cond, dt = Condition(**cfg["condition"]), cfg["data"]["dt_s"]
    tr, va, te = (
        load_sources(cfg["data"][s], cond, dt, cfg["data"]["cache_dir"]) for s in ("train", "validation", "test")
    )
    trainer = training.Trainer(cfg, tr, va)
    rom = trainer.rom
    seqs = {k: rom.sequences(h) for k, h in (("train", tr), ("val", va), ("test", te))}
    data = PeerData(cfg, trainer, seqs)
    data.U = {k: [rom.u_norm(u) for u in s.u] for k, s in seqs.items()}
    data.Y = {k: [rom.y_norm(y) for y in s.y] for k, s in seqs.items()}
    return data


def result(peer: str, seqs, preds: list[np.ndarray], fit_s: float, predict_s: float, **extra) -> dict:
    """What a peer's main() returns (and benchmarks/peers.py tabulates): RMSE per test motion (p,)."""
    with np.errstate(all="ignore"):
        rmse = {name: np.sqrt(np.mean((p - y) ** 2, axis=0)) for name, p, y in zip(seqs.names, preds, seqs.y)}
    return {"peer": peer, "fit_s": fit_s, "predict_s": predict_s, "rmse": rmse, **extra}


def rbfnet_runs(checkpoint: str | None, seqs) -> tuple[list[np.ndarray] | None, float]:
    """rbfnet's free runs of the test sequences (from their initial loads) and the seconds they took;
    (None, nan) without a checkpoint."""
    if not checkpoint:
        return None, float("nan")
    import rbfnet

    rom = rbfnet.load(checkpoint)
    t0 = time.perf_counter()
    out = rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y])
    return out, time.perf_counter() - t0


def print_table(label: str, seqs, preds: list[np.ndarray], ours: list[np.ndarray] | None) -> dict[str, np.ndarray]:
    """Print RMSE per test motion and channel (CN, Cm), the peer's and rbfnet's; returns the peer's."""
    print(
        f"{'test motion':14s} {label + ' CN':>9s} {label + ' Cm':>9s}"
        + ("  rbfnet CN  rbfnet Cm" if ours is not None else "")
    )
    rows = {}
    for i, name in enumerate(seqs.names):
        with np.errstate(all="ignore"):  # a diverged peer prints inf / nan
            e = np.sqrt(np.mean((preds[i] - seqs.y[i]) ** 2, axis=0))
        line = f"{name:14s} {e[0]:9.2e} {e[1]:9.2e}"
        if ours is not None:
            o = np.sqrt(np.mean((ours[i] - seqs.y[i]) ** 2, axis=0))
            line += f"  {o[0]:9.2e}  {o[1]:9.2e}"
        rows[name] = e
        print(line)
    return rows


def report(
    peer: str,
    column: str,
    seqs,
    preds: list[np.ndarray],
    fit_s: float,
    predict_s: float,
    checkpoint: str | None,
    detail: str = "",
) -> dict:
    """What every peer's main() ends with: one summary line (fit and predict times, rbfnet's beside),
    the side-by-side table (``column`` heads the peer's columns) and the :func:`result`."""
    ours, ours_s = rbfnet_runs(checkpoint, seqs)
    print(
        f"\n{peer}{detail}: fit {fit_s:.1f} s, predict the {len(preds)} test motions in {1e3 * predict_s:.0f} ms"
        + (f"; rbfnet predicts them in {1e3 * ours_s:.0f} ms" if ours is not None else "")
    )
    print_table(column, seqs, preds, ours)
    return result(peer, seqs, preds, fit_s, predict_s)
