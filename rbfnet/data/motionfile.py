"""Motion-only files, and the motion behind a CFD load file sampled at that file's times.

A motion file (design card: what ``predict`` reads, what a solver's motion is exported from) is the
time-history CSV without load columns: ``t_s, theta_deg, h_m, theta_dot_degps, h_dot_mps`` and the
metadata header. :func:`motion_history` builds one that :func:`rbfnet.data.history.write` writes.

:func:`motion_at` turns whatever names the motion of a CFD run (a maneuver spec, a
:class:`~rbfnet.maneuvers.Maneuver`, a sampled :class:`~rbfnet.maneuvers.Motion`, a
:class:`~rbfnet.data.history.History`, a motion CSV or an OpenFOAM ``tabulated6DoFMotion`` table)
into a motion sampled exactly at the times a solver wrote its loads.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..conditions import Condition
from ..maneuvers import Maneuver, Motion, parse
from .history import DataError, History, from_simulation, read
from .tabulated6dof import read_tabulated6dof

__all__ = ["MotionLike", "motion_history", "resolve_motion", "motion_at"]

#: what the CFD readers accept as the motion of a run
MotionLike = str | os.PathLike | Maneuver | Motion | History

_FILE_SUFFIXES = (".csv", ".dat", ".txt", ".table")


def motion_history(motion: Motion, condition: Condition, name: str | None = None) -> History:
    """A motion-only history (no load columns) that :func:`rbfnet.data.history.write` writes.

    Args:
        motion: (time,) arrays, SI and radians.
        condition: the flight condition, written into the header.
        name: the ``name`` header key (default: the motion's name).

    Returns:
        History with columns ``t_s, theta_deg, h_m, theta_dot_degps, h_dot_mps``.
    """
    meta = {"name": name} if name else {}
    return from_simulation(motion, {}, condition, meta)


def resolve_motion(motion: MotionLike, condition: Condition) -> Maneuver | Motion:
    """A maneuver (closed form) or a sampled motion from any :data:`MotionLike`.

    A string naming an existing file, or ending in .csv/.dat/.txt/.table, is a file: ``.csv`` a
    time-history or motion CSV, anything else an OpenFOAM ``tabulated6DoFMotion`` table. Any
    other string is a maneuver spec (``KIND:key=value,...``, ``+`` sums).

    Raises:
        DataError: a motion file that cannot be read.
        ManeuverError: a spec that cannot be built.
        TypeError: anything else.
    """
    if isinstance(motion, (Maneuver, Motion)):
        return motion
    if isinstance(motion, History):
        return motion.motion()
    if isinstance(motion, os.PathLike) or (
        isinstance(motion, str) and (Path(motion).is_file() or motion.lower().endswith(_FILE_SUFFIXES))
    ):
        p = Path(motion)
        if p.suffix.lower() == ".csv":
            return read(p, kind="motion").motion()
        return read_tabulated6dof(p, condition)
    if isinstance(motion, str):
        return parse(motion, condition)
    raise TypeError(
        f"motion must be a maneuver spec, Maneuver, Motion, History or file path, got {type(motion).__name__}"
    )


def motion_at(
    motion: Maneuver | Motion,
    t: np.ndarray,
    *,
    path: str | os.PathLike,
    column: str,
    lines: np.ndarray,
    paths: list | None = None,
    name: str | None = None,
) -> Motion:
    """The motion at the times of a load file.

    A maneuver is evaluated in closed form; a sampled motion is interpolated with a cubic spline
    through every channel (exact at its own samples, so a CFD run on the motion's grid gets the
    motion's values back).

    Args:
        motion: from :func:`resolve_motion`.
        t: (time,) the file's times (s), strictly increasing.
        path, column, lines: the file, its time column and the 1-based file line of each time, to
            name in errors.
        paths: the file of each time, where the times come from several files (restarts).
        name: the returned motion's name.

    Returns:
        Motion with ``t`` as its time axis (not necessarily uniform).

    Raises:
        DataError: a file time outside the motion.
    """
    t = np.asarray(t, dtype=float)
    if isinstance(motion, Maneuver):
        lo, hi = 0.0, float(motion.duration_s)
        what = f"maneuver {motion.spec!r}"
    else:
        lo, hi = float(motion.t[0]), float(motion.t[-1])
        what = f"motion {motion.name!r}"
    # times are printed with a few digits: allow a part per million of the span (or 1 ns) of slack
    tol = max(1e-6 * (hi - lo), 1e-9)
    outside = (t < lo - tol) | (t > hi + tol)
    if outside.any():
        i = int(np.nonzero(outside)[0][0])
        raise DataError(
            path if paths is None else paths[i],
            f"time {t[i]:.10g} s lies outside the {what}, which covers {lo:.10g} .. {hi:.10g} s",
            column,
            int(lines[i]),
        )
    if isinstance(motion, Maneuver):
        return Motion(t, *motion.evaluate(t), name=name or motion.kind, spec=motion.spec)
    from scipy.interpolate import CubicSpline

    tt = np.clip(t, lo, hi)
    out = {ch: CubicSpline(motion.t, getattr(motion, ch))(tt) for ch in Motion.CHANNELS}
    return Motion(t, **out, name=name or motion.name, spec=motion.spec)
