"""The classical fixed-centre Gaussian RBF NARX that a user could build in ten lines, as a peer.

scipy's ``RBFInterpolator`` on the same lagged, standardised regressors as rbfnet (same inputs,
lags, lead and normalisers), a few thousand training regressors as centres (every k-th), a linear
polynomial tail, kernel width and smoothing chosen on the validation maneuvers by free-run error;
then a free run on the test motions from the same steady start. This is the paper's own method
(Ghoreyshi et al. 2013, Eqs. 10-12) with the width chosen for the user.

    python benchmarks/peer_rbfinterp.py [--config configs/quickstart.yaml] [key=value ...]
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np
import torch
from comparison import load, report
from scipy.interpolate import RBFInterpolator


def free_run(model, u_std: np.ndarray, y0_std: np.ndarray, n: int, lead: int) -> np.ndarray:
    """Closed loop of a one-step regressor map, steady past at u[0] with loads y0 (standardised)."""
    T, m = u_std.shape
    p = y0_std.shape[0]
    u = np.concatenate([np.repeat(u_std[:1], n - 1, 0), u_std])  # steady past
    y = [y0_std.copy() for _ in range(n)]
    for k in range(n - 1, len(u) - 1):
        x = np.concatenate(
            [np.concatenate([y[k - j] for j in range(n)]), np.concatenate([u[k + lead - j] for j in range(n + lead)])]
        )
        y.append(model(x[None])[0])
        if not np.isfinite(y[-1]).all() or np.abs(y[-1]).max() > 1e3:
            y[-1] = np.full(p, np.nan)
            y += [np.full(p, np.nan)] * (len(u) - len(y))
            break
    return np.asarray(y)[n - 1 :]


EPSILONS = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
SMOOTHINGS = (1e-8, 1e-6, 1e-4, 1e-2)


def select(
    xc: np.ndarray,
    yc: np.ndarray,
    run_val,
    val_y: list[np.ndarray],
    rom,
    epsilons=EPSILONS,
    smoothings=SMOOTHINGS,
):
    """The Gaussian RBFInterpolator on centres ``xc`` (N, D) with values ``yc`` (N, p), its width
    and smoothing chosen on a grid by the validation score (mean over maneuvers and channels of
    RMSE / training envelope of the free runs ``run_val(model)``, physical units): (score, epsilon,
    smoothing, model); (inf, None, None, None) when every free run diverges."""
    env = rom.envelope
    best = (np.inf, None, None, None)
    for eps, smooth in itertools.product(epsilons, smoothings):
        try:
            model = RBFInterpolator(xc, yc, kernel="gaussian", epsilon=eps, smoothing=smooth, degree=1)
        except np.linalg.LinAlgError:
            continue
        preds = run_val(model)
        score = float(
            np.mean(
                [
                    np.sqrt(np.mean((p[:, j] - t[:, j]) ** 2)) / env[o]
                    for p, t in zip(preds, val_y)
                    for j, o in enumerate(rom.outputs)
                ]
            )
        )
        score = score if np.isfinite(score) else np.inf
        print(f"  epsilon {eps:g}, smoothing {smooth:g}: validation score {score:.4g}", flush=True)
        if score < best[0]:
            best = (score, eps, smooth, model)
    return best


def main(argv=None) -> dict:  # see comparison.result
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/quickstart.yaml")
    ap.add_argument("--centers", type=int, default=3000, help="training regressors used as centres")
    ap.add_argument("--checkpoint", help="an rbfnet checkpoint of the same config, for the side-by-side table")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    data = load(args.config, args.overrides)
    cfg, trainer = data.cfg, data.trainer
    n, lead = cfg["model"]["n_lags"], cfg["model"]["lead"]
    x, y = trainer.teacher_data()
    x, y = x.numpy(), y.numpy()
    step = max(1, len(x) // args.centers)
    xc, yc = x[::step], y[::step]
    rom = trainer.rom

    def run_set(model, seqs):
        out = []
        for u, yt in zip(seqs.u, seqs.y):
            ys = free_run(model, rom.u_norm(u), rom.y_norm(yt[0]), n, lead)
            out.append(rom.y_norm.inverse(ys))
        return out

    seq_va, seq_te = data.seqs["val"], data.seqs["test"]
    t0 = time.perf_counter()
    _, eps, smooth, model = select(xc, yc, lambda mdl: run_set(mdl, seq_va), seq_va.y, rom)
    fit_time = time.perf_counter() - t0
    t0 = time.perf_counter()
    preds = run_set(model, seq_te)
    pred_time = time.perf_counter() - t0
    print(
        f"\nRBFInterpolator NARX: {len(xc)} centres, epsilon {eps:g}, smoothing {smooth:g} "
        f"(selection {fit_time:.1f} s, test free runs {pred_time:.1f} s)"
    )
    return report(
        f"scipy RBFInterpolator NARX ({len(xc)} fixed centres)",
        "RBFI",
        seq_te,
        preds,
        fit_time,
        pred_time,
        args.checkpoint,
    )


if __name__ == "__main__":
    torch.set_default_dtype(torch.float64)
    main()
