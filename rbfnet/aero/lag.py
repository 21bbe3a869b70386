"""First-order lags and indicial (Duhamel) sums on a uniform time grid.

Every unsteady level is built from one recurrence. For an indicial kernel ``A exp(-lam s)`` and an
input ``x`` sampled at s_n = n ds, the Duhamel sum of the input increments is

    D_n = sum_{j<=n} A (x_j - x_{j-1}) w exp(-lam (s_n - s_j))
    D_n = E D_{n-1} + A G (x_n - x_{n-1}),     E = exp(-lam ds)

with G = (1 - E) / (lam ds), exact when x is piecewise linear in s between samples (the
"exact" rule), or G = E^(1/2) (OpenFAST's midpoint rule, ``Get_ExpEqn``). ``D`` is the
*deficiency*: a circulatory response is ``x - sum_i D_i``, a decaying (impulsive) response is ``D``.
Both rules converge to the analytic result as ds -> 0; the exact rule is second order.

Arrays are (batch, time); the recurrence runs along the last axis with ``scipy.signal.lfilter``.
:class:`Deficiency` is the same recurrence one sample at a time (a step-by-step run).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

__all__ = ["ramp_gain", "deficiency", "Deficiency", "RULES"]

RULES = ("exact", "midpoint")


def ramp_gain(decay: np.ndarray | float, rule: str = "exact") -> np.ndarray | float:
    """(E, G) for a per-step decay ``lam ds`` (dimensionless, > 0), see the module docstring."""
    decay = np.asarray(decay, dtype=float)
    e = np.exp(-decay)
    if rule == "exact":
        # (1 - e^-x)/x, written with expm1 so that tiny decays keep full precision
        with np.errstate(invalid="ignore", divide="ignore"):
            g = np.where(decay > 1e-12, -np.expm1(-decay) / np.where(decay > 0, decay, 1.0), 1.0 - 0.5 * decay)
    elif rule == "midpoint":
        g = np.exp(-0.5 * decay)
    else:
        raise ValueError(f"unknown discretisation rule {rule!r}; choose from {RULES}")
    return e, g


def deficiency(
    x: np.ndarray,
    decay: float,
    gain: float = 1.0,
    rule: str = "exact",
) -> np.ndarray:
    """Duhamel deficiency ``D`` of input ``x`` for the kernel ``gain * exp(-lam s)``.

    Args:
        x: (batch, time) input samples on a uniform grid.
        decay: lam * ds, the kernel's decay per step (dimensionless, > 0).
        gain: kernel amplitude A.
        rule: "exact" (piecewise-linear input) or "midpoint".

    Returns:
        (batch, time) deficiency D.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    dx = np.empty_like(x)
    dx[:, 1:] = np.diff(x, axis=1)  # dx_n = x_n - x_{n-1}
    dx[:, 0] = 0.0  # the flow is in equilibrium with the first sample: D_0 = 0 (an impulsive
    # start is a rest sample in front, see AeroModel.simulate)
    e, g = ramp_gain(decay, rule)
    return lfilter([gain * float(g)], [1.0, -float(e)], dx, axis=-1)


class Deficiency:
    """:func:`deficiency` one sample at a time, for a step-by-step run.

    :meth:`step` takes x_n (float) and returns D_n = E D_{n-1} + A G (x_n - x_{n-1}), with D_0 = 0 at
    the first sample (the flow in equilibrium with it), as :func:`deficiency` of the whole series.
    """

    __slots__ = ("_e", "_ag", "_x", "d")

    def __init__(self, decay: float, gain: float = 1.0, rule: str = "exact"):
        e, g = ramp_gain(decay, rule)
        self._e, self._ag = float(e), float(gain) * float(g)
        self._x: float | None = None  # x_{n-1}
        self.d = 0.0  # D_{n-1}, then D_n

    def step(self, x: float) -> float:
        if self._x is not None:
            self.d = self._e * self.d + self._ag * (x - self._x)
        self._x = x
        return self.d
