"""One ROM across Mach numbers beside single-Mach ROMs (issue 17): reports/mach.md.

For each level of the Mach-sweep configs (``configs/mach_sweep_euler.yaml``, indicial;
``configs/mach_sweep.yaml``, beddoes-leishman) it trains

- the **Mach-sweep ROM** of the config: one ROM on the training maneuvers at M = 0.2 ... 0.5, with
  the similarity laws of ``rbfnet.similarity`` and the Mach-scheduled inputs;
- the same data with **M as a plain input** (physical time base, no load scaling, no scheduled
  inputs): what the multi-condition settings gain;
- at each test Mach number M, a **single-Mach ROM** trained on the same maneuvers at M alone (the
  same amount of data per Mach), at the Mach-sweep ROM's step there, validated on the validation
  maneuvers at M, its number of centres, width mode and training recipe (``RECIPE``: memory,
  rbf_lags, width scale, start weight, phases) chosen on that validation among the default's and
  the config's;

and measures each one's free-run RMSE on the config's test motions at M = 0.35, 0.45, 0.55
(attached flow: the paper's four; light stall: the three ``light_*``). The verdict is issue 17's
target, computed: at each test Mach, on both levels, in both regimes and channels, the Mach-sweep
ROM's mean RMSE within 1.5x of the single-Mach ROM's.

For the McAlister (1982) measurements (``configs/mcalister_mach.yaml``) it trains one ROM of the
frames at M = 0.07, 0.18 and 0.3 and the same ROM of the M = 0.3 frames alone, and measures both on
the held-out frames at the Mach numbers in between (0.10-0.11, 0.20-0.28).

    python scripts/mach_study.py [--levels euler viscous mcalister] [--quick] [--set KEY=VALUE] [--out reports/mach.md]

About 25 minutes on 2 cores (two trainings at a time; --quick: short phases, a smoke run).
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import platform
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rbfnet import config, similarity, training  # noqa: E402
from rbfnet.atomic import write_text  # noqa: E402
from rbfnet.conditions import Condition  # noqa: E402
from rbfnet.data.source import load_sources  # noqa: E402
from rbfnet.rom import PredictionDiverged  # noqa: E402

LEVELS = {
    "euler": ("mach_sweep_euler", "indicial (inviscid)"),
    "viscous": ("mach_sweep", "beddoes-leishman (viscous)"),
    "mcalister": ("mcalister_mach", "McAlister (1982) measurements"),
}
TARGET = 1.5
PLAIN = {"time_base": "physical", **config.ACROSS_MACH}  # M as a plain input: every Mach-specific setting off
# what a training recipe is (the stall recipe of configs/stall.yaml sets all of them): the single-Mach
# ROMs are tried with the default's and with the Mach-sweep config's
RECIPE = {
    "model": ("memory", "rbf_lags"),
    "training": ("width_scale", "start_weight", "phases"),
}


def _regime(name: str) -> str:
    return "light stall" if name.startswith("light_") else "attached"


def _quick(cfg: dict) -> dict:
    cfg = copy.deepcopy(cfg)
    cfg["training"]["phases"] = [{**cfg["training"]["phases"][0], "epochs": 2}]
    return cfg


def _recipe(cfg: dict) -> dict:
    """The training recipe of a resolved config: its ``RECIPE`` keys, {section: {key: value}}."""
    return {sec: {k: copy.deepcopy(cfg[sec][k]) for k in keys} for sec, keys in RECIPE.items()}


def _single(cfg: dict, mach: float, dt_s: float, n_centers: int, width: str, recipe: dict | None = None) -> dict:
    """The config of a single-Mach ROM at ``mach``: the Mach-sweep config's maneuvers at that Mach
    alone, no Mach input, the step ``dt_s`` (the Mach-sweep ROM's there), with ``recipe`` (of
    :func:`_recipe`) in place of the config's where given."""
    out = copy.deepcopy(cfg)
    for sec, values in (recipe or {}).items():
        out[sec].update(copy.deepcopy(values))
    out["name"] = f"{cfg['name']}_single_M{mach:g}"
    out["condition"]["mach"] = mach
    out["data"]["dt_s"] = dt_s
    for split in ("train", "validation", "test"):
        for src in out["data"][split]:
            src["mach"] = [mach]
    out["model"].update(PLAIN, with_mach=False, n_centers=n_centers, width=width)
    return out


def _job(args) -> dict:
    """Train one config and score it on test histories: {name: (RMSE CN, RMSE Cm)} and the validation score."""
    label, cfg, tests = args
    import torch

    torch.set_num_threads(1)  # two jobs share the two cores
    t0 = time.perf_counter()
    res = training.train(cfg, None, quiet=True)
    rom = res.rom
    ref = Condition(**cfg["condition"])
    hists = load_sources(tests, ref, float(cfg["data"]["dt_s"]), cfg["data"]["cache_dir"], "test", rom.time_base)
    scores = {}
    for h in hists:
        try:
            p = rom.predict(h, warn=False)
        except PredictionDiverged:  # a free run that left the training loads' bound: inf in the tables
            scores[h.name] = (math.inf,) * len(rom.outputs)
            continue
        scores[h.name] = tuple(float(np.sqrt(np.mean((p[o] - h.frame[o]) ** 2))) for o in rom.outputs)
    return {"label": label, "val": res.best_score, "rmse": scores, "time": time.perf_counter() - t0}


def _warm(cfg: dict) -> None:
    """Simulate every history once in this process, so that the parallel jobs only read the cache."""
    ref, dt, tb = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"]), cfg["model"]["time_base"]
    for split in ("train", "validation", "test"):
        load_sources(cfg["data"][split], ref, dt, cfg["data"]["cache_dir"], split, tb)


def study(level: str, quick: bool, work: Path, pool: ProcessPoolExecutor, overrides: list[str] = ()) -> dict:
    name, title = LEVELS[level]
    cfg = config.load(ROOT / "configs" / f"{name}.yaml", list(overrides))
    cfg["data"]["cache_dir"] = str(work / "cache")
    cfg["tracking"]["tensorboard"] = False
    if quick:
        cfg = _quick(cfg)
    test_machs = list(cfg["data"]["test"][0]["mach"])
    multi = config.resolve(cfg, name)
    plain = copy.deepcopy(multi)
    plain["model"].update(PLAIN)
    rom_step = lambda m: similarity.step(  # noqa: E731
        multi["model"]["time_base"],
        multi["data"]["dt_s"],
        Condition(**multi["condition"]),
        Condition(**{**multi["condition"], "mach": m}),
    )
    # the single-Mach ROM is sized and tuned on its validation like the Mach-sweep ROM: the
    # default's and the config's number of centres, widths and training recipe
    defaults = config.defaults()
    recipes = {"default": _recipe(defaults), "config": _recipe(multi)}
    if recipes["default"] == recipes["config"]:
        del recipes["config"]
    variants = sorted(
        {
            (n, w, r)
            for n in (defaults["model"]["n_centers"], int(multi["model"]["n_centers"]))
            for w in (defaults["model"]["width"], multi["model"]["width"])
            for r in recipes
        }
    )
    label = lambda m, n, w, r: f"single M = {m:g}, {n} centres, width {w}, {r} recipe"  # noqa: E731
    singles = {
        (m, n, w, r): _single(multi, m, rom_step(m), n, w, recipes[r]) for m in test_machs for n, w, r in variants
    }
    _warm(multi)
    for c in singles.values():
        _warm(c)
    jobs = [("Mach sweep", multi, multi["data"]["test"]), ("M as a plain input", plain, multi["data"]["test"])]
    jobs += [(label(*key), c, c["data"]["test"]) for key, c in singles.items()]
    out = {r["label"]: r for r in pool.map(_job, jobs)}
    # the single-Mach ROM at each M: the variant with the lowest validation score
    chosen = {}
    for m in test_machs:
        n, w, r = min(variants, key=lambda v: out[label(m, *v)]["val"])
        chosen[m] = out[label(m, n, w, r)] | {"n_centers": n, "width": w, "recipe": r}
    return {
        "level": level,
        "title": title,
        "config": name,
        "machs": test_machs,
        "runs": out,
        "single": chosen,
        "multi": multi,
    }


def mcalister_study(quick: bool, work: Path, pool: ProcessPoolExecutor) -> dict:
    """The measurements across Mach numbers: the ROM of configs/mcalister_mach.yaml (frames at
    M = 0.07, 0.18, 0.3) and the same ROM of the M = 0.3 frames alone (no Mach input, applied at
    the other Mach numbers in the same semichords), on the held-out frames at Mach numbers between."""
    name, title = LEVELS["mcalister"]
    cfg = config.load(ROOT / "configs" / f"{name}.yaml")
    cfg["data"]["cache_dir"] = str(work / "cache")
    cfg["tracking"]["tensorboard"] = False
    if quick:
        cfg = _quick(cfg)
    multi = config.resolve(cfg, name)
    alone = copy.deepcopy(multi)
    for split in ("train", "validation"):
        alone["data"][split] = [s for s in alone["data"][split] if s["mcalister"] != "low-mach"]
    alone["model"].update(config.ACROSS_MACH, with_mach=False)
    jobs = [
        ("across Mach numbers", multi, multi["data"]["test"]),
        ("M = 0.3 frames alone", alone, multi["data"]["test"]),
    ]
    out = {r["label"]: r for r in pool.map(_job, jobs)}
    hists = load_sources(
        multi["data"]["test"],
        Condition(**multi["condition"]),
        multi["data"]["dt_s"],
        None,
        "test",
        multi["model"]["time_base"],
    )
    machs = {h.name: h.condition().mach for h in hists}
    return {"level": "mcalister", "title": title, "config": name, "runs": out, "machs": machs, "multi": multi}


def _mcalister_lines(r: dict) -> list[str]:
    runs, machs = r["runs"], r["machs"]
    a, b = runs["across Mach numbers"], runs["M = 0.3 frames alone"]
    lines = [
        f"## {r['title']}: `configs/{r['config']}.yaml`",
        "",
        "One ROM of the measured frames at M = 0.068-0.072, 0.184-0.186 and 0.28-0.30, beside the same ROM of "
        "the M = 0.3 frames alone (no Mach input; applied at another Mach number in the same semichords). "
        f"Held-out frames at Mach numbers never trained on; validation scores {a['val']:.3g} and {b['val']:.3g}. RMSE of the "
        "free run from steady flow over three cycles.",
        "",
        "| frame | M | across Mach CL | across Mach Cm | M = 0.3 alone CL | M = 0.3 alone Cm |",
        "|---|---|---|---|---|---|",
    ]
    for name in sorted(machs, key=lambda n: (machs[n], n)):
        ra, rb = a["rmse"][name], b["rmse"][name]
        lines.append(
            f"| {name.removeprefix('mcalister_')} | {machs[name]:.3f} | {ra[0]:.3g} | {ra[1]:.3g} | {rb[0]:.3g} | {rb[1]:.3g} |"
        )
    for lo, hi in ((0.1, 0.12), (0.2, 0.28)):
        group = [n for n in machs if lo <= machs[n] <= hi]
        med = [[float(np.median([run["rmse"][n][j] for n in group])) for j in range(2)] for run in (a, b)]
        lines.append(
            f"| median, M = {lo:g}-{hi:g} ({len(group)} frames) | | {med[0][0]:.3g} | {med[0][1]:.3g} | "
            f"{med[1][0]:.3g} | {med[1][1]:.3g} |"
        )
    lines.append("")
    return lines


def _worst(rmse: dict) -> str:
    """The motion with the largest CN RMSE, and its RMSE in each channel."""
    name = max(rmse, key=lambda k: rmse[k][0])
    return f"{name}: CN {rmse[name][0]:.3g}, Cm {rmse[name][1]:.3g}"


def _mean(rmse: dict, mach: float, regime: str, j: int) -> float:
    vals = [v[j] for k, v in rmse.items() if k.endswith(f"_M{mach:g}") and _regime(k) == regime]
    return float(np.mean(vals)) if vals else float("nan")


def report(results: list[dict], wall: float, quick: bool, overrides: list[str] = ()) -> str:
    lines = [
        "# One ROM across Mach numbers (issue 17)",
        "",
        "Written by `python scripts/mach_study.py"
        + "".join(f" --set {o}" for o in overrides)
        + "`"
        + (" --quick (a smoke run: short training)" if quick else "")
        + f"; every number below comes from that run ({wall / 60:.0f} min on {os.cpu_count()} cores, "
        f"{platform.machine()}, Python {platform.python_version()}).",
        "",
        "Each level's Mach-sweep ROM is trained on its config's maneuvers at M = 0.2, 0.3, 0.4, 0.5 and "
        "tested at M = 0.35, 0.45, 0.55 (0.55 outside the trained range). Beside it: the same data with M "
        "as a plain input (physical time base, no load scaling, no scheduled inputs), and at each test "
        "Mach number a single-Mach ROM trained on the same maneuvers at that Mach number alone (its "
        "centres, width mode and training recipe chosen on validation among the default's and the config's). Free-run RMSE from steady flow, mean over the test motions of "
        "each regime (attached: the paper's four test motions; light stall: up to 13 deg).",
        "",
    ]
    verdict = []
    for r in results:
        if r["level"] == "mcalister":
            lines += _mcalister_lines(r)
            continue
        runs, single = r["runs"], r["single"]
        mc = r["multi"]["model"]
        lines += [
            f"## {r['title']}: `configs/{r['config']}.yaml`",
            "",
            f"Mach-sweep ROM: time base `{mc['time_base']}`, load scaling `{mc['load_scaling']}`, mach_order "
            f"{mc['mach_order']}, head_order {mc['head_order']}, linear_order {mc['linear_order']}, Gaussians {'see' if mc['mach_rbf'] else 'blind to'} M, {mc['n_centers']} centres, width {mc['width']}, input memory "
            f"{(str(list(mc['memory'])) + ' semichords') if mc['memory'] else 'none'}, rbf_lags {mc['rbf_lags']}, phases "
            f"{' then '.join(ph['kind'] for ph in r['multi']['training']['phases'])}; validation score {runs['Mach sweep']['val']:.3g} "
            f"(M as a plain input: {runs['M as a plain input']['val']:.3g}). Trained in "
            f"{runs['Mach sweep']['time']:.0f} s.",
            "",
            "| test M | regime | single-Mach CN | single-Mach Cm | Mach sweep CN | Mach sweep Cm | ratio CN | ratio Cm "
            "| M as plain input CN | M as plain input Cm |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for m in r["machs"]:
            for regime in ("attached", "light stall"):
                s = [_mean(single[m]["rmse"], m, regime, j) for j in range(2)]
                u = [_mean(runs["Mach sweep"]["rmse"], m, regime, j) for j in range(2)]
                p = [_mean(runs["M as a plain input"]["rmse"], m, regime, j) for j in range(2)]
                ratio = [a / b for a, b in zip(u, s)]
                verdict.append((r["title"], m, regime, ratio))
                lines.append(
                    f"| {m:g} | {regime} | {s[0]:.3g} | {s[1]:.3g} | {u[0]:.3g} | {u[1]:.3g} | {ratio[0]:.2f} | "
                    f"{ratio[1]:.2f} | {p[0]:.3g} | {p[1]:.3g} |"
                )
        lines += [
            "",
            "Single-Mach ROMs: "
            + "; ".join(
                f"M = {m:g}: {single[m]['n_centers']} centres, width {single[m]['width']}, the "
                f"{single[m]['recipe']}'s training recipe (validation "
                f"{single[m]['val']:.3g}; its worst test motion {_worst(single[m]['rmse'])})"
                for m in r["machs"]
            )
            + ".",
            "",
        ]
    if not verdict:
        return "\n".join(lines)
    met = [v for v in verdict if max(v[3]) <= TARGET]
    worst = max(verdict, key=lambda v: max(v[3]))
    lines += [
        "## Verdict against issue 17's target",
        "",
        f"Target: at each unseen test Mach number, on both levels, in attached flow and light stall, the "
        f"Mach-sweep ROM within {TARGET}x of the single-Mach ROM's RMSE in both channels. Met in "
        f"{len(met)} of {len(verdict)} (level, Mach, regime) cases; "
        + ("**met everywhere**." if len(met) == len(verdict) else "**not met**.")
        + f" Worst: {worst[0]}, M = {worst[1]:g}, {worst[2]}: {worst[3][0]:.2f}x in CN, {worst[3][1]:.2f}x in Cm.",
        "",
        "Cases within the target: "
        + (", ".join(f"{t.split(' ')[0]} M = {m:g} {g}" for t, m, g, _ in met) if met else "none")
        + ".",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", nargs="+", choices=list(LEVELS), default=list(LEVELS))
    ap.add_argument("--quick", action="store_true", help="short training (a smoke run)")
    ap.add_argument("--out", default=str(ROOT / "reports" / "mach.md"))
    ap.add_argument("--jobs", type=int, default=2, help="trainings at a time")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an override of both Mach-sweep configs, as train.py takes it (e.g. model.head_order=2); repeatable",
    )
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(args.jobs) as pool:
        results = [
            mcalister_study(args.quick, Path(tmp), pool)
            if level == "mcalister"
            else study(level, args.quick, Path(tmp), pool, args.set)
            for level in args.levels
        ]
    text = report(results, time.perf_counter() - t0, args.quick, args.set)
    print(text)
    return write_text(Path(args.out), text + "\n")


if __name__ == "__main__":
    main()
