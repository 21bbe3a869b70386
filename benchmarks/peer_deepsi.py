"""deepSI's SUBNET (deep subspace encoder, Beintema et al. 2023) on the same data, as a peer.

A discrete-time state-space model x[k+1] = f(x[k], u[k]), y[k] = h(x[k], u[k]) with residual MLPs
for f, h and an encoder that estimates x from the last ``na`` outputs and ``nb`` inputs; deepSI
trains it on multi-step simulation windows of ``T`` steps (its own truncated free-run loss) with
Adam, and keeps the model best on the validation maneuvers' full simulations. It reads rbfnet's
standardised inputs (with feed-through, so the current motion reaches the loads as rbfnet's
lead 1 does). Each test motion is simulated from steady flow: the encoder sees ``max(na, nb)``
steps of the first input and the initial loads held, as rbfnet starts from its steady state.

    pip install deepSI     # a benchmark dependency only (pyproject extra "bench")
    python benchmarks/peer_deepsi.py [--config configs/quickstart.yaml] [--nx 4] [--lags 4]
                                     [--iterations 3000] [--checkpoint runs/quickstart/best.pt]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from comparison import load, report


def _steady_past(u: np.ndarray, y: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(T, m), (T, p) -> (k + T, .): the first input and output held for k steps in front."""
    return np.concatenate([np.repeat(u[:1], k, 0), u]), np.concatenate([np.repeat(y[:1], k, 0), y])


def main(argv: list[str] | None = None) -> dict:  # see comparison.result
    try:
        import deepSI as dsi
    except ImportError:
        raise SystemExit("this benchmark needs deepSI: pip install -e '.[bench]'") from None
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/quickstart.yaml")
    ap.add_argument("--nx", type=int, default=4, help="state dimension")
    ap.add_argument("--lags", type=int, default=4, help="encoder window na = nb")
    ap.add_argument("--iterations", type=int, default=3000)
    ap.add_argument("--T", type=int, default=100, help="simulation window of the loss (steps)")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--checkpoint", help="an rbfnet checkpoint of the same config, for the side-by-side table")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    torch.manual_seed(args.seed)
    data = load(args.config, args.overrides)
    rom, seqs, U, Y = data.rom, data.seqs, data.U, data.Y
    dt, k = rom.dt_s, args.lags

    def io(split: str) -> list:
        return [dsi.Input_output_data(u=u, y=y, sampling_time=dt) for u, y in zip(U[split], Y[split])]

    train = io("train")
    # deepSI validates by simulating every validation maneuver in one batch: they must have one
    # length, so each is cut to the shortest, after a steady past as in the test runs
    L = min(len(u) for u in U["val"])
    val = [dsi.Input_output_data(*_steady_past(u[:L], y[:L], k), sampling_time=dt) for u, y in zip(U["val"], Y["val"])]
    nu, ny, norm = dsi.get_nu_ny_and_auto_norm(train)
    torch.set_default_dtype(torch.float32)  # deepSI builds its networks in the default dtype
    model = dsi.SUBNET(nu, ny, norm, nx=args.nx, nb=k, na=k, feedthrough=True)
    n_params = sum(p.numel() for p in model.parameters())
    t0 = time.perf_counter()
    dsi.fit(
        model,
        train,
        val,
        n_its=args.iterations,
        T=args.T,
        batch_size=args.batch,
        val_freq=max(1, args.iterations // 20),
    )
    fit_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    preds = []
    for u, y in zip(U["test"], Y["test"]):
        up, yp = _steady_past(u, y, k)
        sim = model.simulate(dsi.Input_output_data(u=up.astype(np.float32), y=yp.astype(np.float32), sampling_time=dt))
        preds.append(rom.y_norm.inverse(np.asarray(sim.y, dtype=float)[k:]))
    predict_s = time.perf_counter() - t1
    return report(
        f"deepSI SUBNET (nx {args.nx}, {n_params} weights)",
        "SUBNET",
        seqs["test"],
        preds,
        fit_s,
        predict_s,
        args.checkpoint,
        f", na = nb = {k}, {args.iterations} iterations, T = {args.T}",
    )


if __name__ == "__main__":
    main()
