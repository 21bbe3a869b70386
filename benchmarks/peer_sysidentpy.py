"""SysIdentPy's polynomial NARX (FROLS structure selection) and neural NARX on the same data, as peers.

SysIdentPy models one output at a time. Each channel gets its own model with output lags
1 ... n and input lags 1 ... n of rbfnet's standardised inputs, fitted on the six training chirps
concatenated: ``--kind polynomial`` (degree 2 by default, terms chosen by FROLS with AIC) or
``--kind neural`` (``NARXNN``: an MLP on the lags, trained one step ahead by Adam). The inputs are
shifted one step so that lag 1 is u[k], the current motion (rbfnet's lead 1; without it the
apparent-mass term is lost). Channels are fed in a cascade: CN from the motion, then Cm from the
motion and CN (the true CN in training, CN's free-run prediction at test), since SysIdentPy has no
joint multi-output simulation. Prediction is SysIdentPy's free-run simulation from the first n
true samples of each test motion.

    pip install sysidentpy    # a benchmark dependency only (pyproject extra "bench")
    python benchmarks/peer_sysidentpy.py [--config configs/quickstart.yaml] [--kind polynomial|neural] [--lags 4] [--degree 2]
                                          [--checkpoint runs/quickstart/best.pt]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from comparison import load, report


def _shifted(u: np.ndarray) -> np.ndarray:
    """x[k] = u[k + 1] (the last row repeated): SysIdentPy's lag 1 then sees the current input."""
    return np.concatenate([u[1:], u[-1:]])


def _model(kind: str, lags: int, m_in: int, args):
    """One channel's SysIdentPy model: output lags 1 ... lags, input lags 1 ... lags of m_in inputs."""
    from sysidentpy.basis_function import Polynomial

    xlag = [list(range(1, lags + 1))] * m_in
    if kind == "polynomial":
        from sysidentpy.model_structure_selection import FROLS
        from sysidentpy.parameter_estimation import LeastSquares

        return FROLS(
            order_selection=True,
            n_info_values=args.info_values,
            ylag=lags,
            xlag=xlag,
            info_criteria="aic",
            estimator=LeastSquares(),
            basis_function=Polynomial(degree=args.degree),
            model_type="NARMAX",
        )
    import torch
    from sysidentpy.neural_network import NARXNN
    from torch import nn

    torch.manual_seed(args.seed)
    # degree-1 basis: the regressors are the lags themselves, lags (1 + m_in) of them
    net = nn.Sequential(
        nn.Linear(lags * (1 + m_in), args.hidden),
        nn.Tanh(),
        nn.Linear(args.hidden, args.hidden),
        nn.Tanh(),
        nn.Linear(args.hidden, 1),
    ).float()  # NARXNN feeds it float32 tensors
    model = NARXNN(
        net=net,
        ylag=lags,
        xlag=lags,
        basis_function=Polynomial(degree=1),
        model_type="NARMAX",
        epochs=args.epochs,
        batch_size=args.batch,
        learning_rate=args.lr,
        loss_func="mse_loss",
        optimizer="Adam",
        random_state=args.seed,
    )
    # sysidentpy 0.9: NARXNN's constructor accepts only an int or a flat list for xlag, while its
    # regressor builder wants the nested per-input list for several inputs; set it after the check
    model.xlag = xlag
    return model


def main(argv: list[str] | None = None) -> dict:  # see comparison.result
    try:
        import sysidentpy  # noqa: F401
    except ImportError:
        raise SystemExit("this benchmark needs sysidentpy: pip install -e '.[bench]'") from None
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/quickstart.yaml")
    ap.add_argument("--kind", choices=("polynomial", "neural"), default="polynomial")
    ap.add_argument("--lags", type=int, default=4)
    ap.add_argument("--degree", type=int, default=2, help="(polynomial) degree of the basis")
    ap.add_argument(
        "--info-values", type=int, default=40, help="(polynomial) terms FROLS considers (AIC picks among them)"
    )
    ap.add_argument("--hidden", type=int, default=16, help="(neural) width of the two tanh layers")
    ap.add_argument("--epochs", type=int, default=30, help="(neural)")
    ap.add_argument("--batch", type=int, default=256, help="(neural)")
    ap.add_argument("--lr", type=float, default=3e-3, help="(neural)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--no-cascade",
        action="store_true",
        help="predict every channel from the inputs alone (default: channel 2 on gets channel 1's prediction)",
    )
    ap.add_argument("--checkpoint", help="an rbfnet checkpoint of the same config, for the side-by-side table")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    data = load(args.config, args.overrides)
    rom, seqs = data.rom, data.seqs
    cascade = not args.no_cascade
    X = np.concatenate([_shifted(rom.u_norm(u)) for u in seqs["train"].u])
    Y = np.concatenate([rom.y_norm(y) for y in seqs["train"].y])
    m = X.shape[1]
    models, fit_s = [], 0.0
    for j, ch in enumerate(rom.outputs):
        # the cascade: CN from the motion; Cm from the motion and CN (true here, predicted at test)
        extra = Y[:, :1] if cascade and j > 0 else np.zeros((len(X), 0))
        model = _model(args.kind, args.lags, m + extra.shape[1], args)
        t0 = time.perf_counter()
        model.fit(X=np.concatenate([X, extra], axis=1), y=Y[:, j : j + 1])
        fit_s += time.perf_counter() - t0
        models.append(model)
        if args.kind == "polynomial":
            print(f"{ch}: {len(model.final_model)} terms selected", flush=True)
    preds, t1 = [], time.perf_counter()
    for u, y in zip(seqs["test"].u, seqs["test"].y):
        x, ys = _shifted(rom.u_norm(u)), rom.y_norm(y)
        cols = []
        for j, mdl in enumerate(models):
            xj = np.concatenate([x, cols[0][:, None]], axis=1) if cascade and j > 0 else x
            with np.errstate(all="ignore"):  # a diverging free run shows as inf / nan in the table
                cols.append(mdl.predict(X=xj, y=ys[: mdl.max_lag, j : j + 1])[: len(y), 0])
        preds.append(rom.y_norm.inverse(np.stack(cols, axis=-1)))
    predict_s = time.perf_counter() - t1
    what = (
        f"polynomial NARX (degree {args.degree}, FROLS + AIC)"
        if args.kind == "polynomial"
        else f"neural NARX (2 x {args.hidden} tanh, {args.epochs} epochs)"
    )
    return report(
        f"SysIdentPy {what}{', Cm fed CN' if cascade else ''}",
        "NARX",
        seqs["test"],
        preds,
        fit_s,
        predict_s,
        args.checkpoint,
        f", lags {args.lags}",
    )


if __name__ == "__main__":
    main()
