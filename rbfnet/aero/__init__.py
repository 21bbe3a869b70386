"""The built-in aerodynamic model hierarchy: stand-ins for the paper's Euler and RANS solvers.

One interface for every level, cheapest first (``relative_cost`` per simulated second, the
``indicial`` level = 1)::

    quasi-steady      thin-airfoil theory with the pitch-rate term           (sanity level)
    theodorsen        incompressible unsteady thin-airfoil theory, state space (exact oracle)
    indicial          Leishman compressible attached-flow indicial model      (plays Euler)
    beddoes-leishman  Leishman-Beddoes dynamic stall, NACA 0012 constants     (plays RANS)
    openfoam-euler    OpenFOAM, slip wall (real CFD, the cheap level)         (rbfnet.aero.openfoam)
    openfoam-rans     OpenFOAM, Spalart-Allmaras RANS (real CFD)

>>> from rbfnet import aero, maneuvers, Condition
>>> cond = Condition(mach=0.3)
>>> m = maneuvers.parse("harmonic-pitch:alpha0_deg=0,amp_deg=5,freq_hz=1,cycles=2").sample(1e-3)
>>> loads = aero.get("indicial").simulate([m], cond)
>>> loads.CN.shape
(1, 2001)

``beddoes-leishman`` is a semi-empirical model of viscous effects, not a RANS solution. An external
solver (a CFD run that takes hours) plugs in as another :class:`AeroModel` whose ``run`` writes case
folders, restarts them and caches results by the hash of (level, maneuver, mesh, time step).
"""

from __future__ import annotations

import difflib

from .beddoes import BeddoesLeishman
from .indicial import Indicial
from .model import START_MODES, AeroModel, Loads
from .openfoam import OpenFOAMEuler, OpenFOAMRANS
from .quasisteady import QuasiSteady
from .theodorsen import Theodorsen

__all__ = ["AeroModel", "Loads", "BUILTIN", "REGISTRY", "get", "START_MODES"]

#: the built-in levels (seconds or less), cheapest first
BUILTIN: dict[str, type[AeroModel]] = {cls.name: cls for cls in (QuasiSteady, Theodorsen, Indicial, BeddoesLeishman)}
#: every level by name: the built-in ones, then external solvers (CFD runs of minutes to hours)
REGISTRY: dict[str, type[AeroModel]] = {**BUILTIN, **{cls.name: cls for cls in (OpenFOAMEuler, OpenFOAMRANS)}}


def get(name: str, **options) -> AeroModel:
    """The model registered as ``name``, built with ``options``."""
    if name not in REGISTRY:
        close = difflib.get_close_matches(name, list(REGISTRY), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise KeyError(f"unknown aerodynamic model {name!r}{hint} (models: {', '.join(REGISTRY)})")
    return REGISTRY[name](**options)
