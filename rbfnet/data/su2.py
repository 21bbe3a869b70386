"""SU2 unsteady ``history.csv`` -> a time history of the project's loads.

The file (SU2 7/8, ``HISTORY_OUTPUT= (ITER, ..., AERO_COEFF)``, ``TIME_DOMAIN= YES``) is comma
separated; header names are quoted and padded with spaces, numbers are padded too::

    "Time_Iter","Outer_Iter","Inner_Iter",     "Cur_Time"    ,       "CD"       ,       "CL"       , ...,       "CMz"      , ...
              0,           0,           0,             0.001,      0.0123456789,       0.345678901, ...

With dual time stepping SU2 writes a row per inner iteration (``HISTORY_WRT_FREQ_INNER``); the
converged value of a physical time step is the last row of its ``Time_Iter``, which is the one
kept. Time comes from ``Cur_Time``; a file without it needs ``dt_s`` (t = Time_Iter * dt_s, the
value SU2 itself puts in ``Cur_Time``).

Conventions assumed (SU2 does not write them into the file):

- Free stream along +x (``AOA= 0`` in the config; the body's angle comes from the prescribed
  motion, ``GRID_MOVEMENT= RIGID_MOTION`` or a motion file), lift along +y, airfoil at rest on the
  x axis with its leading edge at the origin (module :mod:`rbfnet.data.fixedaxes`). ``CL``/``CD``
  are then the fixed-axis force components along y/x.
- ``CMz`` is the moment about +z about ``REF_ORIGIN_MOMENT``. Nose-up pitch is a rotation about
  -z in this frame, so the nose-up moment is ``-CMz``.
- 2-D normalisation: ``REF_AREA`` = ``REF_LENGTH`` = chord (per unit span): forces over q c,
  moments over q c^2.
- The moment origin either stays where it was at rest (``moment_origin="fixed"``) or moves with the
  body (``"moving"``: it is the body point at ``origin_xc``; SU2 translates ``REF_ORIGIN_MOMENT``
  with a rigid plunge, and an origin on the pitch axis is not moved by the pitch).
"""

from __future__ import annotations

import difflib
import os
from pathlib import Path

import numpy as np

from ..conditions import Condition
from .fixedaxes import body_loads, body_point, rest_point
from .history import DataError, History, from_simulation, read_text
from .motionfile import MotionLike, motion_at, resolve_motion

__all__ = ["read_history", "MOMENT_ORIGINS"]

MOMENT_ORIGINS = ("moving", "fixed")


def _fields(line: str) -> list[str]:
    # SU2 names hold no commas; quotes and padding go
    return [f.strip().strip('"').strip() for f in line.split(",")]


def _missing(path: str, want: str, cols: list[str], line: int, extra: str = "") -> DataError:
    lower = {c.lower(): c for c in cols}
    close = [lower[want.lower()]] if want.lower() in lower else difflib.get_close_matches(want, cols, n=1, cutoff=0.6)
    hint = f"; found {close[0]!r}, did you mean {want!r}?" if close else ""
    return DataError(path, f"missing column{hint}{extra}", want, line)


def read_history(
    path: str | os.PathLike,
    motion: MotionLike,
    condition: Condition,
    *,
    moment_origin: str = "moving",
    origin_xc: float | None = None,
    dt_s: float | None = None,
    name: str | None = None,
    fidelity: str | None = None,
) -> History:
    """Read an SU2 unsteady ``history.csv`` into a project time history.

    Args:
        path: the history file.
        motion: the prescribed motion of the run: a maneuver spec string, a Maneuver, a Motion, a
            History, or a motion file (CSV, or an OpenFOAM tabulated6DoFMotion table); it is
            evaluated (or spline-interpolated) at the file's times.
        condition: Mach, chord, pivot and moment reference.
        moment_origin: "moving" (``REF_ORIGIN_MOMENT`` moves with the body) or "fixed" (it stays at
            its position at rest).
        origin_xc: chord fraction of ``REF_ORIGIN_MOMENT`` (at rest); default
            ``condition.moment_ref_xc``.
        dt_s: the physical time step (s), needed only when the file has no ``Cur_Time``.
        name: the history's name (default: the motion's, else the file's stem).
        fidelity: the ``fidelity`` header key (default "su2"; "low"/"high" for fusion).

    Returns:
        History with columns ``t_s, theta_deg, h_m, theta_dot_degps, h_dot_mps, CN, Cm, CL, CD, CC``
        (one row per physical time step; ``Cm`` nose-up about the moving ``moment_ref_xc``) and
        the condition in its metadata.

    Raises:
        DataError: naming file, column and line, for any problem with the file (missing column,
            non-numeric or non-finite cell, ragged row, time not increasing, times outside the motion).
    """
    path = str(path)
    if moment_origin not in MOMENT_ORIGINS:
        raise ValueError(f"moment_origin must be one of {MOMENT_ORIGINS}, got {moment_origin!r}")
    source = resolve_motion(motion, condition)
    text = read_text(path, "SU2's history.csv")
    lines = text.splitlines()
    numbered = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip()]
    if not numbered:
        raise DataError(path, "empty file: no header row and no data")
    header_line, header = numbered[0]
    cols = _fields(header)
    if cols and cols[-1] == "":  # a trailing comma
        cols = cols[:-1]
    for c in cols:
        if cols.count(c) > 1:
            raise DataError(path, "column appears twice", c, header_line)
    rows = numbered[1:]
    if not rows:
        raise DataError(path, "header only: no data rows", line=header_line)

    need = ["CL", "CD", "CMz"]
    for c in need:
        if c not in cols:
            raise _missing(path, c, cols, header_line, " (add AERO_COEFF to HISTORY_OUTPUT)")
    if "Cur_Time" in cols:
        time_col = "Cur_Time"
    elif "Time_Iter" in cols and dt_s is not None:
        time_col = "Time_Iter"
    elif "Time_Iter" in cols:
        raise DataError(path, "no 'Cur_Time' column: pass dt_s (t = Time_Iter * dt_s)", "Cur_Time", header_line)
    else:
        raise _missing(
            path, "Cur_Time", cols, header_line, " (an unsteady history needs Cur_Time, or Time_Iter with dt_s)"
        )
    parse = list(dict.fromkeys(need + [time_col] + (["Time_Iter"] if "Time_Iter" in cols else [])))
    idx = {c: cols.index(c) for c in parse}

    values = {c: np.empty(len(rows)) for c in parse}
    line_of = np.empty(len(rows), dtype=int)
    for r, (n, ln) in enumerate(rows):
        f = _fields(ln)
        if len(f) == len(cols) + 1 and f[-1] == "":
            f = f[:-1]
        if len(f) != len(cols):
            raise DataError(path, f"{len(f)} values where the header has {len(cols)} columns", line=n)
        line_of[r] = n
        for c, j in idx.items():
            try:
                v = float(f[j])
            except ValueError:
                raise DataError(path, f"not a number: {f[j] or '(empty)'!r}", c, n) from None
            if not np.isfinite(v):
                raise DataError(path, f"not finite: {f[j]!r} (the run diverged?)", c, n)
            values[c][r] = v

    # one physical time step = a run of rows with the same Time_Iter (or Cur_Time); keep its last
    step_col = "Time_Iter" if "Time_Iter" in idx else "Cur_Time"
    step = values[step_col]
    back = np.nonzero(np.diff(step) < 0)[0]
    if back.size:
        i = int(back[0]) + 1
        raise DataError(
            path,
            f"time goes back ({step[i - 1]:.10g} -> {step[i]:.10g}); {step_col} must not decrease",
            step_col,
            int(line_of[i]),
        )
    last = np.nonzero(np.r_[np.diff(step) != 0, True])[0]
    t = values[time_col][last] * (dt_s if time_col == "Time_Iter" else 1.0)
    lines_kept = line_of[last]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise DataError(
            path,
            f"time does not increase ({t[i - 1]:.10g} s -> {t[i]:.10g} s) from one time step to the next",
            time_col,
            int(lines_kept[i]),
        )
    if len(t) < 3:
        raise DataError(
            path, f"only {len(t)} physical time steps; a time history needs at least 3", time_col, int(lines_kept[-1])
        )

    label = name or (source.name if hasattr(source, "name") and source.name != "motion" else Path(path).stem)
    mot = motion_at(source, t, path=path, column=time_col, lines=lines_kept, name=label)
    oxc = condition.moment_ref_xc if origin_xc is None else float(origin_xc)
    # CMz is about +z; nose-up is about -z (module docstring)
    cm_origin = -values["CMz"][last]
    origin = rest_point(oxc, condition) if moment_origin == "fixed" else body_point(mot, oxc, condition)
    loads = body_loads(mot, condition, values["CL"][last], values["CD"][last], cm_origin, origin)
    meta = {
        "name": label,
        "fidelity": fidelity or "su2",
        "source": f"SU2 history {Path(path).name} ({moment_origin} moment origin at x/c = {oxc:g})",
    }
    hist = from_simulation(mot, loads, condition, meta)
    hist.meta["dt_s"] = float(np.median(np.diff(t)))
    return hist
