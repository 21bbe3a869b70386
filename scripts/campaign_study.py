"""CFD campaigns beyond one machine, measured: section 6 of reports/openfoam.md.

1. The speed-up of a campaign of 4 short OpenFOAM Euler cases (the level's own 140 x 64 mesh,
   1 c/V of spin-up and 2 c/V of pitching each) through the ``dask`` executor on a local cluster
   of 2 workers against 1 (a ratio from one run of each, every case run afresh), and the
   ``local`` executor (threads) on 2 cores beside it.
2. One RANS case (the level's 200 x 90 mesh, 2 c/V) on 1 and on 2 MPI ranks: what ``ranks`` buys
   on this mesh (run first, before any cluster has run on the machine).
3. A projection of the paper-size campaign from the measured costs (the committed real-CFD runs'
   CPU seconds per c/V): the cases of Table 1 and the test motions at both fidelities, their
   CPU-hours, and the wall time on N cores (each case on one core, or on 2 ranks at the measured
   speed-up; cases placed longest first on the first free core).

The section is written between its markers in reports/openfoam.md (``scripts/openfoam_study.py``
keeps it when it rewrites the rest). About 7 minutes on 2 cores; the cases run in a temporary
folder (``--cache`` to keep them).

    python scripts/campaign_study.py [--out reports/openfoam.md] [--cache DIR]
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import tempfile
import time
from pathlib import Path

import yaml

from rbfnet import aero, executor
from rbfnet import maneuvers as mv
from rbfnet.aero import openfoam as of
from rbfnet.conditions import Condition
from rbfnet.data import history

ROOT = Path(__file__).resolve().parents[1]
COND = Condition(mach=0.3)
TC = COND.chord_m / COND.velocity_mps  # one convective time c/V (s)
BEGIN, END = "<!-- campaign:begin -->", "<!-- campaign:end -->"
#: the paper-size campaign: (fidelity, maneuver file) pairs, every maneuver one case
PAPER = [
    ("euler", "paper_training.yaml"),
    ("euler", "paper_tests.yaml"),
    ("rans", "paper_training.yaml"),
    ("rans", "paper_tests.yaml"),
    ("rans", "paper_rans_training.yaml"),
]
CORES = [1, 2, 16, 64, 256]


def _short(n: int, cv: float):
    """n pitching motions of cv convective times each, at k = 0.05, 0.10, ..."""
    return [
        mv.parse(f"harmonic-pitch:alpha0_deg=2,amp_deg=2,k={0.05 * (i + 1):.2f},duration_s={cv * TC:.8f}", COND).sample(
            0.04 * TC, name=f"k{i + 1}"
        )
        for i in range(n)
    ]


def campaign(level: str, motions, ex: executor.Executor, cache: Path, settings: of.Settings, ranks: int = 1):
    """(wall s, CPU s summed over the cases) of one campaign run afresh in ``cache``."""
    lvl = aero.get(level, settings=settings, cache_dir=str(cache), progress=False, executor=ex, ranks=ranks)
    t0 = time.perf_counter()
    lvl.simulate(motions, COND)
    return time.perf_counter() - t0, sum(lvl.cpu_s.values())


def pressure_iterations(case: Path) -> int:
    """GAMG's pressure iterations summed over a case's solver log."""
    total = 0
    for line in (case / "log.pimpleFoam").read_text().splitlines():
        if "GAMG:  Solving for p" in line and "No Iterations" in line:
            total += int(line.split("No Iterations")[1].split()[0])
    return total


def dataset_costs() -> dict[str, tuple[float, int]]:
    """(CPU-s per c/V, runs) of each level over the committed real-CFD dataset (data/openfoam): each
    file's measured CPU seconds over its simulated convective times, spin-up included. Those runs
    went two at a time on 2 cores (``--jobs 2``), so they include the cost of sharing a node."""
    out = {}
    for fid in ("euler", "rans"):
        cpu = cv = 0.0
        files = sorted((ROOT / "data" / "openfoam" / fid).glob("*.csv"))
        for f in files:
            h = history.read(f)
            cpu += float(h.meta["cpu_s"])
            cv += float(h.frame["t_s"].iloc[-1]) / TC + json.loads(h.meta["settings"])["spinup_cv"]
        out[fid] = (cpu / cv, len(files))
    return out


def makespan(costs: list[float], cores: int) -> float:
    """Wall time of independent cases on ``cores`` (longest first onto the first free core)."""
    free = [0.0] * min(cores, len(costs))
    heapq.heapify(free)
    for c in sorted(costs, reverse=True):
        heapq.heappush(free, heapq.heappop(free) + c)
    return max(free)


def paper_cases(cpu_per_cv: dict[str, float], spinup_cv: float) -> list[tuple[str, str, float, float]]:
    """(fidelity, maneuver, c/V simulated, CPU s) of every case of the paper-size campaign."""
    out = []
    for fid, fname in PAPER:
        path = ROOT / "configs" / "maneuvers" / fname
        for name, man in mv.parse_list(yaml.safe_load(path.read_text()), COND, where=str(path)):
            cv = man.sample(TC * 0.04).t[-1] / TC + spinup_cv
            out.append((fid, f"{fname[:-5]}/{name}", cv, cv * cpu_per_cv[fid]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "reports" / "openfoam.md"))
    ap.add_argument("--cache", help="where the cases run (default: a temporary folder, removed)")
    args = ap.parse_args()
    tmp = tempfile.TemporaryDirectory(prefix="rbfnet-campaign-") if not args.cache else None
    root = Path(args.cache or tmp.name)
    cores = os.cpu_count() or 1

    # 2 first (before any cluster has run on this machine): one RANS case on 1 and 2 ranks
    rans = {}
    one = _short(1, 2.0)
    for r in (1, 2):
        rans[r] = campaign(
            "openfoam-rans", one, executor.Local(1), root / f"rans-{r}ranks", of.Settings(spinup_cv=0.0), r
        )
        print(f"RANS on {r} rank(s): {rans[r][0]:.1f} s wall, {rans[r][1]:.1f} CPU-s", flush=True)
    rans_cpu_per_cv = rans[1][1] / 2.0
    iters = {r: pressure_iterations(next((root / f"rans-{r}ranks" / "openfoam").iterdir())) for r in (1, 2)}
    ranks_speedup = rans[1][0] / rans[2][0]

    # 1. four short Euler cases, afresh each time; and what starting and closing a local cluster costs
    overhead = {}
    for n in (1, 2):
        t0 = time.perf_counter()
        client, cluster = executor.Dask(jobs=n)._connect()
        client.close()
        cluster.close()
        overhead[n] = time.perf_counter() - t0
    settings = of.Settings(spinup_cv=1.0)
    motions = _short(4, 2.0)
    runs = {}
    # the 1- and 2-worker campaigns twice, in turn: one run of each is noisy on a shared machine
    for label, ex in (
        ("dask, 1 worker (run 1)", executor.Dask(jobs=1)),
        ("dask, 2 workers (run 1)", executor.Dask(jobs=2)),
        ("dask, 1 worker (run 2)", executor.Dask(jobs=1)),
        ("dask, 2 workers (run 2)", executor.Dask(jobs=2)),
        ("local, 2 threads", executor.Local(2)),
    ):
        folder = root / label.replace(", ", "-").replace(" ", "").replace("(", "").replace(")", "")
        runs[label] = campaign("openfoam-euler", motions, ex, folder, settings)
        print(f"{label}: {runs[label][0]:.1f} s wall, {runs[label][1]:.1f} CPU-s", flush=True)
    ratios = [runs[f"dask, 1 worker (run {i})"][0] / runs[f"dask, 2 workers (run {i})"][0] for i in (1, 2)]
    w1, w2 = runs["dask, 1 worker (run 1)"][0], runs["dask, 2 workers (run 1)"][0]
    speedup = ratios[0]
    speedup_tasks = (w1 - overhead[1]) / (w2 - overhead[2])
    cv_per_case = 1.0 + 2.0
    euler_cpu_per_cv = runs["dask, 1 worker (run 1)"][1] / (4 * cv_per_case)

    # 3. the paper-size campaign, projected
    measured = dataset_costs()
    per_cv = {fid: v[0] for fid, v in measured.items()}
    cases = paper_cases(per_cv, of.Settings().spinup_cv)
    costs = [c[3] for c in cases]
    eff = speedup / 2.0
    total_h = sum(costs) / 3600
    longest = max(cases, key=lambda c: c[3])

    lines = [
        BEGIN,
        "## 6. Campaigns: the Dask executor, MPI ranks, the paper-size campaign",
        "",
        f"Written by `python scripts/campaign_study.py` on {cores} cores (OpenFOAM from `{of.bashrc()}`).",
        "Every case is run afresh (a new case folder); each row is one run.",
        "",
        f"**Speed-up on 2 workers.** Four short Euler cases (140 x 64 mesh, {settings.spinup_cv:g} c/V of spin-up "
        f"and 2 c/V of pitching each, {4 * round(cv_per_case / 0.04)} steps in all) through the `dask` executor on a "
        "`LocalCluster` of single-threaded worker processes:",
        "",
        "| executor | wall s | CPU-s of the cases |",
        "|---|---|---|",
    ]
    for label, (w, c) in runs.items():
        lines.append(f"| {label} | {w:.1f} | {c:.1f} |")
    lines += [
        "",
        f"Speed-up of 2 workers over 1: **{speedup:.2f}x** in the first run (parallel efficiency {eff:.0%}), "
        f"{ratios[1]:.2f}x in the second. On one worker the wall time was "
        f"{runs['dask, 1 worker (run 1)'][0] / runs['dask, 1 worker (run 1)'][1]:.2f}x and "
        f"{runs['dask, 1 worker (run 2)'][0] / runs['dask, 1 worker (run 2)'][1]:.2f}x the cases' CPU-seconds: the "
        "rest is the cluster's start, the caller's own work and time the machine gave to other processes, which "
        "makes these ratios vary from run to run. The wall times include starting and closing the local cluster "
        f"({overhead[1]:.1f} s with 1 worker, {overhead[2]:.1f} s with 2, measured on their own); without it the first "
        f"run's speed-up is {speedup_tasks:.2f}x. Two cases side by side took "
        f"{runs['dask, 2 workers (run 1)'][1] / runs['dask, 1 worker (run 1)'][1]:.2f}x the CPU-seconds of one at a "
        "time. The local executor on 2 threads: "
        f"{w1 / runs['local, 2 threads'][0]:.2f}x over 1 dask worker. Euler costs {euler_cpu_per_cv:.1f} CPU-s per c/V "
        f"here, one case at a time (section 3 measured {of.CPU_S_PER_CV['euler']} with two cases side by side).",
        "",
        f"**MPI ranks.** One RANS case (200 x 90 mesh, 2 c/V from an impulsive start, 50 steps), run before any "
        f"cluster: 1 rank {rans[1][0]:.1f} s wall ({rans[1][1]:.1f} CPU-s), 2 ranks {rans[2][0]:.1f} s wall "
        f"({rans[2][1]:.1f} CPU-s): **{ranks_speedup:.2f}x** faster for {rans[2][1] / rans[1][1]:.2f}x the CPU. "
        f"GAMG's pressure iterations over the run: {iters[1]:,} on 1 rank, {iters[2]:,} on 2 (its coarse levels "
        "differ on the decomposed mesh)"
        + (
            ", which is why two ranks can cost less CPU than one on this case; that is this mesh and start, not a law."
            if rans[2][1] < rans[1][1] and iters[2] < iters[1]
            else "."
        ),
        "",
        "**The paper-size campaign, projected.** Table 1's six chirps (3 s, 306 c/V each) and the four test motions "
        "at both fidelities, plus the two short RANS maneuvers of the fusion study "
        f"(`configs/maneuvers/`): {len(cases)} cases, {of.Settings().spinup_cv:g} c/V of spin-up each. Each case costs "
        "its simulated c/V times the cost per c/V of the committed real-CFD runs (`data/openfoam`, each file's "
        f"measured CPU seconds): Euler {per_cv['euler']:.1f} ({measured['euler'][1]} runs), RANS {per_cv['rans']:.1f} "
        f"({measured['rans'][1]} runs) CPU-s per c/V, measured two at a time on this machine's 2 cores. The short "
        f"cases above cost less per c/V (Euler {euler_cpu_per_cv:.1f}, RANS {rans_cpu_per_cv:.1f}; 2 to 3 c/V, one at "
        "a time) and are not used for it.",
        "",
        f"- {total_h:.1f} CPU-hours in all (Euler {sum(c[3] for c in cases if c[0] == 'euler') / 3600:.1f}, "
        f"RANS {sum(c[3] for c in cases if c[0] == 'rans') / 3600:.1f});",
        f"- the longest case, {longest[0]} {longest[1]} ({longest[2]:.0f} c/V), takes {longest[3] / 3600:.2f} h of "
        "one core: no number of cores brings the campaign below it with one core per case.",
        "",
        f"| cores | wall time h, one core per case | 2 ranks per case ({ranks_speedup:.2f}x each) |",
        "|---|---|---|",
    ]
    for n in CORES:
        two = f"{makespan([c / ranks_speedup for c in costs], n // 2) / 3600:.2f}" if n >= 2 else "-"
        lines.append(f"| {n} | {makespan(costs, n) / 3600:.2f} | {two} |")
    lines += [
        "",
        "Projection assumptions: a cluster core as fast as this machine's, no queue wait; cases placed longest "
        "first on the first free core; the costs already include two cases sharing a node, and the scheduling "
        "overhead (the cluster's start, seconds) is left out; "
        f"2 ranks speed every case up as they did the measured one. Beyond {len(cases)} cores (one per case) only ranks "
        "shorten the campaign: its wall time is then the longest case's.",
        END,
    ]
    section = "\n".join(lines)
    print(section)
    out = Path(args.out)
    from rbfnet.atomic import write_section, write_text

    write_section(out, section, BEGIN, END)
    json_out = out.parent / "openfoam" / "campaign.json"
    write_text(
        json_out,
        json.dumps(
            {
                "speedup_2_over_1": speedup,
                "speedup_2_over_1_runs": ratios,
                "speedup_2_over_1_without_cluster_start": speedup_tasks,
                "cluster_start_close_s": {str(k): v for k, v in overhead.items()},
                "ranks_speedup_2_over_1": ranks_speedup,
                "runs": {k: {"wall_s": w, "cpu_s": c} for k, (w, c) in runs.items()},
                "rans_ranks": {str(r): {"wall_s": w, "cpu_s": c} for r, (w, c) in rans.items()},
                "cpu_s_per_cv_dataset": per_cv,
                "cpu_s_per_cv_short_cases": {"euler": euler_cpu_per_cv, "rans": rans_cpu_per_cv},
                "paper_campaign": {"cases": len(cases), "cpu_hours": total_h, "longest_case_h": longest[3] / 3600},
                "wall_h_one_core_per_case": {str(n): makespan(costs, n) / 3600 for n in CORES},
                "wall_h_two_ranks_per_case": {
                    str(n): makespan([c / ranks_speedup for c in costs], n // 2) / 3600 for n in CORES if n >= 2
                },
            },
            indent=1,
        )
        + "\n",
    )
    print(f"wrote {out} (section 6) and {json_out}")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
