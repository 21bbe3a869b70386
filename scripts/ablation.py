"""Ablation of the ROM's main choices on a config (default: the quickstart).

Trains one ROM per variant (lag order n, number of centres, linear term, what the RBF layer sees,
the input set, the training phases) and prints the free-run RMSE of CN and Cm on the config's
test motions, the validation score and the training time, beside the paper's RMSE table
(Ghoreyshi et al. 2013, §4.2) where the test set is the paper's.

    python scripts/ablation.py [--config configs/quickstart.yaml] [--only lags,centers] [--out reports/ablation.csv]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from rbfnet import config, training

PAPER = {
    "plunge_1hz": (0.0027, 0.0045),
    "ramp_10dps": (0.004, 0.0045),
    "pitch_0p5hz": (0.0069, 0.0042),
    "pitch_2p5hz": (0.012, 0.0159),
}

STUDIES = {
    "default": [[]],
    "lags": [[f"model.n_lags={n}"] for n in (1, 2, 3, 4, 6, 8)],
    "centers": [[f"model.n_centers={k}"] for k in (8, 16, 32, 64, 96, 128, 192)],
    "linear": [["model.linear=false"], ["model.linear=false", "model.n_centers=192"]],
    "rbf_lags": [["model.rbf_lags=2"], ["model.rbf_lags=null"]],
    "inputs": [["model.inputs=paper"]],
    "phases": [
        ["training.phases.0.epochs=0", "training.phases.1.epochs=0"],
        ["training.phases.1.epochs=0"],
        ["training.phases.0.epochs=0"],
    ],
}


def run(cfg_path: str, overrides: list[str]) -> dict:
    cfg = config.load(cfg_path, overrides + ["tracking.tensorboard=false"])
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = training.train(cfg, Path(tmp) / "run", quiet=True)
        seconds = time.perf_counter() - t0
        table = pd.read_csv(Path(tmp) / "run" / "summary.csv")
    row = {
        "variant": " ".join(overrides) or "(defaults)",
        "val_score": res.best_score,
        "train_s": seconds,
        "n_params": sum(p.numel() for p in res.rom.net.parameters()),
    }
    for r in table.itertuples():
        row[f"{r.maneuver}/{r.channel}"] = r.rmse
    for ph in res.phase_scores:
        row[f"score_{ph['phase']}"] = ph["best_score"]
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/quickstart.yaml")
    ap.add_argument("--only", default=",".join(STUDIES), help=f"studies to run: {', '.join(STUDIES)}")
    ap.add_argument("--out", default=None, help="also write the table as CSV")
    args = ap.parse_args(argv)
    rows = []
    for study in args.only.split(","):
        for ov in STUDIES[study]:
            row = run(args.config, ov)
            row["study"] = study
            rows.append(row)
            print(f"[{study}] {row['variant']}: val {row['val_score']:.3g}, {row['train_s']:.0f} s", flush=True)
            if args.out:  # keep what is done if a later variant fails or the run is stopped
                Path(args.out).parent.mkdir(parents=True, exist_ok=True)
                pd.DataFrame(rows).to_csv(args.out, index=False)
    df = pd.DataFrame(rows)
    rmse_cols = [c for c in df.columns if "/" in c]
    with pd.option_context("display.width", 250, "display.max_columns", 50, "display.float_format", "{:.2e}".format):
        print("\nfree-run RMSE on the test motions (from steady flow with the initial loads):")
        print(df[["study", "variant", "n_params", "train_s", "val_score"] + rmse_cols].to_string(index=False))
        names = {c.split("/")[0] for c in rmse_cols}
        if names <= set(PAPER):
            print(
                "\npaper (Ghoreyshi et al. 2013, Euler ROM): "
                + ", ".join(f"{m} CN {PAPER[m][0]:g} Cm {PAPER[m][1]:g}" for m in PAPER)
            )
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(args.out, index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
