"""McAlister, Pucci, McCroskey & Carr (1982) NACA 0012 oscillating-pitch loops (NASA TM-84245).

The shipped frames (``rbfnet/measurements/mcalister1982_naca0012``, provenance in its README) are
digitized plots: CL, CM (about c/4) and CD (pressure drag) against alpha and against the phase
omega t (degrees, -90 ... 270) of alpha = alpha0 + alpha1 sin(omega t), at Mach M and reduced
frequency k = omega c / (2 U); chord 0.61 m. ``SPLIT.csv`` marks the 66 frames at M ~ 0.3 as
calibration (45) or validation (21): tune on calibration frames only.

The phase curves are the ones used here (alpha is known exactly from the phase). A cycle is put on
a uniform phase grid by *periodic linear interpolation* of the digitized points; nothing is
smoothed. The normal and chord forces follow from the lift and pressure drag:
CN = CL cos(alpha) + CD sin(alpha), CC = CL sin(alpha) - CD cos(alpha).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..conditions import Condition
from .history import DataError, History

__all__ = ["Frame", "ROOT", "CHORD_M", "read_frame", "frames", "loads_at", "cycle", "to_history", "histories"]

#: the shipped frames
ROOT = Path(__file__).resolve().parents[1] / "measurements" / "mcalister1982_naca0012"
#: model chord of the experiment (m)
CHORD_M = 0.61
_PHASE_CURVES = {"CL": "CL_vs_wt_deg", "CM": "CM_vs_wt_deg", "CD": "CD_vs_wt_deg"}
_HEADER = re.compile(r"M=(?P<M>[\d.]+)\s+k=.*?=(?P<k>[\d.]+).*?alpha0=(?P<a0>-?[\d.]+)\s*deg\s+alpha1=(?P<a1>[\d.]+)")


@dataclass
class Frame:
    """One digitized frame.

    Attributes:
        frame_id: the report's frame number, e.g. "10022".
        mach, k: Mach number and reduced frequency omega c / (2 U).
        alpha0_deg, alpha1_deg: mean angle and amplitude (deg).
        curves: curve name -> (x, y) arrays as digitized (x in degrees).
        split: "calibration", "validation", "low-mach" or "" (not in SPLIT.csv).
    """

    frame_id: str
    mach: float
    k: float
    alpha0_deg: float
    alpha1_deg: float
    curves: dict[str, tuple[np.ndarray, np.ndarray]] = field(repr=False)
    split: str = ""
    path: str = ""

    @property
    def condition(self) -> Condition:
        """The test condition: chord 0.61 m, standard speed of sound, pitch about c/4."""
        return Condition(mach=self.mach, chord_m=CHORD_M)

    def freq_hz(self, condition: Condition | None = None) -> float:
        c = condition or self.condition
        return c.frequency_hz(self.k)

    def maneuver_spec(self, cycles: int, condition: Condition | None = None) -> str:
        """The harmonic-pitch spec of this frame, starting at omega t = -90 deg (minimum angle)."""
        return (
            f"harmonic-pitch:alpha0_deg={self.alpha0_deg:g},amp_deg={self.alpha1_deg:g},"
            f"freq_hz={self.freq_hz(condition)!r},cycles={cycles},phase_deg=-90"
        )

    @property
    def regime(self) -> str:
        """'attached', 'light stall' or 'deep stall', by the maximum angle (NACA 0012, M = 0.3)."""
        amax = self.alpha0_deg + self.alpha1_deg
        return "attached" if amax < 12.5 else ("light stall" if amax < 17.0 else "deep stall")


def _split_table(root: Path) -> pd.DataFrame:
    p = root / "SPLIT.csv"
    if not p.is_file():
        raise DataError(p, "no such file (the McAlister split table)")
    return pd.read_csv(p, dtype={"frame": str})


def read_frame(path: str | Path, split: str | None = None) -> Frame:
    """Read one ``frame_NNNNN.csv`` (long format ``curve,x,y`` with a commented header)."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "no such file")
    head = "".join(line for line in path.read_text().splitlines(True)[:5] if line.startswith("#"))
    m = _HEADER.search(head)
    if not m:
        raise DataError(path, "header lacks 'M=... k=... alpha0=... deg alpha1=... deg'", line=1)
    df = pd.read_csv(path, comment="#")
    for c in ("curve", "x", "y"):
        if c not in df.columns:
            raise DataError(path, "missing column", c)
    curves = {}
    for name, g in df.groupby("curve", sort=False):
        curves[str(name)] = (g["x"].to_numpy(float), g["y"].to_numpy(float))
    missing = [c for c in _PHASE_CURVES.values() if c not in curves]
    if missing:
        raise DataError(path, f"missing curves {missing}", "curve")
    fid = path.stem.split("_", 1)[-1]
    return Frame(fid, float(m["M"]), float(m["k"]), float(m["a0"]), float(m["a1"]), curves, split or "", str(path))


def frames(split: str | None = None, root: str | Path | None = None) -> list[Frame]:
    """The frames of SPLIT.csv, optionally only one split ("calibration" / "validation")."""
    root = Path(root) if root is not None else ROOT
    table = _split_table(root)
    if split is not None:
        if split not in set(table["split"]):
            raise ValueError(f"unknown split {split!r}; SPLIT.csv has {sorted(set(table['split']))}")
        table = table[table["split"] == split]
    return [read_frame(root / f"frame_{fid}.csv", s) for fid, s in zip(table["frame"], table["split"])]


def _periodic_interp(x_deg: np.ndarray, y: np.ndarray, grid_deg: np.ndarray) -> np.ndarray:
    """Linear interpolation over one 360-degree period, wrapping across its ends."""
    order = np.argsort(x_deg)
    x, y = x_deg[order], y[order]
    x = np.concatenate([x[-1:] - 360.0, x, x[:1] + 360.0])
    y = np.concatenate([y[-1:], y, y[:1]])
    return np.interp(grid_deg, x, y)


def loads_at(frame: Frame, wt_deg: np.ndarray) -> dict[str, np.ndarray]:
    """The measured loads at phases ``wt_deg`` (any values; the cycle repeats every 360 deg).

    Returns CL, CM, CD by periodic linear interpolation of the digitized points, and CN, CC from
    them at alpha = alpha0 + alpha1 sin(omega t).
    """
    wt = np.asarray(wt_deg, dtype=float)
    wrapped = (wt + 90.0) % 360.0 - 90.0  # into the digitized range -90 ... 270
    out = {key: _periodic_interp(*frame.curves[curve], wrapped) for key, curve in _PHASE_CURVES.items()}
    a = np.radians(frame.alpha0_deg + frame.alpha1_deg * np.sin(np.radians(wt)))
    out["CN"] = out["CL"] * np.cos(a) + out["CD"] * np.sin(a)
    out["CC"] = out["CL"] * np.sin(a) - out["CD"] * np.cos(a)
    return out


def cycle(frame: Frame, n: int = 360) -> pd.DataFrame:
    """One measured cycle on a uniform phase grid omega t = -90, ... (n points, degrees).

    Columns: ``wt_deg, alpha_deg, CL, CM, CD, CN, CC``.
    """
    wt = -90.0 + 360.0 * np.arange(n) / n
    out = {"wt_deg": wt, "alpha_deg": frame.alpha0_deg + frame.alpha1_deg * np.sin(np.radians(wt))}
    return pd.DataFrame({**out, **loads_at(frame, wt)})


def to_history(
    frame: Frame,
    cycles: int = 3,
    points_per_cycle: int = 360,
    condition: Condition | None = None,
    dt_s: float | None = None,
) -> History:
    """The frame as a periodic time history in the project's format.

    The measured cycle repeats ``cycles`` times; t = 0 at omega t = -90 deg (the minimum angle),
    alpha(t) = alpha0 + alpha1 sin(omega t - 90 deg); Cm about c/4 as measured. The time grid is
    ``points_per_cycle`` samples a cycle, or, with ``dt_s``, the uniform step dt_s (s) for
    ``floor(cycles T / dt_s) + 1`` samples: frames at different k then share one ROM step, and
    sample i lies at phase omega t_i - 90 deg = 360 f i dt_s - 90 deg (the loads are interpolated
    there, not resampled from another grid).
    """
    cond = condition or frame.condition
    f = frame.freq_hz(cond)
    if dt_s is None:
        n = cycles * points_per_cycle + 1  # closes the last cycle
        t = np.arange(n) / (points_per_cycle * f)
    else:
        n = int(math.floor(cycles / (f * dt_s) + 1e-9)) + 1
        t = np.arange(n) * float(dt_s)
    w = 2 * math.pi * f
    wt_deg = np.degrees(w * t) - 90.0
    one = loads_at(frame, wt_deg)
    a0, a1 = math.radians(frame.alpha0_deg), math.radians(frame.alpha1_deg)
    theta = a0 + a1 * np.sin(w * t - math.pi / 2)
    data = {
        "t_s": t,
        "theta_deg": np.degrees(theta),
        "h_m": np.zeros(n),
        "theta_dot_degps": np.degrees(a1 * w * np.cos(w * t - math.pi / 2)),
        "h_dot_mps": np.zeros(n),
        "CN": one["CN"],
        "Cm": one["CM"],
        "CL": one["CL"],
        "CD": one["CD"],
        "CC": one["CC"],
    }
    meta = {
        "name": f"mcalister_{frame.frame_id}",
        **cond.metadata(),
        "dt_s": float(t[1] - t[0]),
        "maneuver": frame.maneuver_spec(cycles, cond),
        "fidelity": "experiment",
        "source": f"McAlister et al. 1982 NASA TM-84245 frame {frame.frame_id} (digitized, periodic linear interpolation)",
        "split": frame.split,
        "k": frame.k,
    }
    return History(pd.DataFrame(data), meta)


def histories(
    split: str, dt_s: float, cycles: int = 3, frame_ids=None, root: str | Path | None = None, step=None
) -> list[History]:
    """The frames of one split as histories at the ROM step ``dt_s`` (s), ``cycles`` cycles each;
    ``frame_ids`` picks frames of the split by number (all by default). ``step(condition) -> dt``
    (s), when given, is the ROM step at each frame's own condition (a ROM across Mach numbers,
    :mod:`rbfnet.similarity`)."""
    chosen = frames(split, root)
    if frame_ids is not None:
        want = [str(i).zfill(5) for i in frame_ids]
        have = {fr.frame_id for fr in chosen}
        bad = [i for i in want if i not in have]
        if bad:
            raise DataError(Path(root or ROOT) / "SPLIT.csv", f"frames {bad} are not in the {split!r} split", "frame")
        chosen = [fr for fr in chosen if fr.frame_id in want]
    return [to_history(fr, cycles=cycles, dt_s=dt_s if step is None else step(fr.condition)) for fr in chosen]
