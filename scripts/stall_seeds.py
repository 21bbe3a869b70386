"""What the seed moves in a stall ROM: one config trained from several seeds, each scored as the
probes of ``scripts/stall_probes.py`` score it (validation score, held-out free runs on the ten stall
motions of ``reports/stall.md`` section 1, issue 15's targets), and the seeds' free runs averaged;
then the same seeds for variants of the config (``--variant``), each row summarising the spread.

The seed sets the k-means++ centres, the batching and torch's initialisation; nothing else differs
between the runs of one config, so the spread is how far one training run's figures can be trusted.
Every ROM is trained with its own config's validation set (which picks its iterates, ridge and
kept phase) and scored on the first config's, so that the validation column compares alike. The
training maneuvers' free-run error is in the table too: a seed that lands a better fit there than
the validation score shows is a validation set that does not see what the training learnt. Writes
``reports/stall_seeds.md`` (``--out``) and prints the same figures.

    python scripts/stall_seeds.py [--config configs/stall_physics.yaml] [--seeds 8] [--cache DIR]
                                  [--variant "LABEL=KEY=VALUE;KEY=VALUE" ...]

About 30 minutes for configs/stall_physics.yaml and its eight default variants from 8 seeds on 2 idle cores.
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

#: the variants of the default run (``make states``): what the config's choices do, seed by seed
DEFAULT_VARIANTS = (
    "one stage=fusion.stages=1",
    "three stages=fusion.stages=3",
    # one width per centre (model.width: center) where the config has one per centre and input
    # channel: what the anisotropic widths are worth, seed by seed
    "one width per centre=model.width=center",
    "one stage, the narrow validation set=fusion.stages=1;"
    "data.validation=[{model: beddoes-leishman, maneuvers: configs/maneuvers/stall_validation.yaml}]",
    # the state models (model.states): f'', tau_v, CN_v alone, and with f' but not CN'
    "the states of beddoes-leishman=model.states=beddoes-leishman",
    "the states of beddoes-leishman-sep=model.states=beddoes-leishman-sep",
    # the state model's constants as printed (model.states_fit []) where the config fits them
    "the published constants=model.states_fit=[]",
    # the centres of a stage: fewer Gaussians a step
    "96 centres=model.n_centers=96",
)


def _row(name: str, what: str, roms: list, hists: dict, fit_s: float) -> dict:
    row = stall_probes.free_run_row(name, what, roms, hists, fit_s)
    row["met"] = len(stall_probes._met(row))
    return row


def variant(text: str) -> tuple[str, list[str]]:
    """``"LABEL=KEY=VALUE;KEY=VALUE"`` -> (label, overrides); a label alone has no overrides."""
    label, _, rest = text.partition("=")
    if not label.strip():
        raise argparse.ArgumentTypeError(f"--variant {text!r}: needs LABEL=KEY=VALUE;...")
    return label.strip(), [o.strip() for o in rest.split(";") if o.strip()]


def seeds_of(cfg_path: str, over: list[str], n: int, base: list[str], hists: dict | None, cache: str, label: str):
    """Train ``cfg_path`` with ``over`` from seeds 0 ... n - 1: (rows, one per seed, the seeds' free
    runs averaged last; the histories scored on, the first config's when ``hists`` is None)."""
    rows, roms = [], []
    for seed in range(n):
        cfg, res, fit_s = stall_probes._train(cfg_path, [*base, *over, f"seed={seed}"])
        hists = hists or stall_probes._hists(cfg, cache)
        roms.append(res.rom)
        rows.append(_row(f"seed {seed}", "", [res.rom], hists, fit_s))
        r = rows[-1]
        print(
            f"{label}, seed {seed}: validation {r['validation']:.4g}, training {100 * r['train_CN']:.2f} % / "
            f"{100 * r['train_Cm']:.2f} %, held-out {100 * r['mean_CN']:.2f} % / {100 * r['mean_Cm']:.2f} %, "
            f"{r['met']} of 5 targets ({fit_s:.0f} s)",
            flush=True,
        )
    rows.append(_row(f"mean of the {n} seeds' free runs", "", roms, hists, 0.0))
    return rows, hists


def spread(rows: list[dict]) -> dict:
    """Over the seeds' rows (the averaged row last, left out): spans, the validation choice, medians."""
    seeds = rows[:-1]
    pct, span = stall_probes._pct, stall_probes._span
    best = min(seeds, key=lambda r: r["validation"])
    return {
        "validation": span(seeds, "validation", lambda x: f"{x:.4g}"),
        "train_Cm": span(seeds, "train_Cm", pct),
        "mean_CN": span(seeds, "mean_CN", pct),
        "mean_Cm": span(seeds, "mean_Cm", pct),
        "max_CN": span(seeds, "max_CN", pct),
        "max_Cm": span(seeds, "max_Cm", pct),
        "met": f"{min(r['met'] for r in seeds)}–{max(r['met'] for r in seeds)}",
        "best": best,
        "median_CN": pct(float(np.median([r["mean_CN"] for r in seeds]))),
        "median_Cm": pct(float(np.median([r["mean_Cm"] for r in seeds]))),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/stall_physics.yaml")
    ap.add_argument("--seeds", type=int, default=8, help="seeds 0 ... N-1")
    ap.add_argument(
        "--variant",
        type=variant,
        action="append",
        default=None,
        help='"LABEL=KEY=VALUE;KEY=VALUE": the config with these overrides from the same seeds (repeatable; '
        "default: those of DEFAULT_VARIANTS; --variant none for the config alone)",
    )
    ap.add_argument("--out", default="reports/stall_seeds.md")
    ap.add_argument("--cache", default=None, help="simulation cache folder (default: a temporary one)")
    args = ap.parse_args(argv)
    if args.seeds < 2:
        raise SystemExit("--seeds: at least 2 (a spread needs two runs)")
    if args.variant is None:
        variants = [variant(v) for v in DEFAULT_VARIANTS]
    else:
        variants = [v for v in args.variant if v != ("none", [])]
    torch.set_default_dtype(torch.float64)
    t_start = time.perf_counter()
    tmp = tempfile.TemporaryDirectory()
    cache = args.cache or tmp.name
    base = ["tracking.tensorboard=false", f"data.cache_dir={cache}"]
    rows, hists = seeds_of(args.config, [], args.seeds, base, None, cache, args.config)
    others = [
        (label, over, seeds_of(args.config, over, args.seeds, base, hists, cache, label)[0]) for label, over in variants
    ]
    tmp.cleanup()

    pct = stall_probes._pct
    lines = [
        f"# What the seed moves: `{args.config}` from {args.seeds} seeds",
        "",
        f"Written by `python scripts/stall_seeds.py --config {args.config} --seeds {args.seeds}` "
        f"({time.perf_counter() - t_start:.0f} s on this machine; {platform.machine()}, torch {torch.__version__}). "
        "Each run differs only in the seed (k-means++ centres, batching, initialisation); scored as the probes of "
        "`reports/stall.md` section 6: validation score (on the config's validation set), free runs from steady "
        "flow on the fourteen training maneuvers and the ten held-out stall motions (envelope NRMSE), issue 15's "
        "targets (mean <= 1.0 % / 1.5 %, worst motion <= 2 % / 3 %, peak CN error on the pitch oscillations <= 0.10).",
        "",
        "| run | validation score | training CN | training Cm | mean CN | mean Cm | max CN | max Cm | "
        "peak CN (pitch) | targets met | fit s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['variant']} | {r['validation']:.4g} | {pct(r['train_CN'])} | {pct(r['train_Cm'])} | "
            f"{pct(r['mean_CN'])} | {pct(r['mean_Cm'])} | {pct(r['max_CN'])} | {pct(r['max_Cm'])} | "
            f"{r['peak_pitch']:.3f} | {r['met']} of 5 | {r['fit_s']:.0f} |"
        )
    s = spread(rows)
    best = s["best"]
    summary = (
        f"Over the {args.seeds} seeds: validation score {s['validation']}, held-out mean CN {s['mean_CN']}, "
        f"Cm {s['mean_Cm']}, worst motion CN {s['max_CN']}, Cm {s['max_Cm']}; targets met {s['met']} of 5 "
        f"(median held-out mean {s['median_CN']} / {s['median_Cm']}). The seed that validation would choose, "
        f"{best['variant']}, holds {pct(best['mean_CN'])} / {pct(best['mean_Cm'])}. The {args.seeds} free runs "
        f"averaged: {pct(rows[-1]['mean_CN'])} / {pct(rows[-1]['mean_Cm'])}, worst motion "
        f"{pct(rows[-1]['max_CN'])} / {pct(rows[-1]['max_Cm'])}, {rows[-1]['met']} of 5 targets."
    )
    lines += ["", summary]
    if others:
        lines += [
            "",
            "## Variants, from the same seeds",
            "",
            "Each the config with the overrides shown, trained with its own validation set and scored on the "
            "config's. Spans over the seeds; `chosen` is the seed of the lowest validation score.",
            "",
            "| variant | overrides | validation score | training Cm | mean CN | mean Cm | max CN | max Cm | "
            "targets met | chosen: mean CN / Cm |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
            f"| the config | | {s['validation']} | {s['train_Cm']} | {s['mean_CN']} | {s['mean_Cm']} | {s['max_CN']} | "
            f"{s['max_Cm']} | {s['met']} | {pct(best['mean_CN'])} / {pct(best['mean_Cm'])} |",
        ]
        for label, over, vrows in others:
            v = spread(vrows)
            shown = "; ".join(f"`{o}`" for o in over)
            lines.append(
                f"| {label} | {shown} | {v['validation']} | {v['train_Cm']} | {v['mean_CN']} | {v['mean_Cm']} | "
                f"{v['max_CN']} | {v['max_Cm']} | {v['met']} | {pct(v['best']['mean_CN'])} / {pct(v['best']['mean_Cm'])} |"
            )
        lines += ["", "Seed by seed (validation score; training Cm; held-out mean CN / Cm):", ""]
        for label, _, vrows in [("the config", [], rows), *others]:
            lines.append(
                f"- {label}: "
                + "; ".join(
                    f"{r['variant']} {r['validation']:.4g}, {pct(r['train_Cm'])}, {pct(r['mean_CN'])} / {pct(r['mean_Cm'])}"
                    for r in vrows[:-1]
                )
            )
    lines.append("")
    text = "\n".join(lines)
    write_text(Path(args.out), text)
    print(summary)


if __name__ == "__main__":
    main()
