"""The stall range's peers, sized on validation: writes reports/stall_peers.md (issue 15).

Every model gets the same data: the fourteen stall training maneuvers of ``configs/stall.yaml``
(B-L level, M = 0.3, 4 ms), its three validation maneuvers, and the ten held-out stall motions of
``scripts/stall_study.py`` (the config's three test motions and the seven of
``configs/maneuvers/stall_generalisation.yaml``). Each family is sized on validation, never held to
rbfnet's size:

* rbfnet: ``configs/stall.yaml`` with 200, 400 or 600 centres, and ``configs/stall_cascade.yaml``
  (two stages of 300 centres, the second with the first one's prediction among its inputs);
* the classical fixed-centre Gaussian RBF NARX (``peer_rbfinterp.py``: scipy's RBFInterpolator on
  3000 training regressors of the paper's lags, n = 4, no input memory), width and smoothing from a
  grid;
* SysIdentPy's polynomial NARX (``peer_sysidentpy.py``'s recipe on these channels), degree 1 or 2;
* an LSTM and a GRU (``peer_lstm.py``'s output-error recipe: Adam, BPTT on random windows after a
  steady warm-up, the kept iterate the best on validation), hidden size and learning rate from a
  grid, up to about 20k weights.

The recurrent peers read rbfnet's input channels (its memory channels included), standardised as
rbfnet standardises them. With ``--states`` every model reads the hidden states of the published-
constants B-L model too (``configs/stall_physics.yaml``, ``model.states``, two stages and six
validation maneuvers across the stall envelope): rbfnet at 48, 96, 200, 400 and 600 centres a stage
(chosen among the sizes of at most :func:`gaussian_budget` Gaussians a step), and every peer, on the
same channels and validation set (report ``reports/stall_peers_states.md``). The choice within a family is the validation score rbfnet's training uses (mean envelope NRMSE of
CN and Cm over the validation maneuvers, free run from steady flow). Then the held-out motions:
envelope NRMSE of CN and Cm per motion, and how many motions each peer beats rbfnet on.

    python benchmarks/stall_peers.py [--out reports/stall_peers.md] [--hidden 24 48 64] [--lr 1e-2 3e-3]
                                     [--iterations 800] [--states] [--quick]

About 14 minutes on 2 idle cores (each recurrent fit about a minute; the report says how long it took).
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch
from torch import nn

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "scripts"))

from peer_lstm import LSTMPeer, _predict, fit  # noqa: E402
from peer_rbfinterp import EPSILONS, SMOOTHINGS, free_run, select  # noqa: E402

from rbfnet import config, evaluation, inputs, training  # noqa: E402
from rbfnet.atomic import write_text  # noqa: E402
from rbfnet.conditions import Condition  # noqa: E402
from rbfnet.data.source import load_sources  # noqa: E402

CONFIG = ROOT / "configs" / "stall.yaml"
CASCADE = ROOT / "configs" / "stall_cascade.yaml"
#: the same data and model with the B-L model's hidden states among the inputs (--states)
STATES = ROOT / "configs" / "stall_physics.yaml"
GENERALISATION = ROOT / "configs" / "maneuvers" / "stall_generalisation.yaml"


class GRUPeer(LSTMPeer):
    """The same recipe with a GRU cell."""

    def __init__(self, m: int, p: int, hidden: int):
        super().__init__(m, p, hidden)
        self.lstm = nn.GRU(m, hidden, batch_first=True)


CELLS = {"LSTM": LSTMPeer, "GRU": GRUPeer}


def _nrmse(preds, truth, outputs, envelope) -> np.ndarray:
    """(motions, channels) RMSE / training envelope."""
    return np.array(
        [[evaluation.rmse(p[:, j], y[:, j]) / envelope[o] for j, o in enumerate(outputs)] for p, y in zip(preds, truth)]
    )


def fit_recurrent(cell: str, hidden: int, lr: float, data: dict, iterations: int, seed: int = 0) -> dict:
    """One recurrent peer (``peer_lstm.fit``'s recipe, windows of 500 steps after a 100-step steady
    warm-up), the iterate kept by the validation envelope NRMSE; then its held-out errors."""
    rom, U, seqs = data["rom"], data["U"], data["seqs"]
    warmup = 100

    def nrmse(model, split: str) -> np.ndarray:
        preds = [rom.y_norm.inverse(p) for p in _predict(model, U[split], warmup)]
        return _nrmse(preds, seqs[split].y, rom.outputs, rom.envelope)

    model, best, fit_s = fit(
        SimpleNamespace(**data),
        hidden,
        iterations,
        500,
        warmup,
        lr,
        seed,
        cell=CELLS[cell],
        score=lambda m: nrmse(m, "val").mean(),
        every=40,
    )
    return {
        "model": f"{cell} (hidden {hidden}, lr {lr:g})",
        "family": cell,
        "weights": sum(p.numel() for p in model.parameters()),
        "validation": best,
        "fit_s": fit_s,
        "held": nrmse(model, "held"),
        "train": nrmse(model, "train"),
    }


def gaussian_budget() -> int:
    """The most Gaussians a step of an eligible rbfnet size: configs/stall.yaml's centres, since
    issue 15 keeps the stall ROM's prediction as fast as it was."""
    return int(config.load(CONFIG)["model"]["n_centers"])


def fit_rbfnet(centres: int | None, cache: str, path: Path = CONFIG, label: str | None = None) -> dict:
    """rbfnet from the config at ``path`` (with ``centres`` centres, or the config's own: None)."""
    over = ["tracking.tensorboard=false", f"data.cache_dir={cache}"] + (
        [f"model.n_centers={centres}"] if centres else []
    )
    cfg = config.load(path, over)
    t0 = time.perf_counter()
    res = training.train(cfg, quiet=True)
    fit_s = time.perf_counter() - t0
    rom = res.rom
    n, k = len(rom.stages()), rom.net.n_centers
    label = label or (f"rbfnet ({n} x {k} centres)" if n > 1 else f"rbfnet ({k} centres)")
    out = {"model": label, "family": "rbfnet", "validation": res.best_score, "fit_s": fit_s}
    out["gaussians"] = sum(stage.net.n_centers for stage in rom.stages())  # evaluated a step
    # a cascade's weights are all its stages'
    out["weights"] = sum(p.numel() for stage in rom.stages() for p in stage.net.parameters())
    cond, dt = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"])
    for split, hists in (("held", _held(cfg, cache)), ("train", load_sources(cfg["data"]["train"], cond, dt, cache))):
        seqs = rom.sequences(hists)
        preds = rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y])
        out[split] = _nrmse(preds, seqs.y, rom.outputs, rom.envelope)
    return out


def fit_rbfinterp(cache: str, centres: int = 3000, path: Path = CONFIG) -> dict:
    """The classical RBF NARX: the paper's regressors (n = 4 lags of loads and inputs, no memory;
    the states of the config at ``path``, if it has them), every k-th training regressor a fixed
    Gaussian centre, width and smoothing on validation."""
    cfg = config.load(path, ["tracking.tensorboard=false", f"data.cache_dir={cache}", "model.memory=[]"])
    cond, dt = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"])
    tr = load_sources(cfg["data"]["train"], cond, dt, cache)
    va = load_sources(cfg["data"]["validation"], cond, dt, cache)
    trainer = training.Trainer(cfg, tr, va)
    rom, n, lead = trainer.rom, trainer.net.n_lags, trainer.net.lead
    x, y = (a.numpy() for a in trainer.teacher_data())  # valid rows only (start weight 1: unscaled)
    step = max(1, len(x) // centres)
    xc, yc = x[::step], y[::step]

    def run(model, seqs):
        return [
            rom.y_norm.inverse(free_run(model, rom.u_norm(u), rom.y_norm(yt[0]), n, lead))
            for u, yt in zip(seqs.u, seqs.y)
        ]

    t0 = time.perf_counter()
    seq_va = rom.sequences(va)
    # the attached-flow grid and beyond it: on these data the best of that grid lay on its edge
    score, eps, smooth, model = select(
        xc,
        yc,
        lambda mdl: run(mdl, seq_va),
        seq_va.y,
        rom,
        (0.002,) + EPSILONS + (0.5, 1.0, 2.0),
        SMOOTHINGS + (0.1, 1.0, 10.0),
    )
    fit_s = time.perf_counter() - t0
    if model is None:
        raise SystemExit("RBFInterpolator NARX: every candidate diverged on validation")
    out = {
        "model": f"RBFInterpolator NARX ({len(xc)} centres, epsilon {eps:g}, smoothing {smooth:g})",
        "family": "RBFInterpolator",
        "weights": int(xc.size + yc.size + (xc.shape[1] + 1) * yc.shape[1]),
        "validation": score,
        "fit_s": fit_s,
    }
    for split, hists in (("held", _held(cfg, cache)), ("train", tr)):
        seqs = rom.sequences(hists)
        out[split] = _nrmse(run(model, seqs), seqs.y, rom.outputs, rom.envelope)
    return out


def fit_sysidentpy(degree: int, data: dict, lags: int = 4, info_values: int = 40) -> dict:
    """SysIdentPy's polynomial NARX (FROLS + AIC, ``peer_sysidentpy.py``'s recipe): one model a
    channel on rbfnet's standardised inputs (memory included) shifted so that lag 1 is u[k + 1],
    Cm fed CN (the true CN in training, CN's free run at prediction); free runs from the first
    ``lags`` true samples."""
    from peer_sysidentpy import _model, _shifted

    rom, U, Y, seqs = data["rom"], data["U"], data["Y"], data["seqs"]
    X = np.concatenate([_shifted(u) for u in U["train"]])
    Yt = np.concatenate(Y["train"])
    args = SimpleNamespace(info_values=info_values, degree=degree)
    models, t0 = [], time.perf_counter()
    for j in range(len(rom.outputs)):
        extra = Yt[:, :1] if j > 0 else np.zeros((len(X), 0))
        mdl = _model("polynomial", lags, X.shape[1] + extra.shape[1], args)
        mdl.fit(X=np.concatenate([X, extra], axis=1), y=Yt[:, j : j + 1])
        models.append(mdl)
    fit_s = time.perf_counter() - t0

    def nrmse(split: str) -> np.ndarray:
        preds = []
        for u, y in zip(U[split], Y[split]):
            x, cols = _shifted(u), []
            for j, mdl in enumerate(models):
                xj = np.concatenate([x, cols[0][:, None]], axis=1) if j > 0 else x
                with np.errstate(all="ignore"):  # a diverging free run scores as inf
                    c = mdl.predict(X=xj, y=y[: mdl.max_lag, j : j + 1])[: len(y), 0]
                cols.append(np.where(np.isfinite(c), c, np.inf))
            with np.errstate(all="ignore"):
                preds.append(rom.y_norm.inverse(np.stack(cols, axis=-1)))
        with np.errstate(all="ignore"):
            e = _nrmse(preds, seqs[split].y, rom.outputs, rom.envelope)
        return np.where(np.isfinite(e), e, np.inf)

    val = nrmse("val")
    return {
        "model": f"SysIdentPy polynomial NARX (degree {degree}, FROLS + AIC, {lags} lags)",
        "family": "SysIdentPy",
        "weights": int(sum(len(m.final_model) for m in models)),
        "validation": float(val.mean()),
        "fit_s": fit_s,
        "held": nrmse("held"),
        "train": nrmse("train"),
    }


def _held(cfg: dict, cache: str) -> list:
    cond, dt = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"])
    gen = [{"model": "beddoes-leishman", "maneuvers": str(GENERALISATION)}]
    return load_sources(cfg["data"]["test"], cond, dt, cache) + load_sources(gen, cond, dt, cache)


def _data(cache: str, path: Path = CONFIG) -> dict:
    """The shared data, standardised as rbfnet's ROM of the config at ``path`` standardises them."""
    cfg = config.load(path, ["tracking.tensorboard=false", f"data.cache_dir={cache}"])
    cond, dt = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"])
    tr = load_sources(cfg["data"]["train"], cond, dt, cache)
    va = load_sources(cfg["data"]["validation"], cond, dt, cache)
    rom = training.Trainer(cfg, tr, va).rom  # only its normalisers and envelope
    seqs = {k: rom.sequences(h) for k, h in (("train", tr), ("val", va), ("held", _held(cfg, cache)))}
    names = seqs["held"].names
    U = {k: [rom.u_norm(u) for u in s.u] for k, s in seqs.items()}
    Y = {k: [rom.y_norm(y) for y in s.y] for k, s in seqs.items()}
    return {"rom": rom, "seqs": seqs, "U": U, "Y": Y, "names": names}


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=None, help="default reports/stall_peers.md (with --states: _states.md)")
    ap.add_argument("--hidden", type=int, nargs="+", default=[24, 48, 64])
    ap.add_argument("--lr", type=float, nargs="+", default=[1e-2, 3e-3])
    ap.add_argument("--iterations", type=int, default=800)
    ap.add_argument("--cache", default=None, help="simulation cache folder (default: a temporary one)")
    ap.add_argument("--quick", action="store_true", help="a smoke run: one small size each, 40 iterations")
    ap.add_argument(
        "--states", action="store_true", help="every model reads the B-L model's hidden states (stall_physics.yaml)"
    )
    args = ap.parse_args(argv)
    path = STATES if args.states else CONFIG
    if args.out is None:
        args.out = str(ROOT / "reports" / ("stall_peers_states.md" if args.states else "stall_peers.md"))
    if args.quick:
        args.hidden, args.lr, args.iterations = [8], [1e-2], 40
    torch.set_default_dtype(torch.float64)
    t_start = time.perf_counter()
    tmp = tempfile.TemporaryDirectory()
    cache = args.cache or tmp.name
    data = _data(cache, path)
    # with the states fewer centres may do (a smoke run scored 96 better than 600): smaller sizes too
    sizes = (96,) if args.quick else ((48, 96, 200, 400, 600) if args.states else (200, 400, 600))
    rows = [fit_rbfnet(c, cache, path) for c in sizes]
    if not args.quick and not args.states:  # with the states the config is itself a cascade
        rows.append(fit_rbfnet(None, cache, CASCADE, "rbfnet cascade (2 x 300 centres)"))
    for r in rows:
        print(
            f"{r['model']:32s} val {r['validation']:.4g}  held CN {_pct(r['held'][:, 0].mean())}  ({r['fit_s']:.0f} s)"
        )
    if not args.quick:
        rows.append(fit_rbfinterp(cache, path=path))
        print(f"{rows[-1]['model']:32s} val {rows[-1]['validation']:.4g}  ({rows[-1]['fit_s']:.0f} s)", flush=True)
    try:
        import sysidentpy  # noqa: F401
    except ImportError:
        print("sysidentpy not installed (pip install -e '.[bench]'): its rows are left out", flush=True)
    else:
        for degree in (1,) if args.quick else (1, 2):
            rows.append(fit_sysidentpy(degree, data))
            print(f"{rows[-1]['model']:32s} val {rows[-1]['validation']:.4g}  ({rows[-1]['fit_s']:.0f} s)", flush=True)
    for cell in CELLS:
        for h in args.hidden:
            for lr in args.lr:
                r = fit_recurrent(cell, h, lr, data, args.iterations)
                rows.append(r)
                print(
                    f"{r['model']:32s} val {r['validation']:.4g}  held CN {_pct(r['held'][:, 0].mean())}  "
                    f"({r['weights']} weights, {r['fit_s']:.0f} s)",
                    flush=True,
                )
    budget = gaussian_budget()
    # sizes slower to predict than the stall ROM was are measured, not eligible (issue 15)
    over = [r for r in rows if r.get("gaussians", 0) > budget]
    chosen = {}
    for r in rows:
        if r not in over and (r["family"] not in chosen or r["validation"] < chosen[r["family"]]["validation"]):
            chosen[r["family"]] = r
    ours = chosen["rbfnet"]
    names = data["names"]
    lines = [
        "# The stall range: rbfnet beside recurrent peers sized on validation"
        + (", every model given the B-L model's hidden states" if args.states else ""),
        "",
        f"Written by `python benchmarks/stall_peers.py{' --states' if args.states else ''}` "
        f"({time.perf_counter() - t_start:.0f} s on this machine; "
        f"{platform.machine()}, torch {torch.__version__}). Data: `{path.relative_to(ROOT)}` (fourteen B-L stall "
        "maneuvers, M = 0.3, 4 ms step"
        + (
            "; every model, peers included, reads the hidden states "
            f"{', '.join(inputs.STATE_CHANNELS[data['rom'].states])} of the B-L model "
            + (
                f"with its constants fitted on the training loads (`model.states_fit`: {', '.join(data['rom'].state_constants)}), "
                if data["rom"].state_constants
                else "of the printed table, "
            )
            + f"`model.states: {data['rom'].states}`"
            if args.states
            else ""
        )
        + "); held-out: its three test motions and the seven of "
        "`configs/maneuvers/stall_generalisation.yaml`. Free runs from steady flow with the initial loads; envelope "
        "NRMSE (RMSE / range of the training loads). Each family's size and learning rate are chosen on the "
        f"validation score; recurrent peers get {args.iterations} Adam iterations. rbfnet's size is chosen among "
        f"those that evaluate no more than {budget} Gaussians a step, as many as `configs/stall.yaml`'s "
        "(issue 15 keeps prediction as fast as it was)"
        + (
            ": "
            + ", ".join(f"{r['model']} scores {r['validation']:.4g} on validation" for r in over)
            + f", beyond the bound, and {'is' if len(over) == 1 else 'are'} not chosen (the chosen {chosen['rbfnet']['model']}: "
            f"{chosen['rbfnet']['validation']:.4g})."
            if over
            else "."
        ),
        "",
        "## Every fit",
        "",
        "| model | weights | validation score | fit s | train mean CN | train mean Cm | held-out mean CN | held-out mean Cm |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        mark = " (chosen)" if chosen[r["family"]] is r else ""
        lines.append(
            f"| {r['model']}{mark} | {r['weights']} | {r['validation']:.4g} | {r['fit_s']:.0f} | "
            f"{_pct(r['train'][:, 0].mean())} | {_pct(r['train'][:, 1].mean())} | "
            f"{_pct(r['held'][:, 0].mean())} | {_pct(r['held'][:, 1].mean())} |"
        )
    fams = list(chosen)
    lines += [
        "",
        "## The chosen models on the held-out motions (CN / Cm)",
        "",
        "| motion | " + " | ".join(chosen[f]["model"] for f in fams) + " |",
        "|---|" + "---|" * len(fams),
    ]
    for i, nm in enumerate(names):
        cells = [f"{_pct(chosen[f]['held'][i, 0])} / {_pct(chosen[f]['held'][i, 1])}" for f in fams]
        lines.append(f"| {nm} | " + " | ".join(cells) + " |")
    lines.append(
        "| mean | "
        + " | ".join(f"{_pct(chosen[f]['held'][:, 0].mean())} / {_pct(chosen[f]['held'][:, 1].mean())}" for f in fams)
        + " |"
    )
    lines.append("")
    for f in fams:
        if f == "rbfnet":
            continue
        peer = chosen[f]["held"]
        wins = [int((ours["held"][:, j] < peer[:, j]).sum()) for j in range(2)]
        both = int(((ours["held"][:, 0] < peer[:, 0]) & (ours["held"][:, 1] < peer[:, 1])).sum())
        lines.append(
            f"- rbfnet against the {chosen[f]['model']}: lower CN error on {wins[0]} of {len(names)} motions, lower Cm "
            f"error on {wins[1]}, both on {both}; the peer's mean CN is {peer[:, 0].mean() / ours['held'][:, 0].mean():.2f}x "
            f"rbfnet's, its mean Cm {peer[:, 1].mean() / ours['held'][:, 1].mean():.2f}x."
        )
    text = "\n".join(lines) + "\n"
    write_text(args.out, text)
    print("\n" + text)
    tmp.cleanup()
    return text


if __name__ == "__main__":
    main()
