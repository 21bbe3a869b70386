"""NASA Turbulence Modeling Resource files: the Tecplot ASCII tables of the NACA 0012 case.

``rbfnet/measurements/ladson_tmr_naca0012/`` (CC0): Ladson (1988) static CL and CD at M = 0.15,
Re = 6e6 in three zones (80, 120 and 180 grit trips), Abbott & von Doenhoff, Gregory & O'Reilly,
and CFL3D's SA and SST results. The format: ``#`` comments, a ``variables="a","b",...`` line,
optional ``zone, t="NAME"`` lines, then whitespace-separated numbers.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from .history import DataError, read_text

__all__ = ["read_zones", "MEASUREMENTS"]

MEASUREMENTS = Path(__file__).resolve().parents[1] / "measurements" / "ladson_tmr_naca0012"


def read_zones(path: str | os.PathLike) -> tuple[list[str], dict[str, np.ndarray]]:
    """(variable names, zone name -> (rows, variables) array); a file without zones has one, "".

    Raises:
        DataError: naming the file and line of a row that is not numbers, or has the wrong count.
    """
    path = Path(path)
    names: list[str] = []
    zones: dict[str, list[list[float]]] = {}
    current = ""
    for n, raw in enumerate(read_text(path, "a Tecplot ASCII table").splitlines(), start=1):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        low = s.lower()
        if low.startswith("variables"):
            names = re.findall(r'"([^"]*)"', s)
            continue
        if low.startswith("zone"):
            m = re.search(r't\s*=\s*"([^"]*)"', s)
            current = m.group(1) if m else f"zone {len(zones) + 1}"
            zones.setdefault(current, [])
            continue
        try:
            row = [float(v) for v in s.replace(",", " ").split()]
        except ValueError:
            raise DataError(path, f"not a row of numbers: {s[:60]!r}", line=n) from None
        if names and len(row) != len(names):
            raise DataError(path, f"{len(row)} values, the variables line names {len(names)}", line=n)
        zones.setdefault(current, []).append(row)
    if not zones:
        raise DataError(path, "no data rows")
    return names, {k: np.asarray(v, dtype=float) for k, v in zones.items()}
