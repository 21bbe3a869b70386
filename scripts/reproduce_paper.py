"""Reproduce the studies of Ghoreyshi, Jirasek & Cummings (2013) with rbfnet, and write reports/paper.md.

One command runs them all (about 5 minutes on 2 CPU cores) and writes our numbers beside the
paper's, with figures in reports/paper/:

1. sections 4.1-4.2: a ROM from the six chirps of the Euler-level stand-in (``indicial``), on the
   paper's four test motions, beside the paper's RMSE table; the same on ``beddoes-leishman``;
2. lag order: the validation score of the initial fit for n = 1 ... 8 and the order that
   ``model.n_lags=auto`` picks (the paper chose n = 4 by trial);
3. section 4.3, multi-fidelity at M = 0.3: four ROMs (low only, high only on the two short
   maneuvers, fused, high on all six chirps) on the 10-degree pitch oscillation, with the cost of
   their training data from each level's declared relative cost (the paper: 63 % saved);
4. Fig. 13: the same at M = 0.6, alpha = 5 deg sin(omega t), f = 0.5 Hz;
5. beyond the paper, the stall range (configs/stall_paper.yaml), and study 3 there (configs/stall_fusion.yaml:
   the cheap level's ROM from the eight stall maneuvers, the expensive level from two short ones);
6. time to train and to predict, beside the paper's 88 s and 17 s.

The peers (RBFInterpolator, SysIdentPy, an LSTM, deepSI) have their own report: ``python benchmarks/peers.py``
writes reports/peers.md (about 10 minutes; ``make peers``).

    python scripts/reproduce_paper.py [--out reports/paper.md] [--quick]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from statistics import median

from rbfnet import aero, config, evaluation, plots, training
from rbfnet.conditions import Condition
from rbfnet.data.source import load_sources

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
PAPER_TABLE = {
    "plunge_1hz": (0.0027, 0.0045),
    "ramp_10dps": (0.004, 0.0045),
    "pitch_0p5hz": (0.0069, 0.0042),
    "pitch_2p5hz": (0.012, 0.0159),
}
PAPER_TIMES = "the paper: 88 s to train, 17 s to predict the test motions (its Euler ROM, §4.2)"
PAPER_SAVED = 0.63  # the paper's data cost saved by fusion (§4.3)
REPORTS = ROOT / "reports"


class Study:
    """Trains configs into a work folder and keeps what the report needs."""

    def __init__(self, work: Path, quick: bool):
        self.work, self.quick = work, quick
        self.n = 0

    def overrides(self, extra: list[str]) -> list[str]:
        quick = ["training.phases.0.epochs=12", "training.phases.1.epochs=2"] if self.quick else []
        return extra + quick + ["tracking.tensorboard=false", f"data.cache_dir={self.work / 'cache'}"]

    def train(self, cfg_name: str, extra: list[str] | None = None) -> tuple[training.TrainingResult, Path, float]:
        self.n += 1
        out = self.work / f"{self.n:02d}_{cfg_name}"
        cfg = config.load(CONFIGS / f"{cfg_name}.yaml", self.overrides(extra or []))
        t0 = time.perf_counter()
        res = training.train(cfg, out, quiet=True)
        return res, out, time.perf_counter() - t0


def _test_histories(cfg_name: str, model: str, work: Path, dt: float | None = None):
    cfg = config.load(CONFIGS / f"{cfg_name}.yaml", [f"data.cache_dir={work / 'cache'}"])
    src = [{**s, "model": model} for s in cfg["data"]["test"]]
    return load_sources(src, Condition(**cfg["condition"]), dt or cfg["data"]["dt_s"], cfg["data"]["cache_dir"], "test")


def yaml_maneuvers(path: str) -> list[tuple[str, str]]:
    """(name, spec) of a maneuver file."""
    import yaml

    from rbfnet import maneuvers as mv

    return [(name, m) for name, m in mv.parse_list(yaml.safe_load(Path(path).read_text()))]


def _separation(items, cond: Condition) -> dict[str, tuple[float, float]]:
    """Per maneuver (name, spec or Maneuver): min separation point f and max |vortex CN| on beddoes-leishman."""
    import warnings

    import numpy as np

    from rbfnet import maneuvers as mv

    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the unverified-constants note at M >= 0.5 is in the report's text
        for name, spec in items:
            m = (mv.parse(spec, cond) if isinstance(spec, str) else spec).sample(5e-4)
            loads = aero.get("beddoes-leishman").simulate(m, cond)
            out[name] = (float(np.min(loads.states["f2"])), float(np.max(np.abs(loads.states["cn_v"]))))
    return out


def _rmse(rom, hists, column: str = "rmse") -> dict[str, dict[str, float]]:
    df, _ = evaluation.evaluate(rom, hists)
    return {m: {r.channel: getattr(r, column) for r in g.itertuples()} for m, g in df.groupby("maneuver")}


def _costs_text() -> str:
    """The levels' declared relative costs, as the report states them."""
    return ", ".join(f"{lvl} {aero.get(lvl).relative_cost:g}" for lvl in ("indicial", "beddoes-leishman"))


def _train_split(cfg_name: str, extra: list[str], work: Path) -> tuple[int, float]:
    """(number of maneuvers, simulated seconds) of a config's training data."""
    cfg = config.load(CONFIGS / f"{cfg_name}.yaml", extra + [f"data.cache_dir={work / 'cache'}"])
    hs = load_sources(
        cfg["data"]["train"], Condition(**cfg["condition"]), cfg["data"]["dt_s"], cfg["data"]["cache_dir"]
    )
    return len(hs), float(sum(h.frame["t_s"].iloc[-1] - h.frame["t_s"].iloc[0] for h in hs))


def _cost(cfg_name: str, extra: list[str], work: Path) -> float:
    """Training-data cost: simulated seconds x the level's relative cost, training + validation."""
    cfg = config.load(CONFIGS / f"{cfg_name}.yaml", extra + [f"data.cache_dir={work / 'cache'}"])
    cond, dt = Condition(**cfg["condition"]), cfg["data"]["dt_s"]
    total = 0.0
    for split in ("train", "validation"):
        for src in cfg["data"][split]:
            for h in load_sources([src], cond, dt, cfg["data"]["cache_dir"], split):
                total += (h.frame["t_s"].iloc[-1] - h.frame["t_s"].iloc[0]) * aero.get(src["model"]).relative_cost
    return total


def study_table(st: Study, lines: list[str]) -> tuple[Path, float, dict]:
    """Returns the indicial ROM's checkpoint, its training time, and the quickstart ROM's test NRMSE
    (of the training envelope) for the stall study to compare with."""
    res_e, out_e, t_e = st.train("paper_m03_euler")
    res_b, _, t_b = st.train("quickstart")
    test_e = _test_histories("paper_m03_euler", "indicial", st.work)
    test_b = _test_histories("quickstart", "beddoes-leishman", st.work)
    err_e = _rmse(res_e.rom, test_e)
    err_b = _rmse(res_b.rom, test_b)
    n_train, _ = _train_split("quickstart", [], st.work)
    n_c = {res_e.rom.net.n_centers, res_b.rom.net.n_centers}
    centres = f"a {n_c.pop()}-centre ROM" if len(n_c) == 1 else "a ROM"
    lines += [
        f"## 1. The paper's table (§4.1-4.2): {n_train} chirps, {len(test_b)} test motions",
        "",
        f"Free-run RMSE from steady flow with the initial loads. Paper: its Euler ROM (Cobalt). Ours: {centres} "
        "of the `indicial` level (the Euler stand-in) and of the `beddoes-leishman` level (the RANS stand-in).",
        "",
        "| test motion | paper CN | paper Cm | indicial CN | indicial Cm | beddoes-leishman CN | beddoes-leishman Cm |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, (pc, pm) in PAPER_TABLE.items():
        lines.append(
            f"| {name} | {pc:.2g} | {pm:.2g} | {err_e[name]['CN']:.2e} | {err_e[name]['Cm']:.2e} | "
            f"{err_b[name]['CN']:.2e} | {err_b[name]['Cm']:.2e} |"
        )
    beats = all(err_e[k]["CN"] < pc and err_e[k]["Cm"] < pm for k, (pc, pm) in PAPER_TABLE.items())
    lines += [
        "",
        f"The indicial ROM {'beats' if beats else 'does not beat'} every row of the paper's table. "
        f"Training: {t_e:.0f} s (indicial), {t_b:.0f} s (beddoes-leishman).",
        "",
    ]
    print(f"study 1 done ({t_e + t_b:.0f} s)", flush=True)
    return out_e / "best.pt", t_e, _rmse(res_b.rom, test_b, "nrmse_envelope")


def _ablation_lags() -> dict[int, float] | None:
    """Fully trained validation score by lag order from the committed ablation (scripts/ablation.py)."""
    import pandas as pd

    path = REPORTS / "ablation_quickstart.csv"
    if not path.exists():
        return None
    df = pd.read_csv(path)
    lags = df[df["study"] == "lags"]
    return {int(v.split("=")[1]): float(s) for v, s in zip(lags["variant"], lags["val_score"])}


def _ranking(scores: dict[int, float], among: list[int]) -> str:
    return " < ".join(str(n) for n in sorted(among, key=scores.get))


def _pick(cfg_name: str, st: Study) -> tuple[int, dict[int, float], float]:
    """model.n_lags=auto on a config: the order picked, the initial-fit score by order, seconds."""
    cfg = config.load(CONFIGS / f"{cfg_name}.yaml", st.overrides(["model.n_lags=auto"]))
    cond, dt = Condition(**cfg["condition"]), cfg["data"]["dt_s"]
    tr = load_sources(cfg["data"]["train"], cond, dt, cfg["data"]["cache_dir"])
    va = load_sources(cfg["data"]["validation"], cond, dt, cfg["data"]["cache_dir"])
    log: list[str] = []

    class _Log:
        def log(self, msg):
            log.append(msg)

    t0 = time.perf_counter()
    picked = training.pick_lags(cfg, tr, va, _Log())["model"]["n_lags"]
    scores = dict(part.split(": ") for part in log[0].split("by n: ")[1].rstrip(")").split(", "))
    return int(picked), {int(n): float(v) for n, v in scores.items()}, time.perf_counter() - t0


def study_lags(st: Study, lines: list[str]) -> None:
    picked, scores, secs = _pick("quickstart", st)
    lines += [
        "## 2. Lag order",
        "",
        "The paper chose n = 4 by trial. `model.n_lags=auto` fits the initial model (k-means++ centres, ridge head) "
        "for each n and keeps the best free-run validation score (quickstart data, `beddoes-leishman`):",
        "",
        "| n | " + " | ".join(map(str, scores)) + " |",
        "|---|" + "---|" * len(scores),
        "| validation score | " + " | ".join(f"{v:.3g}" for v in scores.values()) + " |",
        "",
        f"It picks **n = {picked}** ({secs:.0f} s for all {len(scores)}, {secs / len(scores):.1f} s each).",
    ]
    full = _ablation_lags()
    if full:
        common = [n for n in full if n in scores]
        same = sorted(common, key=full.get) == sorted(common, key=scores.get)
        best_full = min(common, key=full.get)
        lines[-1] += (
            f" Fully trained (the committed reports/ablation_quickstart.csv of `python scripts/ablation.py --only "
            f"lags`), the validation score ranks n = {', '.join(map(str, sorted(common)))} as "
            f"{_ranking(full, common)}; the initial fit ranks them {_ranking(scores, common)}: "
            f"{'the same order' if same else 'a different order'}. Fully trained, the best is n = {best_full}"
            f"{'' if best_full == picked else f', not the n = {picked} the initial fit picks'}."
        )
    picked_s, scores_s, secs_s = _pick("stall_paper", st)
    diffs = [b - a for a, b in zip(list(scores_s.values()), list(scores_s.values())[1:])]
    trend = (
        "falls monotonically with n"
        if all(d < 0 for d in diffs)
        else "rises monotonically with n"
        if all(d > 0 for d in diffs)
        else "is not monotonic in n"
    )
    extreme = (
        " (the largest candidate)"
        if picked_s == max(scores_s)
        else " (the smallest candidate)"
        if picked_s == min(scores_s)
        else ""
    )
    lines += [
        "",
        f"In the stall range (`configs/stall_paper.yaml`) it picks **n = {picked_s}**{extreme}; the initial-fit score "
        f"{trend} (" + ", ".join(f"{n}: {v:.3g}" for n, v in scores_s.items()) + f"; {secs_s:.0f} s).",
        "",
    ]
    print("study 2 done", flush=True)


# the fusion studies: fused config, its secondary's config, what the expensive reference trains on
FUSION = {
    "03": {
        "fused": "paper_m03_fusion",
        "euler": "paper_m03_euler",
        "reference": "paper_training.yaml",
        "what": "six chirps",
        "title": "## 3. Multi-fidelity at M = 0.3 (§4.3, Figs. 11-12)",
    },
    "06": {
        "fused": "paper_m06_fusion",
        "euler": "paper_m06_euler",
        "reference": "paper_training.yaml",
        "what": "six chirps",
        "title": "## 4. Multi-fidelity at M = 0.6 (Fig. 13)",
    },
    "stall": {
        "fused": "stall_fusion",
        "euler": "stall_euler",
        "reference": "stall_training.yaml",
        "what": "eight stall maneuvers",
        "title": "### 5b. Multi-fidelity in the stall range",
    },
}


#: fusion strategies trained beside Eq. 7 (`fused`) in each fusion study, on the same data
STRATEGY_ROWS = ("residual", "warm-start")


def _strategy_sentence(rows: dict, ref: dict, data: str = "expensive", each: bool = False) -> str:
    """Which fusion strategy does best (the geometric mean of its CN and Cm RMSE), against the
    reference and against high only on the same ``data``; ``each``: every strategy's ratio to the
    reference too. ``rows``: label ("fused" for Eq. 7, the strategy names, "high") -> {channel: RMSE}."""
    done = [k for k in ("fused", *STRATEGY_ROWS) if k in rows]
    name = {k: "inputs (Eq. 7)" if k == "fused" else k for k in done}
    best = min(done, key=lambda k: (rows[k]["CN"] * rows[k]["Cm"]) ** 0.5)
    b, high = rows[best], rows["high"]
    text = (
        f"Best fusion strategy here: **{name[best]}**, {b['CN'] / ref['CN']:.2f}x / {b['Cm'] / ref['Cm']:.2f}x the "
        f"reference's RMSE (CN / Cm) and {high['CN'] / b['CN']:.2f}x / {high['Cm'] / b['Cm']:.2f}x better than high "
        f"only on the same {data} data (issue 16's target: within 1.5x and at least 1.5x better)."
    )
    if each:
        ratios = ", ".join(
            f"{name[k]} {rows[k]['CN'] / ref['CN']:.2f}x / {rows[k]['Cm'] / ref['Cm']:.2f}x" for k in done
        )
        text += f" Each strategy over the reference (CN / Cm): {ratios}."
    return text


def study_fusion(st: Study, lines: list[str], key: str, low_ckpt: Path | None, figs: Path) -> dict:
    """Four ROMs (low only, high only, fused, the expensive reference) on the study's test motions;
    RMSE averaged over the test motions. Returns the rows (label -> {channel: RMSE})."""
    spec = FUSION[key]
    fused_cfg, euler_cfg, what = spec["fused"], spec["euler"], spec["what"]
    ref_train = str(CONFIGS / "maneuvers" / spec["reference"])
    if low_ckpt is None:
        _, out_low, _ = st.train(euler_cfg)
        low_ckpt = out_low / "best.pt"
    from rbfnet import checkpoint

    low_rom = checkpoint.load(low_ckpt)
    extras = {
        "high": ["fusion.secondary=null"],
        "fused": [f"fusion.secondary={low_ckpt}"],
        "ref": ["fusion.secondary=null", f"data.train.0.maneuvers={ref_train}"],
    }
    n_high, s_high = _train_split(fused_cfg, extras["high"], st.work)
    labels = {
        "low": f"low only ({what}, indicial)",
        "high": f"high only ({n_high} short maneuvers)",
        "fused": "fused (Eq. 7)",
        "ref": f"high on all {what}",
    }
    truth = _test_histories(fused_cfg, "beddoes-leishman", st.work)
    names = [h.name for h in truth]

    def mean_rmse(rom) -> dict[str, float]:
        err = _rmse(rom, truth)
        return {c: float(sum(err[m][c] for m in names) / len(names)) for c in ("CN", "Cm")}

    rows, preds = {"low": mean_rmse(low_rom)}, {}
    _, curves = evaluation.evaluate(low_rom, truth[:1])
    preds["low only"] = curves[0][3]
    for k, extra in extras.items():
        res, _, _ = st.train(fused_cfg, extra)
        rows[k] = mean_rmse(res.rom)
        _, curves = evaluation.evaluate(res.rom, truth[:1])
        preds[labels[k].split(" (")[0]] = curves[0][3]
    # the other fusion strategies (rbfnet.fusion.STRATEGIES) on the same data and secondary
    for name in STRATEGY_ROWS:
        try:
            res, _, _ = st.train(fused_cfg, [f"fusion.secondary={low_ckpt}", f"fusion.strategy={name}"])
        except config.ConfigError as exc:
            labels[name] = f"fused ({name}): not applicable ({exc})"
            continue
        rows[name] = mean_rmse(res.rom)
        labels[name] = f"fused ({name})"
    t, y_true = curves[0][1], curves[0][2]
    fig = plots.fidelity_comparison(t, y_true, preds, title=f"{spec['title'].split('. ', 1)[1]}: {names[0]}")
    plots.save(fig, figs / f"fusion_{'m' + key if key.isdigit() else key}.png")
    low_cost = _cost(euler_cfg, [], st.work)
    costs = {
        "low": low_cost,
        "high": _cost(fused_cfg, extras["high"], st.work),
        "ref": _cost(fused_cfg, extras["ref"], st.work),
    }
    costs["fused"] = costs["high"] + low_cost
    for name in STRATEGY_ROWS:
        costs[name] = costs["fused"]
    ref, fused = rows["ref"], rows["fused"]
    test = (
        f"`{names[0]}`"
        if len(names) == 1
        else f"{len(names)} motions ({', '.join(f'`{n}`' for n in names)}; RMSE averaged)"
    )
    lines += [
        spec["title"],
        "",
        f"Test: {test} on the `beddoes-leishman` level. Data cost: simulated seconds of training and validation "
        f"data x the level's declared relative cost ({_costs_text()}).",
        "",
        "| ROM | RMSE CN | RMSE Cm | data cost | vs reference cost |",
        "|---|---|---|---|---|",
    ]
    for k in ("low", "high", "fused", *STRATEGY_ROWS, "ref"):
        if k not in rows:
            lines.append(f"| {labels[k]} | | | | |")
            continue
        r = rows[k]
        lines.append(
            f"| {labels[k]} | {r['CN']:.2e} | {r['Cm']:.2e} | {costs[k]:.1f} | {costs[k] / costs['ref']:.0%} |"
        )
    below = all(fused[c] < min(rows["low"][c], rows["high"][c]) for c in ("CN", "Cm"))
    within = all(fused[c] <= 1.5 * ref[c] for c in ("CN", "Cm"))
    saved = 1 - costs["fused"] / costs["ref"]
    png = f"fusion_{'m' + key if key.isdigit() else key}.png"
    lines += [
        "",
        f"Fused below both single-fidelity ROMs: **{'yes' if below else 'no'}**; within 1.5x of the expensive "
        f"reference: **{'yes' if within else 'no'}** (CN {fused['CN'] / ref['CN']:.2f}x, Cm {fused['Cm'] / ref['Cm']:.2f}x). "
        f"Data cost saved against the reference: **{saved:.0%}** (the paper: {PAPER_SAVED:.0%}). "
        f"![fusion](paper/{png})",
        "",
        _strategy_sentence(rows, ref),
        "",
    ]
    high = rows["high"]
    if ref["CN"] > high["CN"]:
        # measured, not assumed: how far into separation the reference's data go, against the test
        cond = Condition(**config.load(CONFIGS / f"{fused_cfg}.yaml")["condition"])
        seen = _separation(yaml_maneuvers(ref_train), cond)
        test_f = min(f for f, _ in _separation([(h.name, str(h.meta["maneuver"])) for h in truth], cond).values())
        stalled = [n for n, (f, v) in seen.items() if f < 0.5 or v > 0.05]
        lines += [
            f"Caveat: the expensive reference is *worse* here than the ROM of the two short maneuvers. Its training "
            f"data are mostly stalled flow: {len(stalled)} of its {len(seen)} maneuvers drive the "
            f"`beddoes-leishman` separation point below f = 0.5 or shed a vortex (min f "
            f"{min(f for f, _ in seen.values()):.2f}, max vortex CN {max(v for _, v in seen.values()):.2f}; "
            f"alpha1 and CN1 fall with Mach), while the test stays attached (min f {test_f:.2f}). The "
            "reference spends its centres on dynamic stall the test never reaches; against it the 1.5x verdict "
            "means little.",
            "",
        ]
    if key == "03":
        # what else the fused ROM can be, on the same data: measured here, not assumed
        lines += [
            "Variants of the fused ROM on the same data (free-run RMSE on the same test):",
            "",
            "| fused variant | RMSE CN | RMSE Cm | validation score |",
            "|---|---|---|---|",
        ]
        close = []
        for extra in (
            ["model.n_centers=16"],
            ["model.n_centers=32"],
            ["model.n_centers=192"],
            ["model.n_lags=2"],
            ["model.rbf_lags=2"],
            ["model.width=dim"],
            ["model.lead=0"],
            ["training.phases.1.epochs=0"],
        ):
            res, _, _ = st.train(fused_cfg, [f"fusion.secondary={low_ckpt}"] + extra)
            r = mean_rmse(res.rom)
            lines.append(f"| {' '.join(extra)} | {r['CN']:.2e} | {r['Cm']:.2e} | {res.best_score:.3g} |")
            if all(r[c] <= 1.5 * ref[c] for c in ("CN", "Cm")):
                close.append(" ".join(extra))
        lines += [
            "",
            (
                f"Within 1.5x of the reference: {', '.join(close)}."
                if close
                else "None of them comes within 1.5x of the reference. Our reading (not tested here): "
                f"{s_high:.1f} s of expensive training data ({n_high} maneuvers) leave the "
                "correction to the cheap ROM under-determined; more or longer expensive maneuvers is the next "
                "thing to try."
            ),
            "",
        ]
    print(f"fusion study {key} done", flush=True)
    return rows


def _free_vs_teacher() -> str:
    """What the committed reports/free_vs_teacher_stall.csv (scripts/free_vs_teacher.py) says, in one sentence."""
    import pandas as pd

    path = REPORTS / "free_vs_teacher_stall.csv"
    if not path.exists():
        return "`python scripts/free_vs_teacher.py` compares free-running fine-tuning with teacher forcing alone."
    df = pd.read_csv(path)
    val = df[df["maneuver"] == "(validation score)"].groupby("variant")["value"].mean()
    test = df[df["maneuver"] != "(validation score)"]
    mean = test.groupby("variant")["value"].mean()
    per = test.groupby(["maneuver", "channel", "variant"])["value"].mean().unstack("variant")
    free, teach = "teacher + free", "teacher only"
    worse = [
        f"{m} {c} ({per.loc[(m, c), free] / per.loc[(m, c), teach] - 1:+.0%})"
        for m, c in per.index[per[free] > per[teach]]
    ]
    seeds = sorted(df["seed"].unique())

    def change(a, b):
        return f"{'lowers' if a < b else 'raises'} {{}} by {abs(a / b - 1):.0%}"

    return (
        "Free-running fine-tuning "
        + change(val[free], val[teach]).format("the free-run validation score")
        + " and "
        + (
            change(mean[free], mean[teach]).split(" ", 1)[1]
            if (mean[free] < mean[teach]) == (val[free] < val[teach])
            else change(mean[free], mean[teach])
        ).format("the mean test NRMSE")
        + f" against teacher forcing alone (means over seeds {', '.join(map(str, seeds))}); "
        + (f"it makes {', '.join(worse)} worse" if worse else "no test motion gets worse")
        + " (`python scripts/free_vs_teacher.py`, the committed reports/free_vs_teacher_stall.txt)."
    )


def study_stall(st: Study, lines: list[str], attached_nrmse: dict) -> None:
    import numpy as np

    res, _, secs = st.train("stall_paper")
    truth = _test_histories("stall_paper", "beddoes-leishman", st.work)
    err = _rmse(res.rom, truth)
    nrmse = _rmse(res.rom, truth, "nrmse_envelope")
    cfg = config.load(CONFIGS / "stall_paper.yaml", [f"data.cache_dir={st.work / 'cache'}"])
    train_h = load_sources(
        cfg["data"]["train"], Condition(**cfg["condition"]), cfg["data"]["dt_s"], cfg["data"]["cache_dir"]
    )
    # the angle of attack a maneuver reaches: pitch plus the plunge-induced angle, -atan(h_dot / V)
    v = Condition(**cfg["condition"]).velocity_mps
    peak = [
        float((h.frame["theta_deg"] - np.degrees(np.arctan(h.frame["h_dot_mps"] / v))).abs().max()) for h in train_h
    ]
    vals = [v for e in nrmse.values() for v in e.values()]
    att = sorted(v for e in attached_nrmse.values() for v in e.values())
    lines += [
        "## 5. Beyond the paper: the stall range",
        "",
        f"`configs/stall_paper.yaml`: {len(train_h)} training maneuvers on `beddoes-leishman` whose angle of attack "
        f"(pitch plus plunge-induced) peaks at {min(peak):.0f} to {max(peak):.0f} deg "
        f"(trailing-edge separation, vortex shedding), {1e3 * cfg['data']['dt_s']:g} ms step. Free-run RMSE on "
        f"{len(err)} held-out motions:",
        "",
        "| test motion | RMSE CN | RMSE Cm | NRMSE CN | NRMSE Cm |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {m} | {e['CN']:.3g} | {e['Cm']:.3g} | {nrmse[m]['CN']:.1%} | {nrmse[m]['Cm']:.1%} |" for m, e in err.items()
    ]
    lines += [
        "",
        f"NRMSE: RMSE over the training envelope. Training: {secs:.0f} s. Errors are {min(vals):.1%}-{max(vals):.1%} of "
        f"the training envelope, a median {median(vals) / median(att):.0f} times the quickstart's in attached flow "
        f"(study 1, {min(att):.3%}-{max(att):.3%}). " + _free_vs_teacher(),
        "",
    ]
    print("study 5 done", flush=True)


def study_times(lines: list[str], ckpt: Path, train_s: float) -> None:
    from rbfnet import checkpoint

    rom = checkpoint.load(ckpt)
    cfg = config.load(CONFIGS / "paper_m03_euler.yaml")
    hists = load_sources(cfg["data"]["test"], Condition(**cfg["condition"]), rom.dt_s, None, "test")
    seqs = rom.sequences(hists)
    best = min(_timed(lambda: rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y])) for _ in range(3))
    steps = sum(len(u) for u in seqs.u)
    lines += [
        "## 6. Time to train and to predict",
        "",
        f"Indicial ROM of study 1 on {os.cpu_count()} CPU cores: **{train_s:.0f} s** to train (data generation included), "
        f"**{1e3 * best:.0f} ms** to predict the four test motions ({steps} steps, "
        f"{1e6 * best / steps:.1f} us per step); {PAPER_TIMES}. Rollout benchmarks: `python benchmarks/bench_rollout.py`.",
        "",
    ]


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "reports" / "paper.md"))
    ap.add_argument("--work", help="folder for the runs (default: a temporary folder)")
    ap.add_argument("--quick", action="store_true", help="fewer epochs (a smoke run; numbers not for the report)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    figs = out.parent / "paper"
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        st = Study(Path(args.work) if args.work else Path(tmp), args.quick)
        lines = [
            "# rbfnet beside Ghoreyshi, Jirasek & Cummings (2013)",
            "",
            "Written by `python scripts/reproduce_paper.py`"
            + (" --quick (smoke run)" if args.quick else "")
            + f" on {os.cpu_count()} CPU cores, load average {os.getloadavg()[0]:.1f} at the start (the timings "
            "depend on both). The paper's CFD levels are stood in for by the built-in hierarchy: `indicial` for Euler, "
            "`beddoes-leishman` (semi-empirical, not a RANS solution) for RANS.",
            "",
        ]
        ckpt, t_e, attached = study_table(st, lines)
        study_lags(st, lines)
        study_fusion(st, lines, "03", ckpt, figs)
        study_fusion(st, lines, "06", None, figs)
        study_stall(st, lines, attached)
        study_fusion(st, lines, "stall", None, figs)
        study_times(lines, ckpt, t_e)
    lines += [f"Whole report: {time.perf_counter() - t0:.0f} s.", ""]
    text = "\n".join(lines)
    from rbfnet.atomic import write_text

    write_text(out, text)
    print(text)
    return out


if __name__ == "__main__":
    main()
