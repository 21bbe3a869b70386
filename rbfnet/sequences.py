"""Histories as arrays: the input and output sequences that training and evaluation run on.

:func:`prepare` computes the input set (:mod:`rbfnet.inputs`) and picks the output channels of each
history, under the history's own flight condition; :func:`check_lengths` refuses histories too short
for the lag order; :func:`pad` stacks sequences of different lengths into one batch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import inputs as inp
from . import similarity
from .conditions import Condition
from .data.history import DataError, History
from .settings import ModelSettings

__all__ = ["Sequences", "prepare", "check_lengths", "pad"]


@dataclass
class Sequences:
    """Physical inputs and outputs of a set of histories, one (time, channels) array each."""

    names: list[str]
    u: list[np.ndarray]
    y: list[np.ndarray]
    theta: list[np.ndarray] = field(default_factory=list)  # (time,) effective angle theta - atan(h_dot/V), rad
    mach: list[float] = field(default_factory=list)  # each history's Mach number

    def __len__(self) -> int:
        return len(self.names)


def prepare(
    histories: list[History],
    inputs: str,
    with_mach: bool,
    outputs,
    condition: Condition,
    memory=(),
    dt_s: float | None = None,
    time_base: str = "physical",
    mach_order: int = 0,
    states=None,
) -> Sequences:
    """Input and output arrays of histories (each history's header condition wins).

    ``memory`` (semichords) adds the input memory channels of :mod:`rbfnet.inputs` at the step
    ``dt_s`` (s) of ``condition`` (the ROM's reference; a history at another condition at the step
    ``similarity.step(time_base, ...)`` of its own), default each history's own sample interval.
    ``mach_order`` adds the Mach-scheduled channels about ``condition.mach``. ``states``, a function
    (motion, condition) -> (time, k), adds a physics model's hidden states on each motion
    (:func:`rbfnet.aero.states.compute` of the ROM's model, bound by the caller: the model runs in
    a layer above this one). The outputs are the physical loads (the load scaling of
    :mod:`rbfnet.similarity` is the trainer's and the ROM's)."""
    names, us, ys, th, machs = [], [], [], [], []
    for h in histories:
        cond = h.condition(**condition.to_dict()) if h.meta else condition
        m = h.motion()
        step = None if dt_s is None else similarity.step(time_base, dt_s, condition, cond)
        sc = states(m, cond) if states is not None else None
        us.append(inp.compute(inputs, m, cond, with_mach, memory, step, mach_order, condition.mach, sc))
        missing = [o for o in outputs if o not in h.frame]
        if missing:
            raise DataError(h.path or h.name, f"missing output column(s) {missing}", missing[0])
        ys.append(np.stack([h.frame[o].to_numpy(float) for o in outputs], axis=-1))
        names.append(h.name)
        th.append(m.theta - np.arctan(m.h_dot / cond.velocity_mps))  # the angle the air sees, for loops
        machs.append(cond.mach)
    return Sequences(names, us, ys, th, machs)


def check_lengths(histories: list[History], model: ModelSettings, where: str) -> None:
    """Refuse histories too short for the lag order: a training row needs ``n + lead + 1`` samples.

    Raises:
        DataError: naming the history's file (or name) and its length.
    """
    n = max(model.lag_candidates) if model.n_lags == "auto" else int(model.n_lags)
    need = n + int(model.lead) + 1
    for h in histories:
        if len(h.frame) < need:
            raise DataError(
                h.path or f"{where}: {h.name}",
                f"{len(h.frame)} samples at the ROM step, fewer than the lag order needs "
                f"(n_lags + lead + 1 = {need}); use a longer history or a smaller data.dt_s",
            )


def pad(arrays: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(B, T, c) padded by holding each sequence's last row, and lengths (B,)."""
    lengths = np.array([len(a) for a in arrays])
    T = int(lengths.max())
    out = np.empty((len(arrays), T, arrays[0].shape[1]))
    for b, a in enumerate(arrays):
        out[b, : len(a)] = a
        out[b, len(a) :] = a[-1]
    return out, lengths
