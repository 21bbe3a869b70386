"""The real-CFD dataset: OpenFOAM Euler and RANS time histories, written to ``data/openfoam/``.

One CSV per (fidelity, maneuver) in the project's history format, each with its provenance in
the header: the command, OpenFOAM's version, mesh, solver settings, the case's hash folder and
the CPU seconds the case took (measured with ``wait4``; the fusion study's costs come from them).

============  ==========================================  ==========================================
fidelity      maneuvers                                   use
============  ==========================================  ==========================================
euler         ``openfoam_chirps`` (pitch, plunge, 61 c/V)  the secondary ROM's training data
              ``openfoam_tests`` (two harmonics)          the low-fidelity ROM's own test
rans          ``openfoam_chirps``                         the expensive reference ROM
              ``openfoam_rans_short`` (two, 20 c/V)       the primary ROM of the fusion study
              ``openfoam_tests``                          the held-out test
rans-designs  ``openfoam_rans_designs`` (three)           which RANS runs to buy (fusion_curves.py)
============  ==========================================  ==========================================

Every case is a restartable OpenFOAM case folder in the cache (``--cache``, default
``$RBFNET_CACHE`` or ``~/.cache/rbfnet``): kill the script at any time and run it again, and it
continues each unfinished case from its last write (every 2 c/V) and reads the finished ones.
Each CSV is written as soon as its case ends. No case takes more than about 25 CPU-minutes;
the whole set is about 2.7 CPU-hours, the designs 0.5 of them (``--list`` prints the plan and
the estimate).

    python scripts/openfoam_dataset.py [--jobs 2] [--only rans] [--list] [--out data/openfoam]
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import shlex
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict
from pathlib import Path

import yaml

from rbfnet import __version__, aero
from rbfnet import maneuvers as mv
from rbfnet.aero import openfoam as of
from rbfnet.conditions import Condition
from rbfnet.data import history

ROOT = Path(__file__).resolve().parents[1]
MANEUVERS = ROOT / "configs" / "maneuvers"
CONDITION = Condition(mach=0.3)
DT_S = 5.0e-4  # the files' sampling step (0.051 c/V); the CFD step is 0.04 c/V, the loads are interpolated
#: fidelity -> (level, maneuver files, mesh, settings): the levels' own defaults, chosen in
#: reports/openfoam.md sections 1 and 3 (the Euler level's mesh is the coarse 140 x 64 one)
SETS = {
    "euler": (
        "openfoam-euler",
        ("openfoam_chirps.yaml", "openfoam_tests.yaml"),
        of.OpenFOAMEuler.default_grid,
        of.Settings(),
    ),
    "rans": (
        "openfoam-rans",
        ("openfoam_chirps.yaml", "openfoam_rans_short.yaml", "openfoam_tests.yaml"),
        of.OpenFOAMRANS.default_grid,
        of.Settings(),
    ),
    # which RANS runs to buy (issue 16, scripts/fusion_curves.py): designs at the short maneuvers'
    # RANS cost, in a folder of their own (the level's data above are the validated set)
    "rans-designs": (
        "openfoam-rans",
        ("openfoam_rans_designs.yaml",),
        of.OpenFOAMRANS.default_grid,
        of.Settings(),
    ),
}


def cases(only: list[str] | None = None) -> list[tuple[str, str, mv.Motion]]:
    """(fidelity, maneuver file, sampled motion): the longest first, so that two workers end
    together, except the Euler tests, which no ROM trains on: they come last."""
    out = []
    for fid, (_, files, _, _) in SETS.items():
        if only and fid not in only:
            continue
        for f in files:
            for name, m in mv.parse_list(yaml.safe_load((MANEUVERS / f).read_text()), CONDITION, where=f):
                out.append((fid, f, m.sample(DT_S, name=name)))
    return sorted(out, key=lambda c: (c[0] == "euler" and c[1] == "openfoam_tests.yaml", -len(c[2])))


def estimate_cpu_s(fid: str, motion: mv.Motion) -> float:
    """CPU seconds at the measured rate of the level (``CPU_S_PER_CV``), spin-up included."""
    settings = SETS[fid][3]
    tc = CONDITION.chord_m / CONDITION.velocity_mps
    return (
        of.CPU_S_PER_CV[SETS[fid][0].removeprefix("openfoam-")]
        * 0.04
        / settings.dt_cv
        * (motion.t[-1] / tc + settings.spinup_cv)
    )


def foam_version() -> str:
    """``OpenFOAM <version>`` of the installation the cases run with."""
    out = subprocess.run(
        ["bash", "-c", f'source "{of.bashrc()}" > /dev/null 2>&1; echo "$WM_PROJECT_VERSION"'],
        capture_output=True,
        text=True,
    ).stdout.strip()
    return f"OpenFOAM {out or '(unknown version)'} ({of.bashrc()})"


def write_manifest(out: Path) -> Path:
    """``out/README.md``: what the dataset is, how it was made and what each file cost, from the
    files' own headers (so it describes the files that are there, finished or not)."""
    from rbfnet.atomic import write_text
    from rbfnet.data.history import read_dataset

    lines = [
        "# Real-CFD dataset: OpenFOAM Euler and RANS time histories of a NACA 0012",
        "",
        "Written by `python scripts/openfoam_dataset.py` (this file too). M = 0.3, c = 1 m, V = 102.09 m/s, "
        "Re = 6e6, pitch about c/4, incompressible `pimpleFoam` on a moving 2-D O-grid, loads scaled by "
        "Prandtl-Glauert (1/beta = 1.048). Each run holds the initial pose for 10 c/V, then moves; the file "
        "starts with one rest sample at t = -dt (an impulsive start). The CFD step is 0.04 c/V; the files are "
        f"sampled every {DT_S:g} s. Validation of the levels: `reports/openfoam.md`.",
        "",
        "- `euler/`: `openfoam-euler`, slip wall moving with the mesh, no turbulence model, 140 x 64 O-grid.",
        "- `rans/`: `openfoam-rans`, Spalart-Allmaras with Spalding's wall function, 200 x 90 O-grid "
        "(first cell 2e-4 c, y+ about 30).",
        "- `rans-designs/`: the same RANS level on the designs of the fusion study's expensive runs "
        "(`configs/maneuvers/openfoam_rans_designs.yaml`, `scripts/fusion_curves.py`).",
        "",
        "Every file's header holds the maneuver spec, the solver version, mesh and settings (JSON), the case's "
        "hash folder and `cpu_s`, the CPU seconds of the run measured with wait4 (spin-up included).",
        "",
        "| folder | file | maneuver | CPU s |",
        "|---|---|---|---|",
    ]
    by_set = {}  # folder -> CPU seconds of its files
    for fid in SETS:
        if not (out / fid).is_dir():
            continue
        for h in read_dataset(out / fid):
            by_set[fid] = by_set.get(fid, 0.0) + float(h.meta["cpu_s"])
            lines.append(f"| {fid} | `{h.name}.csv` | `{h.meta.get('maneuver', '')}` | {float(h.meta['cpu_s']):.0f} |")
    lines += [
        "",
        f"Total: {sum(by_set.values()) / 3600:.2f} CPU-hours ({', '.join(f'{k} {v / 3600:.2f}' for k, v in by_set.items())}; "
        f"{platform.machine()}, one core per case, two cases side by side).",
    ]
    path = out / "README.md"
    write_text(path, "\n".join(lines) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--out", default=str(ROOT / "data" / "openfoam"), help="dataset folder (one sub-folder per fidelity)"
    )
    ap.add_argument("--cache", default=None, help="case folders (default: $RBFNET_CACHE or ~/.cache/rbfnet)")
    ap.add_argument("--jobs", type=int, default=2, help="cases side by side (one per core)")
    ap.add_argument("--only", action="append", choices=sorted(SETS), help="one fidelity (repeatable)")
    ap.add_argument("--list", action="store_true", help="print the plan and the CPU estimate, run nothing")
    ap.add_argument("--manifest", action="store_true", help="only (re)write the folder's README.md from its files")
    args = ap.parse_args(argv)
    if args.manifest:
        print(f"wrote {write_manifest(Path(args.out))}")
        return 0
    todo = cases(args.only)
    total = sum(estimate_cpu_s(f, m) for f, _, m in todo)
    for fid, f, m in todo:
        print(f"{fid:5s} {m.name:18s} {f:26s} {len(m):5d} samples  ~{estimate_cpu_s(fid, m) / 60:5.1f} CPU-min")
    print(
        f"{len(todo)} cases, about {total / 3600:.1f} CPU-hours ({total / 3600 / max(1, args.jobs):.1f} h on "
        f"{args.jobs} cores)",
        flush=True,
    )
    if args.list:
        return 0
    of.bashrc()
    command = "python " + " ".join(
        shlex.quote(a)
        for a in [
            str(Path(sys.argv[0]).relative_to(ROOT) if Path(sys.argv[0]).is_absolute() else sys.argv[0]),
            *(argv if argv is not None else sys.argv[1:]),
        ]
    )
    version = foam_version()
    lock = threading.Lock()

    def one(case):
        fid, f, m = case
        level_name, _, grid, settings = SETS[fid]
        level = aero.get(level_name, grid=grid, settings=settings, cache_dir=args.cache, progress=False)
        t0 = time.perf_counter()
        loads = level.simulate([m], CONDITION, start="impulsive")
        (folder,) = level.cpu_s  # one case per level object
        meta = {
            "fidelity": level.fidelity,
            "model": level.name,
            "relative_cost": level.relative_cost,
            "start": "impulsive",
            "source": f"rbfnet {__version__} scripts/openfoam_dataset.py",
            "command": command,
            "maneuvers_file": f"configs/maneuvers/{f}",
            "solver": version,
            "mesh": json.dumps(grid.key()),
            "settings": json.dumps(asdict(settings)),
            "case": folder,
            "cpu_s": round(level.cpu_s[folder], 1),
            "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
            "written": datetime.date.today().isoformat(),
        }
        hist = history.from_simulation(m.with_rest(), loads.item(0), CONDITION, meta)
        with lock:
            path = history.write(Path(args.out) / fid / f"{m.name}.csv", hist)
        return case, path, level.cpu_s[folder], time.perf_counter() - t0

    t0 = time.perf_counter()
    with ThreadPoolExecutor(max(1, args.jobs)) as pool:
        futures = [pool.submit(one, c) for c in todo]
        for fut in as_completed(futures):
            (fid, _, m), path, cpu, wall = fut.result()
            print(
                f"[{time.perf_counter() - t0:6.0f} s] {fid} {m.name}: {cpu:.0f} CPU-s ({wall:.0f} s here) -> "
                f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}",
                flush=True,
            )
    print(f"wrote {write_manifest(Path(args.out))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
