"""Fidelity fusion (Ghoreyshi et al. 2013, Eqs. 5-7) and its strategies, chosen by name.

A secondary ROM, trained on cheap (Euler-level) data, predicts y~ over a maneuver. How the
primary ROM of the expensive (RANS-level) data uses it is ``fusion.strategy`` (:data:`STRATEGIES`):

* ``inputs`` (Eq. 7, the paper's): the primary takes y~[k], ..., y~[k-n+1] as extra inputs (and
  y~[k+1] with ``lead = 1``),  y[k+1] = F(y[k..k-n+1], u[k+1..k-n+1], y~[k+1..k-n+1]);
* ``residual`` (a discrepancy model, in the spirit of Kennedy and O'Hagan 2000): the primary, with
  the same inputs, predicts the expensive level's difference from the secondary's prediction,
  d = y - y~,  d[k+1] = F(d[k..k-n+1], u[k+1..k-n+1], y~[k+1..k-n+1]),  y = y~ + d;
* ``warm-start`` (transfer): the primary starts as a copy of the secondary's network (centres,
  widths, head, linear term and normalisers) and is fine-tuned on the expensive data; it is then
  a plain ROM, with no secondary at prediction.

For the first two y~ simply joins the primary's input channels, so the lag windows, the
normalisers and the rollout treat it like any other input. At prediction the secondary rolls out
first, so no cheap simulation is needed; real low-fidelity histories can be passed instead.
Primary and secondary share the input set; the secondary may have fewer memory channels (none:
the cheap level is attached flow), and reads its own columns of the primary's inputs by name.

Pure arrays in, arrays out: no files, no pandas. Loading or training the secondary ROM of a run is
:func:`rbfnet.training.secondary_from_config`.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np

__all__ = ["STRATEGIES", "Strategy", "strategy", "low_fidelity", "augment", "input_names", "columns", "target", "total"]


@dataclass(frozen=True)
class Strategy:
    """How a fused ROM uses its secondary's prediction y~.

    Attributes:
        name: the ``fusion.strategy`` value.
        joins_inputs: y~ joins the primary's inputs (the secondary runs at prediction).
        residual: the primary's outputs are d = y - y~ (its loads are y~ + d).
        transfer: the primary starts from a copy of the secondary's network.
    """

    name: str
    joins_inputs: bool
    residual: bool
    transfer: bool


#: fusion.strategy -> Strategy (equations in the module docstring)
STRATEGIES = {
    "inputs": Strategy("inputs", joins_inputs=True, residual=False, transfer=False),
    "residual": Strategy("residual", joins_inputs=True, residual=True, transfer=False),
    "warm-start": Strategy("warm-start", joins_inputs=False, residual=False, transfer=True),
}


def strategy(name: str) -> Strategy:
    """The strategy called ``name``; ValueError naming the choices (and the closest one)."""
    if name not in STRATEGIES:
        close = difflib.get_close_matches(str(name), list(STRATEGIES), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown fusion strategy {name!r}{hint} (choose from {', '.join(STRATEGIES)})")
    return STRATEGIES[name]


def target(y: list[np.ndarray], y_low: list[np.ndarray], residual: bool) -> list[np.ndarray]:
    """What the primary learns per history, (time, p): y, or d = y - y~ for a residual ROM."""
    if not residual:
        return list(y)
    return [yi - yl[: len(yi)] for yi, yl in zip(y, y_low)]


def total(out: np.ndarray, y_low: np.ndarray | None, residual: bool) -> np.ndarray:
    """The loads from the primary's outputs (time, p): themselves, or y~ + d for a residual ROM."""
    return out + y_low[: len(out)] if residual else out


def low_fidelity(
    secondary,
    u_base: list[np.ndarray],
    y_low: list[np.ndarray] | None = None,
    check: bool = True,
    names: tuple[str, ...] | None = None,
) -> list[np.ndarray]:
    """y~ per motion, (time, p_low): the secondary's free runs, or the given histories.

    ``names`` are the channels of ``u_base`` (the primary's base inputs); the secondary gets the
    columns of its own input names, in its order."""
    if y_low is not None:
        if len(y_low) != len(u_base):
            raise ValueError(f"fusion: {len(y_low)} low-fidelity histories for {len(u_base)} motions")
        for u, y in zip(u_base, y_low):
            if len(y) < len(u):
                raise ValueError(f"fusion: a low-fidelity history has {len(y)} samples, the motion {len(u)}")
        return [np.asarray(y, dtype=float)[: len(u)] for u, y in zip(u_base, y_low)]
    # a fused secondary reads its base inputs and rolls out its own secondary itself
    own = secondary.base_names()
    if names is not None and tuple(names) != own:
        cols = columns(names, own)
        u_base = [u[:, cols] for u in u_base]
    return secondary.predict_inputs(u_base, check=check)


def columns(names: tuple[str, ...], wanted: tuple[str, ...]) -> list[int]:
    """Indices of ``wanted`` channels in ``names``; ValueError naming the first one missing."""
    missing = [w for w in wanted if w not in names]
    if missing:
        raise ValueError(
            f"fusion: the secondary ROM reads input {missing[0]!r}, which the primary does not have ({', '.join(names)})"
        )
    return [list(names).index(w) for w in wanted]


def augment(u_base: list[np.ndarray], y_low: list[np.ndarray]) -> list[np.ndarray]:
    """Primary inputs: base inputs (time, m0) and y~ (time, p) side by side, (time, m0 + p)."""
    return [np.concatenate([u, y[: len(u)]], axis=-1) for u, y in zip(u_base, y_low)]


def input_names(base: tuple[str, ...], secondary) -> tuple[str, ...]:
    """Channel names of the primary's inputs: the base set, then ``CN_low``, ``Cm_low``, ..."""
    return base + tuple(f"{o}_low" for o in secondary.outputs) if secondary is not None else base
