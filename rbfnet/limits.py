"""Bounds on the work one input may ask for, each overridable from the environment.

A motion of ``duration_s=1e9``, a config of a hundred million centres or a YAML alias bomb must be
refused at once, before any allocation, with a message that names the file and the key; a user
with a real need and the memory for it raises the bound:

    RBFNET_MAX_SAMPLES=20000000 rbfnet simulate ...

=============  ==========================  ===========  ============================================
name           environment variable        default      what it bounds
=============  ==========================  ===========  ============================================
samples        ``RBFNET_MAX_SAMPLES``      5,000,000    samples of one sampled motion or resampled
                                                        history
centers        ``RBFNET_MAX_CENTERS``      20,000       ``model.n_centers``
lags           ``RBFNET_MAX_LAGS``         256          ``model.n_lags``
yaml_bytes     ``RBFNET_MAX_YAML_BYTES``   4 MiB        size of a config or maneuver file
yaml_nodes     ``RBFNET_MAX_YAML_NODES``   1,000,000    values a YAML document expands to
file_bytes     ``RBFNET_MAX_FILE_BYTES``   1 GiB        size of a time-history data file
=============  ==========================  ===========  ============================================

The value is read when a check runs, so a change of the environment applies to the next command.
An unset or empty variable means the default; anything but a positive integer is refused
(``ValueError`` naming the variable).
"""

from __future__ import annotations

import os

__all__ = ["DEFAULTS", "get", "variable"]

DEFAULTS = {
    # 5e6 float64 samples of the nine motion channels are 360 MB; beyond that a typo (duration_s=1e9,
    # cycles=1e12, a tiny dt) is far likelier than a wish, and would exhaust memory minutes later
    "samples": 5_000_000,
    # model size: a typo like n_centers=1e8 is refused before anything is allocated
    "centers": 20_000,
    "lags": 256,
    # a config has hundreds of values; an alias bomb (nine levels of ten aliases) has 10^9 in a few
    # lines, and a traversal of it or an error message that prints it would take the machine's memory
    "yaml_bytes": 4 << 20,
    "yaml_nodes": 1_000_000,
    # 5e6 samples, the most a history may hold, take about 0.6 GB as CSV text
    "file_bytes": 1 << 30,
}


def variable(name: str) -> str:
    """The environment variable of limit ``name`` (``RBFNET_MAX_SAMPLES`` for ``samples``)."""
    if name not in DEFAULTS:
        raise KeyError(f"no limit {name!r} (limits: {', '.join(DEFAULTS)})")
    return f"RBFNET_MAX_{name.upper()}"


def get(name: str) -> int:
    """The limit ``name`` in force: its environment variable if set, else :data:`DEFAULTS`."""
    var = variable(name)
    text = os.environ.get(var, "").strip().replace("_", "")
    if not text:
        return DEFAULTS[name]
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise ValueError(f"{var}={os.environ[var]!r}: must be a positive integer (the default is {DEFAULTS[name]:,})")
    return value
