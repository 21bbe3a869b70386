"""rbfnet: reduced-order models of nonlinear unsteady airfoil loads.

Learns a recurrent Gaussian-RBF NARX model (Ghoreyshi, Jirasek & Cummings 2013) of the normal force
and pitching moment of a pitching and plunging airfoil from time histories computed by a hierarchy
of aerodynamic models (built in, or the user's own CFD).
"""

__version__ = "0.1.0"

from .conditions import Condition  # noqa: E402
from . import maneuvers  # noqa: E402

__all__ = ["Condition", "maneuvers", "__version__"]
