"""Deprecated name of :mod:`rbfnet.data.forcecoeffs` (OpenFOAM ``forceCoeffs`` in,
``tabulated6DoFMotion`` tables out and in): it shared its name with the solver levels of
:mod:`rbfnet.aero.openfoam`. Importing it warns and gives the same functions."""

import warnings

from .forcecoeffs import *  # noqa: F403
from .forcecoeffs import __all__  # noqa: F401

warnings.warn(
    "rbfnet.data.openfoam is renamed rbfnet.data.forcecoeffs; import it from there",
    DeprecationWarning,
    stacklevel=2,
)
