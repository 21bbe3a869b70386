"""The side-by-side table the peer benchmarks print: a peer's free-run RMSE beside rbfnet's."""

from __future__ import annotations

import time

import numpy as np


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
    print(f"{'test motion':14s} {label + ' CN':>9s} {label + ' Cm':>9s}" + ("  rbfnet CN  rbfnet Cm" if ours is not None else ""))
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
