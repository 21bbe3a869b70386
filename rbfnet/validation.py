"""Deprecated name of :mod:`rbfnet.cycles` (McAlister loop comparisons; "validation" means the
held-out split everywhere else). Importing it warns and gives the same functions."""

import warnings

from .cycles import *  # noqa: F403
from .cycles import __all__  # noqa: F401

warnings.warn("rbfnet.validation is renamed rbfnet.cycles; import it from there", DeprecationWarning, stacklevel=2)
