"""OpenFOAM ``tabulated6DoFMotion`` tables: the format, written from and read back into a sampled motion.

The motion table (:func:`write_table`), for ``solidBodyMotionFunction tabulated6DoFMotion``::

    N
    (
    (t ((dx dy dz) (rx ry rz)))
    ...
    )

t in s, the translation of the centre of gravity CofG (m) and the rotation about it (degrees, about
x, y, z), as OpenFOAM applies them: x' = CofG + d + R (x - CofG). Frame: free stream along +x,
lift along +y, airfoil at rest on the x axis with its leading edge at the origin
(:mod:`rbfnet.data.fixedaxes`); nose-up pitch is a rotation about -z, so ``rz = -theta_deg``, as in
the project's OpenFOAM probe (``chirp.py``: rows ``(t ((0 h 0) (0 0 -alpha)))``, ``CofG (0.25 0 0)``,
forceCoeffs ``pitchAxis (0 0 -1)``).

:func:`rbfnet.data.forcecoeffs.write_tabulated6dof` writes a table of any motion (a maneuver, a
history, a file); :func:`rbfnet.data.motionfile.resolve_motion` reads one wherever a motion is asked
for.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from ..atomic import write_text
from ..conditions import Condition
from ..maneuvers import Motion
from .history import DataError, read_text

__all__ = ["write_table", "read_tabulated6dof"]

_NUM = "%.15g"


def write_table(path: str | os.PathLike, motion: Motion, condition: Condition, cofg_xc: float | None = None) -> Path:
    """Write a sampled pitch/plunge motion as an OpenFOAM ``tabulated6DoFMotion`` table, atomically.

    Each row ``(t ((dx dy 0) (0 0 rz)))``: the displacement of the CofG from its rest position
    (m) and the rotation about it, ``rz = -theta_deg`` (nose-up is about -z; the probe's
    convention). With the CofG at chord station xi_g and the pivot at xi_p, the rigid motion
    "pitch theta about the pivot, pivot plunged by h" moves the CofG by::

        dx = (xi_g - xi_p) c (cos(theta) - 1),   dy = h - (xi_g - xi_p) c sin(theta)

    (zero and h when the CofG is the pivot). The header comment states the CofG and frame to put
    into ``dynamicMeshDict``; its ``// key = value`` lines let :func:`read_tabulated6dof` check
    the table against a condition.

    Args:
        path: the table file (e.g. ``constant/motion.dat``).
        motion: the sampled motion (SI, radians); any other motion via
            :func:`rbfnet.data.forcecoeffs.write_tabulated6dof`.
        condition: chord and pivot.
        cofg_xc: chord fraction of CofG (default: the pivot).

    Returns:
        The path written.
    """
    m = motion
    c, xp = condition.chord_m, condition.pivot_xc
    xg = xp if cofg_xc is None else float(cofg_xc)
    arm = (xg - xp) * c
    dx = arm * (np.cos(m.theta) - 1.0)
    dy = m.h - arm * np.sin(m.theta)
    rz = -np.degrees(m.theta)
    g = _NUM % (xg * c)
    head = [
        "// OpenFOAM tabulated6DoFMotion table (solidBodyMotionFunction tabulated6DoFMotion), written by rbfnet",
        "// rows: (t ((dx dy dz) (rx ry rz))): time (s), translation of CofG (m), rotation about CofG (deg)",
        "// frame: free stream along +x, lift along +y, airfoil at rest on the x axis with its leading edge at the origin;",
        "// nose-up pitch is a rotation about -z, so rz = -theta_deg; h is the plunge of the pivot, positive up",
        f'// dynamicMeshDict: tabulated6DoFMotionCoeffs {{ CofG ({g} 0 0); timeDataFileName "<constant>/{Path(path).name}"; }}',
        f"// name = {m.name}",
        f"// chord_m = {_NUM % c}",
        f"// pivot_xc = {_NUM % xp}",
        f"// cofg_xc = {_NUM % xg}",
    ]
    if m.spec:
        head.append(f"// maneuver = {m.spec}")
    body = [
        f"({_NUM % ti} (({_NUM % a} {_NUM % b} 0) (0 0 {_NUM % r})))"
        for ti, a, b, r in zip(m.t, dx + 0.0, dy + 0.0, rz + 0.0)
    ]
    text = "\n".join(head) + f"\n{len(body)}\n(\n" + "\n".join(body) + "\n)\n"
    return write_text(path, text)


_TOKEN = re.compile(r"\(|\)|[^\s()]+")
_META = re.compile(r"^\s*//\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*?)\s*$")


def _tokens(path: Path, text: str) -> tuple[list[tuple[str, int]], dict[str, tuple[str, int]]]:
    """OpenFOAM tokens (comments removed) with their lines, and the ``// key = value`` lines."""
    out: list[tuple[str, int]] = []
    meta: dict[str, tuple[str, int]] = {}
    in_block = False
    for n, line in enumerate(text.splitlines(), start=1):
        rest = line
        code = ""
        while rest:
            if in_block:
                end = rest.find("*/")
                if end < 0:
                    rest = ""
                    break
                rest, in_block = rest[end + 2 :], False
                continue
            i, j = rest.find("//"), rest.find("/*")
            if i >= 0 and (j < 0 or i < j):
                m = _META.match(rest[i:])
                if m:
                    meta[m.group(1)] = (m.group(2), n)
                code += rest[:i]
                break
            if j >= 0:
                code += rest[:j] + " "
                rest, in_block = rest[j + 2 :], True
                continue
            code += rest
            break
        out.extend((tok, n) for tok in _TOKEN.findall(code))
    return out, meta


def read_tabulated6dof(path: str | os.PathLike, condition: Condition, *, cofg_xc: float | None = None) -> Motion:
    """Read a ``tabulated6DoFMotion`` table back into a pitch/plunge motion.

    The inverse of :func:`write_tabulated6dof`: ``theta = -rz`` and ``h = dy + (xi_g - xi_p) c
    sin(theta)``. Rates and accelerations are the derivatives of a cubic spline (not-a-knot)
    through theta(t) and h(t); OpenFOAM itself interpolates the table with a spline.

    Args:
        path: the table.
        condition: chord and pivot (checked against the table's ``// chord_m``, ``// pivot_xc``).
        cofg_xc: chord fraction of the CofG; default the table's ``// cofg_xc``, else the pivot.

    Returns:
        Motion, SI and radians, on the table's times.

    Raises:
        DataError: naming file, column and line: malformed list, a count that disagrees, times not
            increasing, rotations about x or y, translations along z, or an x translation that pitch
            about the pivot cannot produce (surge, or a table written for another pivot or CofG).
    """
    path = Path(path)
    text = read_text(path, "a tabulated6DoFMotion table")
    if not text.strip():
        raise DataError(path, "empty file: no table")
    toks, meta = _tokens(path, text)
    if not toks:
        raise DataError(path, "no table: only comments", line=len(text.splitlines()))
    for key, want in (("chord_m", condition.chord_m), ("pivot_xc", condition.pivot_xc)):
        if key in meta:
            value, n = meta[key]
            try:
                v = float(value)
            except ValueError:
                raise DataError(path, f"header: {key} = {value!r} is not a number", line=n) from None
            if not math.isclose(v, want, rel_tol=1e-9, abs_tol=1e-12):
                raise DataError(
                    path, f"header: the table was written for {key} = {v:g}, the condition has {want:g}", line=n
                )
    if cofg_xc is None and "cofg_xc" in meta:
        value, n = meta["cofg_xc"]
        try:
            cofg_xc = float(value)
        except ValueError:
            raise DataError(path, f"header: cofg_xc = {value!r} is not a number", line=n) from None
    xp, c = condition.pivot_xc, condition.chord_m
    xg = xp if cofg_xc is None else float(cofg_xc)

    pos = 0

    def take(what: str, column: str | None = None) -> tuple[str, int]:
        nonlocal pos
        if pos >= len(toks):
            raise DataError(path, f"table ends early: expected {what}", column, toks[-1][1])
        tok = toks[pos]
        pos += 1
        return tok

    def expect(sym: str) -> int:
        tok, n = take(f"{sym!r}")
        if tok != sym:
            raise DataError(path, f"expected {sym!r}, found {tok!r}", line=n)
        return n

    def number(column: str) -> float:
        tok, n = take("a number", column)
        try:
            v = float(tok)
        except ValueError:
            raise DataError(path, f"not a number: {tok!r}", column, n) from None
        if not math.isfinite(v):
            raise DataError(path, f"not finite: {tok!r}", column, n)
        return v

    count = None
    if toks[0][0] != "(":
        tok, n = toks[0]
        try:
            count = int(tok)
        except ValueError:
            raise DataError(path, f"expected the row count or '(', found {tok!r}", line=n) from None
        pos = 1
    open_line = expect("(")
    rows: list[list[float]] = []
    lines: list[int] = []
    names = ("t", "dx", "dy", "dz", "rx", "ry", "rz")
    while True:
        if pos >= len(toks):
            raise DataError(path, "table ends early: no closing ')'", line=toks[-1][1])
        if toks[pos][0] == ")":
            pos += 1
            break
        n = expect("(")
        t = number("t")
        expect("(")
        expect("(")
        d = [number(k) for k in ("dx", "dy", "dz")]
        expect(")")
        expect("(")
        r = [number(k) for k in ("rx", "ry", "rz")]
        expect(")")
        expect(")")
        expect(")")
        rows.append([t, *d, *r])
        lines.append(n)
    if pos < len(toks):
        raise DataError(path, f"unexpected {toks[pos][0]!r} after the table", line=toks[pos][1])
    if count is not None and count != len(rows):
        raise DataError(path, f"the table says {count} rows but has {len(rows)}", line=toks[0][1])
    if len(rows) < 3:
        raise DataError(
            path, f"only {len(rows)} rows; a motion needs at least 3", line=lines[-1] if lines else open_line
        )
    a = np.asarray(rows)
    ln = np.asarray(lines)
    t = a[:, 0]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise DataError(path, f"time does not increase ({t[i - 1]:.10g} -> {t[i]:.10g})", "t", int(ln[i]))
    for k in (3, 4, 5):  # dz, rx, ry: out of the pitch/plunge plane
        off = np.nonzero(np.abs(a[:, k]) > 1e-12 * max(1.0, c))[0]
        if off.size:
            i = int(off[0])
            raise DataError(
                path,
                f"{names[k]} = {a[i, k]:g}: not a 2-D pitch/plunge motion (only dx, dy and rz may move)",
                names[k],
                int(ln[i]),
            )
    theta = -np.radians(a[:, 6])
    arm = (xg - xp) * c
    h = a[:, 2] + arm * np.sin(theta)
    want_dx = arm * (np.cos(theta) - 1.0)
    # the printed translation carries ~15 digits; 1e-9 c is far above that and far below any surge
    off = np.nonzero(np.abs(a[:, 1] - want_dx) > 1e-9 * c + 1e-12 * np.abs(a[:, 1]))[0]
    if off.size:
        i = int(off[0])
        raise DataError(
            path,
            f"dx = {a[i, 1]:.10g} m where pitch about pivot_xc = {xp:g} with CofG at x/c = {xg:g} gives {want_dx[i]:.10g} m: "
            "the table surges, or was written for another pivot or CofG (pass cofg_xc)",
            "dx",
            int(ln[i]),
        )
    from scipy.interpolate import CubicSpline

    st, sh = CubicSpline(t, theta), CubicSpline(t, h)
    name = meta.get("name", (path.stem, 0))[0]
    spec = meta.get("maneuver", ("", 0))[0]
    return Motion(t, theta, st(t, 1), st(t, 2), h, sh(t, 1), sh(t, 2), name=name, spec=spec)
