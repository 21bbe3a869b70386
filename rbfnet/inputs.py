"""Input channels of the ROM: nondimensional motion variables, chosen by name.

The paper's input vector (Eq. 9) is u = (k_theta, k_h, h, theta): the pitch angle, the plunge, and
their time-dependent reduced frequencies from time gradients. Made nondimensional here:

- ``paper``: theta (rad), q^ = theta_dot c / (2V), h / c, h_dot / V.
- ``effective``: what the air sees, after the design card's conventions: the quarter-chord angle
  alpha_e = theta - atan(h_dot / V) + theta_dot c (1/4 - x_p) / V, its rate alpha_e_dot c / (2V),
  and q^. Translation-invariant (h itself is absent: a plunge offset changes no load), so a ROM
  trained on pitch and plunge chirps sees both through one angle.

Input memory (``memory``, time constants tau_j in semichords c / (2V)): first-order lags of the set's
angle channel (alpha_e, or theta for ``paper``),

    a_j' = (angle - a_j) / tau_j,   discretised   a_j[k] = e_j a_j[k-1] + (1 - e_j) angle[k],
    e_j = exp(-ds / tau_j),  ds = 2 V dt / c  (semichords per ROM step),

exact for an angle held at angle[k] over each step, started steady (a_j[0] = angle[0]). They are
what the motion did over the last few tau_j: the state that separation and the leading-edge vortex
respond to (the Beddoes-Leishman lags are 1.7 to 11 semichords), known from the motion alone and so
never corrupted by the ROM's own errors in a free run. Channels follow the set's own, named
``alpha_e_mem3`` (tau = 3).

Hidden states of a physics model (``states``: a name of :data:`STATE_CHANNELS`) follow the memory
channels: ``beddoes-leishman`` adds ``bl_f2``, ``bl_tau_v``, ``bl_cn_v``. The model runs in the
aero layer (:mod:`rbfnet.aero.states`), so :func:`compute` takes its columns computed.

Optionally the Mach number is appended as a last channel (``with_mach``), and before it, for a
ROM across flight conditions, the Mach-scheduled channels (``mach_order`` q >= 1): each channel of
the set times (M - M_ref)^j, j = 1 ... q, named ``alpha_e*dM``, ``alpha_e*dM^2``. Through the
linear term of the map they make the motion's gains polynomials in M (a linear parameter-varying
model): the Prandtl-Glauert slope 2 pi / beta and the Mach dependence of the non-circulatory loads
are smooth in M, and a Gaussian of (alpha, M) represents such a product only roughly. M_ref is
the ROM's reference condition's Mach number. Arrays are (time, m) for one motion.
"""

from __future__ import annotations

import math

import numpy as np

from .conditions import Condition
from .maneuvers import Motion

__all__ = [
    "INPUT_SETS",
    "instant",
    "names",
    "compute",
    "n_inputs",
    "memory_gains",
    "lag",
    "scheduled",
    "MAX_MEMORY",
    "STATE_CHANNELS",
    "check_states",
    "paper_channels",
    "effective_channels",
    "memory_step",
    "schedule_term",
    "schedule_terms",
]

#: memory channels a ROM may have
MAX_MEMORY = 16

#: physics models whose hidden states a ROM may read (model.states) -> their channel names; the
#: models themselves are :data:`rbfnet.aero.states.STATE_MODELS`. The B-L chain's channels in the
#: order it computes them: f'' (the lagged separation point), tau_v, CN_v, then f' (the static
#: separation point before the boundary-layer lag) and CN' (the normal force after the pressure
#: lag); each name reads a leading run of them
STATE_CHANNELS = {
    "beddoes-leishman": ("bl_f2", "bl_tau_v", "bl_cn_v"),
    "beddoes-leishman-sep": ("bl_f2", "bl_tau_v", "bl_cn_v", "bl_f1"),
    "beddoes-leishman-sep-cn": ("bl_f2", "bl_tau_v", "bl_cn_v", "bl_f1", "bl_cn_prime"),
}


def check_states(name) -> None:
    """ValueError unless ``name`` is None or a key of :data:`STATE_CHANNELS`."""
    if name is not None and (not isinstance(name, str) or name not in STATE_CHANNELS):
        raise ValueError(f"unknown state model {name!r} (choose from {', '.join(STATE_CHANNELS)}, or none)")


# The formulas, once: plain arithmetic on numpy arrays or torch tensors alike, so that the
# exported step (rbfnet.export, TorchScript and ONNX) computes its inputs with these very lines.
def paper_channels(theta, theta_dot, h, h_dot, V, chord: float):
    """The ``paper`` set from pitch theta (rad), its rate (rad/s), plunge h (m, up) and its rate
    (m/s) at speed V (m/s): (theta, q^ = theta_dot c / (2V), h / c, h_dot / V), each of the
    arguments' shape."""
    return theta, theta_dot * chord / (2 * V), h / chord, h_dot / V


def effective_channels(theta, theta_dot, theta_ddot, h_dot, h_ddot, atan_r, V, chord: float, pivot_xc: float):
    """The ``effective`` set: (alpha_e (rad), alpha_e_dot c / (2V), q^), each of the arguments'
    shape, from theta (rad) and its first two derivatives, the plunge rate and acceleration (m/s,
    m/s^2) and ``atan_r`` = atan(h_dot / V), which the caller computes (numpy's, or the export's
    ONNX-safe one)."""
    r = h_dot / V
    lever = chord * (0.25 - pivot_xc) / V
    alpha = theta - atan_r + theta_dot * lever
    # d/dt atan(h_dot / V) = (h_ddot / V) / (1 + r^2)
    alpha_dot = theta_dot - (h_ddot / V) / (1.0 + r * r) + theta_ddot * lever
    return alpha, alpha_dot * chord / (2 * V), theta_dot * chord / (2 * V)


def memory_step(previous, angle, gain):
    """One step of the input memory: a_j[k] = e_j a_j[k-1] + (1 - e_j) angle[k] (:func:`lag` is
    the same recursion over a whole motion)."""
    return gain * previous + (1.0 - gain) * angle


def schedule_term(own, dmach, j: int):
    """own (M - M_ref)^j: one Mach-scheduled channel of order j (plain arithmetic: numbers, arrays,
    tensors, and the FMU's generated C)."""
    return own * dmach**j


def schedule_terms(own, dmach, mach_order: int):
    """The Mach-scheduled channels as a list: own (M - M_ref)^j for j = 1 ... ``mach_order``,
    ``own`` (..., m_set) the set's channels and ``dmach`` M - M_ref (a number, or (..., 1))."""
    return [schedule_term(own, dmach, j) for j in range(1, mach_order + 1)]


def _paper(m: Motion, c: Condition, atan=np.arctan) -> tuple:
    # atan unused: the signature of every set's channels (instant passes math.atan)
    return paper_channels(m.theta, m.theta_dot, m.h, m.h_dot, c.velocity_mps, c.chord_m)


def _effective(m: Motion, c: Condition, atan=np.arctan) -> tuple:
    V = c.velocity_mps
    return effective_channels(
        m.theta, m.theta_dot, m.theta_ddot, m.h_dot, m.h_ddot, atan(m.h_dot / V), V, c.chord_m, c.pivot_xc
    )


class _Stacked:
    """A set's channel formula over a whole motion: (time, m_set) from the channels' tuple."""

    def __init__(self, channels):
        self.channels = channels

    def __call__(self, m: Motion, c: Condition) -> np.ndarray:
        return np.stack(self.channels(m, c), axis=-1)


#: name -> (channel names, function(motion, condition) -> (time, m))
INPUT_SETS = {
    "paper": (("theta", "q_hat", "h_over_c", "h_dot_over_V"), _Stacked(_paper)),
    "effective": (("alpha_e", "alpha_e_dot_hat", "q_hat"), _Stacked(_effective)),
}


def instant(name: str, state, condition: Condition) -> np.ndarray:
    """(m_set,) the set's channels at one instant, ``state`` a motion state of Python floats (the
    attributes of :class:`rbfnet.maneuvers.Motion`): the same formulas as :data:`INPUT_SETS` with
    ``math.atan`` and one small array, where the whole-motion form pays NumPy's per-call overhead
    of stacking (the stepper calls this once a step)."""
    return np.array(INPUT_SETS[name][1].channels(state, condition, math.atan), dtype=float)


def _check(name: str) -> None:
    if name not in INPUT_SETS:
        import difflib

        close = difflib.get_close_matches(name, list(INPUT_SETS), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown input set {name!r}{hint} (choose from {', '.join(INPUT_SETS)})")


def names(
    name: str, with_mach: bool = False, memory=(), mach_order: int = 0, states: str | None = None
) -> tuple[str, ...]:
    """Channel names of an input set, its memory channels, the physics model's states, its
    Mach-scheduled channels, then M."""
    _check(name)
    own = INPUT_SETS[name][0]
    mem = tuple(f"{own[0]}_mem{float(t):g}" for t in memory)
    sched = tuple(f"{ch}*dM" + (f"^{j}" if j > 1 else "") for j in range(1, int(mach_order) + 1) for ch in own)
    check_states(states)
    st = STATE_CHANNELS[states] if states is not None else ()
    return own + mem + st + sched + (("mach",) if with_mach else ())


def n_inputs(name: str, with_mach: bool = False, memory=(), mach_order: int = 0, states: str | None = None) -> int:
    return len(names(name, with_mach, memory, mach_order, states))


def scheduled(u_set: np.ndarray, mach: float, mach_ref: float, mach_order: int) -> np.ndarray:
    """(..., m_set) channels of the set -> (..., q m_set) the Mach-scheduled ones, u_set (M - M_ref)^j
    for j = 1 ... q (the order :func:`names` gives them)."""
    return np.concatenate(schedule_terms(u_set, float(mach) - float(mach_ref), int(mach_order)), axis=-1)


def semichords(velocity, dt_s, chord: float):
    """ds = 2 V dt / c: the semichords travelled in dt_s (s) at speed V (m/s), any shape (the
    exported step's memory gains across Mach numbers use this line too)."""
    return 2.0 * velocity * dt_s / chord


def memory_gains(memory, dt_s: float, condition: Condition) -> np.ndarray:
    """(J,) e_j = exp(-ds / tau_j) of the memory lags at the ROM step ``dt_s`` (s)."""
    ds = semichords(condition.velocity_mps, dt_s, condition.chord_m)
    return np.exp(-ds / np.asarray(memory, dtype=float))


def lag(angle: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """(T,) angle (rad) -> (T, J) memory channels a_j[k] = e_j a_j[k-1] + (1 - e_j) angle[k], a_j[0] = angle[0]."""
    from scipy.signal import lfilter

    out = np.empty((len(angle), len(gains)))
    for j, e in enumerate(gains):
        # lfilter's initial state zi = e angle[0] makes a_j[-1] = angle[0]: a steady past
        out[:, j] = lfilter([1.0 - e], [1.0, -e], angle, zi=[e * angle[0]])[0]
    return out


def compute(
    name: str,
    motion: Motion,
    condition: Condition,
    with_mach: bool = False,
    memory=(),
    dt_s: float | None = None,
    mach_order: int = 0,
    mach_ref: float | None = None,
    state_columns: np.ndarray | None = None,
) -> np.ndarray:
    """(time, m) inputs of one motion, sampled at the ROM step.

    ``memory`` needs the step: ``dt_s`` (s), or the motion's own sample interval. ``mach_order``
    needs ``with_mach`` and the reference Mach number ``mach_ref``. ``state_columns`` (time, k): a
    physics model's hidden states on this motion (:func:`rbfnet.aero.states.compute`), placed
    after the memory channels."""
    _check(name)
    u = INPUT_SETS[name][1](motion, condition)
    own = u
    if mach_order and (not with_mach or mach_ref is None):
        raise ValueError("inputs: Mach-scheduled channels (mach_order) need with_mach and mach_ref")
    if len(memory):
        if dt_s is None:
            if len(motion) < 2:
                raise ValueError(f"motion {motion.name!r}: memory channels need the ROM step (dt_s)")
            dt_s = motion.dt
        u = np.concatenate([u, lag(u[:, 0], memory_gains(memory, dt_s, condition))], axis=-1)
    if state_columns is not None:
        sc = np.asarray(state_columns, dtype=float)
        if sc.ndim != 2 or len(sc) != len(u):
            raise ValueError(f"motion {motion.name!r}: state columns of shape {sc.shape} for {len(u)} samples")
        u = np.concatenate([u, sc], axis=-1)
    if mach_order:
        u = np.concatenate([u, scheduled(own, condition.mach, mach_ref, mach_order)], axis=-1)
    if with_mach:
        u = np.concatenate([u, np.full((len(motion), 1), condition.mach)], axis=-1)
    if not np.isfinite(u).all():
        raise ValueError(f"motion {motion.name!r}: non-finite inputs")
    return u
