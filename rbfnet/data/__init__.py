"""Data at the file boundary: the time-history CSV format and readers of measured data.

- :mod:`rbfnet.data.history`: the project's exchange format (read, validate, write, resample).
- :mod:`rbfnet.data.mcalister`: McAlister et al. (1982) NACA 0012 dynamic-stall frames.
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
