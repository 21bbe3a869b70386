"""Level 0, ``theodorsen``: incompressible unsteady thin-airfoil theory in state-space form.

Theodorsen (NACA Rep. 496, 1935) in the time domain: the circulatory lift lags the
three-quarter-chord angle through R.T. Jones's two-term exponential fit of Wagner's function,

    phi(s) = 1 - 0.165 exp(-0.0455 s) - 0.335 exp(-0.3 s)        (s = 2 V t / c)
    alpha_E = alpha_34 - X1 - X2,   X_i the Duhamel deficiencies (rbfnet.aero.lag)
    CL_c = 2 pi alpha_E,   acting at the quarter chord

plus the exact apparent-mass (non-circulatory) terms. With b = c/2, U = V, pivot at a = 2 x_p - 1
semichords aft of mid-chord and h positive *up* (Theodorsen's h is positive down):

    CL_nc = pi (b/U) theta_dot - pi b h_ddot / U^2 - pi a (b/U)^2 theta_ddot
    Cm_p  = (x_p - 1/4) CL_c + (pi/2) [ -a b h_ddot/U^2 - (1/2 - a)(b/U) theta_dot - (1/8 + a^2)(b/U)^2 theta_ddot ]

about the pivot, moved to the moment reference with the total lift. Linear theory: CN = CL, small
angles (h_dot / V, not its arctangent). This is the exact-oracle level: its frequency response is
Theodorsen's with C(k) replaced by the Jones approximation (|dC| ~ 0.01 for k = 0.05-1), and
:func:`theodorsen_function` / :func:`harmonic_response` give the closed form with Hankel functions.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import hankel2

from ..conditions import Condition
from ..maneuvers import Kinematics
from .lag import deficiency
from .model import AeroModel, Frame, Loads, transfer_moment

__all__ = ["Theodorsen", "theodorsen_function", "jones_function", "harmonic_response", "JONES"]

#: R.T. Jones (1938) two-term Wagner fit: ((A1, b1), (A2, b2)), b per semichord
JONES = ((0.165, 0.0455), (0.335, 0.3))


def theodorsen_function(k: np.ndarray | float) -> np.ndarray:
    """Theodorsen's C(k) = H1(k) / (H1(k) + i H0(k)), Hankel functions of the second kind."""
    k = np.asarray(k, dtype=float)
    h1, h0 = hankel2(1, k), hankel2(0, k)
    return h1 / (h1 + 1j * h0)


def jones_function(k: np.ndarray | float, constants=JONES) -> np.ndarray:
    """Frequency response of the exponential Wagner fit: 1 - sum A_i + sum A_i b_i / (b_i + i k)."""
    k = np.asarray(k, dtype=float)
    out = 1.0 - sum(a for a, _ in constants) + 0j
    for a, b in constants:
        out = out + a * b / (b + 1j * k)
    return out


def harmonic_response(
    k: float,
    pivot_xc: float = 0.25,
    moment_ref_xc: float = 0.25,
    pitch_rad: complex = 1.0,
    plunge_over_b: complex = 0.0,
    ck: complex | None = None,
) -> tuple[complex, complex]:
    """Closed-form complex amplitudes (CL, Cm) of harmonic motion at reduced frequency k.

    theta = pitch_rad e^{i w t} about ``pivot_xc``; h = plunge_over_b * (c/2) e^{i w t}, h up.
    ``ck`` overrides C(k) (e.g. with :func:`jones_function` to check the state-space model).
    """
    a = 2.0 * pivot_xc - 1.0
    c = theodorsen_function(k) if ck is None else ck
    al, eta = pitch_rad, plunge_over_b  # Theodorsen's h_T = -h
    quasi = -1j * k * eta + al + (0.5 - a) * 1j * k * al  # h_T'/U + alpha + (1/2 - a) b alpha'/U
    cl = math.pi * (k * k * eta + 1j * k * al + a * k * k * al) + 2 * math.pi * c * quasi
    cm_p = 0.5 * math.pi * (a * k * k * eta - (0.5 - a) * 1j * k * al + (0.125 + a * a) * k * k * al)
    cm_p += math.pi * (a + 0.5) * c * quasi
    return complex(cl), complex(cm_p + cl * (moment_ref_xc - pivot_xc))


def noncirculatory(kin: Kinematics, cond: Condition) -> tuple[np.ndarray, np.ndarray]:
    """Apparent-mass lift and moment about the pivot, (batch, time) each (see module docstring)."""
    U, b = cond.velocity_mps, 0.5 * cond.chord_m
    a = 2.0 * cond.pivot_xc - 1.0
    rate = (b / U) * kin.theta_dot
    acc = (b / U) ** 2 * kin.theta_ddot
    hacc = b * kin.h_ddot / U**2
    cl = math.pi * (rate - hacc - a * acc)
    cm = 0.5 * math.pi * (-a * hacc - (0.5 - a) * rate - (0.125 + a * a) * acc)
    return cl, cm


def assemble(kin: Kinematics, cond: Condition, cl_circ: np.ndarray) -> Loads:
    """Add apparent mass to a circulatory lift acting at c/4, and move the moment to the reference."""
    cl_nc, cm_nc = noncirculatory(kin, cond)
    cl = cl_circ + cl_nc
    cm_p = (cond.pivot_xc - 0.25) * cl_circ + cm_nc
    cm = transfer_moment(cm_p, cl, cond.pivot_xc, cond.moment_ref_xc)
    return Loads(CN=cl, Cm=cm, CL=cl.copy(), lengths=kin.lengths.copy(), states={"cl_circ": cl_circ})


class Theodorsen(AeroModel):
    """Incompressible unsteady thin-airfoil theory (Jones/Wagner state space + apparent mass)."""

    name = "theodorsen"
    relative_cost = 0.02
    fidelity = "oracle"
    description = "incompressible unsteady thin-airfoil theory, Jones-Wagner state space + apparent mass"

    def __init__(self, constants=JONES, rule: str = "exact"):
        self.constants = tuple(constants)
        self.rule = rule

    def run(self, kin: Kinematics, cond: Condition) -> Loads:
        fr = Frame.build(kin, cond, linear=True)
        alpha_e = fr.alpha_34.copy()
        for a_i, b_i in self.constants:
            alpha_e -= deficiency(fr.alpha_34, b_i * fr.ds, a_i, rule=self.rule)
        loads = assemble(kin, cond, 2.0 * math.pi * alpha_e)
        loads.states["alpha_e"] = alpha_e
        return loads
