"""What the seed moves in a stall ROM: one config trained from several seeds, each scored as the
probes of ``scripts/stall_probes.py`` score it (validation score, held-out free runs on the ten stall
motions of ``reports/stall.md`` section 1, issue 15's targets), and the seeds' free runs averaged.

The seed sets the k-means++ centres, the batching and torch's initialisation; nothing else differs
between the runs, so the spread is how far one training run's figures can be trusted. Writes
``reports/stall_seeds.md`` (``--out``) and prints the same table.

    python scripts/stall_seeds.py [--config configs/stall_physics.yaml] [--seeds 5] [--cache DIR]

About 2 minutes for configs/stall_physics.yaml on 2 idle cores.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import stall_probes  # noqa: E402

from rbfnet.atomic import write_text  # noqa: E402


def _row(name: str, what: str, roms: list, hists: dict, fit_s: float) -> dict:
    row = stall_probes.free_run_row(name, what, roms, hists, fit_s)
    row["met"] = len(stall_probes._met(row))
    return row


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/stall_physics.yaml")
    ap.add_argument("--seeds", type=int, default=5, help="seeds 0 ... N-1")
    ap.add_argument("--out", default="reports/stall_seeds.md")
    ap.add_argument("--cache", default=None, help="simulation cache folder (default: a temporary one)")
    args = ap.parse_args(argv)
    if args.seeds < 2:
        raise SystemExit("--seeds: at least 2 (a spread needs two runs)")
    torch.set_default_dtype(torch.float64)
    t_start = time.perf_counter()
    tmp = tempfile.TemporaryDirectory()
    cache = args.cache or tmp.name
    base = ["tracking.tensorboard=false", f"data.cache_dir={cache}"]
    rows, roms, hists = [], [], None
    for seed in range(args.seeds):
        cfg, res, fit_s = stall_probes._train(args.config, [*base, f"seed={seed}"])
        hists = hists or stall_probes._hists(cfg, cache)
        roms.append(res.rom)
        rows.append(_row(f"seed {seed}", "", [res.rom], hists, fit_s))
        r = rows[-1]
        print(
            f"seed {seed}: validation {r['validation']:.4g}, held-out {100 * r['mean_CN']:.2f} % / "
            f"{100 * r['mean_Cm']:.2f} %, {r['met']} of 5 targets ({fit_s:.0f} s)",
            flush=True,
        )
    rows.append(_row(f"mean of the {args.seeds} seeds' free runs", "", roms, hists, 0.0))
    tmp.cleanup()

    pct = stall_probes._pct
    lines = [
        f"# What the seed moves: `{args.config}` from {args.seeds} seeds",
        "",
        f"Written by `python scripts/stall_seeds.py --config {args.config} --seeds {args.seeds}` "
        f"({time.perf_counter() - t_start:.0f} s on this machine; {platform.machine()}, torch {torch.__version__}). "
        "Each run differs only in the seed (k-means++ centres, batching, initialisation); scored as the probes of "
        "`reports/stall.md` section 6: validation score, free runs from steady flow on the ten held-out stall "
        "motions (envelope NRMSE), issue 15's targets (mean <= 1.0 % / 1.5 %, worst motion <= 2 % / 3 %, peak CN "
        "error on the pitch oscillations <= 0.10).",
        "",
        "| run | validation score | mean CN | mean Cm | max CN | max Cm | peak CN (pitch) | targets met | fit s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['variant']} | {r['validation']:.4g} | {pct(r['mean_CN'])} | {pct(r['mean_Cm'])} | "
            f"{pct(r['max_CN'])} | {pct(r['max_Cm'])} | {r['peak_pitch']:.3f} | {r['met']} of 5 | {r['fit_s']:.0f} |"
        )
    seeds = rows[:-1]
    span = stall_probes._span
    best = min(seeds, key=lambda r: r["validation"])
    summary = (
        f"Over the {args.seeds} seeds: validation score {span(seeds, 'validation', lambda x: f'{x:.4g}')}, "
        f"held-out mean CN {span(seeds, 'mean_CN', pct)}, Cm {span(seeds, 'mean_Cm', pct)}, worst motion CN "
        f"{span(seeds, 'max_CN', pct)}, Cm {span(seeds, 'max_Cm', pct)}; targets met "
        f"{min(r['met'] for r in seeds)}–{max(r['met'] for r in seeds)} of 5 "
        f"(median held-out mean {pct(float(np.median([r['mean_CN'] for r in seeds])))} / "
        f"{pct(float(np.median([r['mean_Cm'] for r in seeds])))}). The seed that validation would choose, "
        f"{best['variant']}, holds {pct(best['mean_CN'])} / {pct(best['mean_Cm'])}. The {args.seeds} free runs "
        f"averaged: {pct(rows[-1]['mean_CN'])} / {pct(rows[-1]['mean_Cm'])}, worst motion "
        f"{pct(rows[-1]['max_CN'])} / {pct(rows[-1]['max_Cm'])}, {rows[-1]['met']} of 5 targets."
    )
    lines += ["", summary, ""]
    text = "\n".join(lines)
    write_text(Path(args.out), text)
    print(summary)


if __name__ == "__main__":
    main()
