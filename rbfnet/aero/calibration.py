"""Constants of the state model fitted on the training loads (``model.states_fit``).

A ROM with a physics model's hidden states (``model.states``, :mod:`rbfnet.aero.states`) runs the
Leishman-Beddoes chain of the *published* NACA 0012 table beside the map. That table is not the
user's airfoil: its time constants (T_f, T_v, T_vl, T_p) and the shape of its separation curve (S1,
S2) set when the separation point moves and when the vortex forms and leaves, and the Gaussians of
the ROM must then re-time those events from the inputs. Calibrating these constants on the data
is the usual first step with the B-L model (Leishman & Beddoes 1989 tune them per airfoil); here
it is done on the ROM's own training histories, so that no held-out data take part:

    c* = argmin_c  sum_h sum_k sum_o ( (y_o^BL(c)[h, k] - y_o[h, k]) / range_o )^2

over the named constants c (a subset of :class:`rbfnet.aero.beddoes.Params`' fields, the others
the published table's), where y^BL(c) is the causal B-L model (the states' own chain, started from
steady flow) simulated on each training motion at the ROM step, y the history's loads (each output
the model computes: CN, Cm, CL, CD, CC), range_o the training span of output o. The loads' own
constants (k0 ... k2, x_v, cm0: the centre of pressure) change no state, but fitting them with the
others keeps the moment's mismatch from bending the time constants.

The chain switches (stall onset, the vortex's release, the sigma1 and sigma3 cases), so the cost
has local minima a line search falls into (a vortex timed one passage off). The search starts from
the published table and sweeps a grid one constant at a time around the best point so far (log c
within a factor of 3, then 1.6, 1.25, 1.1 and 1.04; 11 points each), then polishes the best point
by Nelder-Mead, each positive constant kept within a factor of 10 of the table; at most ``max_evaluations`` simulations of the training motions. It is deterministic,
and a process keeps each fit it made (keyed by the histories and the settings), so the seeds of a
study and the stages of a cascade pay for one. About 20 s for configs/stall_physics.yaml's
fourteen maneuvers (reports/stall_seeds.md: its first seed's fit against the next ones').

One set of constants holds at every Mach number of the histories (each simulated at its own
condition). The fitted constants are not the data's own where the data come from a finer
simulation step or another model: they are those of the chain *at the ROM step* that explain the
loads best.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence

import numpy as np
from scipy.optimize import minimize

from ..conditions import Condition
from ..data.history import History
from .beddoes import Params
from .states import model_for

__all__ = ["FITTABLE", "POSITIVE", "check", "fit"]

#: constants ``model.states_fit`` may name (Params' fields, not the exponent m or the drag cd0)
FITTABLE = tuple(f for f in Params.__dataclass_fields__ if f not in ("m", "cd0"))
#: constants that must stay positive (time constants, the separation curve's widths, ...)
POSITIVE = frozenset({"cna", "alpha1", "s1", "s2", "tp", "tf", "eta", "cn1", "tv", "tvl", "st_sh", "x_v"})
# the coarse search's half-widths in log c (factors of 3, then of 1.25) and its points per sweep
_SWEEPS = tuple(np.log([3.0, 1.6, 1.25, 1.1, 1.04]))
_GRID = 11
# the polish's first simplex: steps of 2 % in each constant
_POLISH = 0.02
# the fits this process has made: a digest of the histories and the fit's settings -> constants
_FITTED: dict[str, dict[str, float]] = {}
#: the loads a B-L simulation returns, by output column
_LOADS = ("CN", "Cm", "CL", "CD", "CC")


def check(names: Sequence[str]) -> tuple[str, ...]:
    """``names`` as a tuple; ValueError naming an unknown or repeated constant."""
    names = tuple(str(n) for n in names)
    unknown = [n for n in names if n not in FITTABLE]
    if unknown:
        raise ValueError(f"unknown constants {unknown} (choose from {', '.join(FITTABLE)})")
    if len(set(names)) != len(names):
        raise ValueError(f"a constant is named twice: {list(names)}")
    return names


def fit(
    histories: list[History],
    outputs: Sequence[str],
    condition: Condition,
    names: Sequence[str],
    max_evaluations: int = 1500,
    log: Callable[[str], None] = lambda msg: None,
) -> dict[str, float]:
    """The constants ``names`` of the state model that fit the loads ``outputs`` of ``histories``.

    Args:
        histories: the training histories, each at its own header condition (``condition`` fills
            what a header lacks), sampled evenly (the ROM step).
        outputs: load columns; those the B-L model computes (CN, Cm, CL, CD, CC) are fitted.
        names: constants to fit (:data:`FITTABLE`), in radians and semichords as
            :class:`rbfnet.aero.beddoes.Params` holds them.
        max_evaluations: cap on the simulations of the least-squares fit.

    Returns:
        name -> fitted value: overrides of the published table (``ROM.state_constants``).

    Raises:
        ValueError: no constant named, or no output the model computes.
    """
    names = check(names)
    if not names:
        raise ValueError("no constants to fit")
    fitted = [o for o in outputs if o in _LOADS]
    if not fitted:
        raise ValueError(f"outputs {list(outputs)}: none is a load the B-L model computes ({', '.join(_LOADS)})")
    # one simulation per flight condition, its motions batched (each is run alone inside it)
    groups: dict[Condition, tuple[list, list]] = {}
    digest = hashlib.sha256(repr((names, fitted, condition, int(max_evaluations))).encode())
    for h in histories:
        cond = h.condition(**condition.to_dict()) if h.meta else condition
        y = np.stack([h.frame[o].to_numpy(float) for o in fitted], axis=-1)  # (T, p)
        motion = h.motion()
        motions, ys = groups.setdefault(cond, ([], []))
        motions.append(motion)
        ys.append(y)
        digest.update(repr(cond).encode())
        for a in (motion.t, *(getattr(motion, c) for c in motion.CHANNELS), y):
            digest.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    key = digest.hexdigest()
    if key in _FITTED:  # the same fit again (the seeds of a study, a cascade's stages): deterministic
        return dict(_FITTED[key])
    span = np.ptp(np.concatenate([y for _, ys in groups.values() for y in ys]), axis=0)  # (p,)
    log(
        f"model.states_fit: fitting {', '.join(names)} to the {', '.join(fitted)} of {len(histories)} training "
        f"histories (at most {max_evaluations} simulations)"
    )
    span = np.where(span > 0, span, 1.0)
    base = model_for().params(condition)
    x0 = np.array([getattr(base, n) for n in names], dtype=float)

    def residual(x: np.ndarray) -> np.ndarray:
        model = model_for(dict(zip(names, x.tolist())), keep=False)
        out = []
        for cond, (motions, ys) in groups.items():
            loads = model.simulate(motions, cond)
            for b, y in enumerate(ys):
                sim = np.stack([getattr(loads, o)[b, : len(y)] for o in fitted], axis=-1)  # (T, p)
                out.append(((sim - y) / span).ravel())
        return np.concatenate(out)

    # the search variable z: a positive constant is c0 exp(z), |z| <= ln 10; another c0 + |c0| z
    positive = np.array([n in POSITIVE and v > 0 for n, v in zip(names, x0)])
    scale = np.where(np.abs(x0) > 0, np.abs(x0), 1.0)
    to_x = lambda z: np.where(positive, x0 * np.exp(z), x0 + scale * z)  # noqa: E731
    bound = np.log(10.0)
    bounds = [(-bound, bound) if pos else (None, None) for pos in positive]
    cost = lambda z: float(np.mean(residual(to_x(z)) ** 2))  # noqa: E731
    lo = np.array([b[0] if b[0] is not None else -np.inf for b in bounds])
    hi = np.array([b[1] if b[1] is not None else np.inf for b in bounds])
    z = np.zeros(len(names))
    c0 = best = cost(z)
    n_eval = 1
    # a coarse search one constant at a time on a grid (the cost has local minima a line search
    # falls into, e.g. a vortex timed one passage off), then a local polish by Nelder-Mead
    for width in _SWEEPS:
        for i in range(len(names)):
            centre = z[i]
            for step in np.linspace(-width, width, _GRID):
                trial = z.copy()
                trial[i] = np.clip(centre + step, lo[i], hi[i])
                c = cost(trial)
                n_eval += 1
                if c < best:
                    best, z = c, trial
    clipped = lambda v: cost(np.clip(v, lo, hi))  # noqa: E731
    simplex = np.vstack([z, z + _POLISH * np.eye(len(names))])  # (n + 1, n)
    res = minimize(
        clipped,
        z,
        method="Nelder-Mead",
        options={
            "maxfev": max(1, max_evaluations - n_eval),
            "xatol": 1e-4,
            "fatol": 1e-4 * best,
            "initial_simplex": simplex,
        },
    )
    n_eval += res.nfev
    if res.fun < best:
        best, z = float(res.fun), np.clip(res.x, lo, hi)
    x = to_x(z)
    log(
        f"model.states_fit: {', '.join(f'{n} {a:.4g} -> {b:.4g}' for n, a, b in zip(names, x0, x))}; "
        f"the B-L loads' RMS error over the training range {np.sqrt(c0):.4g} -> {np.sqrt(best):.4g} "
        f"({n_eval} simulations)"
    )
    _FITTED[key] = {n: float(v) for n, v in zip(names, x)}
    return dict(_FITTED[key])
