"""Real CFD in the hierarchy: OpenFOAM levels ``openfoam-euler`` and ``openfoam-rans``.

Behind the one ``simulate(motions, condition)`` interface, each motion becomes an OpenFOAM case:
a 2-D NACA 0012 O-grid (:mod:`rbfnet.aero.ogrid`), incompressible ``pimpleFoam`` on a mesh that
moves as a rigid body (``dynamicMotionSolverFvMesh``, ``solidBody`` with a
``tabulated6DoFMotion`` table of the maneuver), ``forceCoeffs`` at every step, read back by
:func:`rbfnet.data.forcecoeffs.read_force_coeffs` into CN, Cm (about the moment reference, moving
with the body), CL, CD.

* ``openfoam-euler``: slip wall moving with the mesh (see :func:`_wall`), no turbulence model
  (laminar momentum equation at the RANS level's Reynolds number: with no boundary layer to
  resolve, viscosity is negligible), on the 140 x 64 O-grid: the cheap level;
* ``openfoam-rans``: no-slip (moving) wall, Spalart-Allmaras with the Spalding wall function, on
  the 200 x 90 O-grid.

Units are SI: free stream ``condition.velocity_mps`` along +x, chord ``condition.chord_m``, the
leading edge at the origin at rest, kinematic viscosity V c / Re. The flow is incompressible:
loads are scaled by the Prandtl-Glauert factor 1 / sqrt(1 - M^2) (1.048 at M = 0.3;
``Settings.prandtl_glauert``), a first-order compressibility correction valid in attached
subsonic flow. Each run first holds the initial pose for ``spinup_cv`` convective times c/V
(settling the flow) and then moves; the history starts when the motion does, as an
``impulsive`` start of the built-in levels.

Runs are long (19 s of one core per c/V for RANS on its 18k-cell mesh, 8.5 s for Euler on 9k), so:

* every case folder is self-contained (mesh, dictionaries, motion table, ``Allrun``, ``case.json``
  with provenance) and restartable (``startFrom latestTime``; ``Allrun`` again continues);
  ``NP=4 ./Allrun`` decomposes and runs under ``mpirun`` for larger meshes and clusters;
* results are cached under ``cache_dir/openfoam/<hash>/`` by a hash of (level, sampled motion,
  condition, mesh, settings); a finished case is never run again;
* cases run side by side, ``jobs`` on this machine (one per core is what pays on 18k cells) or as
  tasks on a Dask cluster (``executor``, :mod:`rbfnet.executor`), each on ``ranks`` MPI ranks;
* progress shows simulated time against the target.

The case folder (settings, plan, the files written) is :mod:`rbfnet.aero.foamcase`; running cases
and reading their loads is :mod:`rbfnet.aero.foamrun`; this module holds the levels, the steady
polar and the case cache, and re-exports the public names of both, so ``rbfnet.aero.openfoam``
stays the one import of a user.

OpenFOAM itself is found through its ``etc/bashrc``: ``$RBFNET_OPENFOAM_BASHRC``, else
``$WM_PROJECT_DIR/etc/bashrc``, else the usual install places (Debian's ``openfoam`` package:
``/usr/share/openfoam/etc/bashrc``). Without one, :class:`OpenFOAMMissing` says how to install it.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
from dataclasses import asdict
from pathlib import Path
from typing import ClassVar

import numpy as np

from ..conditions import Condition
from ..executor import Executor, Local
from ..maneuvers import Kinematics, Motion
from .foamcase import (
    CasePlan,
    OpenFOAMMissing,
    Settings,
    bashrc,
    plan,
    steady_plan,
    write_case,
)
from .foamrun import (
    OpenFOAMFailed,
    finished,
    foam,
    read_case,
    read_steady,
    run_case,
    run_cases,
    simulated_time,
    stop_all,
    stop_cases,
)
from .model import AeroModel, Loads
from .ogrid import OGrid

__all__ = [
    "OpenFOAMMissing",
    "OpenFOAMFailed",
    "Settings",
    "CasePlan",
    "CPU_S_PER_CV",
    "bashrc",
    "foam",
    "finished",
    "simulated_time",
    "plan",
    "steady_plan",
    "write_case",
    "run_case",
    "run_cases",
    "stop_all",
    "stop_cases",
    "read_case",
    "read_steady",
    "polar",
    "OpenFOAMEuler",
    "OpenFOAMRANS",
]

#: CPU seconds of one core per convective time c/V on each level's own mesh (RANS 200 x 90, 18k
#: cells; Euler 140 x 64, 9k cells) at dt 0.04 c/V, measured by scripts/openfoam_study.py §3
#: (pitching at k = 0.1, two cases side by side, one per core; reports/openfoam.md).
#: ``relative_cost`` of the levels is this times V/c at M = 0.3 (c = 1 m): CPU-seconds per
#: simulated second, a unit the built-in levels' declared costs do not share. Cost accounting between the two CFD levels uses each run's measured CPU seconds (``DONE``).
CPU_S_PER_CV = {"euler": 8.5, "rans": 18.7}


def polar(
    alphas_deg,
    fidelity: str,
    condition: Condition,
    grid: OGrid | None = None,
    settings: Settings | None = None,
    cache_dir: str | os.PathLike | None = None,
    jobs: int = 1,
    iterations: int = 1000,
    executor: Executor | None = None,
) -> list[dict]:
    """Steady loads at each angle (deg): :func:`read_steady` rows plus ``cpu_s`` and ``case``.
    Cases are cached like the unsteady ones; they run through ``executor`` (default: ``jobs`` side
    by side on this machine)."""
    grid, settings = grid or OGrid(), settings or Settings()
    root = _cache_root(cache_dir)
    folders = []
    for a in alphas_deg:
        p = steady_plan(math.radians(float(a)), condition, fidelity, grid, settings, iterations)
        key = {
            "level": f"openfoam-{fidelity}",
            "steady_alpha_deg": float(a),
            "condition": condition.to_dict(),
            "mesh": grid.key(),
            "settings": asdict(settings),
            "iterations": iterations,
        }
        digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
        folder = root / f"steady-{fidelity}-{float(a):g}deg-{digest}"
        if not finished(folder):
            _fresh(folder, p)
        folders.append(folder)
    todo = [f for f in folders if not finished(f)]
    run_cases(todo, executor or Local(jobs))
    out = []
    for f in folders:
        row = read_steady(f)
        row.update(cpu_s=float(json.loads((f / "DONE").read_text())["cpu_s"]), case=str(f))
        out.append(row)
    return out


def _cache_root(cache_dir) -> Path:
    base = cache_dir or os.environ.get("RBFNET_CACHE") or (Path.home() / ".cache" / "rbfnet")
    return Path(base) / "openfoam"


def _fresh(folder: Path, p: CasePlan) -> None:
    """Write the case beside ``folder`` and rename it into place: a half-written case is never
    taken for a case; an unfinished one is continued (startFrom latestTime), not rewritten."""
    if folder.exists() and not (folder / "case.json").is_file():
        shutil.rmtree(folder)
    if not folder.exists():
        tmp = folder.with_name(folder.name + ".writing")
        shutil.rmtree(tmp, ignore_errors=True)
        write_case(tmp, p)
        tmp.rename(folder)


# -- the levels ---------------------------------------------------------------------------------
def _motion_key(kin: Kinematics, b: int) -> dict:
    n = int(kin.lengths[b])
    arr = np.stack([kin.t[b, :n], kin.theta[b, :n], kin.h[b, :n]])
    return {"samples": hashlib.sha256(np.round(arr, 12).tobytes()).hexdigest()[:20], "n": n, "dt": kin.dt}


class _OpenFOAMLevel(AeroModel):
    """An OpenFOAM level (see the module docstring).

    Args:
        grid: the mesh (default: the level's ``default_grid``).
        settings: solver settings (default :class:`Settings` ()).
        cache_dir: where case folders live (default ``$RBFNET_CACHE``, else ``~/.cache/rbfnet``,
            then ``openfoam/``).
        jobs: cases run side by side (on this machine; ignored with an ``executor``).
        ranks: MPI ranks per case (1: serial; more only pays on larger meshes).
        progress: show a tqdm bar of simulated time.
        executor: where the cases run (:mod:`rbfnet.executor`; default ``Local(jobs)``). With
            ``dask``, ``cache_dir`` must be a folder the workers share.
    """

    fidelity_kind: ClassVar[str] = "rans"
    default_grid: ClassVar[OGrid] = OGrid()
    external = True
    min_mach = 0.0
    max_mach = 0.5

    def __init__(
        self,
        grid: OGrid | None = None,
        settings: Settings | None = None,
        cache_dir: str | None = None,
        jobs: int = 1,
        ranks: int = 1,
        progress: bool = True,
        executor: Executor | None = None,
    ):
        if int(ranks) < 1:
            raise ValueError(f"{self.name}: ranks must be >= 1, got {ranks}")
        self.grid = grid or self.default_grid
        self.settings = settings or Settings()
        self.cache_dir = _cache_root(cache_dir).resolve()
        self.jobs, self.ranks, self.show_progress = int(jobs), int(ranks), progress
        self.executor = executor or Local(self.jobs)
        self.cpu_s: dict[str, float] = {}

    def cache_key(self) -> dict:
        return {**super().cache_key(), "mesh": self.grid.key(), "settings": asdict(self.settings)}

    def case_dir(self, kin: Kinematics, b: int, cond: Condition) -> Path:
        key = {**self.cache_key(), "motion": _motion_key(kin, b), "condition": cond.to_dict()}
        digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
        name = (kin.names[b] if b < len(kin.names) else "motion").replace("/", "_")
        return self.cache_dir / f"{self.name}-{name}-{digest}"

    def run(self, kin: Kinematics, cond: Condition) -> Loads:
        bashrc()  # one clear message before any case is written
        cases = self._cases(kin, cond)
        self._run_all([f for f, _ in cases if not finished(f)])
        n_max = kin.steps
        out = {k: np.zeros((kin.batch, n_max)) for k in ("CN", "Cm", "CL", "CD", "CC")}
        for b, (folder, motion) in enumerate(cases):
            h = read_case(folder, motion.t)
            n = len(motion.t)
            for k in out:
                out[k][b, :n] = h.frame[k].to_numpy(float)
                out[k][b, n:] = out[k][b, n - 1]
            done = json.loads((folder / "DONE").read_text())
            self.cpu_s[folder.name] = float(done["cpu_s"])
        return Loads(CN=out["CN"], Cm=out["Cm"], CL=out["CL"], CD=out["CD"], CC=out["CC"], lengths=kin.lengths.copy())

    def run_campaign(self, batches: list[tuple[list[Motion], Condition, str]]) -> int:
        """Run every case of several batches, ``(motions, condition, start)`` each, at once through
        the executor: a campaign across flight conditions and data splits, side by side. The
        batches' :meth:`simulate` calls then read the finished cases. Returns the cases run."""
        bashrc()
        folders: list[Path] = []
        for motions, cond, start in batches:
            kin = self.kinematics(motions, cond, start)
            folders += [f for f, _ in self._cases(kin, cond) if not finished(f)]
        folders = list(dict.fromkeys(folders))  # a case in two splits runs once
        self._run_all(folders)
        return len(folders)

    def _cases(self, kin: Kinematics, cond: Condition) -> list[tuple[Path, Motion]]:
        """(case folder, motion) of each motion of the batch; unfinished cases written (or kept, to
        continue from their last write)."""
        cases = []
        for b in range(kin.batch):
            n = int(kin.lengths[b])
            motion = Motion(
                t=kin.t[b, :n] - kin.t[b, 0],
                theta=kin.theta[b, :n],
                theta_dot=kin.theta_dot[b, :n],
                theta_ddot=kin.theta_ddot[b, :n],
                h=kin.h[b, :n],
                h_dot=kin.h_dot[b, :n],
                h_ddot=kin.h_ddot[b, :n],
                name=kin.names[b] if b < len(kin.names) else "motion",
            )
            folder = self.case_dir(kin, b, cond)
            if not finished(folder):
                _fresh(folder, plan(motion, cond, self.fidelity_kind, self.grid, self.settings))
            cases.append((folder, motion))
        return cases

    def _run_all(self, folders: list[Path]) -> None:
        if not folders:
            return
        ends = {f: float(json.loads((f / "case.json").read_text())["end_s"]) for f in folders}
        bar = None
        if self.show_progress:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=sum(ends.values()),
                unit="s sim",
                desc=f"{self.name}: {len(folders)} case(s)",
                bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s simulated [{elapsed}<{remaining}]",
            )

        def poll() -> None:  # on the caller, from the case folders (shared with the workers)
            bar.n = sum(min(simulated_time(f), ends[f]) for f in folders)
            bar.refresh()

        try:
            run_cases(folders, self.executor, self.ranks, poll=poll if bar is not None else None)
        finally:
            if bar is not None:
                poll()
                bar.close()


class OpenFOAMEuler(_OpenFOAMLevel):
    """OpenFOAM, slip wall moving with the mesh, no turbulence model: the cheap CFD level."""

    name = "openfoam-euler"
    relative_cost = CPU_S_PER_CV["euler"] * 102.09  # CPU-s per simulated second at M = 0.3, c = 1 m
    fidelity = "low"
    fidelity_kind = "euler"
    # no boundary layer to resolve: on the 140 x 64 mesh the k = 0.1 pitching loads are those of the
    # 200 x 90 one to 0.1 % (reports/openfoam.md section 3), at half the cost
    default_grid = OGrid(n_around=140, n_radial=64)
    description = "OpenFOAM pimpleFoam, moving slip wall (inviscid), NACA 0012 O-grid, Prandtl-Glauert scaled"

    def cache_key(self) -> dict:
        # the wall was a plain slip wall (fluid crossing the moving wall) before it moved: new hash
        return {**super().cache_key(), "wall": "moving-slip"}


class OpenFOAMRANS(_OpenFOAMLevel):
    """OpenFOAM, Spalart-Allmaras RANS with wall functions: the expensive CFD level."""

    name = "openfoam-rans"
    relative_cost = CPU_S_PER_CV["rans"] * 102.09
    fidelity = "high"
    fidelity_kind = "rans"
    description = "OpenFOAM pimpleFoam, Spalart-Allmaras RANS, NACA 0012 O-grid, Prandtl-Glauert scaled"
