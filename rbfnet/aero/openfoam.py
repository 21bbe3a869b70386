"""Real CFD in the hierarchy: OpenFOAM levels ``openfoam-euler`` and ``openfoam-rans``.

Behind the one ``simulate(motions, condition)`` interface, each motion becomes an OpenFOAM case:
a 2-D NACA 0012 O-grid (:mod:`rbfnet.aero.ogrid`), incompressible ``pimpleFoam`` on a mesh that
moves as a rigid body (``dynamicMotionSolverFvMesh``, ``solidBody`` with a
``tabulated6DoFMotion`` table of the maneuver), ``forceCoeffs`` at every step, read back by
:func:`rbfnet.data.openfoam.read_force_coeffs` into CN, Cm (about the moment reference, moving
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

OpenFOAM itself is found through its ``etc/bashrc``: ``$RBFNET_OPENFOAM_BASHRC``, else
``$WM_PROJECT_DIR/etc/bashrc``, else the usual install places (Debian's ``openfoam`` package:
``/usr/share/openfoam/etc/bashrc``). Without one, :class:`OpenFOAMMissing` says how to install it.
"""

from __future__ import annotations

import functools
import glob
import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from .._version import __version__
from ..conditions import Condition
from ..data.history import History
from ..data.openfoam import read_force_coeffs, read_tabulated6dof, write_tabulated6dof
from ..executor import Executor, Local
from ..maneuvers import Kinematics, Motion
from .model import AeroModel, Loads
from .ogrid import OGrid, write_polymesh

__all__ = [
    "OpenFOAMMissing",
    "OpenFOAMFailed",
    "Settings",
    "bashrc",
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

BASHRC_PLACES = (
    "/usr/share/openfoam/etc/bashrc",
    "/usr/lib/openfoam/openfoam*/etc/bashrc",
    "/opt/openfoam*/etc/bashrc",
    "/opt/OpenFOAM-*/etc/bashrc",
    "/usr/local/openfoam*/etc/bashrc",
)
FORCE_FILE = "postProcessing/forceCoeffs1"
#: CPU seconds of one core per convective time c/V on each level's own mesh (RANS 200 x 90, 18k
#: cells; Euler 140 x 64, 9k cells) at dt 0.04 c/V, measured by scripts/openfoam_study.py §3
#: (pitching at k = 0.1, two cases side by side, one per core; reports/openfoam.md).
#: ``relative_cost`` of the levels is this times V/c at M = 0.3 (c = 1 m): CPU-seconds per
#: simulated second, a unit the built-in levels' declared costs do not share. Cost accounting between the two CFD levels uses each run's measured CPU seconds (``DONE``).
CPU_S_PER_CV = {"euler": 8.5, "rans": 18.7}


class OpenFOAMMissing(RuntimeError):
    """No OpenFOAM installation was found."""


class OpenFOAMFailed(RuntimeError):
    """A case stopped before its end time; the message names the case and its log."""


@dataclass(frozen=True)
class Settings:
    """Solver settings of the OpenFOAM levels (times in convective units c/V).

    Args:
        dt_cv: time step (c/V). The probe's 0.04 gives 785 steps a cycle at k = 0.1.
        reynolds: V c / nu.
        spinup_cv: convective times at the initial pose before the motion starts.
        n_outer, n_correctors: PIMPLE outer and pressure correctors. Plain PIMPLE (one outer
            corrector, no relaxation) diverged on this mesh in the probe; 4 under-relaxed outer
            correctors (U 0.8, p 0.5, none on the final pass) were stable.
        relax_u, relax_p: under-relaxation of the non-final outer correctors.
        write_cv: fields are written (restart points) every this many c/V; the last 2 are kept.
        prandtl_glauert: scale the loads by 1 / sqrt(1 - M^2).
        nu_tilda_ratio: far-field nuTilda / nu (SA); 3 is the usual fully turbulent choice.
    """

    dt_cv: float = 0.04
    reynolds: float = 6.0e6
    spinup_cv: float = 10.0
    n_outer: int = 4
    n_correctors: int = 2
    relax_u: float = 0.8
    relax_p: float = 0.5
    write_cv: float = 2.0
    prandtl_glauert: bool = True
    nu_tilda_ratio: float = 3.0

    def __post_init__(self):
        if not (self.dt_cv > 0 and self.reynolds > 0 and self.spinup_cv >= 0 and self.write_cv > 0):
            raise ValueError(f"Settings: dt_cv, reynolds, write_cv must be > 0 and spinup_cv >= 0, got {self}")
        if self.n_outer < 1 or self.n_correctors < 1:
            raise ValueError("Settings: n_outer and n_correctors must be >= 1")


def bashrc() -> Path:
    """OpenFOAM's ``etc/bashrc`` (see the module docstring), or :class:`OpenFOAMMissing`."""
    for var in ("RBFNET_OPENFOAM_BASHRC",):
        if os.environ.get(var):
            p = Path(os.environ[var])
            if not p.is_file():
                raise OpenFOAMMissing(f"${var} = {p}: no such file")
            return p
    if os.environ.get("WM_PROJECT_DIR") and (Path(os.environ["WM_PROJECT_DIR"]) / "etc" / "bashrc").is_file():
        return Path(os.environ["WM_PROJECT_DIR"]) / "etc" / "bashrc"
    for pattern in BASHRC_PLACES:
        hits = sorted(glob.glob(pattern))
        if hits:
            return Path(hits[-1])
    raise OpenFOAMMissing(
        "OpenFOAM was not found (no etc/bashrc in $RBFNET_OPENFOAM_BASHRC, $WM_PROJECT_DIR or "
        f"{', '.join(BASHRC_PLACES)}). Install it, e.g. on Debian/Ubuntu: apt-get install openfoam "
        "(or point RBFNET_OPENFOAM_BASHRC at your installation's etc/bashrc)"
    )


def foam(command: str, case: Path, log: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run an OpenFOAM tool in ``case`` with the environment sourced, output to ``case/log``."""
    script = f'source "{bashrc()}" > /dev/null 2>&1; cd "{case}" && {command} > "{log}" 2>&1'
    proc = subprocess.run(["bash", "-c", script], capture_output=True, text=True)
    if check and proc.returncode != 0:
        tail = (case / log).read_text(errors="replace")[-1500:] if (case / log).is_file() else proc.stderr
        raise OpenFOAMFailed(f"{case}: {command.split()[0]} failed (exit {proc.returncode}); {case / log}:\n{tail}")
    return proc


# -- the case -----------------------------------------------------------------------------------
def _header(cls: str, obj: str, location: str = "") -> str:
    loc = f'    location "{location}";\n' if location else ""
    return f"FoamFile\n{{\n    version 2.0;\n    format ascii;\n    class {cls};\n{loc}    object {obj};\n}}\n"


def _vec(v) -> str:
    return "(" + " ".join(f"{float(x):.12g}" for x in v) + ")"


@dataclass
class CasePlan:
    """What a case folder will run: the level, the motion on the CFD clock and its times."""

    fidelity: str  # "euler" | "rans"
    motion: Motion  # on the CFD clock: t = 0 is the start of the spin-up
    t_start_s: float  # CFD time at which the maneuver starts (= the spin-up)
    end_s: float  # CFD end time
    dt_s: float  # CFD step
    condition: Condition
    grid: OGrid
    settings: Settings
    provenance: dict = field(default_factory=dict)
    steady_alpha: float | None = None  # a steady simpleFoam case at this angle (rad) instead of a motion
    iterations: int = 0  # (steady) SIMPLE iterations at most


def steady_plan(
    alpha_rad: float, condition: Condition, fidelity: str, grid: OGrid, settings: Settings, iterations: int = 3000
) -> CasePlan:
    """A steady case: the airfoil at rest on the mesh's x axis, the free stream turned by alpha."""
    if fidelity not in ("euler", "rans"):
        raise ValueError(f"fidelity must be 'euler' or 'rans', got {fidelity!r}")
    m = Motion.from_samples(
        np.array([0.0, 1.0, 2.0]), np.full(3, alpha_rad), np.zeros(3), name=f"steady_{math.degrees(alpha_rad):g}deg"
    )
    return CasePlan(
        fidelity,
        m,
        0.0,
        float(iterations),
        1.0,
        condition,
        grid,
        settings,
        steady_alpha=float(alpha_rad),
        iterations=int(iterations),
    )


def plan(motion: Motion, condition: Condition, fidelity: str, grid: OGrid, settings: Settings) -> CasePlan:
    """The CFD clock for ``motion``: ``spinup_cv`` at the initial pose, then the maneuver, sampled
    at the CFD step for the motion table (cubic interpolation of the motion's samples)."""
    from scipy.interpolate import CubicSpline

    if fidelity not in ("euler", "rans"):
        raise ValueError(f"fidelity must be 'euler' or 'rans', got {fidelity!r}")
    tc = condition.chord_m / condition.velocity_mps  # one convective time (s)
    dt = settings.dt_cv * tc
    t_spin = math.ceil(settings.spinup_cv / settings.dt_cv - 1e-9) * dt
    dur = float(motion.t[-1] - motion.t[0])
    n_move = int(math.ceil(dur / dt - 1e-9))  # CFD steps of the maneuver: it ends at or past dur
    # the table runs one step past the end time (OpenFOAM may evaluate the motion there); the
    # motion is extended by its spline over that last fraction of a step
    tm = np.arange(n_move + 2) * dt  # maneuver time at the CFD steps
    if len(motion) >= 4:
        th = CubicSpline(motion.t - motion.t[0], motion.theta)(tm)
        h = CubicSpline(motion.t - motion.t[0], motion.h)(tm)
    else:
        th = np.interp(tm, motion.t - motion.t[0], motion.theta)
        h = np.interp(tm, motion.t - motion.t[0], motion.h)
    n_spin = int(round(t_spin / dt))
    t_all = np.concatenate([np.arange(n_spin) * dt, t_spin + tm])
    th_all = np.concatenate([np.full(n_spin, th[0]), th])
    h_all = np.concatenate([np.full(n_spin, h[0]), h])
    m = Motion.from_samples(t_all, th_all, h_all, name=motion.name, spec=motion.spec)
    return CasePlan(fidelity, m, t_spin, float(t_spin + n_move * dt), dt, condition, grid, settings)


def _wall(rans: bool, steady: bool) -> tuple[str, str]:
    """The wall's velocity and pressure conditions. A moving wall must move the fluid with it: the flux through
    it relative to the mesh is zero, so U.n = meshPhi / |Sf| (``movingWallVelocity``). OpenFOAM's
    ``slip`` sets U.n = 0 in the absolute frame, which on a pitching mesh lets fluid through the
    wall and removes the pitch-rate and added-mass effects: v1912 has no moving slip wall, so the
    inviscid level builds one from ``fixedNormalInletOutletVelocity`` (a directionMixed condition:
    the normal component from the nested ``movingWallVelocity``, the tangential one zero-gradient).
    pimpleFoam does not hold that directionMixed condition to its flux, so its pressure is
    ``fixedFluxPressure``, whose gradient carries the wall flux (with zeroGradient it diverged).
    """
    if steady:
        return ("type noSlip;" if rans else "type slip;"), "type zeroGradient;"
    if rans:
        return "type movingWallVelocity; value uniform (0 0 0);", "type zeroGradient;"
    return (
        "type fixedNormalInletOutletVelocity; fixTangentialInflow false; "
        "normalVelocity { type movingWallVelocity; value uniform (0 0 0); } value uniform (0 0 0);",
        "type fixedFluxPressure; value uniform 0;",
    )


def write_case(folder: str | os.PathLike, p: CasePlan) -> Path:
    """Write a complete, restartable case for the plan into ``folder`` (created)."""
    case = Path(folder)
    for d in ("0", "constant", "system"):
        (case / d).mkdir(parents=True, exist_ok=True)
    c, V = p.condition.chord_m, p.condition.velocity_mps
    s = p.settings
    rans = p.fidelity == "rans"
    nu = V * c / s.reynolds  # the inviscid level keeps it: with a slip wall it only damps the far field
    span = p.grid.span * c
    quality = write_polymesh(p.grid, case, c)
    steady = p.steady_alpha is not None
    a = p.steady_alpha or 0.0  # steady: the free stream turns; unsteady: the mesh moves
    U = _vec((V * math.cos(a), V * math.sin(a), 0.0))
    lift_dir, drag_dir = _vec((-math.sin(a), math.cos(a), 0.0)), _vec((math.cos(a), math.sin(a), 0.0))

    def W(rel: str, text: str) -> None:
        (case / rel).write_text(text)

    W(
        "constant/transportProperties",
        _header("dictionary", "transportProperties", "constant") + f"transportModel Newtonian;\nnu {nu:.10g};\n",
    )
    W(
        "constant/turbulenceProperties",
        _header("dictionary", "turbulenceProperties", "constant")
        + (
            "simulationType RAS;\nRAS\n{\n    RASModel SpalartAllmaras;\n    turbulence on;\n    printCoeffs on;\n}\n"
            if rans
            else "simulationType laminar;\n"
        ),
    )
    wall_u, wall_p = _wall(rans, steady)
    W(
        "0/U",
        _header("volVectorField", "U", "0")
        + f"""dimensions [0 1 -1 0 0 0 0];
internalField uniform {U};
boundaryField
{{
    wall {{ {wall_u} }}
    farfield {{ type freestreamVelocity; freestreamValue uniform {U}; value uniform {U}; }}
    frontAndBack {{ type empty; }}
}}
""",
    )
    W(
        "0/p",
        _header("volScalarField", "p", "0")
        + f"""dimensions [0 2 -2 0 0 0 0];
internalField uniform 0;
boundaryField
{{
    wall {{ {wall_p} }}
    farfield {{ type freestreamPressure; freestreamValue uniform 0; value uniform 0; }}
    frontAndBack {{ type empty; }}
}}
""",
    )
    if rans:
        nt = s.nu_tilda_ratio * nu
        W(
            "0/nuTilda",
            _header("volScalarField", "nuTilda", "0")
            + f"""dimensions [0 2 -1 0 0 0 0];
internalField uniform {nt:.10g};
boundaryField
{{
    wall {{ type fixedValue; value uniform 0; }}
    farfield {{ type freestream; freestreamValue uniform {nt:.10g}; value uniform {nt:.10g}; }}
    frontAndBack {{ type empty; }}
}}
""",
        )
        W(
            "0/nut",
            _header("volScalarField", "nut", "0")
            + """dimensions [0 2 -1 0 0 0 0];
internalField uniform 0;
boundaryField
{
    wall { type nutUSpaldingWallFunction; value uniform 0; }
    farfield { type calculated; value uniform 0; }
    frontAndBack { type empty; }
}
""",
        )
    pivot = p.condition.pivot_xc * c
    if not steady:
        write_tabulated6dof(case / "constant" / "motion.dat", p.motion, p.condition)
    motion_dict = (
        "dynamicFvMesh staticFvMesh;\n"
        if steady
        else f"""dynamicFvMesh dynamicMotionSolverFvMesh;
motionSolver solidBody;
solidBodyCoeffs
{{
    solidBodyMotionFunction tabulated6DoFMotion;
    tabulated6DoFMotionCoeffs
    {{
        CofG ({pivot:.12g} 0 0);
        timeDataFileName "<constant>/motion.dat";
    }}
}}
"""
    )
    W("constant/dynamicMeshDict", _header("dictionary", "dynamicMeshDict", "constant") + motion_dict)
    write_every = p.iterations if steady else max(1, int(round(s.write_cv / s.dt_cv))) * p.dt_s
    W(
        "system/controlDict",
        _header("dictionary", "controlDict", "system")
        + f"""application {"simpleFoam" if steady else "pimpleFoam"};
startFrom latestTime;
startTime 0;
stopAt endTime;
endTime {p.end_s:.12g};
deltaT {p.dt_s:.12g};
writeControl {"timeStep" if steady else "runTime"};
writeInterval {write_every:.12g};
purgeWrite 2;
writeFormat binary;
writePrecision 12;
writeCompression off;
timeFormat general;
timePrecision 12;
runTimeModifiable false;
adjustTimeStep no;
functions
{{
    forceCoeffs1
    {{
        type forceCoeffs;
        libs ("libforces.so");
        writeControl timeStep;
        writeInterval 1;
        log false;
        patches (wall);
        rho rhoInf;
        rhoInf 1;
        CofR ({p.condition.moment_ref_xc * c:.12g} 0 0);
        liftDir {lift_dir};
        dragDir {drag_dir};
        pitchAxis (0 0 -1);
        magUInf {V:.12g};
        lRef {c:.12g};
        Aref {c * span:.12g};
    }}
}}
""",
    )
    bounded = "bounded " if steady else ""  # steady SIMPLE: the bounded form of the convection terms
    nut_div = f"    div(phi,nuTilda) {bounded}Gauss linearUpwind grad(nuTilda);\n" if rans else ""
    W(
        "system/fvSchemes",
        _header("dictionary", "fvSchemes", "system")
        + f"""ddtSchemes {{ default {"steadyState" if steady else "Euler"}; }}
gradSchemes {{ default Gauss linear; grad(U) cellLimited Gauss linear 1; }}
divSchemes
{{
    default none;
    div(phi,U) {bounded}Gauss linearUpwind grad(U);
{nut_div}    div((nuEff*dev2(T(grad(U))))) Gauss linear;
}}
laplacianSchemes {{ default Gauss linear corrected; }}
interpolationSchemes {{ default linear; }}
snGradSchemes {{ default corrected; }}
wallDist {{ method meshWave; }}
""",
    )
    W(
        "system/fvSolution",
        _header("dictionary", "fvSolution", "system")
        + f"""solvers
{{
    p {{ solver GAMG; smoother GaussSeidel; tolerance 1e-7; relTol {0.05 if steady else 0.01}; }}
    pFinal {{ $p; relTol 0; tolerance 1e-6; }}
    pcorr {{ $pFinal; }}
    "(U|nuTilda)" {{ solver smoothSolver; smoother symGaussSeidel; nSweeps 1; tolerance 1e-9; relTol 0.1; }}
    "(U|nuTilda)Final" {{ $U; relTol 0; tolerance 1e-7; }}
}}
SIMPLE
{{
    nNonOrthogonalCorrectors 0;
    consistent yes;
    residualControl {{ p 1e-5; U 1e-6; nuTilda 1e-6; }}
}}
PIMPLE
{{
    nOuterCorrectors {s.n_outer};
    nCorrectors {s.n_correctors};
    nNonOrthogonalCorrectors 0;
    correctPhi no;
    moveMeshOuterCorrectors no;
}}
relaxationFactors
{{
    {
            "equations { U 0.9; nuTilda 0.9; }"
            if steady
            else f'equations {{ "(U|nuTilda)" {s.relax_u}; "(U|nuTilda)Final" 1; }} fields {{ p {s.relax_p}; pFinal 1; }}'
        }
}}
""",
    )
    # scotch and metis are stubs in some distribution builds: simple decomposition always works
    W(
        "system/decomposeParDict",
        _header("dictionary", "decomposeParDict", "system")
        + "numberOfSubdomains 2;\nmethod simple;\nsimpleCoeffs { n (2 1 1); delta 0.001; }\n",
    )
    allrun = case / "Allrun"
    solver = "simpleFoam" if steady else "pimpleFoam"
    allrun.write_text(f"""#!/bin/bash
# Run (or continue: startFrom latestTime) this rbfnet OpenFOAM case. NP=4 ./Allrun runs it on 4
# ranks (decomposePar, mpirun, reconstructPar); submit this script to a cluster scheduler as it is.
set -e
# stopped (SIGTERM or SIGINT, to the process group or to this shell alone, as when its caller
# dies): the solver is stopped too and reaped first, so its CPU time reaches whoever waits for
# this script; it runs in the background so that the trap runs at once, not after the solver
child=
trap '[ -n "$child" ] && kill -TERM "$child" 2>/dev/null; [ -n "$child" ] && wait "$child"; exit 143' TERM INT
cd "$(dirname "$0")"
# one run of this case at a time: a second one (a task run again on another worker while the first
# one's solver is still stopping) waits here; the solver inherits the lock, so it holds until the
# solver is gone, and no lock outlives its processes
exec 9>> .lock
flock 9
source "${{FOAM_BASHRC:-{bashrc_or_default()}}}" > /dev/null 2>&1 || true
# stopped before its first write, a run starts again from 0 and computes its forces again: kept,
# the earlier ones would make the solver write beside them (coefficient_0.dat) instead
if ! ls -d [0-9]* processor0/[0-9]* 2> /dev/null | grep -q -v -E '(^|/)0$'; then
    rm -rf {FORCE_FILE}
fi
NP=${{NP:-1}}
DECOMPOSED=$(ls -d processor[0-9]* 2> /dev/null | wc -l)
if [ "$NP" -gt 1 ]; then
    foamDictionary -entry numberOfSubdomains -set "$NP" system/decomposeParDict > /dev/null
    foamDictionary -entry simpleCoeffs.n -set "($NP 1 1)" system/decomposeParDict > /dev/null
    if [ "$DECOMPOSED" -ne "$NP" ]; then
        # not decomposed yet, or for another rank count: from the latest write, reconstructed first
        if [ "$DECOMPOSED" -gt 0 ]; then
            reconstructPar -latestTime > log.reconstructPar 2>&1
            rm -rf processor[0-9]*
        fi
        decomposePar -force -latestTime > log.decomposePar 2>&1
    fi
    mpirun --allow-run-as-root -np "$NP" {solver} -parallel >> log.{solver} 2>&1 &
    child=$!
    wait "$child"
    child=
    reconstructPar -latestTime > log.reconstructPar 2>&1
else
    if [ "$DECOMPOSED" -gt 0 ]; then  # run on ranks before: continue from its latest write
        reconstructPar -latestTime > log.reconstructPar 2>&1
        rm -rf processor[0-9]*
    fi
    {solver} >> log.{solver} 2>&1 &
    child=$!
    wait "$child"
    child=
fi
""")
    allrun.chmod(0o755)
    info = {
        "level": f"openfoam-{p.fidelity}",
        "maneuver": p.motion.spec,
        "name": p.motion.name,
        "condition": p.condition.to_dict(),
        "mesh": p.grid.key(),
        "mesh_quality": quality,
        "settings": asdict(p.settings),
        "dt_s": p.dt_s,
        "t_start_s": p.t_start_s,
        "end_s": p.end_s,
        "solver": solver,
        "steady_alpha_deg": None if not steady else math.degrees(a),
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        **p.provenance,
    }
    info["rbfnet"] = __version__
    (case / "case.json").write_text(json.dumps(info, indent=1) + "\n")
    return case


def bashrc_or_default() -> str:
    try:
        return str(bashrc())
    except OpenFOAMMissing:
        return "/usr/share/openfoam/etc/bashrc"


def simulated_time(case: Path) -> float:
    """The last time in the case's forceCoeffs output (s), or 0 before the first step."""
    files = sorted(
        glob.glob(str(case / FORCE_FILE / "*" / "coefficient.dat"))
        + glob.glob(str(case / FORCE_FILE / "*" / "forceCoeffs.dat"))
    )
    last = 0.0
    for f in files:
        try:
            with open(f, "rb") as fh:
                fh.seek(0, os.SEEK_END)
                fh.seek(max(0, fh.tell() - 4096))
                lines = [ln for ln in fh.read().decode(errors="replace").splitlines() if ln and not ln.startswith("#")]
            if lines:
                last = max(last, float(lines[-1].split()[0]))
        except (OSError, ValueError, IndexError):
            continue
    return last


def finished(case: Path) -> bool:
    """A case written completely and run to its end (``run_case`` writes DONE last)."""
    return (case / "case.json").is_file() and (case / "DONE").is_file()


#: process groups of the cases running in this process now (their Allrun shells' pids) and their
#: case folders, for :func:`stop_all` and :func:`stop_cases`
_LIVE: dict[int, Path] = {}


def _die_with_parent() -> None:
    """In the case's shell, before exec: ask Linux to send it SIGTERM when its parent dies (SIGKILL
    included), which its trap passes on to the solver. Elsewhere a no-op."""
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def run_cases(folders: list[Path], executor: Executor, ranks: int = 1, poll=None) -> None:
    """Run (or continue) every case folder through ``executor``, each on ``ranks`` MPI ranks.

    Every case runs even when others fail; then one :class:`OpenFOAMFailed` names each failed case
    with its log's tail. Interrupted (Ctrl-C, or SIGTERM through the CLI's handler), the solvers of
    these cases are stopped where they run (threads here, or every Dask worker) before this returns:
    they would otherwise run their cases to the end. ``poll()`` runs on the caller about twice a
    second (a progress bar read from the case folders)."""
    folders = [Path(f).resolve() for f in folders]  # absolute: the workers may start elsewhere
    outcomes = executor.map(
        functools.partial(run_case, np_ranks=int(ranks)), folders, poll=poll, stop=stop_cases, label=lambda f: f.name
    )
    failed = [(f, o) for f, o in zip(folders, outcomes) if isinstance(o, BaseException)]
    if failed:
        parts = []
        for f, exc in failed:
            text = str(exc) if isinstance(exc, OpenFOAMFailed) else f"{f}: {type(exc).__name__}: {exc}"
            parts.append(text)
        raise OpenFOAMFailed(
            f"{len(failed)} of {len(folders)} case(s) failed ({executor.describe()}); the others finished:\n\n"
            + "\n\n".join(parts)
        )


def stop_all() -> None:
    """SIGTERM to every running case's process group (the caller is being stopped: a signal
    handler calls this so that cases run by worker threads stop too)."""
    for pid in list(_LIVE):
        try:
            os.killpg(pid, signal.SIGTERM)
        except (ProcessLookupError, PermissionError):
            pass


def stop_cases(folders) -> None:
    """SIGTERM to the process groups of those of ``folders`` whose cases this process runs now (on
    a Dask worker: only this campaign's, not another caller's)."""
    mine = {Path(f).resolve() for f in folders}
    for pid, case in list(_LIVE.items()):
        if case in mine:
            try:
                os.killpg(pid, signal.SIGTERM)
            except (ProcessLookupError, PermissionError):
                pass


def run_case(case: str | os.PathLike, progress=None, np_ranks: int = 1) -> float:
    """Run (or continue) a case to its end time; returns the CPU seconds it took (user + system of
    the case's own processes, from wait4, so side-by-side runs each count their own), summed over
    every run of the case: an interrupted run records its part in ``cpu.jsonl`` and the run that
    finishes adds them up. ``progress(t_done_s)`` is called about once a second while it runs.
    :class:`OpenFOAMFailed` if the solver stops short of the end.

    The solver runs in its own process group: when this process is interrupted (Ctrl-C, an
    exception in ``progress``), the solver is stopped with it rather than left running."""
    case = Path(case).resolve()
    info = json.loads((case / "case.json").read_text())
    end = float(info["end_s"])
    env = {**os.environ, "NP": str(np_ranks), "FOAM_BASHRC": str(bashrc())}
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        ["bash", str(case / "Allrun")],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        preexec_fn=_die_with_parent,
    )
    _LIVE[proc.pid] = case
    cpu = None
    try:
        while True:
            if hasattr(os, "wait4"):  # the child's own CPU time, with the solver it waited for
                pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
                if pid:
                    proc.returncode = os.waitstatus_to_exitcode(status)
                    cpu = usage.ru_utime + usage.ru_stime
                    break
            elif proc.poll() is not None:
                break
            if progress is not None:
                progress(simulated_time(case))
            time.sleep(1.0)
    finally:
        if cpu is None and proc.returncode is None:  # interrupted: stop the solver, keep its CPU time
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            if hasattr(os, "wait4"):
                _, _, usage = os.wait4(proc.pid, 0)
                cpu = usage.ru_utime + usage.ru_stime
            else:
                proc.wait()
        _LIVE.pop(proc.pid, None)
        wall = time.perf_counter() - t0
        if cpu is None:  # no wait4 on this platform: wall time x ranks
            cpu = wall * max(1, np_ranks)
        with open(case / "cpu.jsonl", "a") as f:
            f.write(
                json.dumps({"wall_s": wall, "cpu_s": cpu, "ranks": np_ranks, "reached_s": simulated_time(case)}) + "\n"
            )
    reached = simulated_time(case)
    if progress is not None:
        progress(reached)
    solver = info.get("solver", "pimpleFoam")
    log = case / f"log.{solver}"
    text = log.read_text(errors="replace") if log.is_file() else ""
    # a steady case may stop early, converged (residualControl); a transient one must reach its end
    complete = reached >= end - 0.5 * float(info["dt_s"]) or (solver == "simpleFoam" and "solution converged" in text)
    if proc.returncode != 0 or not complete:
        raise OpenFOAMFailed(
            f"{case}: {solver} stopped at t = {reached:.6g} s of {end:.6g} s (exit {proc.returncode}); "
            f"see {log}:\n{text[-1500:]}"
        )
    runs = [json.loads(line) for line in (case / "cpu.jsonl").read_text().splitlines() if line.strip()]
    total_cpu, total_wall = sum(r["cpu_s"] for r in runs), sum(r["wall_s"] for r in runs)
    (case / "DONE").write_text(
        json.dumps({"wall_s": total_wall, "cpu_s": total_cpu, "ranks": np_ranks, "runs": len(runs)}) + "\n"
    )
    return total_cpu


def read_case(case: str | os.PathLike, times_s: np.ndarray | None = None):
    """The case's loads from its forceCoeffs output: a History on the maneuver's clock (t = 0 when
    the motion starts), Prandtl-Glauert scaled if the case says so, optionally interpolated to
    ``times_s``."""
    case = Path(case)
    info = json.loads((case / "case.json").read_text())
    cond = Condition(**info["condition"])

    motion = read_tabulated6dof(case / "constant" / "motion.dat", cond)
    hist = read_force_coeffs(
        case / FORCE_FILE, motion, cond, pitch_axis=(0, 0, -1), name=info["name"], fidelity=info["level"]
    )
    df = hist.frame.copy()
    df = df[df["t_s"] >= float(info["t_start_s"]) - 1e-9].reset_index(drop=True)
    df["t_s"] = df["t_s"] - float(info["t_start_s"])
    if info["settings"].get("prandtl_glauert", True):
        k = 1.0 / math.sqrt(1.0 - cond.mach**2)
        for col in ("CN", "Cm", "CL", "CD", "CC"):
            if col in df:
                df[col] = df[col] * k
    if times_s is not None:
        out = {"t_s": np.asarray(times_s, dtype=float)}
        for col in df.columns:
            if col != "t_s":
                out[col] = np.interp(out["t_s"], df["t_s"].to_numpy(), df[col].to_numpy(float))
        import pandas as pd

        df = pd.DataFrame(out)
    meta = dict(hist.meta)
    meta.update({"model": info["level"], "source": f"OpenFOAM case {case}", "start": "impulsive"})
    return History(df, meta, str(case))


def read_steady(case: str | os.PathLike) -> dict:
    """The converged loads of a steady case: CL, CD (wind axes), CN, Cm (about the moment reference),
    Prandtl-Glauert scaled as the case says; ``iterations`` run and whether SIMPLE converged."""
    case = Path(case)
    info = json.loads((case / "case.json").read_text())
    rows, cols = [], None
    for f in sorted(glob.glob(str(case / FORCE_FILE / "*" / "coefficient.dat"))):
        for ln in Path(f).read_text().splitlines():
            if ln.startswith("#"):
                words = ln.lstrip("#").split()
                if words and words[0] == "Time":
                    cols = words
            elif ln.strip():
                rows.append([float(v) for v in ln.split()])
    if cols is None or not rows:
        raise OpenFOAMFailed(f"{case}: no forceCoeffs output")
    # the loads are the mean over the last fifth of the iterations: SIMPLE often ends in a small
    # two-iteration oscillation (1e-4 of CL on this mesh) rather than a fixed point
    arr = np.asarray(rows)
    tail = arr[arr[:, 0] >= 0.8 * arr[-1, 0]]
    mean = dict(zip(cols, tail.mean(axis=0)))
    a = math.radians(float(info["steady_alpha_deg"]))
    cond = Condition(**info["condition"])
    k = 1.0 / math.sqrt(1.0 - cond.mach**2) if info["settings"].get("prandtl_glauert", True) else 1.0
    cl, cd, cm = k * mean["Cl"], k * mean["Cd"], k * mean["CmPitch"]
    log = case / "log.simpleFoam"
    # converged: SIMPLE's residual control, or the lift within 0.1 % over the last fifth of the run
    spread = float(np.ptp(tail[:, cols.index("Cl")]))
    steady_cl = spread <= 1e-3 * max(abs(mean["Cl"]), 0.05)
    return {
        "alpha_deg": math.degrees(a),
        "CL": cl,
        "CD": cd,
        "Cm": cm,
        "CN": cl * math.cos(a) + cd * math.sin(a),
        "iterations": int(arr[-1, 0]),
        "cl_spread": k * spread,
        "converged": bool(steady_cl or (log.is_file() and "solution converged" in log.read_text())),
    }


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
