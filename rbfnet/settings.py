"""The resolved config as typed, frozen dataclasses: ``settings.training.patience`` in place of
``cfg["training"]["patience"]``.

:func:`rbfnet.config.resolve` turns a user's YAML into a validated nested dict, the form that
checkpoints store and that rebuilds a run; :func:`of` reads that dict into a :class:`Settings`,
which the Trainer and the run orchestration pass down. The defaults and their documentation live
in one place, :data:`rbfnet.config.DEFAULTS_YAML`; the classes here declare the fields and their
types only (a test holds the two to the same keys). A key missing from the dict (a checkpoint
written before the key existed) takes its default.

Units are those of the config: seconds, metres, radians inside; the loads' envelope and the
divergence bound in standardised units, as documented beside each default.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from .conditions import Condition
from .config import OUTPUT_ERROR_DEFAULTS, defaults

__all__ = [
    "Settings",
    "DataSettings",
    "ExecutorSettings",
    "ModelSettings",
    "FusionSettings",
    "TrainingSettings",
    "TeacherPhase",
    "FreePhase",
    "OutputErrorPhase",
    "TrackingSettings",
    "PHASES",
    "of",
]


@dataclass(frozen=True)
class ExecutorSettings:
    """``data.executor``: where the cases of the CFD levels run (:mod:`rbfnet.executor`)."""

    kind: str
    address: str | None
    jobs: int


@dataclass(frozen=True)
class DataSettings:
    """``data``: the ROM step (s), its outputs and the data sources of each split (source
    mappings as :mod:`rbfnet.data.source` reads them)."""

    dt_s: float
    outputs: tuple[str, ...]
    train: tuple[dict, ...]
    validation: tuple[dict, ...]
    test: tuple[dict, ...]
    cache_dir: str | None
    executor: ExecutorSettings
    case_dir: str | None


@dataclass(frozen=True)
class ModelSettings:
    """``model``: the input set and the network (``n_lags`` an int, or "auto" before the lag
    search; ``rbf_lags`` None for all n; ``memory`` time constants in semichords; ``states`` a physics model's name of
    :data:`rbfnet.inputs.STATE_CHANNELS`, or None; ``states_fit`` that model's constants fitted on the
    training loads, :mod:`rbfnet.aero.calibration`)."""

    inputs: str
    with_mach: bool
    time_base: str
    load_scaling: str
    mach_order: int
    head_order: int
    linear_order: int
    mach_rbf: bool
    memory: tuple[float, ...]
    states: str | None
    states_fit: tuple[str, ...]
    n_lags: int | str
    lag_candidates: tuple[int, ...]
    n_centers: int
    width: str
    linear: bool
    lead: int
    rbf_lags: int | None


@dataclass(frozen=True)
class FusionSettings:
    """``fusion``: the low-fidelity ROM (a checkpoint path, a config path or an inline mapping),
    how the primary uses it, and how many ROMs of this config chain into a cascade."""

    secondary: Any
    strategy: str
    stages: int


@dataclass(frozen=True)
class TeacherPhase:
    """A one-step phase on the true lags (``solver`` ridge: centres and widths by Adam, head by
    ridge; adam: all by Adam, ``batch_size`` rows a step)."""

    kind: str
    solver: str
    epochs: int
    lr: float
    batch_size: int


@dataclass(frozen=True)
class FreePhase:
    """A closed-loop phase: rollouts of ``horizons`` steps (a curriculum in equal shares of the
    epochs; 0 = whole maneuvers), ``windows`` per epoch, by L-BFGS or Adam."""

    kind: str
    optimizer: str
    epochs: int
    lr: float
    horizons: tuple[int, ...]
    windows: int
    steps_per_epoch: int
    clip: float

    def horizon(self, epoch: int) -> int:
        """The horizon (steps) of ``epoch``: stage = epoch * len(horizons) // epochs."""
        hs = self.horizons
        return int(hs[min(len(hs) - 1, epoch * len(hs) // max(self.epochs, 1))])


@dataclass(frozen=True)
class OutputErrorPhase:
    """The head solved by ridge for the free-run error of whole training maneuvers
    (:mod:`rbfnet.response`), each ``ridge`` tried on validation."""

    kind: str
    ridge: tuple[float, ...]
    epochs: int = 1  # one solve: counted as one epoch in the logs and the resume state


#: phase kind -> its class
PHASES = {"teacher": TeacherPhase, "free": FreePhase, "output-error": OutputErrorPhase}


@dataclass(frozen=True)
class TrainingSettings:
    """``training``: the head's ridge candidates, the sample weights, the centres' start, the
    phases in order, early stopping and the divergence bound (standardised)."""

    ridge: tuple[float, ...]
    start_weight: float
    start_steps: int
    history_weight: str
    width_scale: float
    lloyd_steps: int
    phases: tuple[TeacherPhase | FreePhase | OutputErrorPhase, ...]
    patience: int
    validate_every: int
    divergence_bound: float


@dataclass(frozen=True)
class TrackingSettings:
    """``tracking``: TensorBoard and how often it gets validation figures (epochs)."""

    tensorboard: bool
    figure_every: int


@dataclass(frozen=True)
class Settings:
    """A resolved config, typed (see the module docstring)."""

    name: str
    seed: int
    device: str
    dtype: str
    condition: Condition
    data: DataSettings
    model: ModelSettings
    fusion: FusionSettings
    training: TrainingSettings
    tracking: TrackingSettings


def _tuple(value) -> tuple:
    return tuple(value) if isinstance(value, (list, tuple)) else value


def _section(cls, given: dict, default: dict, nested: dict | None = None):
    """``cls`` from the mapping ``given``, a missing key taken from ``default``; lists become
    tuples, and the fields named in ``nested`` are built by their function."""
    nested = nested or {}
    kw = {}
    for f in dataclasses.fields(cls):
        if f.name not in given and f.name not in default:
            continue  # a field with a default of its own (OutputErrorPhase.epochs)
        value = given[f.name] if f.name in given else default[f.name]
        kw[f.name] = nested[f.name](value) if f.name in nested else _tuple(value)
    return cls(**kw)


def _phase(ph: dict, base: dict):
    """The typed phase of ``ph``; a missing key from ``base``, the parsed defaults."""
    kind = ph["kind"]
    if kind not in PHASES:
        raise ValueError(f"training.phases: unknown kind {kind!r} (choose from {', '.join(PHASES)})")
    default = (
        OUTPUT_ERROR_DEFAULTS
        if kind == "output-error"
        else next(p for p in base["training"]["phases"] if p["kind"] == kind)
    )
    return _section(PHASES[kind], ph, default)


def of(cfg: dict) -> Settings:
    """The :class:`Settings` of a resolved config (:func:`rbfnet.config.resolve`)."""
    base = defaults()  # parsed once: every section's and phase's missing keys come from it
    data = _section(
        DataSettings,
        cfg.get("data", {}),
        base["data"],
        {
            "executor": lambda ex: _section(ExecutorSettings, ex, base["data"]["executor"]),
            **{k: lambda v: tuple(v) for k in ("train", "validation", "test")},
        },
    )
    training = _section(
        TrainingSettings,
        cfg.get("training", {}),
        base["training"],
        {"phases": lambda phases: tuple(_phase(p, base) for p in phases)},
    )
    return _section(
        Settings,
        cfg,
        base,
        {
            "condition": lambda c: Condition(**c),
            "data": lambda _: data,
            "model": lambda m: _section(ModelSettings, m, base["model"]),
            "fusion": lambda f: _section(FusionSettings, f, base["fusion"]),
            "training": lambda _: training,
            "tracking": lambda t: _section(TrackingSettings, t, base["tracking"]),
        },
    )
