"""Level 0, ``quasi-steady``: thin-airfoil theory with the pitch-rate term, no wake lag.

Theodorsen's theory with C(k) = 1: the circulatory lift follows the three-quarter-chord angle
instantly, CL_c = 2 pi alpha_34 with alpha_34 = theta - h_dot/V + theta_dot c (3/4 - x_p)/V, plus
the same apparent-mass terms (:func:`rbfnet.aero.theodorsen.noncirculatory`). It agrees with
``theodorsen`` to first order in the reduced frequency and is the sanity level of the hierarchy:
the difference between the two is exactly the wake's circulatory lag. Incompressible, linear.
"""

from __future__ import annotations

import math

from ..conditions import Condition
from ..maneuvers import Kinematics
from .model import AeroModel, Frame, Loads
from .theodorsen import assemble

__all__ = ["QuasiSteady"]


class QuasiSteady(AeroModel):
    """Quasi-steady thin-airfoil theory: CL = 2 pi alpha_34 + apparent mass."""

    name = "quasi-steady"
    relative_cost = 0.01
    fidelity = "oracle"
    description = "quasi-steady thin-airfoil theory with the pitch-rate term and apparent mass"

    def run(self, kin: Kinematics, cond: Condition) -> Loads:
        fr = Frame.build(kin, cond, linear=True)
        return assemble(kin, cond, 2.0 * math.pi * fr.alpha_34)
