"""Input channels of the ROM: nondimensional motion variables, chosen by name.

The paper's input vector (Eq. 9) is u = (k_theta, k_h, h, theta): the pitch angle, the plunge, and
their time-dependent reduced frequencies from time gradients. Made nondimensional here:

- ``paper``: theta (rad), q^ = theta_dot c / (2V), h / c, h_dot / V.
- ``effective``: what the air sees, after the design card's conventions: the quarter-chord angle
  alpha_e = theta - atan(h_dot / V) + theta_dot c (1/4 - x_p) / V, its rate alpha_e_dot c / (2V),
  and q^. Translation-invariant (h itself is absent: a plunge offset changes no load), so a ROM
  trained on pitch and plunge chirps sees both through one angle.

Optionally the Mach number is appended as a further channel (``with_mach``). Arrays are
(time, m) for one motion.
"""

from __future__ import annotations

import numpy as np

from .conditions import Condition
from .maneuvers import Motion

__all__ = ["INPUT_SETS", "names", "compute", "n_inputs"]


def _paper(m: Motion, c: Condition) -> np.ndarray:
    V, ch = c.velocity_mps, c.chord_m
    return np.stack([m.theta, m.theta_dot * ch / (2 * V), m.h / ch, m.h_dot / V], axis=-1)


def _effective(m: Motion, c: Condition) -> np.ndarray:
    V, ch = c.velocity_mps, c.chord_m
    r = m.h_dot / V
    lever = ch * (0.25 - c.pivot_xc) / V
    alpha = m.theta - np.arctan(r) + m.theta_dot * lever
    # d/dt atan(h_dot / V) = (h_ddot / V) / (1 + r^2)
    alpha_dot = m.theta_dot - (m.h_ddot / V) / (1.0 + r * r) + m.theta_ddot * lever
    return np.stack([alpha, alpha_dot * ch / (2 * V), m.theta_dot * ch / (2 * V)], axis=-1)


#: name -> (channel names, function(motion, condition) -> (time, m))
INPUT_SETS = {
    "paper": (("theta", "q_hat", "h_over_c", "h_dot_over_V"), _paper),
    "effective": (("alpha_e", "alpha_e_dot_hat", "q_hat"), _effective),
}


def _check(name: str) -> None:
    if name not in INPUT_SETS:
        import difflib

        close = difflib.get_close_matches(name, list(INPUT_SETS), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown input set {name!r}{hint} (choose from {', '.join(INPUT_SETS)})")


def names(name: str, with_mach: bool = False) -> tuple[str, ...]:
    """Channel names of an input set."""
    _check(name)
    return INPUT_SETS[name][0] + (("mach",) if with_mach else ())


def n_inputs(name: str, with_mach: bool = False) -> int:
    return len(names(name, with_mach))


def compute(name: str, motion: Motion, condition: Condition, with_mach: bool = False) -> np.ndarray:
    """(time, m) inputs of one motion."""
    _check(name)
    u = INPUT_SETS[name][1](motion, condition)
    if with_mach:
        u = np.concatenate([u, np.full((len(motion), 1), condition.mach)], axis=-1)
    if not np.isfinite(u).all():
        raise ValueError(f"motion {motion.name!r}: non-finite inputs")
    return u
