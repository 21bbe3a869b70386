"""All peers on the same data, side by side with rbfnet: writes reports/peers.md (and prints it).

Trains rbfnet's quickstart ROM (the six chirps of the ``beddoes-leishman`` level, the paper's
§4.1-4.2 recipe), then runs each peer benchmark on the same config with its defaults and rbfnet's
checkpoint beside it:

* ``peer_rbfinterp.py``: scipy ``RBFInterpolator``, the paper's fixed-centre RBF NARX;
* ``peer_sysidentpy.py``: SysIdentPy's polynomial NARX, degree 1 and 2 (FROLS + AIC), and its
  neural NARX; one model per channel, Cm fed CN's prediction (and degree 1 with independent channels);
* ``peer_lstm.py``: an LSTM of rbfnet's size, and one sized on validation (hidden 14, 32 or 64);
* ``peer_deepsi.py``: deepSI's SUBNET.

Free-run RMSE on the paper's four test motions, fit and predict times. Peers that are not
installed (``pip install -e '.[bench]'``) are listed as skipped. About 16 minutes on 2 cores.

    python benchmarks/peers.py [--out reports/peers.md] [--only lstm deepsi ...]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

# name -> (module, extra arguments): the settings of the committed report
PEERS = {
    "rbfinterp": ("peer_rbfinterp", []),
    "sysidentpy-1": ("peer_sysidentpy", ["--degree", "1"]),
    "sysidentpy-2": ("peer_sysidentpy", ["--degree", "2"]),
    "sysidentpy-nn": ("peer_sysidentpy", ["--kind", "neural"]),
    "lstm": ("peer_lstm", ["--iterations", "1200"]),  # rbfnet's size (1094 weights)
    # and sized on validation (issue 15: peers are never held to rbfnet's size)
    "lstm-sized": ("peer_lstm", ["--iterations", "1200", "--hidden", "14", "32", "64"]),
    "deepsi": ("peer_deepsi", ["--iterations", "1500"]),
    # the README's remark on the cascade: the same linear model with the channels independent
    "sysidentpy-1-independent": ("peer_sysidentpy", ["--degree", "1", "--no-cascade"]),
}


def _rbfnet(config_path: str, ckpt: Path) -> dict:
    from comparison import load, result

    from rbfnet import checkpoint, config, training

    cfg = config.load(config_path, ["tracking.tensorboard=false"])
    t0 = time.perf_counter()
    rom = training.train(cfg, quiet=True).rom
    fit_s = time.perf_counter() - t0
    checkpoint.save(rom, ckpt)
    seqs = load(config_path).seqs["test"]
    rom.predict_inputs(seqs.u[:1], y0=[seqs.y[0][0]])  # builds the compiled kernel outside the timing
    t1 = time.perf_counter()
    preds = rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y])
    return result(f"rbfnet ({rom.net.n_centers} centres, learnable)", seqs, preds, fit_s, time.perf_counter() - t1)


def _markdown(rows: list[dict], skipped: dict[str, str], config_path: str, total_s: float) -> str:
    motions = list(rows[0]["rmse"])
    head = "| model | fit s | predict ms | " + " | ".join(f"{m} CN | {m} Cm" for m in motions) + " |"
    lines = [
        "# rbfnet beside its peers",
        "",
        f"Written by `python benchmarks/peers.py` ({total_s:.0f} s on this machine). Data: `{config_path}` "
        "(six chirps of the `beddoes-leishman` level; validation and test motions as in the paper's "
        "§4.1-4.2). Every model predicts in free run from steady flow with the initial loads. "
        "RMSE of CN and Cm; fit includes each peer's own model selection; predict is the four test motions.",
        "",
        head,
        "|" + "---|" * (3 + 2 * len(motions)),
    ]
    for r in rows:
        cells = [f"{r['rmse'][m][j]:.2e}" for m in motions for j in range(2)]
        lines.append(f"| {r['peer']} | {r['fit_s']:.1f} | {1e3 * r['predict_s']:.0f} | " + " | ".join(cells) + " |")
    ours = rows[0]
    lines += ["", "Ratio of each peer's RMSE to rbfnet's (median over the test motions, CN / Cm):", ""]
    for r in rows[1:]:
        q = np.array([[r["rmse"][m][j] / ours["rmse"][m][j] for j in range(2)] for m in motions])
        with np.errstate(invalid="ignore"):
            med = np.nanmedian(np.where(np.isfinite(q), q, np.inf), axis=0)
        ratio = " / ".join(f"{v:.3g}x" if np.isfinite(v) else "diverged" for v in med)
        lines.append(f"- {r['peer']}: {ratio}; predicts in {r['predict_s'] / ours['predict_s']:.3g}x rbfnet's time")
    for name, why in skipped.items():
        lines.append(f"- {name}: skipped ({why})")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(ROOT / "configs" / "quickstart.yaml"))
    ap.add_argument("--out", default=str(ROOT / "reports" / "peers.md"))
    ap.add_argument("--only", nargs="+", choices=list(PEERS), default=list(PEERS))
    args = ap.parse_args(argv)
    import importlib

    import torch

    from rbfnet.atomic import write_text

    t0 = time.perf_counter()
    skipped: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        ckpt = Path(tmp) / "rbfnet.pt"
        rows = [_rbfnet(args.config, ckpt)]
        for name in args.only:
            module, extra = PEERS[name]
            print(f"\n== {name}", flush=True)
            torch.set_default_dtype(torch.float64)  # as each peer's __main__ has it (deepSI sets its own)
            try:
                rows.append(
                    importlib.import_module(module).main(["--config", args.config, "--checkpoint", str(ckpt), *extra])
                )
            except SystemExit as exc:
                if not isinstance(exc.code, str):  # argparse or a crash: not a missing package
                    raise
                skipped[name] = exc.code  # a peer that is not installed says so and exits
    text = _markdown(
        rows,
        skipped,
        Path(args.config).relative_to(ROOT).as_posix() if Path(args.config).is_relative_to(ROOT) else args.config,
        time.perf_counter() - t0,
    )
    write_text(args.out, text)
    print("\n" + text)
    return text


if __name__ == "__main__":
    main()
