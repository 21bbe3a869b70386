"""Similarity laws of a ROM across flight conditions: one nondimensional problem for every Mach number.

A ROM trained at several Mach numbers (``model.with_mach``) learns one map for all of them. How
much of the Mach dependence that map must learn depends on the units it works in; two choices,
each a registry of names:

**Time base** (``model.time_base``): what one ROM step is. The config's ``data.dt_s`` is the step
at the reference condition (the config's ``condition``); at another condition c the step is

    dt(c) = dt_s * rate(ref) / rate(c),

so that the step is the same amount of the base's time everywhere:

- ``physical``: rate 1; one step is dt_s seconds at every condition (a single-condition ROM).
- ``convective``: rate V / c; one step is the same number of semichords s = 2 V t / c.
- ``compressible``: rate V beta^2 / c, beta = sqrt(1 - M^2); one step is the same amount of
  s' = beta^2 s, the time in which the compressible indicial kernels exp(-b_i beta^2 s) of
  attached flow (Leishman 1988; ``rbfnet.aero.indicial``) do not depend on M.

**Load scaling** (``model.load_scaling``): the network learns f(M) / f(M_ref) times the loads,

- ``none``: f = 1;
- ``prandtl-glauert``: f = beta, so the attached-flow lift slope 2 pi / beta becomes one slope.

With ``compressible`` and ``prandtl-glauert`` together the circulatory part of attached flow is
the same map at every Mach number; what is left (the non-circulatory loads, the Mach dependence
of separation) the Gaussians and the Mach-scheduled inputs (``model.mach_order``,
:mod:`rbfnet.inputs`) carry. ``reports/mach.md`` measures each choice.
"""

from __future__ import annotations

import difflib
import math

from .conditions import Condition

__all__ = [
    "TIME_BASES",
    "TIME_BASE_CODES",
    "LOAD_SCALINGS",
    "LOAD_SCALING_CODES",
    "rate",
    "scale",
    "step",
    "load_factor",
    "check",
]


def _beta2(mach: float) -> float:
    return 1.0 - mach * mach


#: name -> the integer the compiled and exported steps know the time base by (rbfnet.export, fmu.c)
TIME_BASE_CODES = {"physical": 0, "convective": 1, "compressible": 2}


def rate(code: int, velocity, chord: float, beta2):
    """The time base's time per second (1/s, or any unit common to all conditions) at speed
    ``velocity`` (m/s) and beta^2 = 1 - M^2, the base by its :data:`TIME_BASE_CODES` number.

    Plain arithmetic on numbers, arrays and tensors alike: :data:`TIME_BASES` and the exported
    step (:mod:`rbfnet.export`, TorchScript and ONNX, where M is an input) use these lines."""
    if code == 1:  # convective: V / c
        return velocity / chord
    if code == 2:  # compressible: V beta^2 / c
        return velocity * beta2 / chord
    return velocity * 0.0 + 1.0  # physical: 1, of the argument's type


#: name -> rate(condition): the base's time per second (:func:`rate`)
TIME_BASES = {
    name: (lambda c, code=code: float(rate(code, c.velocity_mps, c.chord_m, _beta2(c.mach))))
    for name, code in TIME_BASE_CODES.items()
}

#: name -> the integer the compiled and exported steps know the load scaling by (rbfnet.export, fmu.c)
LOAD_SCALING_CODES = {"none": 0, "prandtl-glauert": 1}


def _sqrt(x):
    """The square root of a number (``math.sqrt``, exact), or of a tensor or a C expression
    (rbfnet.fmu's symbols) by its own ``sqrt()``."""
    if isinstance(x, (int, float)):
        return math.sqrt(x)
    return x.sqrt()


def scale(code: int, beta2):
    """f(M) of the load scaling by its :data:`LOAD_SCALING_CODES` number at beta^2 = 1 - M^2.

    Plain arithmetic on numbers, tensors and C symbols alike: :data:`LOAD_SCALINGS`, the exported
    step (TorchScript, ONNX) and the FMU (its generated ``formulas.h``) use these lines."""
    if code == 1:  # prandtl-glauert: beta
        return _sqrt(beta2)
    return beta2 * 0.0 + 1.0  # none: 1, of the argument's type


#: name -> f(M), the loads the network learns are f(M) / f(M_ref) times the physical ones
LOAD_SCALINGS = {name: (lambda mach, code=code: scale(code, _beta2(mach))) for name, code in LOAD_SCALING_CODES.items()}


def check(kind: str, name: str) -> None:
    """Refuse an unknown time base (``kind`` "time_base") or load scaling ("load_scaling")."""
    reg = TIME_BASES if kind == "time_base" else LOAD_SCALINGS
    if name not in reg:
        close = difflib.get_close_matches(str(name), list(reg), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown {kind} {name!r}{hint} (choose from {', '.join(reg)})")


def step(time_base: str, dt_s: float, ref: Condition, condition: Condition) -> float:
    """The ROM step (s) at ``condition`` of a ROM whose step is ``dt_s`` (s) at ``ref``."""
    check("time_base", time_base)
    rate = TIME_BASES[time_base]
    if condition == ref or time_base == "physical":
        return float(dt_s)
    return float(dt_s) * rate(ref) / rate(condition)


def load_factor(load_scaling: str, mach: float, ref_mach: float) -> float:
    """f(M) / f(M_ref): the network's loads are this times the physical loads (dimensionless)."""
    check("load_scaling", load_scaling)
    f = LOAD_SCALINGS[load_scaling]
    return f(float(mach)) / f(float(ref_mach))
