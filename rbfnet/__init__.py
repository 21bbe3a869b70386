"""rbfnet: reduced-order models of nonlinear unsteady airfoil loads.

Learns a recurrent Gaussian-RBF NARX model (Ghoreyshi, Jirasek & Cummings 2013) of the normal force
and pitching moment of a pitching and plunging airfoil from time histories computed by a hierarchy
of aerodynamic models (built in, or the user's own CFD).
"""

from . import maneuvers
from ._version import __version__
from .conditions import Condition


def load(path, device: str = "cpu"):
    """The trained ROM stored in a checkpoint (loaded with ``weights_only=True``: no code runs).

    >>> rom = rbfnet.load("runs/quickstart/best.pt")
    >>> df = rom.predict("harmonic-pitch:amp_deg=5,freq_hz=2.5,duration_s=3")
    """
    # imported on use: at module top it would load torch and pandas with every ``import rbfnet.X``
    from .checkpoint import load as _load

    return _load(path, device)


__all__ = ["Condition", "maneuvers", "load", "__version__"]
