"""Data at the file boundary: the time-history CSV format and readers of measured data.

- :mod:`rbfnet.data.history`: the project's exchange format (read, validate, write, resample).
- :mod:`rbfnet.data.mcalister`: McAlister et al. (1982) NACA 0012 dynamic-stall frames.
- :mod:`rbfnet.data.su2`: SU2 ``history.csv`` in.
- :mod:`rbfnet.data.forcecoeffs`: OpenFOAM ``forceCoeffs`` in, ``tabulated6DoFMotion`` tables out and in.
- :mod:`rbfnet.data.tabulated6dof`: the ``tabulated6DoFMotion`` table format itself.
- :mod:`rbfnet.data.motionfile`: motion-only files (what a solver is asked to run).
- :mod:`rbfnet.data.fixedaxes`: solver (fixed-axis) forces and moments to body loads.
"""

from .history import (
    DataError,
    History,
    from_simulation,
    read,
    read_dataset,
    write,
    write_many,
)

__all__ = ["DataError", "History", "read", "read_dataset", "write", "write_many", "from_simulation"]
