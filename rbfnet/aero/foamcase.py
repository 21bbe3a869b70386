"""An OpenFOAM case of the CFD levels: where OpenFOAM is, the solver settings, the case plan
(spin-up, steps, end time) and the case folder written from it.

A folder is self-contained: the O-grid mesh (:mod:`rbfnet.aero.ogrid`), the dictionaries, the
``tabulated6DoFMotion`` table of the maneuver, an ``Allrun`` that runs or continues it (``NP=4
./Allrun`` on 4 MPI ranks; submit it to a scheduler as it is) and ``case.json`` with provenance.
:mod:`rbfnet.aero.foamrun` runs the folders; :mod:`rbfnet.aero.openfoam` holds the levels.
"""

from __future__ import annotations

import glob
import json
import math
import os
import string
import time
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from .._version import __version__
from ..conditions import Condition
from ..data.forcecoeffs import write_tabulated6dof
from ..maneuvers import Motion
from .ogrid import OGrid, write_polymesh

__all__ = ["OpenFOAMMissing", "Settings", "CasePlan", "bashrc", "plan", "steady_plan", "write_case", "FORCE_FILE"]

BASHRC_PLACES = (
    "/usr/share/openfoam/etc/bashrc",
    "/usr/lib/openfoam/openfoam*/etc/bashrc",
    "/opt/openfoam*/etc/bashrc",
    "/opt/OpenFOAM-*/etc/bashrc",
    "/usr/local/openfoam*/etc/bashrc",
)
FORCE_FILE = "postProcessing/forceCoeffs1"


class OpenFOAMMissing(RuntimeError):
    """No OpenFOAM installation was found."""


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


class _Template(string.Template):
    # "$" is OpenFOAM's macro and the shell's variable sign in these files; "@{name}" is ours
    delimiter = "@"


def template(name: str, **values) -> str:
    """The case-file template ``name`` (package data, ``rbfnet/aero/templates/``) with its
    ``@{key}`` fields filled from ``values`` (a KeyError names a field left unfilled)."""
    text = (resources.files(__package__) / "templates" / name).read_text()
    return _Template(text).substitute(values)


def write_case(folder: str | os.PathLike, p: CasePlan) -> Path:
    """Write a complete, restartable case for the plan into ``folder`` (created).

    The dictionaries and ``Allrun`` are the templates of ``rbfnet/aero/templates/`` (the FoamFile
    header added here), filled with the plan's numbers: what a case runs is read there, as files."""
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
    solver = "simpleFoam" if steady else "pimpleFoam"

    def W(rel: str, name: str | None = None, cls: str = "dictionary", **values) -> None:
        # rel = "<folder>/<object>"; name: the template, by default the object's own name
        location, obj = rel.split("/")
        (case / rel).write_text(_header(cls, obj, location) + template(name or obj, **values))

    W("constant/transportProperties", nu=f"{nu:.10g}")
    W("constant/turbulenceProperties", "turbulenceProperties." + ("rans" if rans else "laminar"))
    wall_u, wall_p = _wall(rans, steady)
    W("0/U", cls="volVectorField", U=U, wall=wall_u)
    W("0/p", cls="volScalarField", wall=wall_p)
    if rans:
        W("0/nuTilda", cls="volScalarField", nu_tilda=f"{s.nu_tilda_ratio * nu:.10g}")
        W("0/nut", cls="volScalarField")
    if not steady:
        write_tabulated6dof(case / "constant" / "motion.dat", p.motion, p.condition)
    W(
        "constant/dynamicMeshDict",
        "dynamicMeshDict." + ("static" if steady else "moving"),
        pivot=f"{p.condition.pivot_xc * c:.12g}",
    )
    write_every = p.iterations if steady else max(1, int(round(s.write_cv / s.dt_cv))) * p.dt_s
    W(
        "system/controlDict",
        solver=solver,
        end_time=f"{p.end_s:.12g}",
        delta_t=f"{p.dt_s:.12g}",
        write_control="timeStep" if steady else "runTime",
        write_interval=f"{write_every:.12g}",
        cofr=f"{p.condition.moment_ref_xc * c:.12g}",
        lift_dir=lift_dir,
        drag_dir=drag_dir,
        mag_u=f"{V:.12g}",
        l_ref=f"{c:.12g}",
        a_ref=f"{c * span:.12g}",
    )
    bounded = "bounded " if steady else ""  # steady SIMPLE: the bounded form of the convection terms
    W(
        "system/fvSchemes",
        ddt="steadyState" if steady else "Euler",
        bounded=bounded,
        nu_tilda_div=f"    div(phi,nuTilda) {bounded}Gauss linearUpwind grad(nuTilda);\n" if rans else "",
    )
    W(
        "system/fvSolution",
        p_rel_tol=0.05 if steady else 0.01,
        n_outer=s.n_outer,
        n_correctors=s.n_correctors,
        relaxation="equations { U 0.9; nuTilda 0.9; }"
        if steady
        else f'equations {{ "(U|nuTilda)" {s.relax_u}; "(U|nuTilda)Final" 1; }} fields {{ p {s.relax_p}; pFinal 1; }}',
    )
    # scotch and metis are stubs in some distribution builds: simple decomposition always works
    # (Allrun sets the rank count and the split with foamDictionary)
    W("system/decomposeParDict")
    allrun = case / "Allrun"
    allrun.write_text(template("Allrun", bashrc=bashrc_or_default(), force_file=FORCE_FILE, solver=solver))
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
