"""An LSTM of about rbfnet's size on the same data, as a peer: accuracy in free run, fit and predict time.

The usual recurrent-network recipe for load prediction: an LSTM (hidden size H, about 1100 weights
for H = 14, close to the quickstart ROM's 1104) reads the same standardised inputs as rbfnet and a
linear layer maps its state to (CN, Cm). It never sees the loads it predicts (an output-error
model), so every prediction is a free run. Each sequence starts with ``--warmup`` steps of the
first input held constant, so the state starts from steady flow as rbfnet's does. Trained by
Adam with full backpropagation through time on random windows of the six training chirps;
the kept model is the best on the validation maneuvers. With several ``--hidden`` sizes, one LSTM
is trained per size and the best on validation is kept (the fit time counts them all). Then the
paper's four test motions.

    python benchmarks/peer_lstm.py [--config configs/quickstart.yaml] [--hidden 14 [32 ...]] [--iterations 400]
                                   [--checkpoint runs/quickstart/best.pt]

With --checkpoint, rbfnet's errors on the same test motions are printed beside it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from comparison import load, report
from torch import nn


class LSTMPeer(nn.Module):
    """(B, T, m) standardised inputs -> (B, T, p) standardised outputs."""

    def __init__(self, m: int, p: int, hidden: int):
        super().__init__()
        self.lstm = nn.LSTM(m, hidden, batch_first=True)
        self.head = nn.Linear(hidden, p)

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        h, _ = self.lstm(u)
        return self.head(h)


def _with_warmup(u: np.ndarray, warmup: int) -> np.ndarray:
    """(T, m) -> (warmup + T, m): the first input held for ``warmup`` steps (a steady past)."""
    return np.concatenate([np.repeat(u[:1], warmup, 0), u])


def _predict(model: LSTMPeer, us: list[np.ndarray], warmup: int) -> list[np.ndarray]:
    with torch.no_grad():
        return [model(torch.as_tensor(_with_warmup(u, warmup))[None])[0, warmup:].numpy() for u in us]


def _score(preds, ys) -> float:
    return float(np.mean([np.sqrt(np.mean((p - y) ** 2)) for p, y in zip(preds, ys)]))


def fit(
    data,
    hidden: int,
    iterations: int,
    window: int,
    warmup: int,
    lr: float,
    seed: int,
    cell: type[nn.Module] | None = None,
    score=None,
    every: int = 20,
):
    """One recurrent peer trained on ``data``'s training maneuvers (``data.U``, ``data.Y``: standardised
    (T, m) / (T, p) arrays per split): (model, best validation score, fit seconds).

    ``cell`` is the module class (default :class:`LSTMPeer`); ``score(model)`` the validation score
    to keep the best iterate by (default: the mean standardised RMSE), evaluated every ``every``
    iterations."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    U, Y = data.U, data.Y
    model = (cell or LSTMPeer)(U["train"][0].shape[1], len(data.rom.outputs), hidden).double()
    if score is None:
        score = lambda m: _score(_predict(m, U["val"], warmup), Y["val"])  # noqa: E731
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, iterations, eta_min=lr / 30)
    best, best_state = float("inf"), None
    t0 = time.perf_counter()
    for it in range(iterations):
        # a window per training maneuver, each preceded by the steady warm-up at its first input
        xs, ys = [], []
        for u, y in zip(U["train"], Y["train"]):
            s = int(rng.integers(0, max(1, len(u) - window)))
            if rng.random() < 0.3:
                s = 0  # starts from steady flow are what the test motions do
            seg_u, seg_y = u[s : s + window], y[s : s + window]
            xs.append(_with_warmup(seg_u, warmup))
            ys.append(np.concatenate([np.repeat(seg_y[:1], warmup, 0), seg_y]))
        L = min(len(x) for x in xs)
        x = torch.as_tensor(np.stack([a[:L] for a in xs]))  # (B, warmup + window, m)
        y = torch.as_tensor(np.stack([a[:L] for a in ys]))  # (B, warmup + window, p)
        loss = ((model(x)[:, warmup:] - y[:, warmup:]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        sched.step()
        if (it + 1) % every == 0 or it + 1 == iterations:
            v = float(score(model))
            if v < best:
                best, best_state = v, {k: t.clone() for k, t in model.state_dict().items()}
            print(f"hidden {hidden}, iteration {it + 1}: loss {loss.item():.3e}, validation {v:.3e}", flush=True)
    model.load_state_dict(best_state)
    return model, best, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> dict:  # see comparison.result
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/quickstart.yaml")
    ap.add_argument(
        "--hidden", type=int, nargs="+", default=[14], help="hidden sizes; with several, the best on validation is kept"
    )
    ap.add_argument("--iterations", type=int, default=400)
    ap.add_argument("--window", type=int, default=600, help="training window (steps), after the warm-up")
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--lr", type=float, default=1e-2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--checkpoint", help="an rbfnet checkpoint of the same config, for the side-by-side table")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    data = load(args.config, args.overrides)
    fits = [fit(data, h, args.iterations, args.window, args.warmup, args.lr, args.seed) for h in args.hidden]
    fit_s = sum(f[2] for f in fits)  # the selection is part of the fit
    k = min(range(len(fits)), key=lambda i: fits[i][1])
    model, hidden = fits[k][0], args.hidden[k]
    n_params = sum(p.numel() for p in model.parameters())
    rom, seqs = data.rom, data.seqs
    t1 = time.perf_counter()
    preds = [rom.y_norm.inverse(p) for p in _predict(model, data.U["test"], args.warmup)]
    predict_s = time.perf_counter() - t1
    sized = f", sized on validation from {', '.join(map(str, args.hidden))}" if len(args.hidden) > 1 else ""
    return report(
        f"LSTM (hidden {hidden}, {n_params} weights{sized})",
        "LSTM",
        seqs["test"],
        preds,
        fit_s,
        predict_s,
        args.checkpoint,
        f", {args.iterations} iterations",
    )


if __name__ == "__main__":
    main()
