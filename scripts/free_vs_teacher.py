"""Does free-running fine-tuning improve on teacher forcing? Measured, per seed.

For each seed, trains the config twice: with its phases as they are, and with every ``free`` phase
switched off (epochs = 0: the model teacher forcing alone keeps). Prints, per seed, the free-run
validation score of both kept models and the free-run NRMSE (training envelope) of each test
maneuver and channel, then the mean over seeds. With ``--out``, writes the table as CSV and text.

    python scripts/free_vs_teacher.py [--config configs/stall_paper.yaml] [--seeds 0 1 2] [--out reports/free_vs_teacher_stall]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import pandas as pd

from rbfnet import config, training


def _train(cfg_path: str, overrides: list[str]) -> tuple[float, pd.DataFrame, float]:
    cfg = config.load(cfg_path, overrides + ["tracking.tensorboard=false"])
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = training.train(cfg, Path(tmp) / "run", quiet=True)
        seconds = time.perf_counter() - t0
        table = pd.read_csv(Path(tmp) / "run" / "summary.csv")
    return res.best_score, table, seconds


def main(argv: list[str] | None = None) -> pd.DataFrame:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/stall_paper.yaml")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--out", help="write OUT.csv and OUT.txt")
    ap.add_argument("overrides", nargs="*", help="config overrides key.sub=value for both variants")
    args = ap.parse_args(argv)
    phases = config.load(args.config, args.overrides)["training"]["phases"]
    off = [f"training.phases.{i}.epochs=0" for i, ph in enumerate(phases) if ph["kind"] == "free"]
    if not off:
        raise SystemExit(f"{args.config}: no free phase to compare")
    rows = []
    for seed in args.seeds:
        for variant, extra in (("teacher only", off), ("teacher + free", [])):
            score, table, seconds = _train(args.config, args.overrides + [f"seed={seed}"] + extra)
            print(f"seed {seed}, {variant:14s}: validation score {score:.4g} ({seconds:.0f} s)", flush=True)
            rows.append(
                {"seed": seed, "variant": variant, "maneuver": "(validation score)", "channel": "", "value": score}
            )
            for r in table.itertuples():
                rows.append(
                    {
                        "seed": seed,
                        "variant": variant,
                        "maneuver": r.maneuver,
                        "channel": r.channel,
                        "value": r.nrmse_envelope,
                    }
                )
    df = pd.DataFrame(rows)
    wide = df.pivot_table(index=["maneuver", "channel"], columns=["variant", "seed"], values="value")
    mean = df.groupby(["maneuver", "channel", "variant"])["value"].mean().unstack("variant")
    mean["change"] = mean["teacher + free"] / mean["teacher only"] - 1.0
    tests = mean.drop(index="(validation score)", level=0)
    lines = [
        f"free-running fine-tuning vs teacher forcing alone: {args.config}, seeds {args.seeds}",
        "values: free-run validation score, and test NRMSE (RMSE / training envelope) of each maneuver",
        "",
        "per seed:",
        wide.to_string(float_format=lambda v: f"{v:.4f}"),
        "",
        "mean over seeds (change = teacher + free vs teacher only):",
        mean.assign(change=mean["change"].map(lambda v: f"{v:+.1%}")).to_string(float_format=lambda v: f"{v:.4f}"),
        "",
        f"test NRMSE, mean over maneuvers, channels and seeds: teacher only {tests['teacher only'].mean():.4f}, "
        f"teacher + free {tests['teacher + free'].mean():.4f} ({tests['teacher + free'].mean() / tests['teacher only'].mean() - 1:+.1%}); "
        f"better on {(tests['change'] < 0).sum()} of {len(tests)} maneuver-channels",
    ]
    text = "\n".join(lines)
    print("\n" + text)
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(out.with_suffix(".csv"), index=False)
        out.with_suffix(".txt").write_text(text + "\n")
    return df


if __name__ == "__main__":
    main()
