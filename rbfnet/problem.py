"""One fit's problem before training: the prepared sequences, the fusion wiring, the normalisers,
the network and the ROM that the :class:`rbfnet.trainer.Trainer` then trains.

:func:`build` checks what the config and the histories must agree on (lengths, Mach numbers of a
scheduled ROM, a fused model's secondary) and returns a :class:`Problem`: the training and
validation sequences (the network's inputs with the secondary's predictions joined for Eq. 7, the
loads scaled by the Mach similarity law), the strategy, the ROM (its network fresh, or the
secondary's for a warm start) and the loads' envelope. Nothing here trains or writes.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

import numpy as np
import torch

from . import config as cfgmod
from . import fusion, similarity
from . import inputs as inp
from . import settings as typed
from .aero import calibration
from .aero import states as aero_states
from .data.history import History
from .data.normalizer import Normalizer
from .narx import NARX
from .rom import ROM
from .sequences import Sequences, check_lengths, prepare

__all__ = ["Problem", "build"]


@dataclass
class Problem:
    """What a fit starts from.

    Attributes:
        strategy: the fusion strategy (``inputs`` for a plain ROM).
        tr, va: training and validation sequences at the ROM step, as the network sees them.
        f_va: per validation history, f(M) / f(M_ref) of the load scaling (1 without one).
        rom: the ROM whose network is trained (on ``device`` in ``dtype``).
        net: its network.
        envelope: output -> range of the training loads (the score's scale).
    """

    strategy: fusion.Strategy
    tr: Sequences
    va: Sequences
    f_va: list[float]
    rom: ROM
    net: NARX
    envelope: dict[str, float]


def build(
    st: typed.Settings,
    cfg: dict,
    train: list[History],
    val: list[History],
    secondary: ROM | None,
    train_low: list[np.ndarray] | None,
    val_low: list[np.ndarray] | None,
    device: torch.device,
    dtype: torch.dtype,
    log=lambda msg: None,
) -> Problem:
    """The :class:`Problem` of a resolved config ``cfg`` (typed: ``st``) on these histories.

    ``train_low`` / ``val_low``: real low-fidelity outputs per history instead of the secondary's
    rollout. The network is built from torch's current random state (the caller seeds it).

    Raises:
        ConfigError, DataError: naming what does not fit.
    """
    mc = st.model
    outputs = st.data.outputs
    if not train:
        raise cfgmod.ConfigError("data.train: no training histories")
    if not val:
        raise cfgmod.ConfigError(
            "data.validation: no validation histories (validation is free-running on held-out maneuvers)"
        )
    check_lengths(train, mc, "data.train")
    check_lengths(val, mc, "data.validation")
    dt, memory = float(st.data.dt_s), mc.memory
    tb, order, head_order, lin_order = mc.time_base, int(mc.mach_order), int(mc.head_order), int(mc.linear_order)
    # the physics model's hidden states on each motion (model.states), computed here, in the workflow layer
    constants = _state_constants(st, train, secondary, log)
    sfun = functools.partial(aero_states.compute, mc.states, constants=constants) if mc.states is not None else None
    tr = prepare(train, mc.inputs, mc.with_mach, outputs, st.condition, memory, dt, tb, order, sfun)
    va = prepare(val, mc.inputs, mc.with_mach, outputs, st.condition, memory, dt, tb, order, sfun)
    base_names = inp.names(mc.inputs, mc.with_mach, memory, order, mc.states)
    trained_machs = sorted({round(m, 9) for m in tr.mach})
    for key, q in (("mach_order", order), ("head_order", head_order), ("linear_order", lin_order)):
        if q >= len(trained_machs):
            # a polynomial of order q through q or fewer Mach numbers (the channels u dM^j, the head,
            # the linear term) is arbitrary between them: on the training data its top terms are
            # combinations of the lower ones
            raise cfgmod.ConfigError(
                f"model.{key} {q} needs training data at more than {q} Mach numbers, got "
                f"{len(trained_machs)} ({', '.join(f'{m:g}' for m in trained_machs)})"
            )
    input_range = {ch: _range([u[:, j] for u in tr.u]) for j, ch in enumerate(base_names)}
    strat = fusion.strategy(st.fusion.strategy) if secondary is not None else fusion.STRATEGIES["inputs"]
    if secondary is not None:
        _check_secondary(secondary, st, strat)
    # the loads' training envelope (the score's scale and the divergence bound) is of the loads
    # themselves, whatever the primary learns
    envelope = {o: _span([y[:, j] for y in tr.y]) for j, o in enumerate(outputs)}
    if strat.transfer:
        net = _transfer(secondary, base_names, outputs, st, log)
        u_norm, y_norm = copy.deepcopy(secondary.u_norm), copy.deepcopy(secondary.y_norm)
    feeds = secondary if strat.joins_inputs else None
    if feeds is not None:
        low_tr = fusion.low_fidelity(secondary, tr.u, train_low, names=base_names)
        low_va = fusion.low_fidelity(secondary, va.u, val_low, names=base_names)
        tr.u, va.u = fusion.augment(tr.u, low_tr), fusion.augment(va.u, low_va)
        # a residual ROM learns d = y - y~; its validation error is that of y (y~ is known)
        tr.y, va.y = fusion.target(tr.y, low_tr, strat.residual), fusion.target(va.y, low_va, strat.residual)
    # the network learns f(M) / f(M_ref) times the loads (rbfnet.similarity; 1 without scaling)
    scale = lambda seqs: [  # noqa: E731
        similarity.load_factor(mc.load_scaling, m, st.condition.mach) for m in seqs.mach
    ]
    f_va = scale(va)  # validation compares physical loads: divided back there
    tr.y = [y * f for y, f in zip(tr.y, scale(tr))]
    va.y = [y * f for y, f in zip(va.y, f_va)]
    names = fusion.input_names(base_names, feeds)
    if not strat.transfer:
        u_norm = Normalizer.fit(tr.u, names)
        y_norm = Normalizer.fit(tr.y, outputs)
        j = names.index("mach") if head_order or lin_order else -1  # the channel a scheduled map reads dM from
        # Gaussians blind to M see neither it nor the channels scheduled in it (rbfnet.inputs names)
        blind = () if mc.mach_rbf else tuple(i for i, c in enumerate(names) if c == "mach" or "*dM" in c)
        net = NARX(
            len(outputs),
            len(names),
            mc.n_lags,
            mc.n_centers,
            mc.width,
            mc.linear,
            mc.lead,
            mc.rbf_lags,
            head_order,
            j,
            blind_inputs=blind,
            linear_order=lin_order,
        )
        if head_order or lin_order:  # dM = M - M_ref from the standardised Mach channel
            net.set_mach_affine(float(u_norm.std[j]), float(u_norm.mean[j]) - float(st.condition.mach))
    elif head_order or lin_order or not mc.mach_rbf:
        raise cfgmod.ConfigError(
            "model.head_order / linear_order / mach_rbf: a warm-started network keeps its secondary's head and "
            "Gaussians (head_order 0, linear_order 0, mach_rbf true)"
        )
    net.to(device=device, dtype=dtype)
    rom = ROM(
        net,
        u_norm,
        y_norm,
        mc.inputs,
        outputs,
        st.data.dt_s,
        st.condition,
        mc.with_mach,
        feeds,
        envelope,
        input_range,
        cfg,
        memory,
        strategy=strat.name if feeds is not None else "inputs",
        time_base=tb,
        load_scaling=mc.load_scaling,
        mach_order=order,
        states=mc.states,
        state_constants=constants,
    )
    return Problem(strat, tr, va, f_va, rom, net, envelope)


def _state_constants(st: typed.Settings, train: list[History], secondary: ROM | None, log) -> dict[str, float]:
    """The state model's constants (overrides of its published table): fitted on the training
    histories for ``model.states_fit``, or a secondary's that reads the same states (it reads the
    primary's state columns, so one chain must feed both: a cascade's later stage takes the first's)."""
    mc = st.model
    if mc.states is None:
        return {}
    try:
        names = calibration.check(mc.states_fit)
    except ValueError as exc:
        raise cfgmod.ConfigError(f"model.states_fit: {exc}") from None
    if secondary is not None and secondary.states is not None:
        if set(secondary.state_constants) != set(names):
            raise cfgmod.ConfigError(
                f"fusion: the secondary ROM's state model has {sorted(secondary.state_constants) or 'no'} fitted "
                f"constants, the primary's model.states_fit names {list(names) or 'none'}; the secondary reads the "
                "primary's state channels, so both fit the same constants"
            )
        return dict(secondary.state_constants)
    if not names:
        return {}
    return calibration.fit(train, st.data.outputs, st.condition, names, log=log)


def _range(columns: list[np.ndarray]) -> tuple[float, float]:
    """(min, max) over the samples of every history's column."""
    return float(min(c.min() for c in columns)), float(max(c.max() for c in columns))


def _span(columns: list[np.ndarray]) -> float:
    """max - min over the samples of every history's column."""
    lo, hi = _range(columns)
    return hi - lo


def _check_secondary(secondary: ROM, st: typed.Settings, strat) -> None:
    """ConfigError unless the secondary ROM of a fused model can run on the primary's samples."""
    mc, dt, outputs = st.model, float(st.data.dt_s), st.data.outputs
    if (secondary.time_base, secondary.dt_s) != (mc.time_base, dt):
        # the secondary runs on the primary's samples: both ROMs must step alike at every Mach
        raise cfgmod.ConfigError(
            f"fusion: the secondary ROM steps {secondary.dt_s:g} s at its reference ({secondary.time_base} time "
            f"base), the primary {dt:g} s ({mc.time_base}); the time base and data.dt_s must match"
        )
    if (secondary.inputs, secondary.with_mach) != (mc.inputs, mc.with_mach) or not set(secondary.memory) <= set(
        mc.memory
    ):
        # the secondary reads its columns of the primary's base inputs (rbfnet.fusion)
        raise cfgmod.ConfigError(
            f"fusion: the secondary ROM uses inputs {secondary.inputs!r} (with_mach {secondary.with_mach}, "
            f"memory {list(secondary.memory)}), the primary {mc.inputs!r} (with_mach {mc.with_mach}, "
            f"memory {list(mc.memory)}); the input set and with_mach must match, and the secondary's memory "
            "must be among the primary's"
        )
    if secondary.states not in (None, mc.states):
        raise cfgmod.ConfigError(
            f"fusion: the secondary ROM reads the states of {secondary.states!r}, the primary "
            f"{mc.states or 'none'}; a secondary with states needs a primary with the same (model.states)"
        )
    if strat.residual and tuple(secondary.outputs) != outputs:
        raise cfgmod.ConfigError(
            f"fusion.strategy residual: the secondary ROM predicts {', '.join(secondary.outputs)}, the primary "
            f"{', '.join(outputs)}; a residual needs the same outputs"
        )


def _transfer(secondary: ROM, base_names: tuple[str, ...], outputs: tuple[str, ...], st: typed.Settings, log) -> NARX:
    """A copy of the secondary's network, the start of a warm-started primary; ConfigError when
    the two ROMs do not see the same channels."""
    if secondary.fused:
        raise cfgmod.ConfigError(
            "fusion.strategy warm-start: the secondary ROM is itself fused; warm-start from a plain ROM"
        )
    if secondary.input_names() != base_names or tuple(secondary.outputs) != outputs:
        raise cfgmod.ConfigError(
            f"fusion.strategy warm-start: the primary starts as a copy of the secondary's network, so both take "
            f"the same inputs and outputs; the secondary has {', '.join(secondary.input_names())} -> "
            f"{', '.join(secondary.outputs)}, the primary {', '.join(base_names)} -> {', '.join(outputs)}"
        )
    net = copy.deepcopy(secondary.net)
    mc = st.model
    got = {"n_lags": net.n_lags, "n_centers": net.n_centers, "lead": net.lead, "rbf_lags": net.rbf_lags}
    want = {k: getattr(mc, k) for k in got}
    differ = [
        f"{k} {want[k]} -> {v}" for k, v in got.items() if want[k] != v and not (k == "rbf_lags" and want[k] is None)
    ]
    if differ:
        log(f"fusion: warm-start takes the secondary's network: {'; '.join(differ)}")
    return net
