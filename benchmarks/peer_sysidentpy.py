"""SysIdentPy's polynomial NARX (FROLS structure selection) on the same data, as a peer.

SysIdentPy models one output at a time. Here each channel gets its own polynomial NARX (degree 2,
output lags 1 ... n, input lags 1 ... n of rbfnet's standardised inputs, terms chosen by FROLS
with AIC) on the six training chirps concatenated. The inputs are shifted one step so that lag 1 is
u[k], the current motion (rbfnet's lead 1; without it the apparent-mass term is lost). Prediction
is SysIdentPy's free-run simulation from the first n true samples of each test motion. The other
channel is not fed in (that would need a joint simulation loop SysIdentPy does not provide).

    pip install sysidentpy    # a benchmark dependency only (pyproject extra "bench")
    python benchmarks/peer_sysidentpy.py [--config configs/quickstart.yaml] [--lags 4] [--degree 2]
                                          [--checkpoint runs/quickstart/best.pt]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from comparison import load, print_table, rbfnet_runs, result


def _shifted(u: np.ndarray) -> np.ndarray:
    """x[k] = u[k + 1] (the last row repeated): SysIdentPy's lag 1 then sees the current input."""
    return np.concatenate([u[1:], u[-1:]])


def main(argv: list[str] | None = None) -> dict:
    try:
        from sysidentpy.basis_function import Polynomial
        from sysidentpy.model_structure_selection import FROLS
        from sysidentpy.parameter_estimation import LeastSquares
    except ImportError:
        raise SystemExit("this benchmark needs sysidentpy: pip install -e '.[bench]'") from None
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/quickstart.yaml")
    ap.add_argument("--lags", type=int, default=4)
    ap.add_argument("--degree", type=int, default=2)
    ap.add_argument("--info-values", type=int, default=40, help="terms FROLS considers (AIC picks among them)")
    ap.add_argument("--checkpoint", help="an rbfnet checkpoint of the same config, for the side-by-side table")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    data = load(args.config, args.overrides)
    rom, seqs = data.rom, data.seqs
    X = np.concatenate([_shifted(rom.u_norm(u)) for u in seqs["train"].u])
    Y = np.concatenate([rom.y_norm(y) for y in seqs["train"].y])
    m = X.shape[1]
    models, fit_s = [], 0.0
    for j, ch in enumerate(rom.outputs):
        model = FROLS(order_selection=True, n_info_values=args.info_values, ylag=args.lags,
                      xlag=[list(range(1, args.lags + 1))] * m, info_criteria="aic", estimator=LeastSquares(),
                      basis_function=Polynomial(degree=args.degree), model_type="NARMAX")
        t0 = time.perf_counter()
        model.fit(X=X, y=Y[:, j: j + 1])
        fit_s += time.perf_counter() - t0
        models.append(model)
        print(f"{ch}: {len(model.final_model)} terms selected", flush=True)
    preds, t1 = [], time.perf_counter()
    for u, y in zip(seqs["test"].u, seqs["test"].y):
        x, ys = _shifted(rom.u_norm(u)), rom.y_norm(y)
        cols = [mdl.predict(X=x, y=ys[: mdl.max_lag, j: j + 1])[:, 0] for j, mdl in enumerate(models)]
        preds.append(rom.y_norm.inverse(np.stack(cols, axis=-1)[: len(y)]))
    predict_s = time.perf_counter() - t1
    ours, ours_s = rbfnet_runs(args.checkpoint, seqs["test"])
    print(f"\nSysIdentPy polynomial NARX (degree {args.degree}, lags {args.lags}, FROLS + AIC): fit {fit_s:.1f} s, "
          f"predict the {len(preds)} test motions in {1e3 * predict_s:.0f} ms"
          + (f"; rbfnet predicts them in {1e3 * ours_s:.0f} ms" if ours is not None else ""))
    print_table("NARX", seqs["test"], preds, ours)
    return result(f"SysIdentPy polynomial NARX (degree {args.degree})", seqs["test"], preds, fit_s, predict_s)


if __name__ == "__main__":
    main()
