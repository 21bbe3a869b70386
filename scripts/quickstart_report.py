"""Run the quickstart as a new user does (``python train.py``) and write reports/quickstart.md.

Every figure of the README's "Results (quickstart ...)" section comes from this report: the time
the run takes and its parts, the model it keeps (phase, epoch, validation score) against the best
teacher-forced one, the free-run RMSE on the paper's four test motions of the kept model and of
teacher forcing alone (the same config with the free phase switched off), and the worst error on
the eight motions of ``configs/maneuvers/generalisation.yaml``. Training is deterministic in
float64 on one machine, but the free-running phase amplifies rounding differences between CPUs
and numpy builds: another machine may keep another epoch, with other test errors. Timings depend
on the machine and its load and are labelled so. About a minute on 2 CPU cores.

    python scripts/quickstart_report.py [--out reports/quickstart.md] [--work DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
GENERALISATION = ROOT / "configs" / "maneuvers" / "generalisation.yaml"
#: what the README promises on the generalisation motions (tests/test_quickstart.py asserts it)
GENERALISATION_LIMIT = 0.01

_VAL = re.compile(r"(init|(\w+) epoch (\d+)/(\d+)): validation score ([0-9.eE+-]+).*?( \*)?$")
_PHASE = re.compile(r"phase (\d+) \((\w+)\) done in ([0-9.]+) s")
_INIT = re.compile(r"init: k-means\+\+ centres \((\d+)\).*\(([0-9.]+) s\)")


def _cpu_s() -> float:
    """CPU seconds (user + system) of this process so far: less load-dependent than wall time."""
    import resource

    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _train(out: Path, extra: list[str]) -> tuple[float, float]:
    """``python train.py --out OUT [overrides]`` in this process: (wall, CPU) seconds."""
    from rbfnet.cli import main as cli

    t0, c0 = time.perf_counter(), _cpu_s()
    rc = cli(["train", "--out", str(out), *extra])
    if rc:
        raise SystemExit(f"train.py failed with exit code {rc}")
    return time.perf_counter() - t0, _cpu_s() - c0


def _log(run: Path) -> dict:
    """What the run's train.log says: validations, the kept one, phase times, centres."""
    vals, phases, init = [], {}, {}
    for line in (run / "train.log").read_text().splitlines():
        msg = line.split("  ", 1)[-1]
        if m := _INIT.search(msg):
            init = {"centres": int(m.group(1)), "seconds": float(m.group(2))}
        if m := _VAL.search(msg):
            phase = "init" if m.group(1) == "init" else m.group(2)
            epoch = 0 if phase == "init" else int(m.group(3))
            vals.append({"phase": phase, "epoch": epoch, "score": float(m.group(5)), "best": bool(m.group(6))})
        if m := _PHASE.search(msg):
            phases[m.group(2)] = float(m.group(3))
    kept = [v for v in vals if v["best"]][-1]
    best_teacher = min((v for v in vals if v["phase"] in ("init", "teacher")), key=lambda v: v["score"])
    return {"vals": vals, "kept": kept, "best_teacher": best_teacher, "phases": phases, "init": init}


def _test(run: Path) -> pd.DataFrame:
    return pd.read_csv(run / "summary.csv").set_index(["maneuver", "channel"])


def _generalisation(run: Path) -> pd.DataFrame:
    from rbfnet import checkpoint, evaluation
    from rbfnet.data.source import load_sources

    rom = checkpoint.load(run / "best.pt")
    hists = load_sources(
        [{"model": "beddoes-leishman", "maneuvers": str(GENERALISATION)}], rom.condition, rom.dt_s, run / "cache"
    )
    df, _ = evaluation.evaluate(rom, hists)
    return df


def _fmt(v: float) -> str:
    return f"{v:.2e}"


def report(work: Path) -> str:
    import torch

    t_all = time.perf_counter()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    full, teach = work / "quickstart", work / "teacher_only"
    wall, cpu = _train(full, [])
    wall_teacher, _ = _train(teach, ["training.phases.1.epochs=0"])
    lg, lg_t = _log(full), _log(teach)
    kept, bt = lg["kept"], lg["best_teacher"]
    te, te_t = _test(full), _test(teach)
    gen = _generalisation(full)
    worst = gen.sort_values("nrmse_envelope").iloc[-1]

    motions = list(dict.fromkeys(m for m, _ in te.index))
    rows = [
        "| test motion | kept CN | kept Cm | teacher only CN | teacher only Cm | kept / teacher only CN | "
        "kept / teacher only Cm |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in motions:
        a, b = te.loc[m], te_t.loc[m]
        rows.append(
            f"| {m} | {_fmt(a.loc['CN', 'rmse'])} | {_fmt(a.loc['Cm', 'rmse'])} | {_fmt(b.loc['CN', 'rmse'])} | "
            f"{_fmt(b.loc['Cm', 'rmse'])} | {a.loc['CN', 'rmse'] / b.loc['CN', 'rmse']:.2f} | "
            f"{a.loc['Cm', 'rmse'] / b.loc['Cm', 'rmse']:.2f} |"
        )
    ratio = te["rmse"] / te_t["rmse"]
    better = int((ratio < 1).sum())
    gain = 1 - kept["score"] / bt["score"]
    same_model = kept["phase"] in ("init", "teacher")
    if same_model:
        verdict = (
            "The free phase found no better validation score; the kept model is the teacher-forced one, so the two "
            "columns are the same model."
        )
    else:
        verdict = (
            f"The free phase lowers the validation score by {gain:.1%} ({bt['score']:.2e} to {kept['score']:.2e}); "
            f"on the test motions the kept model is better than teacher forcing alone on {better} of {len(ratio)} "
            f"motion-channels (ratios {ratio.min():.2f} to {ratio.max():.2f})."
        )
    ph = lg["phases"]
    lines = [
        "# The quickstart, run as a new user runs it",
        "",
        "Written by `python scripts/quickstart_report.py`: `python train.py` (configs/quickstart.yaml), and the same "
        "with `training.phases.1.epochs=0` (teacher forcing alone). Every number below comes from these two runs.",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPU cores, torch {torch.__version__} "
        f"({torch.get_num_threads()} threads), Python {platform.python_version()}, load average "
        f"{load:.1f} at the start. Training is deterministic in "
        "float64 on one machine; on another the free phase may keep another epoch, with other test errors.",
        "",
        "## Time (machine-dependent)",
        "",
        f"- `python train.py`: **{wall:.0f} s** wall time in all (data generation, training, test, writing the run "
        f"folder; {cpu:.0f} CPU seconds over its threads); initialisation {lg['init']['seconds']:.1f} s, teacher forcing {ph.get('teacher', 0):.1f} s, "
        f"free-running fine-tuning {ph.get('free', 0):.1f} s.",
        f"- Teacher forcing alone: {wall_teacher:.0f} s.",
        "",
        "## The kept model",
        "",
        f"- {lg['init']['centres']} centres. Kept: **{kept['phase']} epoch {kept['epoch']}**, validation score "
        f"**{kept['score']:.2e}**. Best before the free phase: {bt['phase']} epoch {bt['epoch']}, "
        f"{bt['score']:.2e} (teacher forcing alone keeps {lg_t['kept']['phase']} epoch {lg_t['kept']['epoch']}, "
        f"{lg_t['kept']['score']:.2e}).",
        f"- {verdict}",
        "",
        "## Test motions (free-run RMSE from steady flow with the initial loads)",
        "",
        *rows,
        "",
        f"## Motions the ROM never saw (`configs/maneuvers/generalisation.yaml`, {gen.maneuver.nunique()} motions)",
        "",
        f"Worst NRMSE (RMSE over the training envelope): **{worst.nrmse_envelope:.2%}** ({worst.maneuver} "
        f"{worst.channel}); {'within' if gen.nrmse_envelope.max() <= GENERALISATION_LIMIT else 'NOT within'} "
        f"{GENERALISATION_LIMIT:.0%}.",
        "",
        f"Whole report: {time.perf_counter() - t_all:.0f} s.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "reports" / "quickstart.md"))
    ap.add_argument("--work", help="folder for the two run folders (default: a temporary folder)")
    args = ap.parse_args(argv)
    os.chdir(ROOT)  # train.py's default config is relative to the repository
    with tempfile.TemporaryDirectory() as tmp:
        text = report(Path(args.work) if args.work else Path(tmp))
    from rbfnet.atomic import write_text

    write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
