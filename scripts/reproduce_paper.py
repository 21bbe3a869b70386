"""Reproduce the studies of Ghoreyshi, Jirasek & Cummings (2013) with rbfnet, and write reports/paper.md.

One command runs them all (about 6 minutes on 2 CPU cores) and writes our numbers beside the
paper's, with figures in reports/paper/:

1. sections 4.1-4.2: a ROM from the six chirps of the Euler-level stand-in (``indicial``), on the
   paper's four test motions, beside the paper's RMSE table; the same on ``beddoes-leishman``;
2. lag order: the validation score of the initial fit for n = 1 ... 8 and the order that
   ``model.n_lags=auto`` picks (the paper chose n = 4 by trial);
3. section 4.3, multi-fidelity at M = 0.3: four ROMs (low only, high only on the two short
   maneuvers, fused, high on all six chirps) on the 10-degree pitch oscillation, with the cost of
   their training data from each level's declared relative cost (the paper: 63 % saved);
4. Fig. 13: the same at M = 0.6, alpha = 5 deg sin(omega t), f = 0.5 Hz;
5. beyond the paper, the stall range (configs/stall.yaml);
6. time to train and to predict, beside the paper's 88 s and 17 s.

Not yet here (issue 4): the peers (SysIdentPy, deepSI, an LSTM) and the fusion study in the stall range.

    python scripts/reproduce_paper.py [--out reports/paper.md] [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rbfnet import aero, config, evaluation, plots, training
from rbfnet.conditions import Condition
from rbfnet.data.source import load_sources

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
PAPER_TABLE = {"plunge_1hz": (0.0027, 0.0045), "ramp_10dps": (0.004, 0.0045),
               "pitch_0p5hz": (0.0069, 0.0042), "pitch_2p5hz": (0.012, 0.0159)}
PAPER_TIMES = "the paper: 88 s to train, 17 s to predict the test motions (its Euler ROM, §4.2)"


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


def _rmse(rom, hists) -> dict[str, dict[str, float]]:
    df, _ = evaluation.evaluate(rom, hists)
    return {m: {r.channel: r.rmse for r in g.itertuples()} for m, g in df.groupby("maneuver")}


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


def study_table(st: Study, lines: list[str]) -> tuple[Path, float]:
    lines += ["## 1. The paper's table (§4.1-4.2): six chirps, four test motions", "",
              "Free-run RMSE from steady flow with the initial loads. Paper: its Euler ROM (Cobalt). Ours: a 96-centre ROM "
              "of the `indicial` level (the Euler stand-in) and of the `beddoes-leishman` level (the RANS stand-in).", "",
              "| test motion | paper CN | paper Cm | indicial CN | indicial Cm | beddoes-leishman CN | beddoes-leishman Cm |",
              "|---|---|---|---|---|---|---|"]
    res_e, out_e, t_e = st.train("paper_m03_euler")
    res_b, _, t_b = st.train("quickstart")
    err_e = _rmse(res_e.rom, _test_histories("paper_m03_euler", "indicial", st.work))
    err_b = _rmse(res_b.rom, _test_histories("quickstart", "beddoes-leishman", st.work))
    for name, (pc, pm) in PAPER_TABLE.items():
        lines.append(f"| {name} | {pc:.2g} | {pm:.2g} | {err_e[name]['CN']:.2e} | {err_e[name]['Cm']:.2e} | "
                     f"{err_b[name]['CN']:.2e} | {err_b[name]['Cm']:.2e} |")
    beats = all(err_e[k]["CN"] < pc and err_e[k]["Cm"] < pm for k, (pc, pm) in PAPER_TABLE.items())
    lines += ["", f"The indicial ROM {'beats' if beats else 'does not beat'} every row of the paper's table. "
              f"Training: {t_e:.0f} s (indicial), {t_b:.0f} s (beddoes-leishman).", ""]
    print(f"study 1 done ({t_e + t_b:.0f} s)", flush=True)
    return out_e / "best.pt", t_e


def study_lags(st: Study, lines: list[str]) -> None:
    cfg = config.load(CONFIGS / "quickstart.yaml", st.overrides(["model.n_lags=auto"]))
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
    lines += ["## 2. Lag order", "",
              "The paper chose n = 4 by trial. `model.n_lags=auto` fits the initial model (k-means++ centres, ridge head) "
              "for each n and keeps the best free-run validation score (quickstart data, `beddoes-leishman`):", "",
              "| n | " + " | ".join(scores) + " |", "|---|" + "---|" * len(scores),
              "| validation score | " + " | ".join(f"{float(v):.3g}" for v in scores.values()) + " |", "",
              f"It picks **n = {picked}** ({time.perf_counter() - t0:.0f} s for all eight). Fully trained, "
              "`python scripts/ablation.py --only lags` ranks the orders the same way (reports/ablation_quickstart.txt).", ""]
    print("study 2 done", flush=True)


def study_fusion(st: Study, lines: list[str], mach: str, low_ckpt: Path | None, figs: Path) -> None:
    fused_cfg, euler_cfg = f"paper_m{mach}_fusion", f"paper_m{mach}_euler"
    chirps = str(CONFIGS / "maneuvers" / "paper_training.yaml")
    if low_ckpt is None:
        _, out_low, _ = st.train(euler_cfg)
        low_ckpt = out_low / "best.pt"
    from rbfnet import checkpoint

    low_rom = checkpoint.load(low_ckpt)
    variants = {
        "high only (2 short maneuvers)": ["fusion.secondary=null"],
        "fused (Eq. 7)": [f"fusion.secondary={low_ckpt}"],
        "high on all six chirps": ["fusion.secondary=null", f"data.train.0.maneuvers={chirps}"],
    }
    truth = _test_histories(fused_cfg, "beddoes-leishman", st.work)
    name = truth[0].name
    rows, preds, times = {}, {}, {}
    rows["low only (six chirps, indicial)"] = _rmse(low_rom, truth)[name]
    _, curves = evaluation.evaluate(low_rom, truth)
    preds["low only"] = curves[0][3]
    for label, extra in variants.items():
        res, out, secs = st.train(fused_cfg, extra)
        rows[label] = _rmse(res.rom, truth)[name]
        _, curves = evaluation.evaluate(res.rom, truth)
        preds[label.split(" (")[0]] = curves[0][3]
        times[label] = secs
    t, y_true = curves[0][1], curves[0][2]
    fig = plots.fidelity_comparison(t, y_true, preds, title=f"M = 0.{mach[1]}: {name}")
    plots.save(fig, figs / f"fusion_m{mach}.png")
    low_cost = _cost(euler_cfg, [], st.work)
    costs = {"low only (six chirps, indicial)": low_cost,
             "high only (2 short maneuvers)": _cost(fused_cfg, ["fusion.secondary=null"], st.work),
             "high on all six chirps": _cost(fused_cfg, ["fusion.secondary=null", f"data.train.0.maneuvers={chirps}"], st.work)}
    costs["fused (Eq. 7)"] = costs["high only (2 short maneuvers)"] + low_cost
    ref = rows["high on all six chirps"]
    fused = rows["fused (Eq. 7)"]
    title = "## 3. Multi-fidelity at M = 0.3 (§4.3, Figs. 11-12)" if mach == "03" else "## 4. Multi-fidelity at M = 0.6 (Fig. 13)"
    lines += [title, "",
              f"Test: `{name}` on the `beddoes-leishman` level. Data cost: simulated seconds of training and validation "
              "data x the level's declared relative cost (indicial 1, beddoes-leishman 5).", "",
              "| ROM | RMSE CN | RMSE Cm | data cost | vs reference cost |", "|---|---|---|---|---|"]
    for label in ("low only (six chirps, indicial)", "high only (2 short maneuvers)", "fused (Eq. 7)", "high on all six chirps"):
        r = rows[label]
        lines.append(f"| {label} | {r['CN']:.2e} | {r['Cm']:.2e} | {costs[label]:.1f} | "
                     f"{costs[label] / costs['high on all six chirps']:.0%} |")
    singles = [rows["low only (six chirps, indicial)"], rows["high only (2 short maneuvers)"]]
    below = all(fused[c] < min(s[c] for s in singles) for c in ("CN", "Cm"))
    within = all(fused[c] <= 1.5 * ref[c] for c in ("CN", "Cm"))
    saved = 1 - costs["fused (Eq. 7)"] / costs["high on all six chirps"]
    lines += ["", f"Fused below both single-fidelity ROMs: **{'yes' if below else 'no'}**; within 1.5x of the expensive "
              f"reference: **{'yes' if within else 'no'}** (CN {fused['CN'] / ref['CN']:.2f}x, Cm {fused['Cm'] / ref['Cm']:.2f}x). "
              f"Data cost saved against the reference: **{saved:.0%}** (the paper: 63 %). "
              f"![fusion](paper/fusion_m{mach}.png)", ""]
    high = rows["high only (2 short maneuvers)"]
    if ref["CN"] > high["CN"]:
        lines += ["Caveat: the expensive reference (six chirps on the expensive level) is *worse* here than the ROM of the "
                  "two short maneuvers, which we do not yet understand; against such a reference the 1.5x verdict means "
                  "little.", ""]
    if mach == "03":
        # what else the fused ROM can be, on the same data: measured here, not assumed
        lines += ["Variants of the fused ROM on the same data (free-run RMSE on the same test):", "",
                  "| fused variant | RMSE CN | RMSE Cm | validation score |", "|---|---|---|---|"]
        close = []
        for extra in (["model.n_centers=16"], ["model.n_centers=32"], ["model.n_centers=192"], ["model.n_lags=2"],
                      ["model.rbf_lags=2"], ["model.width=dim"], ["model.lead=0"], ["training.phases.1.epochs=0"]):
            res, _, _ = st.train(fused_cfg, [f"fusion.secondary={low_ckpt}"] + extra)
            r = _rmse(res.rom, truth)[name]
            lines.append(f"| {' '.join(extra)} | {r['CN']:.2e} | {r['Cm']:.2e} | {res.best_score:.3g} |")
            if all(r[c] <= 1.5 * ref[c] for c in ("CN", "Cm")):
                close.append(" ".join(extra))
        lines += ["", (f"Within 1.5x of the reference: {', '.join(close)}." if close else
                       "None of them comes within 1.5x of the reference: three seconds of expensive data leave the "
                       "correction to the cheap ROM under-determined; more or longer expensive maneuvers is the next "
                       "thing to try."), ""]
    print(f"study {3 if mach == '03' else 4} done", flush=True)


def study_stall(st: Study, lines: list[str]) -> None:
    res, _, secs = st.train("stall")
    err = _rmse(res.rom, _test_histories("stall", "beddoes-leishman", st.work))
    lines += ["## 5. Beyond the paper: the stall range", "",
              "`configs/stall.yaml`: eight training maneuvers reaching 19-20 deg on `beddoes-leishman` (trailing-edge "
              "separation, vortex shedding), 4 ms step. Free-run RMSE on three held-out motions:", "",
              "| test motion | RMSE CN | RMSE Cm |", "|---|---|---|"]
    lines += [f"| {m} | {e['CN']:.3g} | {e['Cm']:.3g} |" for m, e in err.items()]
    lines += ["", f"Training: {secs:.0f} s. Errors are 2-5 % of the training envelope, an order of magnitude above attached "
              "flow. Free-running fine-tuning lowers the validation score by about 30 % and the test NRMSE by about 16 % "
              "against teacher forcing alone, but makes the plunge motion worse (`python scripts/free_vs_teacher.py`, "
              "reports/free_vs_teacher_stall.txt). The fusion study in the stall range is not done yet.", ""]
    print("study 5 done", flush=True)


def study_times(lines: list[str], ckpt: Path, train_s: float) -> None:
    from rbfnet import checkpoint

    rom = checkpoint.load(ckpt)
    cfg = config.load(CONFIGS / "paper_m03_euler.yaml")
    hists = load_sources(cfg["data"]["test"], Condition(**cfg["condition"]), rom.dt_s, None, "test")
    seqs = training.prepare(hists, rom.inputs, rom.with_mach, rom.outputs, rom.condition)
    best = min(_timed(lambda: rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y])) for _ in range(3))
    steps = sum(len(u) for u in seqs.u)
    lines += ["## 6. Time to train and to predict", "",
              f"Indicial ROM of study 1 on 2 CPU cores: **{train_s:.0f} s** to train (data generation included), "
              f"**{1e3 * best:.0f} ms** to predict the four test motions ({steps} steps, "
              f"{1e6 * best / steps:.1f} us per step); {PAPER_TIMES}. Rollout benchmarks: `python benchmarks/bench_rollout.py`.", ""]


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
        lines = ["# rbfnet beside Ghoreyshi, Jirasek & Cummings (2013)", "",
                 "Written by `python scripts/reproduce_paper.py`" + (" --quick (smoke run)" if args.quick else "") +
                 ". The paper's CFD levels are stood in for by the built-in hierarchy: `indicial` for Euler, "
                 "`beddoes-leishman` (semi-empirical, not a RANS solution) for RANS.", ""]
        ckpt, t_e = study_table(st, lines)
        study_lags(st, lines)
        study_fusion(st, lines, "03", ckpt, figs)
        study_fusion(st, lines, "06", None, figs)
        study_stall(st, lines)
        study_times(lines, ckpt, t_e)
    lines += [f"Whole report: {time.perf_counter() - t0:.0f} s.", ""]
    text = "\n".join(lines)
    from rbfnet.atomic import write_text

    write_text(out, text)
    print(text)
    return out


if __name__ == "__main__":
    main()
