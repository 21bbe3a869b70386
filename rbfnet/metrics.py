"""Error measures of a predicted load history against the truth, and the channels they are taken on.

The primitives that :mod:`rbfnet.evaluation` (metrics tables, reports) and :mod:`rbfnet.plots`
(RMSE in legends) share; they know nothing of ROMs, files or the rest of the package:

* ``rmse`` in the units of the inputs;
* ``envelope``: the range each channel spans over a set of histories (the *training* envelope, the
  denominator of ``nrmse_envelope``);
* ``loop_area`` and ``loop_area_error``: the hysteresis-loop area of a periodic motion, which
  measures the phase lag/aerodynamic damping that a pointwise error hides.

Histories are dicts ``channel -> (time,)`` arrays; angles are in radians.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np

__all__ = ["CHANNELS", "LOADS", "rmse", "envelope", "loop_area", "loop_area_error"]

#: load channels predicted by the ROMs: normal-force and pitching-moment coefficients (-)
CHANNELS = ("CN", "Cm")
#: every load channel a history may carry and a ROM may be trained on: also lift, drag and chord
#: force (CL, CD, CC; the McAlister frames give CL)
LOADS = CHANNELS + ("CL", "CD", "CC")


def _as_1d(x, what: str) -> np.ndarray:
    """``x`` as a float (time,) array; ValueError naming ``what`` otherwise."""
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"{what}: expected a 1-D (time,) array, got shape {a.shape}")
    return a


def _pair(pred, truth, what: str) -> tuple[np.ndarray, np.ndarray]:
    p = _as_1d(pred, f"{what} prediction")
    t = _as_1d(truth, f"{what} truth")
    if p.shape != t.shape:
        raise ValueError(f"{what}: prediction shape {p.shape} != truth shape {t.shape}")
    if p.size == 0:
        raise ValueError(f"{what}: empty history")
    return p, t


def rmse(pred: np.ndarray, truth: np.ndarray) -> float:
    """Root-mean-square error of ``pred`` against ``truth``.

    Parameters: ``pred``, ``truth`` — (time,) arrays of the same shape, any units.
    Returns: float, in the units of the inputs.
    """
    p, t = _pair(pred, truth, "rmse")
    return float(np.sqrt(np.mean((p - t) ** 2)))


def envelope(truths: Iterable[Mapping[str, np.ndarray]], channels: Iterable[str] = CHANNELS) -> dict[str, float]:
    """Range (max - min) of each channel over a whole set of histories (the training envelope).

    Parameters: ``truths`` — iterable of histories ``channel -> (time,)`` array; ``channels`` — names.
    Returns: ``channel -> range`` (coefficient units), taken over all samples of all histories.
    """
    channels = tuple(channels)
    lo = {c: math.inf for c in channels}
    hi = {c: -math.inf for c in channels}
    n = 0
    for i, h in enumerate(truths):
        n += 1
        for c in channels:
            if c not in h:
                raise ValueError(f"envelope: history {i} has no channel {c!r} (has {sorted(h)})")
            a = _as_1d(h[c], f"envelope: history {i}, channel {c!r}")
            if a.size == 0:
                continue
            lo[c] = min(lo[c], float(np.min(a)))
            hi[c] = max(hi[c], float(np.max(a)))
    if n == 0:
        raise ValueError("envelope: no histories given")
    for c in channels:
        if not math.isfinite(hi[c] - lo[c]):
            raise ValueError(f"envelope: channel {c!r} has no finite samples")
    return {c: hi[c] - lo[c] for c in channels}


def loop_area(alpha: np.ndarray, y: np.ndarray) -> float:
    """Signed area enclosed by the closed curve (alpha, y) over whole cycles.

    Shoelace formula on the polygon of the samples, closed by joining the last point to the first,
    so pass whole cycles (a repeated end point is harmless: it adds a zero-length edge). Over
    several cycles the areas add up.

    Parameters: ``alpha`` — (time,) angle of attack (rad); ``y`` — (time,) load coefficient (-).
    Returns: float, rad x coefficient; positive = counter-clockwise in the (alpha, y) plane.
    """
    x, yy = _pair(alpha, y, "loop_area")
    # centre first: the area is translation invariant, and products of offsets about the mean
    # avoid cancellation when the loop sits far from the origin (e.g. CN ~ 1 at alpha ~ 0.3 rad)
    x = x - x.mean()
    yy = yy - yy.mean()
    return float(0.5 * np.sum(x * np.roll(yy, -1) - np.roll(x, -1) * yy))


def loop_area_error(alpha: np.ndarray, pred: np.ndarray, truth: np.ndarray, period_steps: int) -> float:
    """|area(pred) - area(truth)| over the LAST whole cycle (the last ``period_steps`` samples).

    For periodic motions: earlier cycles carry the start transient. ``period_steps`` is the number
    of samples in one period (the last sample is one step before the period closes).

    Parameters: ``alpha`` (rad), ``pred``, ``truth`` (-) — (time,) arrays; ``period_steps`` — int >= 3.
    Returns: float, rad x coefficient.
    """
    a = _as_1d(alpha, "loop_area_error alpha")
    p, t = _pair(pred, truth, "loop_area_error")
    if a.shape != p.shape:
        raise ValueError(f"loop_area_error: alpha shape {a.shape} != prediction shape {p.shape}")
    n = int(period_steps)
    if n != period_steps or n < 3:
        raise ValueError(f"loop_area_error: period_steps must be an integer >= 3, got {period_steps!r}")
    if n > a.size:
        raise ValueError(f"loop_area_error: period_steps={n} exceeds the history length {a.size}")
    a, p, t = a[-n:], p[-n:], t[-n:]
    return abs(loop_area(a, p) - loop_area(a, t))
