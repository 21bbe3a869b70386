"""Level 1, ``indicial``: Leishman's compressible indicial model of attached flow (the paper's Euler).

Leishman & Beddoes (1989), Leishman & Nguyen (1990), Leishman, *Principles of Helicopter
Aerodynamics* ch. 8; discrete form after OpenFAST ``UnsteadyAero.f90`` (equation numbers of
Damiani & Hayman, NREL/TP-5000-66347). Inviscid and linear; s = 2 V t / c, beta = sqrt(1 - M^2),
T_I = c / a.

Circulatory part (Eqs 1.13-1.16), driven by the three-quarter-chord angle
alpha_34 = alpha_c4 + q/2 (the alpha and q responses share one indicial function)::

    alpha_E = alpha_34 - X1 - X2,  X_i deficiencies of alpha_34 with kernel A_i exp(-b_i beta^2 s)
    CN_c = CNa (alpha_E - alpha0),  CNa = 2 pi / beta,  (A1, A2, b1, b2) = (0.3, 0.7, 0.14, 0.53)

Impulsive (non-circulatory) part (Eqs 1.10-1.19), time constants in *seconds*::

    K_a = 1 / [(1 - M) + pi beta M^2 (A1 b1 + A2 b2)],   T_a = 0.75 K_a T_I
    K_q = 1 / [(1 - M) + 2 pi beta M^2 (A1 b1 + A2 b2)], T_q = 0.75 K_q T_I
    CN_a^nc = (4 / M) D_a,   D_a the deficiency of alpha_c4 with kernel exp(-t / T_a)
    CN_q^nc = (1 / M) D_q,   D_q that of q = theta_dot c / V with exp(-t / T_q)

so that a step in angle gives CN = 4 alpha / M at s = 0+ (piston theory). Moment about c/4
(Eqs 1.25-1.29)::

    Cm_a^nc = -CN_a^nc / 4
    Cm_q^nc = -(7 / 12 M) D_mq,   kernel exp(-t / (k_mq^2 T_I)),  k_mq = 7 / [15 (1 - M) + 3 pi beta M^2 A5 b5]
    Cm_q^c  = -(CNa / 16) (q - X5),  X5 the deficiency of q with A5 exp(-b5 beta^2 s), (A5, b5) = (1, 5)

(the ``c/U`` factor of OpenFAST's Eq 1.25 is dropped: q is already dimensionless). The circulatory
lift acts at the aerodynamic centre, the quarter chord here. Chord force from full leading-edge
suction, CC = CN_c tan(alpha_E); CL and CD are taken about the free-stream direction.

The model is compressible: as M -> 0 the impulsive terms become singular (4/M with T_a -> 0), so it
refuses M < 0.05; use ``theodorsen`` there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..conditions import Condition
from ..maneuvers import Kinematics
from .lag import Deficiency, deficiency
from .model import AeroModel, Frame, Loads, transfer_moment

__all__ = ["Indicial", "Attached", "AttachedStream", "attached_flow"]

#: compressible indicial constants (OpenFAST AirfoilInfo.f90 defaults)
A1, A2, B1, B2 = 0.3, 0.7, 0.14, 0.53
A5, B5 = 1.0, 5.0


@dataclass
class Attached:
    """Components of the attached-flow solution, (batch, time) arrays."""

    frame: Frame
    alpha_e: np.ndarray  # effective (circulatory) angle, rad
    cn_c: np.ndarray  # circulatory normal force
    cn_nc: np.ndarray  # impulsive normal force (angle + pitch rate)
    cm_nc: np.ndarray  # impulsive moment about c/4
    cm_qc: np.ndarray  # circulatory pitch-rate moment about c/4

    @property
    def cn_pot(self) -> np.ndarray:
        return self.cn_c + self.cn_nc


def time_constants(cond: Condition) -> dict[str, float]:
    """T_alpha, T_q, T_mq (s) of the impulsive responses at this condition."""
    m, beta = cond.mach, cond.beta
    t_i = cond.chord_m / cond.speed_of_sound_mps
    ab = A1 * B1 + A2 * B2
    k_a = 1.0 / ((1.0 - m) + math.pi * beta * m * m * ab)
    k_q = 1.0 / ((1.0 - m) + 2.0 * math.pi * beta * m * m * ab)
    k_mq = 7.0 / (15.0 * (1.0 - m) + 3.0 * math.pi * beta * m * m * A5 * B5)
    return {"T_alpha": 0.75 * k_a * t_i, "T_q": 0.75 * k_q * t_i, "T_mq": k_mq**2 * t_i, "K_alpha": k_a}


def attached_flow(
    kin: Kinematics,
    cond: Condition,
    cna: float | None = None,
    alpha0: float = 0.0,
    rule: str = "exact",
) -> Attached:
    """The compressible attached-flow solution (module docstring).

    Args:
        kin: (batch, time) kinematics.
        cond: flight condition.
        cna: circulatory normal-force slope (1/rad); default 2 pi / beta.
        alpha0: zero-lift angle (rad).
        rule: "exact" or "midpoint" discretisation of the Duhamel sums.
    """
    fr = Frame.build(kin, cond)
    m, beta = cond.mach, cond.beta
    cna = 2.0 * math.pi / beta if cna is None else float(cna)
    b2 = beta * beta
    alpha_e = fr.alpha_34.copy()
    for a_i, b_i in ((A1, B1), (A2, B2)):
        alpha_e -= deficiency(fr.alpha_34, b_i * b2 * fr.ds, a_i, rule=rule)
    cn_c = cna * (alpha_e - alpha0)

    tc = time_constants(cond)
    d_a = deficiency(fr.alpha_c4, fr.dt / tc["T_alpha"], rule=rule)
    d_q = deficiency(fr.q, fr.dt / tc["T_q"], rule=rule)
    d_mq = deficiency(fr.q, fr.dt / tc["T_mq"], rule=rule)
    cn_a_nc = 4.0 / m * d_a
    cn_nc = cn_a_nc + d_q / m
    cm_nc = -0.25 * cn_a_nc - 7.0 / (12.0 * m) * d_mq
    q_lag = fr.q - deficiency(fr.q, B5 * b2 * fr.ds, A5, rule=rule)
    cm_qc = -cna / 16.0 * q_lag
    return Attached(fr, alpha_e, cn_c, cn_nc, cm_nc, cm_qc)


class AttachedStream:
    """:func:`attached_flow`'s angles and normal force one sample at a time (a step-by-step run):
    :meth:`step` of the motion at t_n returns (alpha_34, alpha_E, CN_pot) there (rad, rad, -), equal
    to the batch solution of the motion sampled at the same instants, started at the first call.

    Args:
        cond: flight condition.
        dt: the sample interval (s).
        cna, alpha0, rule: as :func:`attached_flow`.
    """

    def __init__(self, cond: Condition, dt: float, cna: float | None = None, alpha0: float = 0.0, rule: str = "exact"):
        self.cond, self.alpha0 = cond, float(alpha0)
        m, beta = cond.mach, cond.beta
        self.cna = 2.0 * math.pi / beta if cna is None else float(cna)
        ds = 2.0 * cond.velocity_mps * dt / cond.chord_m
        b2 = beta * beta
        self._x = [Deficiency(b_i * b2 * ds, a_i, rule) for a_i, b_i in ((A1, B1), (A2, B2))]
        tc = time_constants(cond)
        self._d_a = Deficiency(dt / tc["T_alpha"], rule=rule)
        self._d_q = Deficiency(dt / tc["T_q"], rule=rule)
        self._m = m

    def step(self, theta: float, theta_dot: float, h_dot: float) -> tuple[float, float, float]:
        alpha_c4, q, alpha_34 = Frame.angles(theta, theta_dot, h_dot, self.cond)
        alpha_e = alpha_34
        for x in self._x:  # the same order of subtraction as attached_flow
            alpha_e = alpha_e - x.step(alpha_34)
        cn_c = self.cna * (alpha_e - self.alpha0)
        cn_nc = 4.0 / self._m * self._d_a.step(alpha_c4) + self._d_q.step(q) / self._m
        return float(alpha_34), float(alpha_e), float(cn_c + cn_nc)


def body_to_wind(cn: np.ndarray, cc: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(CL, CD) from the normal and chord (toward the leading edge) forces, body at pitch theta."""
    c, s = np.cos(theta), np.sin(theta)
    return cn * c + cc * s, cn * s - cc * c


class Indicial(AeroModel):
    """Compressible indicial attached-flow model (inviscid, linear): the paper's Euler level."""

    name = "indicial"
    relative_cost = 1.0
    fidelity = "low"
    description = "Leishman compressible indicial attached-flow model (stands in for Euler CFD)"
    min_mach = 0.05
    max_mach = 0.85

    def __init__(self, rule: str = "exact"):
        self.rule = rule

    def run(self, kin: Kinematics, cond: Condition) -> Loads:
        att = attached_flow(kin, cond, rule=self.rule)
        cn = att.cn_pot
        cm_c4 = att.cm_nc + att.cm_qc
        cc = att.cn_c * np.tan(att.alpha_e)
        cl, cd = body_to_wind(cn, cc, kin.theta)
        cm = transfer_moment(cm_c4, cn, 0.25, cond.moment_ref_xc)
        return Loads(
            CN=cn,
            Cm=cm,
            CL=cl,
            CD=cd,
            CC=cc,
            lengths=kin.lengths.copy(),
            states={"alpha_e": att.alpha_e, "cn_c": att.cn_c, "cn_nc": att.cn_nc},
        )
