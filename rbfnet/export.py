"""Export a trained ROM for simulators: its one-step map and lag buffer as TorchScript or ONNX.

A flight simulator calls the ROM once per ROM time step with the motion state at the new instant
and keeps the ROM's memory (the lag buffers) as one state vector of its own. The exported module
has two methods, both in physical units on the way in and out:

* ``start(motion) -> (loads, state)``: steady flow at the initial motion state (the lag buffers
  filled with it and with the map's fixed point, as :class:`rbfnet.rom.Stepper` does), or
  ``start_from(motion, loads)`` with known trim loads (TorchScript only);
* ``forward(motion, state) -> (loads, state)``: one step.

``motion`` is (B, 6): theta (rad), theta_dot (rad/s), h (m), h_dot (m/s), theta_ddot (rad/s^2),
h_ddot (m/s^2) at the new instant, and for a ROM across Mach numbers (``ROM.across_mach``: a Mach
input trained at several Mach numbers, or a time base whose step depends on M) (B, 7) with the
Mach number M last: the speed V = M a that the inputs are made nondimensional with, the memory
gains and the load scaling follow it at every step, so one export serves the trained Mach range.
The caller steps at ``ROM.dt_at(ROM.at_mach(M))`` and checks the range (``ROM.mach_range``). ``loads`` is (B, p) in the ROM's outputs (CN, Cm). ``state``
is (B, S) and opaque to the caller; its layout, for a plain ROM, is

    state = [ y[k-1], ..., y[k-n]  (n p values, standardised, newest first),
              u[k-1+lead], ..., u[k-n]  ((n + lead) m values, standardised, newest first),
              the physics model's state  (a ROM with model.states only: rbfnet.chain, 15 values) ]

and a fused ROM appends its secondary ROM's state behind its own (a cascade's earlier stages carry
no physics state: the last stage's inputs, the physics model's states among them, are computed once
a step and feed every stage its columns, by channel name, as :meth:`rbfnet.rom.ROM.predict` feeds
them). A ROM with a physics model's
hidden states (``model.states``) carries that model's causal chain in torch (:mod:`rbfnet.chain`),
one flight condition only (a ROM across Mach numbers with states is refused). Input memory channels
(:mod:`rbfnet.inputs`) are input channels like the others: each step continues their lags from
the newest input lag of the state, so they need no state of their own. A free run through ``start``
then ``forward`` once per step equals :meth:`rbfnet.rom.ROM.predict` from steady flow.

TorchScript (``torch.jit.script``, then ``torch.jit.freeze``) keeps the methods in one file. ONNX has one graph per file:
``to_onnx`` writes ``NAME.onnx`` (the step) and ``NAME.start.onnx`` (the steady start, a fixed
number of Newton steps). Neither export checks for divergence: the caller
should stop when the loads stop being finite or leave the training range (``ROM.divergence_bound``).

For simulators that load FMUs, :mod:`rbfnet.fmu` writes the same ROM as an FMI 2.0 co-simulation
unit of native code (``rbfnet export --out rom.fmu``), which stops the run itself at that bound.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from . import chain, fusion
from .atomic import replace, write_bytes
from .inputs import (
    INPUT_SETS,
    effective_channels,
    memory_gains,
    memory_step,
    paper_channels,
    schedule_terms,
    semichords,
)
from .narx import FixedPoint
from .rom import ROM
from .similarity import LOAD_SCALING_CODES, TIME_BASE_CODES, rate, scale

__all__ = ["StepModule", "to_torchscript", "to_onnx", "motion_row", "motion_doc", "STATE_DOC", "STATE_DOC_MACH"]

STATE_DOC = "motion (B, 6): theta rad, theta_dot rad/s, h m, h_dot m/s, theta_ddot rad/s^2, h_ddot m/s^2"
#: the motion vector of a ROM across Mach numbers
STATE_DOC_MACH = STATE_DOC.replace("(B, 6)", "(B, 7)") + ", M"


def motion_doc(rom: ROM) -> str:
    """The motion vector the exports of ``rom`` take (:data:`STATE_DOC` or :data:`STATE_DOC_MACH`)."""
    return STATE_DOC_MACH if rom.across_mach else STATE_DOC


_INPUT_CODES = {"effective": 0, "paper": 1}


class StepModule(nn.Module):
    """The ROM's step with explicit state (see the module docstring); scriptable and ONNX-exportable.

    Args:
        rom: a trained ROM (plain or fused); its network is copied.
        start_iterations: Newton steps of the steady start, after 10 plain fixed-point iterations
            (:class:`rbfnet.narx.FixedPoint`, the loaded ROM's solve with a fixed number of
            steps; Newton converges quadratically, 8 steps are ample).
        fed: a cascade's earlier stage, built by the stage after it, which feeds it its columns of
            the base inputs (``_step``, ``_start_at``): no physics chain or state of its own, and
            its own ``start``/``forward`` are not to be called.
        onnx_safe: atan(h_dot / V) from +, *, / and sqrt (:func:`_atan`, ONNX Runtime has no float64
            Atan); False (the TorchScript export) takes ``torch.atan``: the same angle to
            round-off, in one op a step instead of about 40.
    """

    def __init__(self, rom: ROM, start_iterations: int = 8, fed: bool = False, onnx_safe: bool = True):
        super().__init__()
        import copy

        if rom.states is not None and rom.across_mach:
            raise ValueError(
                f"the TorchScript and ONNX export: a ROM across Mach numbers that reads the {rom.states!r} model's "
                "states (model.states) is not exported (the model's constants would follow M at every step)"
            )

        net = copy.deepcopy(rom.net).cpu()
        net.requires_grad_(False)  # inference only
        self.net = net
        dt = net.head.weight.dtype
        self.n, self.p, self.lead, self.m = net.n_lags, net.n_out, net.lead, net.n_in
        self.iterations = int(start_iterations)
        self.steady = FixedPoint(net, self.n, self.p, self.iterations)  # the same net: no copy
        c = rom.condition
        self.V, self.chord, self.pivot, self.mach = c.velocity_mps, c.chord_m, c.pivot_xc, c.mach
        self.sound = c.speed_of_sound_mps
        self.code = _INPUT_CODES[rom.inputs]
        self.onnx_safe = bool(onnx_safe)
        self.with_mach = bool(rom.with_mach)
        # M in the motion vector: a ROM across Mach numbers (one of one condition holds M_ref)
        self.mach_in = bool(rom.across_mach)
        self.n_motion = 7 if self.mach_in else 6
        # with a Mach input the memory gains follow the step at M: e_j = exp(-ds(M) / tau_j), ds the
        # semichords of one ROM step there (rbfnet.similarity: dt(M) = dt_s rate(ref) / rate(M))
        self.dt_s = float(rom.dt_s)
        self.base_code = TIME_BASE_CODES[rom.time_base]
        self.beta2_ref = 1.0 - c.mach * c.mach
        self.rate_ref = float(rate(self.base_code, c.velocity_mps, c.chord_m, self.beta2_ref))
        # the network's loads are f(M) / f(M_ref) times the physical ones (rbfnet.similarity.scale)
        self.scaling = LOAD_SCALING_CODES[rom.load_scaling]
        self.scale_ref = float(scale(self.scaling, self.beta2_ref))
        self.mach_order = int(rom.mach_order)
        self.register_buffer("inv_tau", torch.tensor([1.0 / float(t) for t in rom.memory], dtype=dt))
        # input memory (rbfnet.inputs): a_j[k] = e_j a_j[k-1] + (1 - e_j) angle[k], its previous
        # value read back from the newest input lag of the state (columns m_set ... m_set + J)
        self.m_set = len(INPUT_SETS[rom.inputs][0])
        self.n_mem = len(rom.memory)
        self.register_buffer("mem_gain", torch.tensor(memory_gains(rom.memory, rom.dt_s, c), dtype=dt))
        self.register_buffer("u_mean", torch.tensor(rom.u_norm.mean, dtype=dt))
        self.register_buffer("u_std", torch.tensor(rom.u_norm.std, dtype=dt))
        self.register_buffer("y_mean", torch.tensor(rom.y_norm.mean, dtype=dt))
        self.register_buffer("y_std", torch.tensor(rom.y_norm.std, dtype=dt))
        self.fused = rom.secondary is not None
        self.residual = bool(rom.residual)  # loads = y~ + the network's d (fusion.strategy residual)
        # TorchScript needs an attribute of one type: a plain ROM carries an unused stand-in. A
        # cascade's earlier stages are fed their columns of this stage's base inputs by channel
        # name, as ROM.predict feeds them: the input formula and the physics chain run once a step
        self.low = (
            StepModule(rom.secondary, start_iterations, fed=True, onnx_safe=onnx_safe) if self.fused else _NoSecondary()
        )
        cols = fusion.columns(rom.base_names(), rom.secondary.base_names()) if self.fused else []
        self.register_buffer("low_cols", torch.tensor(cols, dtype=torch.long))
        # a physics model's hidden states (model.states): its chain in torch, its memory in the
        # state (a fed stage has neither: it reads the states among its inputs)
        self.has_states = rom.states is not None and not fed
        self.physics = (
            chain.step_module(rom.states, c, rom.dt_s, rom.state_constants) if self.has_states else _NoStates()
        )
        self.n_physics = chain.STATE_SIZE if self.has_states else 0
        self.own = self.n * self.p + (self.n + self.lead) * self.m + self.n_physics
        self.state_size = self.own + (self.low.state_size if self.fused else 0)

    def _base(
        self, motion: torch.Tensor, u_prev: torch.Tensor, steady: bool, physics: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, 6) motion -> (B, m0) physical inputs (rbfnet.inputs, in torch), with the physics
        model's next state (B, n_physics); ``u_prev`` (B, m) the previous standardised input (its
        memory channels continue) and ``physics`` (B, n_physics) the physics model's state, both
        unused when ``steady``."""
        th, thd, h, hd, thdd, hdd = (motion[:, 0], motion[:, 1], motion[:, 2], motion[:, 3], motion[:, 4], motion[:, 5])
        ch = self.chord
        # (B,) speed: the ROM's, or M a of each row's Mach number (column 6)
        V = motion[:, 6] * self.sound if self.mach_in else torch.full_like(th, self.V)
        # (B,) atan(h_dot / V), rad: read by the effective set and the physics chain
        atan_hv = _atan(hd / V) if self.onnx_safe else torch.atan(hd / V)
        if self.code == 0:  # the formulas of rbfnet.inputs
            a, a_dot, q = effective_channels(th, thd, thdd, hd, hdd, atan_hv, V, ch, self.pivot)
            u = torch.stack([a, a_dot, q], dim=-1)
        else:
            th_, q, h_c, hd_v = paper_channels(th, thd, h, hd, V, ch)
            u = torch.stack([th_, q, h_c, hd_v], dim=-1)
        own = u  # (B, m_set)
        if self.n_mem > 0:
            angle = u[:, :1]  # (B, 1)
            if steady:
                mem = angle.expand(angle.shape[0], self.n_mem)
            else:
                j0, j1 = self.m_set, self.m_set + self.n_mem
                prev = u_prev[:, j0:j1] * self.u_std[j0:j1] + self.u_mean[j0:j1]  # (B, J) physical
                gain = self.mem_gain
                if self.mach_in:
                    gain = torch.exp(-self._semichords(motion[:, 6]).unsqueeze(1) * self.inv_tau)  # (B, J)
                mem = memory_step(prev, angle, gain)
            u = torch.cat([u, mem], dim=-1)
        if self.has_states:  # after the memory, as rbfnet.inputs.compute places them
            if steady:
                st, physics = self.physics.start(motion, atan_hv)
            else:
                st, physics = self.physics(motion, atan_hv, physics)
            u = torch.cat([u, st], dim=-1)
        if self.mach_order > 0:
            d = motion[:, 6:7] - self.mach  # (B, 1): M - M_ref
            u = torch.cat([u] + schedule_terms(own, d, self.mach_order), dim=-1)  # the set's channels x (M - M_ref)^j
        if self.with_mach:
            u = torch.cat([u, motion[:, 6:7] if self.mach_in else torch.full_like(u[:, :1], self.mach)], dim=-1)
        return u, physics

    def _semichords(self, mach: torch.Tensor) -> torch.Tensor:
        """(B,) Mach numbers -> (B,) semichords 2 V dt(M) / c of one ROM step at each, with
        dt(M) = dt_s rate(ref) / rate(M) (:func:`rbfnet.similarity.step`, its rates)."""
        v = mach * self.sound  # (B,) m/s
        dt = self.dt_s * self.rate_ref / rate(self.base_code, v, self.chord, 1.0 - mach * mach)  # (B,) s
        return semichords(v, dt, self.chord)

    def _factor(self, motion: torch.Tensor) -> torch.Tensor:
        """(B, 1) f(M) / f(M_ref) of the load scaling (rbfnet.similarity): ones without one."""
        if self.scaling == 0:
            return motion.new_ones(motion.shape[0], 1)
        m = motion[:, 6:7]
        return scale(self.scaling, 1.0 - m * m) / self.scale_ref

    @torch.jit.export
    def start(self, motion: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Steady flow at ``motion`` (B, 6), loads at the map's fixed point: loads (B, p), state (B, S)."""
        u, physics = self._base(motion, motion, True, motion.new_zeros(motion.shape[0], 0))
        return self._start_at(motion, u, None, physics)

    @torch.jit.export
    def start_from(self, motion: torch.Tensor, loads: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Steady flow at ``motion`` (B, 6) with known initial (trim) loads (B, p), as ``y0`` of
        :meth:`rbfnet.rom.ROM.predict`: loads (B, p), state (B, S)."""
        u, physics = self._base(motion, motion, True, motion.new_zeros(motion.shape[0], 0))
        return self._start_at(motion, u, loads, physics)

    def _start_at(
        self, motion: torch.Tensor, u: torch.Tensor, loads: torch.Tensor | None, physics: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The steady start from this stage's physical base inputs u (B, m0) and the physics
        model's started state (B, n_physics); the earlier stages first, on their columns of u."""
        low_state = motion.new_zeros(motion.shape[0], 0)
        low_y = motion.new_zeros(motion.shape[0], 0)
        if self.fused:
            low_y, low_state = self.low._start_at(motion, torch.index_select(u, 1, self.low_cols), None, low_state)
        us = (torch.cat([u, low_y], dim=-1) - self.u_mean) / self.u_std  # (B, m)
        u_hist = us.repeat(1, self.n + self.lead)  # (B, (n + lead) m), all u[0]
        if loads is None:
            y = self._steady(u_hist)
        elif self.residual:
            y = ((loads - low_y) * self._factor(motion) - self.y_mean) / self.y_std
        else:
            y = (loads * self._factor(motion) - self.y_mean) / self.y_std
        state = torch.cat([y.repeat(1, self.n), u_hist, physics, low_state], dim=-1)
        return self._loads(y, low_y, motion), state

    def _loads(self, y: torch.Tensor, low_y: torch.Tensor, motion: torch.Tensor) -> torch.Tensor:
        """Physical loads from the network's standardised outputs y (B, p): y~ + d when residual."""
        out = (y * self.y_std + self.y_mean) / self._factor(motion)
        if self.residual:
            out = out + low_y
        return out

    def _steady(self, u_hist: torch.Tensor) -> torch.Tensor:
        """The fixed point y* = F(y*), F(y) = step([y, ..., y], u_hist), for u_hist (B, (n + lead) m):
        the loaded ROM's solve (:class:`rbfnet.narx.FixedPoint`), its steps fixed."""
        return self.steady(u_hist)

    def forward(self, motion: torch.Tensor, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One ROM step: motion (B, 6) at the new instant k, state (B, S) -> loads (B, p), state."""
        nu = self.n * self.p + (self.n + self.lead) * self.m
        u_prev = state[:, self.n * self.p : self.n * self.p + self.m]  # u[k-1], the newest input of the state
        physics = state[:, nu : self.own]  # the physics model's state (model.states), (B, 0) without
        u, physics = self._base(motion, u_prev, False, physics)
        return self._step(motion, u, state, physics)

    def _step(
        self, motion: torch.Tensor, u: torch.Tensor, state: torch.Tensor, physics: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One step from this stage's physical base inputs u (B, m0) at instant k, its state and the
        physics model's next state; the earlier stages first, on their columns of u."""
        ny = self.n * self.p
        nu = ny + (self.n + self.lead) * self.m
        y_hist = state[:, :ny]  # y[k-1], ..., y[k-n]
        u_hist = state[:, ny:nu]  # u[k-1+lead], ..., u[k-n]
        low_state = state[:, self.own :]
        low_y = motion.new_zeros(motion.shape[0], 0)
        if self.fused:
            low_y, low_state = self.low._step(
                motion, torch.index_select(u, 1, self.low_cols), low_state, motion.new_zeros(motion.shape[0], 0)
            )
        us = (torch.cat([u, low_y], dim=-1) - self.u_mean) / self.u_std  # (B, m)
        if self.lead == 1:
            # x_k sees u[k] (the new input) .. u[k-n]: shift it in first
            u_hist = torch.cat([us, u_hist[:, : -self.m]], dim=-1)
            y = self.net(torch.cat([y_hist, u_hist], dim=-1))
        else:
            y = self.net(torch.cat([y_hist, u_hist], dim=-1))
            u_hist = torch.cat([us, u_hist[:, : -self.m]], dim=-1)
        y_hist = torch.cat([y, y_hist[:, : -self.p]], dim=-1)
        return self._loads(y, low_y, motion), torch.cat([y_hist, u_hist, physics, low_state], dim=-1)


def _atan(x: torch.Tensor) -> torch.Tensor:
    """atan from +, *, / and sqrt only (ONNX Runtime has no float64 Atan): three argument halvings,
    atan(x) = 2 atan(x / (1 + sqrt(1 + x^2))), bring |z| below tan(pi/16 / 2) ~ 0.0985 for any x;
    the odd Taylor series to z^19 is then exact to ~1e-21."""
    z = x
    for _ in range(3):
        z = z / (1.0 + torch.sqrt(1.0 + z * z))
    z2 = z * z
    s = torch.zeros_like(z)
    for j in range(9, -1, -1):  # Horner: sum_j (-1)^j z^(2j+1) / (2j+1)
        s = s * z2 + ((-1.0) ** j) / (2 * j + 1)
    return 8.0 * z * s


class _NoStates(nn.Module):
    """Stand-in for the physics model of a ROM without states (never called)."""

    @torch.jit.export
    def start(self, motion: torch.Tensor, atan_hv: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return motion.new_zeros(motion.shape[0], 0), motion.new_zeros(motion.shape[0], 0)

    def forward(
        self, motion: torch.Tensor, atan_hv: torch.Tensor, state: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return motion.new_zeros(motion.shape[0], 0), state


class _NoSecondary(nn.Module):
    """Stand-in for the secondary of a plain ROM (never called)."""

    state_size: int = 0

    @torch.jit.export
    def start(self, motion: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return motion.new_zeros(motion.shape[0], 0), motion.new_zeros(motion.shape[0], 0)

    def forward(self, motion: torch.Tensor, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return motion.new_zeros(motion.shape[0], 0), state

    def _start_at(
        self, motion: torch.Tensor, u: torch.Tensor, loads: torch.Tensor | None, physics: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return motion.new_zeros(motion.shape[0], 0), physics

    def _step(
        self, motion: torch.Tensor, u: torch.Tensor, state: torch.Tensor, physics: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return motion.new_zeros(motion.shape[0], 0), state


class _Start(nn.Module):
    """``StepModule.start`` as a forward method (one ONNX graph per method)."""

    def __init__(self, inner: StepModule):
        super().__init__()
        self.inner = inner

    def forward(self, motion: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.inner.start(motion)


def _metadata(rom: ROM, module: StepModule) -> dict[str, str]:
    return {
        "rbfnet_outputs": ",".join(rom.outputs),
        "rbfnet_dt_s": repr(rom.dt_s),
        "rbfnet_state_size": str(module.state_size),
        "rbfnet_motion": motion_doc(rom),
        # a ROM across Mach numbers steps dt_s at the reference Mach number, rbfnet.similarity.step elsewhere
        "rbfnet_time_base": rom.time_base,
        "rbfnet_reference_mach": repr(rom.condition.mach),
    }


def to_torchscript(rom: ROM, path: str | Path, start_iterations: int = 8) -> Path:
    """Write ``rom`` as a TorchScript module (``torch.jit.load(path)``; methods ``start``,
    ``start_from`` and ``forward``); the time step, outputs and state size ride along as extra
    files. Frozen (``torch.jit.freeze``: the weights and constants folded into the graphs, which
    makes a step call faster, most for a ROM with the B-L chain's many small ops). Written atomically."""
    scripted = torch.jit.script(StepModule(rom, start_iterations, onnx_safe=False).eval())
    extra = {k: v.encode() for k, v in _metadata(rom, scripted).items()}
    module = torch.jit.freeze(scripted, preserved_attrs=["start", "start_from"])
    return replace(path, lambda fh: torch.jit.save(module, fh, _extra_files=extra), binary=True)


def to_onnx(
    rom: ROM, path: str | Path, start_iterations: int = 8, opset: int = 17, dtype: str = "float64"
) -> tuple[Path, Path]:
    """Write the step as ``path`` and the steady start as ``path`` with ``.start.onnx``; batch
    size is dynamic, the state dimension fixed and named ``state_dim``. ``dtype`` "float32" writes
    both in single precision (every input, output and weight; for runtimes and accelerators
    without float64); a free run then differs from the float64 one by float32 rounding amplified
    by the loop (``tests/test_export.py`` measures it). Needs the ``onnx`` extra
    (``pip install rbfnet[onnx]``)."""
    try:
        import onnx  # noqa: F401
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("ONNX export needs the onnx package: pip install 'rbfnet[onnx]'") from None
    if dtype not in ("float64", "float32"):
        raise ValueError(f"dtype must be 'float64' or 'float32', got {dtype!r}")
    path = Path(path)
    start_path = path.with_name(path.name.removesuffix(".onnx") + ".start.onnx")
    module = StepModule(rom, start_iterations).eval()
    if dtype == "float32":
        module = module.to(torch.float32)
    dt = module.y_mean.dtype
    motion = torch.zeros(2, module.n_motion, dtype=dt)
    if module.mach_in:
        motion[:, 6] = module.mach  # a real Mach number: V = 0 would divide by zero in the trace
    state = torch.zeros(2, module.state_size, dtype=dt)

    batch = {0: "batch"}
    _export(
        module,
        (motion, state),
        path,
        ["motion", "state"],
        ["loads", "next_state"],
        {"motion": batch, "state": batch, "loads": batch, "next_state": batch},
        opset,
        _metadata(rom, module),
        {"state": module.state_size, "next_state": module.state_size},
    )
    # scripted, so that the fixed-point loop becomes one ONNX Loop instead of being unrolled
    _export(
        torch.jit.script(_Start(module)),
        (motion,),
        start_path,
        ["motion"],
        ["loads", "state"],
        {"motion": batch, "loads": batch, "state": batch},
        opset,
        _metadata(rom, module),
        {"state": module.state_size},
    )
    return path, start_path


def _export(module, args, path: Path, names_in, names_out, axes, opset: int, meta: dict, state: dict) -> None:
    import io
    import warnings

    import onnx  # optional dependency (rbfnet[onnx]): imported only when exporting to ONNX

    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tracer notes on the unrolled start loop
        torch.onnx.export(
            module,
            args,
            buf,
            input_names=names_in,
            output_names=names_out,
            dynamic_axes=axes,
            opset_version=opset,
            dynamo=False,
        )
    model = onnx.load_from_string(buf.getvalue())
    # the state's width is fixed: say so (the exporter names what it infers, e.g. Concatstate_dim_1)
    for value in [*model.graph.input, *model.graph.output]:
        if value.name in state:
            dim = value.type.tensor_type.shape.dim[1]
            dim.Clear()
            dim.dim_value = int(state[value.name])
            dim.denotation = "state_dim"
    for k, v in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    write_bytes(path, model.SerializeToString())


def motion_row(
    theta: float,
    theta_dot: float,
    h: float = 0.0,
    h_dot: float = 0.0,
    theta_ddot: float = 0.0,
    h_ddot: float = 0.0,
    dtype: torch.dtype = torch.float64,
    mach: float | None = None,
) -> torch.Tensor:
    """One motion state as the (1, 6) tensor the exported modules take (SI units, radians), or
    (1, 7) with the Mach number ``mach`` last for a ROM across Mach numbers (``ROM.across_mach``)."""
    row = [theta, theta_dot, h, h_dot, theta_ddot, h_ddot] + ([] if mach is None else [mach])
    return torch.tensor([row], dtype=dtype)
