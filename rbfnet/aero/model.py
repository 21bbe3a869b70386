"""The one interface of the aerodynamic model hierarchy, and the kinematics every level shares.

``model.simulate(motions, condition) -> Loads`` for a batch of motions sampled with one time step.
Each level declares ``relative_cost`` (the cost of one simulated second relative to the
``indicial`` level, which plays the paper's Euler solver; ``beddoes-leishman`` plays RANS at the
paper's Euler/RANS cost ratio of about 1:5, Ghoreyshi et al. 2013 §4.2) so that multi-fidelity
cost savings can be accounted for, and ``fidelity`` ("low" / "high" / "oracle").

An external, long-running solver (CFD) implements the same interface; it is expected to run
cases in folders and cache results, see ``rbfnet.aero`` module docs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..conditions import Condition
from ..maneuvers import Kinematics, Motion

__all__ = ["Loads", "AeroModel", "Frame", "START_MODES", "default_step"]

#: "steady" (the default): the motion starts from steady flow at its initial state, every lag state
#: in equilibrium with the first sample (rates included), so there is no start-up transient.
#: "impulsive": the airfoil rests at theta(0), h(0) until t = 0 and then starts moving, as a CFD
#: run started from a steady solution does; the loads carry the start-up transient (the paper's
#: initial jump, its Fig. 7) and gain a leading *rest sample* at t = -dt (use
#: ``motion.with_rest()`` for the matching kinematics).
START_MODES = ("steady", "impulsive")


@dataclass
class Loads:
    """Simulated loads of a batch, (batch, time) arrays, dimensionless coefficients.

    ``CN`` along the body normal, ``CC`` along the chord toward the leading edge, ``CL``/``CD``
    normal / parallel to the free stream, ``Cm`` nose-up about ``condition.moment_ref_xc``.
    ``states`` holds internal model variables (e.g. separation point) for diagnostics.
    """

    CN: np.ndarray
    Cm: np.ndarray
    CL: np.ndarray
    lengths: np.ndarray
    CD: np.ndarray | None = None
    CC: np.ndarray | None = None
    states: dict[str, np.ndarray] = field(default_factory=dict)

    def channels(self) -> dict[str, np.ndarray]:
        """The load coefficients present, name -> (batch, time)."""
        out = {"CN": self.CN, "Cm": self.Cm, "CL": self.CL}
        if self.CD is not None:
            out["CD"] = self.CD
        if self.CC is not None:
            out["CC"] = self.CC
        return out

    def item(self, b: int) -> dict[str, np.ndarray]:
        """Motion b's loads, cut to its own length: name -> (time,)."""
        n = int(self.lengths[b])
        return {k: v[b, :n] for k, v in self.channels().items()}


@dataclass
class Frame:
    """Kinematics seen by the airfoil, (batch, time) arrays, SI and radians.

    Attributes:
        alpha_c4: angle of the normal velocity at the quarter chord,
            theta - atan(h_dot / V) + theta_dot c (1/4 - x_p) / V (rad).
        q: nondimensional pitch rate theta_dot c / V.
        alpha_34: angle at the three-quarter chord, alpha_c4 + q / 2 (rad).
        ds: step in semichords, 2 V dt / c.

    The lag states start in equilibrium with the first sample (deficiencies zero).
    """

    alpha_c4: np.ndarray
    q: np.ndarray
    alpha_34: np.ndarray
    ds: float
    dt: float

    @classmethod
    def build(cls, kin: Kinematics, cond: Condition, linear: bool = False) -> Frame:
        alpha_c4, q, alpha_34 = cls.angles(kin.theta, kin.theta_dot, kin.h_dot, cond, linear)
        return cls(
            alpha_c4=alpha_c4, q=q, alpha_34=alpha_34, ds=2.0 * cond.velocity_mps * kin.dt / cond.chord_m, dt=kin.dt
        )

    @staticmethod
    def angles(theta, theta_dot, h_dot, cond: Condition, linear: bool = False):
        """(alpha_c4, q, alpha_34) of the attributes above from the motion (arrays of any shape or
        floats; rad, rad/s, m/s): :func:`quarter_chord` with numpy's atan."""
        V = cond.velocity_mps
        plunge = -(h_dot / V if linear else np.arctan(h_dot / V))
        return quarter_chord(theta, theta_dot, plunge, V, cond.chord_m, cond.pivot_xc)


# The two formulas below are plain arithmetic, so that one line serves numbers, arrays, torch
# tensors (the exports' chain, rbfnet.chain, scripts them) and the FMU's generated C (rbfnet.fmu).


def quarter_chord(theta, theta_dot, plunge, V: float, chord: float, pivot_xc: float):
    """(alpha_c4 (rad), q (-), alpha_34 (rad)) of :class:`Frame` from theta (rad), theta_dot (rad/s)
    and the plunge's angle ``plunge`` = -atan(h_dot / V) (rad), which the caller computes (numpy's
    atan, or the export's ONNX-safe one); V (m/s), chord (m), pivot_xc (x/c)."""
    alpha_c4 = theta + plunge + theta_dot * chord * (0.25 - pivot_xc) / V
    q = theta_dot * chord / V
    return alpha_c4, q, alpha_c4 + 0.5 * q


def rate_34(theta_dot, theta_ddot, h_dot, h_ddot, V: float, chord: float, pivot_xc: float):
    """d alpha_34 / dt (rad/s) of :func:`quarter_chord`'s alpha_34 from the motion's rates and
    accelerations at the same instant (rad/s, rad/s^2, m/s, m/s^2): it needs no neighbouring sample
    (the causal B-L chain's "toward alpha0" test, rbfnet.aero.beddoes)."""
    r = h_dot / V
    # d/dt atan(h_dot / V) = (h_ddot / V) / (1 + r^2)
    return (
        theta_dot
        - (h_ddot / V) / (1.0 + r * r)
        + theta_ddot * chord * (0.25 - pivot_xc) / V
        + 0.5 * theta_ddot * chord / V
    )


class AeroModel:
    """Base class of a level of the hierarchy.

    Subclasses set ``name``, ``relative_cost``, ``fidelity`` and implement :meth:`run`.
    """

    name: ClassVar[str] = ""
    relative_cost: ClassVar[float] = 1.0
    fidelity: ClassVar[str] = "low"
    description: ClassVar[str] = ""
    #: below this Mach number a compressible level refuses to run (see aero-models.md pitfall 2)
    min_mach: ClassVar[float] = 0.0
    max_mach: ClassVar[float] = 1.0
    #: bump when a change of the model changes its results (invalidates cached simulations)
    revision: ClassVar[str] = "1"
    #: an external solver that runs cases in folders (takes ``jobs`` and ``cache_dir`` options)
    external: ClassVar[bool] = False

    def cache_key(self) -> dict:
        """What identifies this model's results (with the maneuver, condition and step)."""
        return {"model": self.name, "revision": self.revision}

    def simulate(
        self,
        motions: Kinematics | Motion | list[Motion],
        condition: Condition,
        start: str = "steady",
    ) -> Loads:
        """Loads of a batch of motions at one flight condition.

        Args:
            motions: a :class:`Kinematics` batch, one :class:`Motion`, or a list of motions with a
                common time step.
            condition: the flight condition.
            start: "steady" or "impulsive", see :data:`START_MODES`.

        Returns:
            :class:`Loads` with (batch, time) arrays; entries past each motion's length are padding.
            With an impulsive start the time axis gains the rest sample in front (use
            ``motion.with_rest()`` for the matching kinematics).
        """
        return self.run(self.kinematics(motions, condition, start), condition)

    def kinematics(self, motions: Kinematics | Motion | list[Motion], condition: Condition, start: str) -> Kinematics:
        """The batch :meth:`simulate` runs: the motions stacked (with the rest sample in front for an
        impulsive start), once the start mode and the Mach number are checked for this model."""
        if start not in START_MODES:
            raise ValueError(f"start must be one of {START_MODES}, got {start!r}")
        kin = motions if isinstance(motions, Kinematics) else Kinematics.stack(motions)
        if start == "impulsive":
            kin = kin.with_rest()
        if not self.min_mach <= condition.mach <= self.max_mach:
            raise ValueError(
                f"model {self.name!r} is valid for {self.min_mach} <= M <= {self.max_mach}, got M = {condition.mach}"
                + ("; use 'theodorsen' for incompressible flow" if condition.mach < self.min_mach else "")
            )
        return kin

    def run(self, kin: Kinematics, cond: Condition) -> Loads:  # pragma: no cover
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<aero model {self.name} (cost {self.relative_cost}, {self.fidelity})>"


def transfer_moment(cm_about: np.ndarray, cn: np.ndarray, from_xc: float, to_xc: float) -> np.ndarray:
    """Move a pitching moment (nose-up, per c) from one chord station to another.

    A normal force ahead of the new point pitches the nose up: Cm_to = Cm_from + CN (to - from).
    """
    if math.isclose(from_xc, to_xc):
        return cm_about
    return cm_about + cn * (to_xc - from_xc)


def default_step(condition: Condition) -> float:
    """The largest of 1, 2, 5 x 10^j s not above 0.01 c / V: a step of at most 0.02 semichords
    (aero-models.md pitfall 4 asks ds <= 0.05 and dt << T_alpha). 5e-5 s for c = 1 m at M = 0.3,
    the paper's CFD step."""
    limit = 0.01 * condition.chord_m / condition.velocity_mps
    e = math.floor(math.log10(limit))
    for mant in (5, 2, 1):
        if mant * 10.0**e <= limit * (1 + 1e-12):
            return mant * 10.0**e
    return 5 * 10.0 ** (e - 1)  # pragma: no cover
