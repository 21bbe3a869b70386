"""OpenFOAM files in and out: ``forceCoeffs`` output in, ``tabulated6DoFMotion`` tables out (and in).

forceCoeffs output, two layouts, told apart by the column header (the last ``#`` line before the
data, first word ``Time``)::

    # Force coefficients                                 coefficient.dat (ESI, v1912 and later)
    # dragDir     : (1 0 0)
    # liftDir     : (0 1 0)
    # pitchAxis   : (0 0 1)
    # CofR        : (0.25 0 0)
    # Time        Cd   Cd(f)  Cd(r)  Cl  Cl(f)  Cl(r)  CmPitch  CmRoll  CmYaw  Cs  Cs(f)  Cs(r)
    0.04          0.0112  ...

    # Time        Cm   Cd   Cl   Cl(f)   Cl(r)           forceCoeffs.dat (Foundation, older ESI)

Columns are found by name (``Cd``, ``Cl``, and ``CmPitch`` or ``Cm``), so the order within a
version does not matter; whitespace or tabs separate them. A restarted run that appends to the
file (or a concatenation of the per-start-time files) brings a second block with its own header,
whose times may overlap the first: from each block's first time on, the later block wins.

The directions and CofR of forceCoeffs are fixed in space: ``Cl``/``Cd`` are fixed-axis force
components and ``Cm`` is about a point that does not follow a plunge. :func:`read_force_coeffs`
turns them into the project's body loads (see its docstring for the moment transfer).

The ``tabulated6DoFMotion`` table format lives in :mod:`rbfnet.data.tabulated6dof`; its writer and
reader are importable from here.
"""

from __future__ import annotations

import difflib
import math
import os
import re
from pathlib import Path

import numpy as np

from ..conditions import Condition
from ..maneuvers import Maneuver, Motion
from .fixedaxes import body_loads, rest_point
from .history import DataError, History, from_simulation, read_text
from .motionfile import MotionLike, motion_at, resolve_motion
from .tabulated6dof import read_tabulated6dof, write_table

__all__ = ["read_force_coeffs", "write_tabulated6dof", "read_tabulated6dof", "FORCE_COEFF_FILES"]

#: the file names forceCoeffs writes (searched for when a folder is given)
FORCE_COEFF_FILES = ("coefficient.dat", "forceCoeffs.dat")

_HEADER_VECTORS = {"liftDir": "lift_dir", "dragDir": "drag_dir", "pitchAxis": "pitch_axis"}


def _unit(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) == 0:
        raise ValueError(f"{what} must be a non-zero 3-vector, got {v!r}")
    return a / np.linalg.norm(a)


def _vector(text: str) -> np.ndarray | None:
    m = re.fullmatch(r"\(\s*(\S+)\s+(\S+)\s+(\S+)\s*\)", text.strip())
    if not m:
        return None
    try:
        return np.array([float(x) for x in m.groups()])
    except ValueError:
        return None


def _suggest(want: str, cols: list[str]) -> str:
    """'; found X, did you mean WANT?' for a column spelt with other case or a typo, else ''."""
    lower = {c.lower(): c for c in cols}
    close = [lower[want.lower()]] if want.lower() in lower else difflib.get_close_matches(want, cols, n=1, cutoff=0.6)
    return f"; found {close[0]!r}, did you mean {want!r}?" if close else ""


def _fmt_vec(v) -> str:
    return "(" + " ".join(f"{x:g}" for x in np.asarray(v, float)) + ")"


# ----------------------------------------------------------------------------------------------
# forceCoeffs output
# ----------------------------------------------------------------------------------------------


def _force_files(path: Path) -> list[Path]:
    """The file itself, or every forceCoeffs file under a folder (postProcessing/NAME), in the
    order of their start-time folders."""
    if not path.is_dir():
        return [path]
    found = [p for n in FORCE_COEFF_FILES for p in path.rglob(n)]
    if not found:
        raise DataError(path, f"no {' or '.join(FORCE_COEFF_FILES)} under this folder")

    def start(p: Path) -> tuple[float, str]:
        try:
            return float(p.parent.name), str(p)
        except ValueError:
            return math.inf, str(p)

    return sorted(found, key=start)


def _parse_force_file(path: Path, blocks: list[dict], allow_empty: bool = False) -> None:
    """Append the blocks of one file: dict(t, cd, cl, cm, lines, header=dict, kind).

    ``allow_empty``: a file with a header and no rows is no error (in a folder of restarts, a run
    stopped before its first step leaves one)."""
    text = read_text(path, "a forceCoeffs file (coefficient.dat or forceCoeffs.dat)")
    lines = text.splitlines()
    if not any(ln.strip() for ln in lines):
        raise DataError(path, "empty file: no '# Time ...' column header and no data")
    meta: dict[str, tuple[str, int]] = {}
    block: dict | None = None
    for n, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s.lstrip("#").strip()
            words = body.split()
            if words and words[0] == "Time":
                cols = words
                if "CmPitch" in cols:
                    kind, cm_col = "coefficient.dat", "CmPitch"
                elif "Cm" in cols:
                    kind, cm_col = "forceCoeffs.dat", "Cm"
                else:
                    hint = _suggest("CmPitch", cols) or _suggest("Cm", cols) or f" (columns: {' '.join(cols)})"
                    raise DataError(
                        path,
                        f"missing column: no 'CmPitch' (coefficient.dat) or 'Cm' (forceCoeffs.dat){hint}",
                        "CmPitch",
                        n,
                    )
                for c in ("Cd", "Cl"):
                    if c not in cols:
                        raise DataError(path, f"missing column{_suggest(c, cols)}", c, n)
                dup = [c for c in ("Time", "Cd", "Cl", cm_col) if cols.count(c) > 1]
                if dup:
                    raise DataError(path, "column appears twice", dup[0], n)
                block = {
                    "kind": kind,
                    "cols": cols,
                    "header_line": n,
                    "path": path,
                    "idx": {"t": 0, "cd": cols.index("Cd"), "cl": cols.index("Cl"), "cm": cols.index(cm_col)},
                    "names": {"t": "Time", "cd": "Cd", "cl": "Cl", "cm": cm_col},
                    "t": [],
                    "cd": [],
                    "cl": [],
                    "cm": [],
                    "lines": [],
                    "meta": dict(meta),
                }
                blocks.append(block)
                meta = {}
            elif ":" in body:
                key, value = (x.strip() for x in body.split(":", 1))
                meta[key] = (value, n)
            continue
        if block is None:
            raise DataError(path, "data before the '# Time ...' column header", line=n)
        f = s.split()
        if len(f) != len(block["cols"]):
            raise DataError(
                path,
                f"{len(f)} values where the header (line {block['header_line']}) has {len(block['cols'])} columns",
                line=n,
            )
        for key, j in block["idx"].items():
            try:
                v = float(f[j])
            except ValueError:
                raise DataError(path, f"not a number: {f[j]!r}", block["names"][key], n) from None
            if not math.isfinite(v):
                raise DataError(path, f"not finite: {f[j]!r} (the run diverged?)", block["names"][key], n)
            block[key].append(v)
        block["lines"].append(n)
        tb = block["t"]
        if len(tb) > 1 and tb[-1] <= tb[-2]:
            how = "repeats" if tb[-1] == tb[-2] else "goes back"
            raise DataError(
                path,
                f"time {how} ({tb[-2]:.10g} -> {tb[-1]:.10g}) inside one block; a restart block must start with its own '# Time' header",
                "Time",
                n,
            )
    mine = [b for b in blocks if b["path"] == path]
    if not mine:
        raise DataError(path, "no '# Time ...' column header (is this forceCoeffs output?)", line=len(lines))
    if not any(b["lines"] for b in mine) and not allow_empty:
        raise DataError(path, "header only: no data rows", line=mine[-1]["header_line"])


def _check_header(block: dict, given: dict[str, np.ndarray]) -> None:
    """The directions the header states must be the ones the caller passed."""
    for key, arg in _HEADER_VECTORS.items():
        if key not in block["meta"]:
            continue
        value, n = block["meta"][key]
        v = _vector(value)
        if v is None or np.linalg.norm(v) == 0:
            raise DataError(block["path"], f"header: {key} = {value!r} is not a vector", line=n)
        if np.linalg.norm(v / np.linalg.norm(v) - given[arg]) > 1e-6:
            raise DataError(
                block["path"],
                f"header says {key} {_fmt_vec(v)} but {arg}={_fmt_vec(given[arg])} was passed; pass {arg}={tuple(float(x) for x in v)}",
                line=n,
            )


def read_force_coeffs(
    path: str | os.PathLike,
    motion: MotionLike,
    condition: Condition,
    *,
    lift_dir=(0, 1, 0),
    drag_dir=(1, 0, 0),
    pitch_axis=(0, 0, 1),
    cofr_xc: float | None = None,
    name: str | None = None,
    fidelity: str | None = None,
) -> History:
    """Read OpenFOAM forceCoeffs output into a project time history.

    Args:
        path: ``coefficient.dat`` or ``forceCoeffs.dat``, or a folder (``postProcessing/NAME``)
            whose start-time subfolders hold them (merged in time order as restart blocks).
        motion: the prescribed motion (maneuver spec, Maneuver, Motion, History, motion CSV or the
            run's tabulated6DoFMotion table), evaluated at the file's times.
        condition: Mach, chord, pivot and moment reference.
        lift_dir, drag_dir, pitch_axis: the 3-vectors of the forceCoeffs dictionary (drag_dir is
            the free stream; lift_dir normal to it). Where the file header states them they must
            agree (else DataError). The OpenFOAM probe used pitchAxis (0 0 -1).
        cofr_xc: chord fraction of CofR with the airfoil at rest. Default: from the header's CofR
            when it has one (leading edge at the origin, chord along drag_dir; it must then equal
            ``condition.moment_ref_xc`` or cofr_xc must be given), else ``condition.moment_ref_xc``.
        name: the history's name (default: the motion's, else the file's folder).
        fidelity: the ``fidelity`` header key (default "openfoam").

    Returns:
        History with ``t_s, theta_deg, h_m, theta_dot_degps, h_dot_mps, CN, Cm, CL, CD, CC``.

    Moment transfer. Take the frame x = drag_dir, y = lift_dir (so z = x cross y and the airfoil's
    nose-up axis is -z) and the resultant force F = q c (Cd, Cl). forceCoeffs gives
    ``Cm_file = (M(P) . pitch_axis) / (q c^2)`` about the fixed CofR P, so the nose-up moment about
    P is ``Cm(P) = s Cm_file`` with ``s = pitch_axis . (-z) = +-1``. The moment reference Q of the
    project moves with the body (pivot xi_p, chord station xi_r)::

        Qx = xi_p c + (xi_r - xi_p) c cos(theta),   Qy = h - (xi_r - xi_p) c sin(theta)

    and M_z(Q) = M_z(P) + (P - Q) x F; with M = -M_z (nose-up) and F = (Fx, Fy)::

        Cm(Q) = Cm(P) + [(Qx - Px) Cl - (Qy - Py) Cd] / c

    For pure plunge with P = Q at rest (CofR at the quarter chord, pivot there too) this is
    ``Cm_c/4 = Cm_file - (h / c) Cd``: the probe's correction with C_Fx = Cd. The normal force is
    ``CN = Cl cos(theta) + Cd sin(theta)``.

    Raises:
        DataError: naming file, column and line (missing column, non-numeric cell, ragged row,
            time not increasing inside a block, header directions that disagree, times outside
            the motion).
        ValueError: lift_dir/drag_dir not orthogonal, pitch_axis not normal to them.
    """
    path = Path(path)
    e_d, e_l = _unit(drag_dir, "drag_dir"), _unit(lift_dir, "lift_dir")
    if abs(float(e_d @ e_l)) > 1e-6:
        raise ValueError(f"lift_dir {tuple(lift_dir)} and drag_dir {tuple(drag_dir)} must be orthogonal")
    nose_up = -np.cross(e_d, e_l)
    e_p = _unit(pitch_axis, "pitch_axis")
    s = float(e_p @ nose_up)
    if abs(abs(s) - 1.0) > 1e-6:
        raise ValueError(f"pitch_axis {tuple(pitch_axis)} must be normal to lift_dir and drag_dir")
    s = math.copysign(1.0, s)
    given = {"lift_dir": e_l, "drag_dir": e_d, "pitch_axis": e_p}

    source = resolve_motion(motion, condition)
    files = _force_files(path)
    blocks: list[dict] = []
    for f in files:
        _parse_force_file(f, blocks, allow_empty=len(files) > 1)
    for b in blocks:
        _check_header(b, given)

    # merge restart blocks: a block supersedes everything from its first time on
    t: list[float] = []
    rows: list[tuple[float, float, float, Path, int]] = []
    for b in blocks:
        if not b["t"]:
            continue
        t0 = b["t"][0]
        cut = 1e-9 * max(1.0, abs(t0))
        keep = [i for i, ti in enumerate(t) if ti < t0 - cut]
        t = [t[i] for i in keep] + list(b["t"])
        rows = [rows[i] for i in keep] + [
            (cd, cl, cm, b["path"], n) for cd, cl, cm, n in zip(b["cd"], b["cl"], b["cm"], b["lines"])
        ]
    if not rows:
        raise DataError(path, f"no data rows in any of {len(files)} forceCoeffs files")
    tt = np.asarray(t)
    last = rows[-1]
    if len(tt) < 3:
        raise DataError(last[3], f"only {len(tt)} time steps; a time history needs at least 3", "Time", last[4])
    cd = np.array([r[0] for r in rows])
    cl = np.array([r[1] for r in rows])
    cm_file = np.array([r[2] for r in rows])
    lines = np.array([r[4] for r in rows])
    row_paths = [r[3] for r in rows]

    if cofr_xc is None:
        cofr_xc = condition.moment_ref_xc
        for b in blocks:
            if "CofR" in b["meta"]:
                value, n = b["meta"]["CofR"]
                v = _vector(value)
                if v is None:
                    raise DataError(b["path"], f"header: CofR = {value!r} is not a vector", line=n)
                xc = float(v @ e_d) / condition.chord_m
                yc = float(v @ e_l) / condition.chord_m
                if abs(xc - condition.moment_ref_xc) > 1e-6 or abs(yc) > 1e-6:
                    raise DataError(
                        b["path"],
                        f"header: CofR {_fmt_vec(v)} m is x/c = {xc:.6g}, y/c = {yc:.6g} from a leading edge at the origin, "
                        f"not the moment reference x/c = {condition.moment_ref_xc:g}; pass cofr_xc (CofR's chord fraction at rest)",
                        line=n,
                    )
    label = name or (source.name if isinstance(source, Motion) and source.name != "motion" else _case_name(path))
    mot = motion_at(source, tt, path=row_paths[0], column="Time", lines=lines, paths=row_paths, name=label)
    # forceCoeffs' CofR is fixed in space: the moment is about the rest position of cofr_xc
    origin = rest_point(float(cofr_xc), condition)
    loads = body_loads(mot, condition, cl, cd, s * cm_file, origin)
    kinds = sorted({b["kind"] for b in blocks})
    meta = {
        "name": label,
        "fidelity": fidelity or "openfoam",
        "source": f"OpenFOAM {'+'.join(kinds)} {path.name} (fixed CofR at x/c = {float(cofr_xc):g}, pitchAxis {_fmt_vec(e_p)})",
    }
    hist = from_simulation(mot, loads, condition, meta)
    hist.meta["dt_s"] = float(np.median(np.diff(tt)))
    return hist


def _case_name(path: Path) -> str:
    """CASE of CASE/postProcessing/NAME/<time>/coefficient.dat, else the file's stem."""
    parts = path.resolve().parts
    if "postProcessing" in parts:
        i = parts.index("postProcessing")
        if i > 0:
            return parts[i - 1]
    return path.stem


# ----------------------------------------------------------------------------------------------
# tabulated6DoFMotion tables (the format: rbfnet.data.tabulated6dof)
# ----------------------------------------------------------------------------------------------


def _sampled(motion: MotionLike, condition: Condition, dt_s: float | None) -> Motion:
    src = resolve_motion(motion, condition)
    if isinstance(src, Maneuver):
        if dt_s is None:
            raise ValueError("a maneuver needs dt_s (the table's time step) to be tabulated")
        return src.sample(dt_s)
    return src


def write_tabulated6dof(
    path: str | os.PathLike,
    motion: MotionLike,
    condition: Condition,
    cofg_xc: float | None = None,
    *,
    dt_s: float | None = None,
) -> Path:
    """Write an OpenFOAM ``tabulated6DoFMotion`` table of a pitch/plunge motion, atomically.

    The motion is resolved (:func:`rbfnet.data.motionfile.resolve_motion`; a maneuver is sampled at
    ``dt_s``), then written by :func:`rbfnet.data.tabulated6dof.write_table`, whose docstring gives
    the rows, the CofG displacement and the header that :func:`read_tabulated6dof` checks.

    Args:
        path: the table file (e.g. ``constant/motion.dat``).
        motion: a Motion or History (or a motion file), or a maneuver (spec) with ``dt_s``.
        condition: chord and pivot.
        cofg_xc: chord fraction of CofG (default: the pivot).
        dt_s: sampling step (s) for a maneuver.

    Returns:
        The path written.
    """
    return write_table(path, _sampled(motion, condition, dt_s), condition, cofg_xc)
