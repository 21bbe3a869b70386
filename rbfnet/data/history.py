"""The time-history CSV format: one maneuver per file, units in the column names.

Layout (design card)::

    # name = chirp-pitch-a0
    # mach = 0.3
    # velocity_mps = 102.09
    # chord_m = 1.0
    # pivot_xc = 0.25
    # moment_ref_xc = 0.25
    # fidelity = high
    # source = rbfnet simulate --model beddoes-leishman
    t_s,theta_deg,h_m,theta_dot_degps,h_dot_mps,CN,Cm,CL,CD,CC
    0.0,0.0,0.0,31.4,0.0,0.0123,...

Required columns ``t_s, theta_deg, h_m``; a load file also ``CN, Cm``; optional ``CL, CD, CC,
theta_dot_degps, h_dot_mps``. A motion file (for ``predict``) is the same without loads. A dataset
is a folder of such files. Everything that breaks the contract raises :class:`DataError`, whose
message names the file, the column and the line.
"""

from __future__ import annotations

import fnmatch
import io
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .. import limits
from ..atomic import write_text
from ..conditions import SPEED_OF_SOUND_MPS, Condition
from ..maneuvers import Motion
from ..metrics import CHANNELS, LOADS

__all__ = [
    "DataError",
    "History",
    "read",
    "write",
    "read_dataset",
    "from_simulation",
    "MOTION_COLUMNS",
    "LOAD_COLUMNS",
    "OPTIONAL_COLUMNS",
    "atomic_write_text",
    "check_step",
]

MOTION_COLUMNS = ("t_s", "theta_deg", "h_m")
#: the load columns of a loads file: the ROMs' channels (one definition, in metrics)
LOAD_COLUMNS = CHANNELS
OPTIONAL_COLUMNS = ("theta_dot_degps", "h_dot_mps", "CL", "CD", "CC")
_NUMERIC_META = ("mach", "velocity_mps", "speed_of_sound_mps", "chord_m", "pivot_xc", "moment_ref_xc", "dt_s")

#: a uniform step may wander by this fraction of itself (files print times with few digits)
STEP_TOLERANCE = 1e-3
#: |theta| beyond this is not an airfoil maneuver (deg)
MAX_ABS_THETA_DEG = 90.0
#: the largest chord assumed where a file does not state one (for the plunge bound)
MAX_CHORD_M = 10.0
#: a sample step longer than this many semichords c / (2V) carries no unsteady aerodynamics: it is
#: what times in milliseconds look like (a 1 ms step read as 1 s is 200 semichords at 100 m/s, c = 1 m)
MAX_SEMICHORDS_PER_STEP = 50.0
#: |CN|, |Cm| beyond these are not airfoil loads
MAX_ABS_LOAD = {"CN": 10.0, "Cm": 5.0, "CL": 10.0, "CD": 10.0, "CC": 10.0}


class DataError(ValueError):
    """A file that breaks the time-history contract.

    Attributes:
        path: the file (or folder) at fault.
        column: the column at fault, if one is.
        line: the 1-based line of the file, if one is.
        problem: what is wrong, without the place.
    """

    def __init__(self, path: str | os.PathLike, message: str, column: str | None = None, line: int | None = None):
        self.path = str(path)
        self.column = column
        self.line = line
        self.problem = message  # the message without the place
        where = [self.path]
        if column is not None:
            where.append(f"column {column!r}")
        if line is not None:
            where.append(f"line {line}")
        super().__init__(": ".join([", ".join(where), message]))


@dataclass
class History:
    """One maneuver's time history: a DataFrame in file units plus its metadata.

    Attributes:
        frame: columns as in the file (``t_s``, ``theta_deg``, ``h_m``, loads ...).
        meta: header keys (``name``, ``mach``, ``chord_m`` ...), numbers as floats.
        path: where it was read from, if it was.
    """

    frame: pd.DataFrame
    meta: dict = field(default_factory=dict)
    path: str | None = None

    @property
    def name(self) -> str:
        return str(self.meta.get("name") or (Path(self.path).stem if self.path else "history"))

    @property
    def has_loads(self) -> bool:
        return all(c in self.frame.columns for c in LOAD_COLUMNS)

    @property
    def dt(self) -> float:
        t = self.frame["t_s"].to_numpy()
        return float(np.median(np.diff(t)))

    def condition(self, **defaults) -> Condition:
        """The flight condition of the header (``defaults`` fill keys the file lacks)."""
        m = {**defaults, **{k: v for k, v in self.meta.items() if k in _NUMERIC_META}}
        where = self.path or self.name
        if "mach" not in m:
            raise DataError(where, "header has no 'mach' (add '# mach = 0.3') and none was given")
        a = float(m.get("speed_of_sound_mps", SPEED_OF_SOUND_MPS))
        if "velocity_mps" in m and "speed_of_sound_mps" not in m:
            a = float(m["velocity_mps"]) / float(m["mach"])
        try:
            cond = Condition(
                mach=float(m["mach"]),
                speed_of_sound_mps=a,
                chord_m=float(m.get("chord_m", 1.0)),
                pivot_xc=float(m.get("pivot_xc", 0.25)),
                moment_ref_xc=float(m.get("moment_ref_xc", 0.25)),
            )
        except ValueError as exc:
            raise DataError(where, f"header: {exc}") from None
        if "velocity_mps" in m and not math.isclose(cond.velocity_mps, float(m["velocity_mps"]), rel_tol=1e-3):
            raise DataError(
                where,
                f"header: velocity_mps = {m['velocity_mps']} disagrees with mach x speed_of_sound_mps = {cond.velocity_mps:.6g}",
            )
        return cond

    def motion(self) -> Motion:
        """The motion in SI units and radians; rates from the file when it has them."""
        f = self.frame
        td = np.radians(f["theta_dot_degps"].to_numpy()) if "theta_dot_degps" in f else None
        hd = f["h_dot_mps"].to_numpy() if "h_dot_mps" in f else None
        return Motion.from_samples(
            f["t_s"].to_numpy(),
            np.radians(f["theta_deg"].to_numpy()),
            f["h_m"].to_numpy(),
            td,
            hd,
            name=self.name,
            spec=str(self.meta.get("maneuver", "")),
        )

    def loads(self) -> dict[str, np.ndarray]:
        """Load columns present, name -> (time,) array."""
        return {c: self.frame[c].to_numpy() for c in LOADS if c in self.frame}

    def resample(self, dt_s: float) -> History:
        """The history on a uniform grid t0, t0 + dt, ... (cubic spline through every column)."""
        from scipy.interpolate import CubicSpline

        t = self.frame["t_s"].to_numpy()
        # a leading rest sample (t < 0 <= t[1], an impulsive start) holds for all t < 0: keep it
        # out of the spline and put it back at t = -dt
        rest = len(t) > 1 and t[0] < 0 <= t[1]
        body = self.frame.iloc[1:] if rest else self.frame
        tb = body["t_s"].to_numpy()
        steps = (tb[-1] - tb[0]) / dt_s
        cap = limits.get("samples")
        if not steps < cap:
            raise DataError(
                self.path or self.name,
                f"{tb[-1] - tb[0]:g} s resampled to dt = {dt_s:g} s is {steps:.3g} samples, more than the "
                f"{cap:,} one history may hold ({limits.variable('samples')} raises the bound)",
                "t_s",
            )
        n = int(math.floor(steps + 1e-9)) + 1
        if n < 3:
            raise DataError(self.path or self.name, f"resampling to dt = {dt_s} s leaves {n} samples", "t_s")
        tn = tb[0] + dt_s * np.arange(n)
        out = {"t_s": tn}
        for c in self.frame.columns:
            if c != "t_s":
                out[c] = CubicSpline(tb, body[c].to_numpy())(tn)
        if rest:
            for c in out:
                first = tn[0] - dt_s if c == "t_s" else float(self.frame[c].iloc[0])
                out[c] = np.concatenate([[first], out[c]])
        meta = {**self.meta, "dt_s": dt_s}
        return History(pd.DataFrame(out), meta, self.path)


# ----------------------------------------------------------------------------------------------
# reading
# ----------------------------------------------------------------------------------------------


def _parse_header(path: str, lines: list[str]) -> tuple[dict, int]:
    meta: dict = {}
    n = 0
    for n, raw in enumerate(lines):
        s = raw.strip()
        if not s:
            continue
        if not s.startswith("#"):
            return meta, n
        body = s.lstrip("#").strip()
        if "=" in body:
            key, value = (x.strip() for x in body.split("=", 1))
            if key in _NUMERIC_META:
                try:
                    meta[key] = float(value)
                except ValueError:
                    raise DataError(path, f"header key {key!r} = {value!r} is not a number", line=n + 1) from None
            elif key:
                meta[key] = value
    return meta, len(lines)


def read_text(path: str | os.PathLike, expected: str) -> str:
    """The text of a file, or a DataError that says why not (missing, a folder, a pipe or a device,
    larger than ``limits.get("file_bytes")``, not UTF-8)."""
    p = Path(path)
    if p.exists() and not p.is_dir() and not p.is_file():
        raise DataError(path, f"not a regular file (a pipe or a device), expected {expected}")
    cap = limits.get("file_bytes")
    if p.is_file() and p.stat().st_size > cap:
        raise DataError(
            path,
            f"{p.stat().st_size:,} bytes, larger than the {cap:,} a data file may have "
            f"({limits.variable('file_bytes')} raises the bound)",
        )
    try:
        return p.read_text()
    except FileNotFoundError:
        raise DataError(path, "no such file") from None
    except IsADirectoryError:
        raise DataError(path, f"is a folder, expected {expected}") from None
    except UnicodeDecodeError:
        raise DataError(path, "not a text file (could not decode as UTF-8)") from None
    except OSError as exc:
        raise DataError(path, f"cannot read: {exc.strerror}") from None


def read(
    path: str | os.PathLike,
    kind: str = "loads",
    resample_dt: float | None = None,
) -> History:
    """Read and validate one time-history file.

    Args:
        path: the CSV file.
        kind: "loads" (needs CN, Cm), "motion" (loads ignored) or "any".
        resample_dt: resample onto this uniform step (s) instead of refusing a non-uniform one.

    Raises:
        DataError: naming file, column and line.
    """
    path = str(path)
    if kind not in ("loads", "motion", "any"):
        raise ValueError(f"kind must be 'loads', 'motion' or 'any', got {kind!r}")
    text = read_text(path, "a CSV file")
    lines = text.splitlines()
    meta, first = _parse_header(path, lines)
    body = [ln for ln in lines[first:]]
    if not any(ln.strip() for ln in body):
        raise DataError(
            path, "empty file: no header row and no data" if not meta else "no column header row after the metadata"
        )
    header_line = first + 1  # 1-based line of the column names
    try:
        df = pd.read_csv(io.StringIO("\n".join(body)), skip_blank_lines=False, dtype=str, keep_default_na=False)
    except pd.errors.ParserError as exc:
        raise DataError(path, f"malformed CSV: {str(exc).strip().splitlines()[0]}") from None
    import csv

    cols = [c.strip() for c in next(csv.reader([body[0]]))]
    if len(set(cols)) != len(cols):
        dup = next(c for c in cols if cols.count(c) > 1)
        raise DataError(path, "column appears twice", dup, header_line)
    if len(df.columns) != len(cols):  # an unbalanced quote joins lines into one field
        raise DataError(
            path,
            f"malformed CSV: the column header has {len(cols)} names but the file parses into "
            f"{len(df.columns)} columns (an unbalanced quote?)",
            line=header_line,
        )
    df.columns = cols
    # a row with fewer (or more) fields than the header is a broken file, not missing values
    for i, row in enumerate(csv.reader(body[1:])):
        if row and any(c.strip() for c in row) and len(row) != len(cols):
            raise DataError(
                path, f"{len(row)} values where the header has {len(cols)} columns", line=header_line + 1 + i
            )
    required = MOTION_COLUMNS + (LOAD_COLUMNS if kind == "loads" else ())
    for c in required:
        if c not in cols:
            import difflib

            close = difflib.get_close_matches(c, cols, n=1, cutoff=0.6)
            hint = f"; found {close[0]!r}, did you mean {c!r}?" if close else f" (columns: {', '.join(cols)})"
            if c in LOAD_COLUMNS and kind == "loads" and not any(x in cols for x in LOAD_COLUMNS):
                hint = " (this looks like a motion file; loads CN and Cm are needed here)"
            elif c in MOTION_COLUMNS and not close and any(x in cols for x in LOAD_COLUMNS):
                hint = " (this looks like a file of loads only; a motion needs t_s, theta_deg and h_m)"
            raise DataError(path, f"missing required column{hint}", c, header_line)
    # a load file is a valid motion file: its loads are dropped below
    keep = [c for c in cols if c in MOTION_COLUMNS + LOAD_COLUMNS + OPTIONAL_COLUMNS]
    if kind == "motion":
        keep = [c for c in keep if c not in LOADS]
    if len(df) == 0:
        raise DataError(path, "header only: no data rows", line=header_line)
    # data rows: line numbers in the file, blank lines kept by skip_blank_lines=False
    line_of = header_line + 1 + np.arange(len(df))
    blank = (df[cols].apply(lambda s: s.str.strip()) == "").all(axis=1).to_numpy()
    if blank.any():
        # trailing blank lines are harmless; blank lines inside the data are not
        last_data = np.nonzero(~blank)[0]
        if last_data.size == 0:
            raise DataError(path, "header only: no data rows", line=header_line)
        inner = np.nonzero(blank[: last_data[-1] + 1])[0]
        if inner.size:
            raise DataError(path, "blank line inside the data", line=int(line_of[inner[0]]))
        df = df.iloc[: last_data[-1] + 1]
        line_of = line_of[: last_data[-1] + 1]
    out = {}
    for c in keep:
        s = df[c].str.strip()
        vals = pd.to_numeric(s, errors="coerce").to_numpy(dtype=float)
        bad = np.isnan(vals) & ~s.str.lower().isin(["nan"]).to_numpy()
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            shown = s.iloc[i] if s.iloc[i] else "(empty)"
            raise DataError(path, f"not a number: {shown!r}", c, int(line_of[i]))
        nonfinite = ~np.isfinite(vals)
        if nonfinite.any():
            i = int(np.nonzero(nonfinite)[0][0])
            raise DataError(path, f"not finite: {s.iloc[i]!r}", c, int(line_of[i]))
        out[c] = vals
    frame = pd.DataFrame(out)
    hist = History(frame, meta, path)
    _validate(hist, line_of, resample_dt)
    if resample_dt is not None:
        hist = hist.resample(resample_dt)
    return hist


def _validate(hist: History, line_of: np.ndarray, resample_dt: float | None) -> None:
    path, f = hist.path, hist.frame
    t = f["t_s"].to_numpy()
    if len(t) < 3:
        raise DataError(path, f"only {len(t)} data rows; a time history needs at least 3", "t_s", int(line_of[-1]))
    dt = np.diff(t)
    if (dt == 0).any():
        i = int(np.nonzero(dt == 0)[0][0]) + 1
        raise DataError(path, f"duplicate time {float(t[i]):g} s", "t_s", int(line_of[i]))
    if (dt < 0).any():
        i = int(np.nonzero(dt < 0)[0][0]) + 1
        raise DataError(
            path,
            f"time decreases ({float(t[i - 1]):g} s -> {float(t[i]):g} s); time must increase strictly",
            "t_s",
            int(line_of[i]),
        )
    step = float(np.median(dt))
    # a header dt_s that contradicts the time column: one of them is wrong (a copied header, ms)
    if "dt_s" in hist.meta and resample_dt is None:
        head = float(hist.meta["dt_s"])
        if not abs(head - step) <= STEP_TOLERANCE * step:
            raise DataError(
                path,
                f"the header says dt_s = {head:g} s but the time column steps by {step:.6g} s",
                "t_s",
                int(line_of[1]),
            )
    off = np.abs(dt - step) > STEP_TOLERANCE * step + 1e-12
    if off.any() and resample_dt is None:
        i = int(np.nonzero(off)[0][0]) + 1
        raise DataError(
            path,
            f"non-uniform time step: {dt[i - 1]:.6g} s where the median step is {step:.6g} s "
            "(resample it, e.g. with resample_dt / --resample-dt-s)",
            "t_s",
            int(line_of[i]),
        )
    th = f["theta_deg"].to_numpy()
    big = np.abs(th) > MAX_ABS_THETA_DEG
    if big.any():
        i = int(np.nonzero(big)[0][0])
        raise DataError(
            path, f"|theta| = {abs(th[i]):.4g} deg exceeds {MAX_ABS_THETA_DEG:g} deg", "theta_deg", int(line_of[i])
        )
    for c, lim in MAX_ABS_LOAD.items():
        if c in f:
            v = f[c].to_numpy()
            bad = np.abs(v) > lim
            if bad.any():
                i = int(np.nonzero(bad)[0][0])
                raise DataError(
                    path,
                    f"|{c}| = {abs(v[i]):.4g} is not an airfoil load coefficient (limit {lim:g})",
                    c,
                    int(line_of[i]),
                )
    h = f["h_m"].to_numpy()
    # 1000 chords, or without a chord in the header 1000 chords of the largest wing (10 m)
    lim = 1000.0 * float(hist.meta.get("chord_m", MAX_CHORD_M))
    bad = np.abs(h) > lim
    if bad.any():
        i = int(np.nonzero(bad)[0][0])
        what = (
            "1000 chords"
            if "chord_m" in hist.meta
            else f"{lim:g} m (1000 chords of {MAX_CHORD_M:g} m; no chord_m in the header)"
        )
        raise DataError(path, f"|h| = {abs(h[i]):.4g} m exceeds {what}", "h_m", int(line_of[i]))
    _check_degrees(hist, line_of)
    if "mach" in hist.meta:
        # without chord_m in the header the largest chord: the bound is then the loosest
        chord = {} if "chord_m" in hist.meta else {"chord_m": MAX_CHORD_M}
        _check_step(hist, _header_condition(hist, **chord), int(line_of[1]))


def _header_condition(hist: History, **defaults) -> Condition | None:
    try:
        return hist.condition(**defaults)
    except (DataError, ValueError, TypeError):
        return None  # reported where the condition is used


def check_step(hist: History, condition: Condition) -> None:
    """For a history read at ``condition`` because its header names none (a motion file for a ROM,
    a data folder for a config): refuse a sample step longer than :data:`MAX_SEMICHORDS_PER_STEP`
    semichords, almost always times in milliseconds. A header with a condition was checked against
    it when the file was read.

    Raises:
        DataError: naming the file and ``t_s``.
    """
    if "mach" not in hist.meta:
        _check_step(hist, condition)


def _check_step(hist: History, condition: Condition | None, line: int | None = None) -> None:
    if condition is None or len(hist.frame) < 2:
        return
    step = float(np.median(np.diff(hist.frame["t_s"].to_numpy())))
    ds = 2.0 * condition.velocity_mps * step / condition.chord_m
    if ds > MAX_SEMICHORDS_PER_STEP:
        raise DataError(
            hist.path or hist.name,
            f"the time column steps by {step:.6g} s, {ds:.4g} semichords c/(2V) at V = "
            f"{condition.velocity_mps:.4g} m/s, c = {condition.chord_m:g} m (at most "
            f"{MAX_SEMICHORDS_PER_STEP:g} resolve unsteady loads): are the times in milliseconds? "
            "t_s is in seconds",
            "t_s",
            line,
        )


def _velocity(hist: History) -> float | None:
    """Free-stream speed (m/s) from the header, or None when it does not say."""
    try:
        return hist.condition().velocity_mps if "mach" in hist.meta else None
    except (DataError, ValueError, TypeError):
        return None


def _check_degrees(hist: History, line_of: np.ndarray) -> None:
    """Refuse a theta column that is clearly in radians.

    With loads: the normal-force slope dCN/dtheta of any airfoil is below ~0.2 per degree (2 pi/beta
    per radian is 0.11/deg at M = 0.3); a slope of more than 1 per 'degree' means radians.
    With a rate column: theta_dot_degps against the derivative of theta_deg.
    """
    f = hist.frame
    th = f["theta_deg"].to_numpy()
    span = np.ptp(th)
    if span <= 0:
        return
    if "CN" in f and "h_m" in f and np.ptp(f["h_m"].to_numpy()) == 0:
        cn = f["CN"].to_numpy()
        slope = np.polyfit(th, cn, 1)[0]
        if abs(slope) > 1.0 and span < 1.0:
            raise DataError(
                hist.path,
                f"theta looks like radians: CN changes {slope:.3g} per unit of theta (about 0.11 per degree "
                "is expected); convert to degrees",
                "theta_deg",
                int(line_of[0]),
            )
    elif "CN" in f and span < 1.0 and _velocity(hist) is not None:
        # pitch and plunge together: CN against theta and against the plunge's induced angle
        # -atan(h_dot / V) in degrees; in degrees both slopes are about 0.1 per degree, with theta in
        # radians the theta slope is 57 times the other
        t = f["t_s"].to_numpy()
        hd = f["h_dot_mps"].to_numpy() if "h_dot_mps" in f else np.gradient(f["h_m"].to_numpy(), t)
        induced = -np.degrees(np.arctan(hd / _velocity(hist)))
        if np.ptp(induced) > 0.2:
            a = np.column_stack([th - th.mean(), induced - induced.mean(), np.ones_like(th)])
            (k_theta, k_plunge, _), *_ = np.linalg.lstsq(a, f["CN"].to_numpy(), rcond=None)
            if abs(k_plunge) > 0.02 and abs(k_theta) > 10 * abs(k_plunge):
                raise DataError(
                    hist.path,
                    f"theta looks like radians: CN changes {k_theta:.3g} per unit of theta and {k_plunge:.3g} per degree "
                    "of the plunge's induced angle (about the same is expected); convert to degrees",
                    "theta_deg",
                    int(line_of[0]),
                )
    if "theta_dot_degps" in f:
        t = f["t_s"].to_numpy()
        deriv = np.gradient(th, t)
        given = f["theta_dot_degps"].to_numpy()
        scale = np.abs(deriv).max()
        if scale > 0 and np.abs(given).max() > 0:
            ratio = np.abs(given).max() / scale
            if ratio > 20 or ratio < 0.05:
                raise DataError(
                    hist.path,
                    f"theta_dot_degps is {ratio:.3g} times the rate of theta_deg; one of them is not in degrees",
                    "theta_dot_degps",
                    int(line_of[0]),
                )


def read_dataset(
    folder: str | os.PathLike, kind: str = "loads", resample_dt: float | None = None, files: Iterable[str] | None = None
) -> list[History]:
    """Every ``*.csv`` of a folder, validated, sorted by name; one Mach number and chord for all.
    ``files``: only those matching one of these patterns (``fnmatch``, e.g. ``chirp_*.csv``);
    a pattern that matches nothing is an error (a typo must not silently drop data).

    Raises:
        DataError: a bad file, an empty folder, a pattern matching no file, or mixed flight conditions.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise DataError(folder, "no such folder" if not folder.exists() else "not a folder")
    found = sorted(folder.glob("*.csv"))
    if files is None:
        files = found
    else:
        pats = list(files)
        for pat in pats:
            if not any(fnmatch.fnmatch(p.name, pat) for p in found):
                raise DataError(
                    folder,
                    f"files: {pat!r} matches no .csv file here "
                    f"(there are: {', '.join(p.name for p in found) or 'none'})",
                )
        files = [p for p in found if any(fnmatch.fnmatch(p.name, pat) for pat in pats)]
    if not files:
        raise DataError(folder, "no .csv time-history files in this folder")
    out = [read(p, kind, resample_dt) for p in files]
    for key in ("mach", "chord_m"):
        vals = {h.path: h.meta.get(key) for h in out if key in h.meta}
        distinct = sorted({round(float(v), 9) for v in vals.values()})
        if len(distinct) > 1:
            first = next(iter(vals.items()))
            odd = next(p for p, v in vals.items() if round(float(v), 9) != round(float(first[1]), 9))
            raise DataError(
                odd,
                f"mixed {key} in one dataset: {vals[odd]} here, {first[1]} in {first[0]}; "
                "split the dataset by flight condition",
            )
    return out


# ----------------------------------------------------------------------------------------------
# writing
# ----------------------------------------------------------------------------------------------


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write a text file so that readers see the old file or the whole new one: the public name
    this module always had for :func:`rbfnet.atomic.write_text`."""
    write_text(path, text)


def to_text(hist: History, float_format: str = "%.10g") -> str:
    """The file text of a history (metadata header, then CSV)."""
    head = "".join(f"# {k} = {v}\n" for k, v in hist.meta.items() if v is not None and v != "")
    return head + hist.frame.to_csv(index=False, float_format=float_format, lineterminator="\n")


def write(path: str | os.PathLike, hist: History, float_format: str = "%.10g") -> Path:
    """Write atomically; returns the path. ``float_format="%.17g"`` round-trips float64 exactly."""
    path = Path(path)
    write_text(path, to_text(hist, float_format))
    return path


def from_simulation(
    motion: Motion,
    loads: dict[str, np.ndarray],
    condition: Condition,
    meta: dict | None = None,
) -> History:
    """A history from a sampled motion and its loads (SI/radians in, file units out)."""
    n = len(motion)
    data = {
        "t_s": motion.t,
        "theta_deg": np.degrees(motion.theta),
        "h_m": motion.h,
        "theta_dot_degps": np.degrees(motion.theta_dot),
        "h_dot_mps": motion.h_dot,
    }
    for c in ("CN", "Cm", "CL", "CD", "CC"):
        if c in loads:
            data[c] = np.asarray(loads[c])[:n]
    head = {"name": motion.name, **condition.metadata(), "dt_s": motion.dt}
    if motion.spec:
        head["maneuver"] = motion.spec
    head.update(meta or {})
    return History(pd.DataFrame(data), head)


def write_many(folder: str | os.PathLike, histories: Iterable[History]) -> list[Path]:
    """Write several histories as ``NAME.csv`` into a folder (created); each file atomically."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [write(folder / f"{h.name}.csv", h) for h in histories]
