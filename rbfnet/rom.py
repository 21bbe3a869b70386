"""A trained reduced-order model: motions in, free-run loads out.

:class:`ROM` wraps the network (:class:`rbfnet.narx.NARX`) with what it needs to meet the world:
the input set, the normalisers, the time step, and for a fused model (Eqs. 5-7) the secondary ROM
whose predictions y~ join the inputs. At prediction the secondary rolls out first, so no cheap
simulation is needed.

>>> rom = rbfnet.load("runs/quickstart/best.pt")
>>> frames = rom.predict(["harmonic-pitch:amp_deg=5,freq_hz=2.5,duration_s=3"])   # DataFrames
>>> sim = rom.stepper(); y = sim.step(theta=0.01, theta_dot=0.2, h=0.0, h_dot=0.0)  # one step

Free runs start from steady flow at the motion's initial state, as the training data do: the past
is taken as steady at the first input, with the initial loads ``y0`` when they are known (the
trim loads, from a steady solution or the static polar), else the map's own fixed point there.
``start="rest"`` instead puts a rest sample in front of a moving first sample (the airfoil at
rest until t = 0, for data simulated with an impulsive start).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import torch

from . import chain, fusion, native, similarity
from . import inputs as inp
from . import maneuvers as mv
from .aero import states as aero_states
from .conditions import Condition
from .data.history import DataError, History
from .data.normalizer import Normalizer
from .narx import NARX, RolloutDiverged
from .sequences import Sequences, prepare

__all__ = ["ROM", "Stepper", "PredictionDiverged"]

_ANGLES = ("alpha_e", "theta")  # input channels in radians, reported in degrees


class PredictionDiverged(RuntimeError):
    """A free-running prediction left the bound derived from the training data."""


class ROM:
    """A trained ROM.

    Attributes:
        net: the NARX network (standardised units).
        u_norm, y_norm: input and output normalisers (inputs include y~ for a fused ROM).
        inputs: name of the input set (:mod:`rbfnet.inputs`); ``with_mach`` appends M.
        memory: time constants (semichords) of the input memory channels (:mod:`rbfnet.inputs`).
        states: the physics model whose hidden states are input channels (:mod:`rbfnet.aero.states`),
            or None.
        state_constants: that model's constants where they differ from its published table
            (:class:`rbfnet.aero.beddoes.Params` field -> value, radians and semichords; fitted on
            the training loads by ``model.states_fit``), empty for the table as printed.
        outputs: output channel names, e.g. ("CN", "Cm").
        dt_s: the ROM's time step (s) at its reference condition; at another, :meth:`dt_at`.
        condition: the flight condition of the training data (default for predictions); for a
            ROM across Mach numbers the reference condition of its time base and load scaling.
        time_base, load_scaling, mach_order: a ROM across Mach numbers (:mod:`rbfnet.similarity`,
            :mod:`rbfnet.inputs`): what one step is at another Mach number, the scaling of the
            loads the network learns, the order of the Mach-scheduled input channels.
        secondary: the low-fidelity ROM of a fused model, else None.
        strategy: how a fused ROM uses the secondary's prediction y~ (:data:`rbfnet.fusion.STRATEGIES`):
            "inputs" (y~ joins the inputs) or "residual" (the network predicts y - y~ from the same inputs).
        envelope: training range of each output (max - min), for NRMSE and divergence bounds.
        input_range: per input channel (min, max) over the training data (for range warnings).
        config: the resolved training config (plain dict).
    """

    def __init__(
        self,
        net: NARX,
        u_norm: Normalizer,
        y_norm: Normalizer,
        inputs: str,
        outputs,
        dt_s: float,
        condition: Condition,
        with_mach: bool = False,
        secondary: ROM | None = None,
        envelope: dict | None = None,
        input_range: dict | None = None,
        config: dict | None = None,
        memory=(),
        strategy: str = "inputs",
        time_base: str = "physical",
        load_scaling: str = "none",
        mach_order: int = 0,
        states: str | None = None,
        state_constants: dict | None = None,
    ):
        inp.check_states(states)
        if state_constants and states is None:
            raise ValueError("a ROM's state_constants need a state model (states)")
        if strategy not in ("inputs", "residual"):
            raise ValueError(f"a ROM's fusion strategy is 'inputs' or 'residual', got {strategy!r}")
        similarity.check("time_base", time_base)
        similarity.check("load_scaling", load_scaling)
        if (load_scaling, int(mach_order)) != ("none", 0) and not with_mach:
            raise ValueError("a ROM with a load scaling or Mach-scheduled inputs needs with_mach (M is read from them)")
        self.time_base, self.load_scaling, self.mach_order = time_base, load_scaling, int(mach_order)
        self.net = net
        self.strategy = strategy
        self.memory = tuple(float(t) for t in memory)
        self.states = states
        # overrides of the state model's published constants (fitted: model.states_fit)
        self.state_constants = {str(k): float(v) for k, v in (state_constants or {}).items()}
        self.u_norm, self.y_norm = u_norm, y_norm
        self.inputs, self.with_mach = inputs, with_mach
        self.outputs = tuple(outputs)
        self.dt_s = float(dt_s)
        self.condition = condition
        self.secondary = secondary
        self.envelope = dict(envelope or {})
        self.input_range = dict(input_range or {})
        self.config = config or {}

    # -- properties ---------------------------------------------------------------------------
    @property
    def fused(self) -> bool:
        return self.secondary is not None

    @property
    def residual(self) -> bool:
        """The network predicts d = y - y~ and the loads are y~ + d (``fusion.strategy: residual``)."""
        return self.secondary is not None and self.strategy == "residual"

    @property
    def n_lags(self) -> int:
        return self.net.n_lags

    @property
    def device(self) -> torch.device:
        return self.net.rbf.centers.device

    @property
    def dtype(self) -> torch.dtype:
        return self.net.rbf.centers.dtype

    def base_names(self) -> tuple[str, ...]:
        """Channel names of the base inputs: the input set, its memory channels, the states, M."""
        return inp.names(self.inputs, self.with_mach, self.memory, self.mach_order, self.states)

    def stages(self) -> list[ROM]:
        """This ROM, its secondary, the secondary's secondary ...: index 0 is this one (a cascade's
        last stage), the last the first stage, which has no secondary."""
        out = [self]
        while out[-1].secondary is not None:
            out.append(out[-1].secondary)
        return out

    def dt_at(self, condition: Condition) -> float:
        """The ROM step (s) at ``condition``: ``dt_s`` at the reference condition, the same amount
        of the time base's time elsewhere (:func:`rbfnet.similarity.step`)."""
        return similarity.step(self.time_base, self.dt_s, self.condition, condition)

    def load_factor(self, mach: float) -> float:
        """The network's loads are this times the physical ones at Mach ``mach`` (:mod:`rbfnet.similarity`)."""
        return similarity.load_factor(self.load_scaling, mach, self.condition.mach)

    def input_names(self) -> tuple[str, ...]:
        """Channel names of the map's inputs: the base inputs, then y~ of a fused ROM."""
        return fusion.input_names(self.base_names(), self.secondary)

    def to(self, device) -> ROM:
        self.net.to(device)
        if self.secondary is not None:
            self.secondary.to(device)
        return self

    # -- inputs -------------------------------------------------------------------------------
    def _motion(self, item, condition: Condition) -> mv.Motion:
        """A Motion sampled at the ROM step (at ``condition``) from a spec, maneuver, Motion, History or DataFrame."""
        dt = self.dt_at(condition)
        if isinstance(item, str) or isinstance(item, mv.Maneuver):
            man = mv.parse(item, condition) if isinstance(item, str) else item
            return man.sample(dt, name=getattr(man, "kind", "motion"))
        if isinstance(item, pd.DataFrame):
            item = History(item, {})
        if isinstance(item, History):
            if not math.isclose(item.dt, dt, rel_tol=1e-6):
                item = item.resample(dt)
            return item.motion()
        if isinstance(item, mv.Motion):
            if len(item) > 1 and not math.isclose(item.dt, dt, rel_tol=1e-6):
                from scipy.interpolate import CubicSpline

                tn = np.arange(int(math.floor(item.t[-1] / dt + 1e-9)) + 1) * dt
                th = CubicSpline(item.t, item.theta)(tn)
                h = CubicSpline(item.t, item.h)(tn)
                return mv.Motion.from_samples(tn, th, h, name=item.name, spec=item.spec)
            return item
        raise TypeError(
            f"cannot predict from {type(item).__name__}; give a spec, Maneuver, Motion, History or DataFrame"
        )

    def base_inputs(self, motion: mv.Motion, condition: Condition) -> np.ndarray:
        """(time, m0) physical inputs of the input set (without y~)."""
        return inp.compute(
            self.inputs,
            motion,
            condition,
            self.with_mach,
            self.memory,
            self.dt_at(condition),
            self.mach_order,
            self.condition.mach,
            self.state_columns(motion, condition),
        )

    def state_columns(self, motion: mv.Motion, condition: Condition) -> np.ndarray | None:
        """(time, k) hidden states of the ROM's physics model on ``motion`` (None without one)."""
        if self.states is None:
            return None
        # the compiled chain where it builds (rbfnet.chain.native: the same states to round-off)
        fast = chain.native(self.states, motion, condition, self.state_constants)
        if fast is not None:
            return fast
        return aero_states.compute(self.states, motion, condition, self.state_constants)

    def sequences(self, histories: list[History]) -> Sequences:
        """Input and output arrays of histories with this ROM's input channels, each history
        resampled to the ROM step (at its own condition) first if it has another (the memory lags
        are per ROM step); the outputs are the physical loads."""
        at_step = []
        for h in histories:
            dt = self.dt_at(h.condition(**self.condition.to_dict()) if h.meta else self.condition)
            at_step.append(h if math.isclose(h.dt, dt, rel_tol=1e-6) else h.resample(dt))
        return prepare(
            at_step,
            self.inputs,
            self.with_mach,
            self.outputs,
            self.condition,
            self.memory,
            self.dt_s,
            self.time_base,
            self.mach_order,
            self.state_columns,  # None for each history of a ROM without states
        )

    def check_length(self, n_samples: int, where: str) -> None:
        """Refuse a motion of fewer than ``n_lags + 1`` samples at the ROM step (DataError naming ``where``)."""
        if n_samples < self.n_lags + 1:
            raise DataError(
                where,
                f"{n_samples} samples at the ROM step {self.dt_s:g} s, fewer than the lag order + 1 "
                f"({self.n_lags + 1}) that a prediction needs",
            )

    def range_report(self, u: np.ndarray, name: str = "motion", only: str | None = None) -> str | None:
        """One message naming the input channels that leave the training range, and by how much
        (angles in degrees, the rest in their nondimensional units); None when all stay inside
        (within 5 % of each channel's span; the Mach number within 0.01 of a single trained Mach).
        ``u`` is (time, m0) of all base inputs, or (time, 1) of the one channel ``only``."""
        parts = []
        for j, ch in enumerate(self.base_names() if only is None else (only,)):
            if ch not in self.input_range or "*dM" in ch:
                continue  # the Mach-scheduled channels leave with the motion or M, reported as such
            if ch == "mach":
                # a span of zero (one trained Mach) would flag any rounding: M itself is exact
                lo, hi = self.input_range[ch]
                worst = max(lo - u[:, j].min(), u[:, j].max() - hi)
                if worst > max(0.05 * (hi - lo), 0.01):
                    parts.append(
                        f"M = {u[:, j].min() if lo - u[:, j].min() >= worst else u[:, j].max():g} is outside the "
                        f"trained Mach range [{lo:g}, {hi:g}]"
                    )
                continue
            lo, hi = self.input_range[ch]
            span = max(hi - lo, 1e-12)
            below, above = lo - u[:, j].min(), u[:, j].max() - hi
            worst = max(below, above)
            if worst > 0.05 * span:
                side = "below" if below >= above else "above"
                k, unit = (math.degrees(1.0), " deg") if ch.split("_mem")[0] in _ANGLES else (1.0, "")
                parts.append(
                    f"{ch} goes {k * worst:.3g}{unit} {side} [{k * lo:.3g}, {k * hi:.3g}]{unit} "
                    f"({100 * worst / span:.0f}% of its span)"
                )
        return f"{name}: outside the training range: " + "; ".join(parts) if parts else None

    # -- prediction ---------------------------------------------------------------------------
    @torch.no_grad()
    def predict_histories(
        self,
        named: list[tuple[str, object]],
        condition: Condition | None = None,
        y0=None,
        start: str = "steady",
        source: str = "rbfnet predict",
    ) -> list[History]:
        """:meth:`predict` of named motions as time histories, the file format's header filled.

        Args:
            named: (name, motion) pairs, a motion as :meth:`predict` takes it (a History's header
                condition wins over ``condition``).
            condition, y0, start: as in :meth:`predict`.
            source: the header's ``source`` (the command that made the predictions).

        Returns:
            one History per motion, in order: its loads at the ROM step of its condition, with
            ``fidelity: rom``, the condition, ``dt_s`` and, for a maneuver, its spec.
        """
        frames = self.predict([it for _, it in named], condition, y0=y0, start=start)
        base = condition or self.condition
        out = []
        for (name, it), df in zip(named, frames):
            c = it.condition() if isinstance(it, History) and "mach" in it.meta else base
            meta = {"name": name, **c.metadata(), "dt_s": self.dt_at(c), "fidelity": "rom", "source": source}
            if isinstance(it, mv.Maneuver):
                meta["maneuver"] = it.spec
            out.append(History(df, meta))
        return out

    def predict_inputs(
        self,
        u_base: list[np.ndarray],
        y0: list[np.ndarray] | None = None,
        y_low: list[np.ndarray] | None = None,
        check: bool = True,
    ) -> list[np.ndarray]:
        """Free runs from physical base inputs.

        Args:
            u_base: per motion a (time, m0) array at the ROM step.
            y0: per motion the initial steady outputs (p,) in physical units; default: the map's
                fixed point at the first input.
            y_low: for a fused ROM, real low-fidelity histories (time, p) to use instead of the
                secondary's rollout.
            check: stop a prediction that leaves the training-derived bound (PredictionDiverged).

        Returns:
            per motion a (time, p) array of outputs in physical units.
        """
        low = None
        if self.fused:
            low = fusion.low_fidelity(self.secondary, u_base, y_low, check, self.base_names())
            u_full = fusion.augment(u_base, low)
        else:
            u_full = list(u_base)
        lengths = [len(u) for u in u_full]
        # the network's loads are f(M) / f(M_ref) times the physical ones, M from the Mach channel
        # (the last base input) of each motion (rbfnet.similarity; 1 without a load scaling)
        # (without a scaling the factor is 1 whatever that column holds)
        fac = np.array([self.load_factor(u[0, -1]) for u in u_base])
        T = max(lengths)
        B = len(u_full)
        m = u_full[0].shape[1]
        ub = np.empty((B, T, m))
        for b, u in enumerate(u_full):
            ub[b, : len(u)] = u
            ub[b, len(u) :] = u[-1]  # hold the last input past the end (cut below)
        start = None
        if y0 is not None:
            y0 = np.stack([np.asarray(y, dtype=float).reshape(-1) for y in y0])  # (B, p) loads
            if self.residual:
                y0 = y0 - np.stack([y[0] for y in low])  # the network starts from d[0] = y[0] - y~[0]
            start = self.y_norm(y0 * fac[:, None])
        bound = self.divergence_bound() if check else None
        try:
            if self.device.type == "cpu":
                y = self.net.rollout_fast(self.u_norm(ub), start, bound=bound)
            else:
                dev, dt = self.device, self.dtype
                u_std = torch.as_tensor(self.u_norm(ub), device=dev, dtype=dt)
                st = None if start is None else torch.as_tensor(start, device=dev, dtype=dt)
                y = self.net.rollout(u_std, None, bound=bound, y0=st).cpu().numpy()
        except RolloutDiverged as exc:
            raise PredictionDiverged(
                f"prediction diverged at step {exc.step} (t = {exc.step * self.dt_s:.4g} s): the free run left "
                f"{bound:g} standard deviations of the training loads; the motion is probably outside the training range"
            ) from None
        out = self.y_norm.inverse(y)
        return [
            fusion.total(out[b, :n] / fac[b], low[b] if low else None, self.residual) for b, n in enumerate(lengths)
        ]

    def predict_tensor(self, u: torch.Tensor, y0: torch.Tensor | None = None, lengths=None) -> torch.Tensor:
        """Batched free runs on tensors: physical base inputs (B, T, m0) -> outputs (B, T, p).

        ``y0`` (B, p) gives the initial steady loads; ``lengths`` (B,) the valid steps of each row
        (outputs past them repeat the last valid one). No gradients flow (inference).
        """
        arr = u.detach().cpu().double().numpy()
        L = [int(n) for n in (lengths if lengths is not None else [arr.shape[1]] * arr.shape[0])]
        starts = None if y0 is None else list(y0.detach().cpu().double().numpy())
        ys = self.predict_inputs([a[:n] for a, n in zip(arr, L)], y0=starts)
        out = np.stack([np.concatenate([y, np.repeat(y[-1:], arr.shape[1] - len(y), 0)]) for y in ys])
        return torch.as_tensor(out, dtype=u.dtype, device=u.device)

    def divergence_bound(self) -> float:
        """|y| bound in standardised units: 10 training envelopes around the mean."""
        if not self.envelope:
            return 50.0
        env = np.array([self.envelope.get(o, 1.0) for o in self.outputs])
        return float(10.0 * (env / self.y_norm.std).max())

    def mach_mismatch(self, condition: Condition, where: str) -> str | None:
        """A warning text when ``condition`` is at another Mach number than this ROM knows (it was
        trained at one Mach number and has no Mach input: its loads are that Mach number's)."""
        if self.with_mach or abs(condition.mach - self.condition.mach) <= 0.01:
            return None
        return (
            f"{where}: M = {condition.mach:g}, but the ROM was trained at M = {self.condition.mach:g} without a Mach "
            f"input; its loads are those of M = {self.condition.mach:g}"
        )

    def at_mach(self, mach: float | None) -> Condition:
        """The training condition at Mach ``mach`` (speed V = M a; chord, pivot and speed of sound
        kept): the condition a multi-condition ROM (``with_mach``) predicts at. None: unchanged."""
        if mach is None:
            return self.condition
        return Condition(**{**self.condition.to_dict(), "mach": float(mach)})

    @property
    def across_mach(self) -> bool:
        """A ROM across Mach numbers: a Mach input trained at more than one Mach number, or any of
        the multi-condition settings (a time base other than physical, whose step depends on M; a
        load scaling; scheduled inputs). Its exports take M in the motion vector; a ROM of one
        condition keeps the six-column motion."""
        span = self.mach_range()
        return (span is not None and span[1] > span[0]) or (
            self.time_base,
            self.load_scaling,
            self.mach_order,
        ) != ("physical", "none", 0)

    def mach_range(self) -> tuple[float, float] | None:
        """(lowest, highest) Mach number of the training data of a ROM with a Mach input; None without one."""
        return tuple(self.input_range["mach"]) if self.with_mach and "mach" in self.input_range else None

    def predict(
        self,
        motions,
        condition: Condition | None = None,
        y0=None,
        warn: bool = True,
        start: str = "steady",
        mach: float | None = None,
    ):
        """Loads of one or several motions, as DataFrames in the time-history format.

        Args:
            motions: a spec string, Maneuver, Motion, History or DataFrame, or a list of them.
            condition: flight condition (default: the training condition; a History's header wins).
            mach: Mach number (shorthand for the training condition at that Mach number; not with
                ``condition``). A ROM with a Mach input (``with_mach``) predicts across its training
                range of Mach numbers and warns outside it; one without warns at any other Mach.
            y0: initial steady loads, (p,) for all motions or one (p,) per motion; default: the
                map's fixed point.
            warn: warn when inputs leave the training range (the frame gets ``out_of_range = 1``).
            start: "steady" or "rest" (module docstring; "impulsive", the name ``simulate`` uses, is
                the same as "rest").

        Returns:
            a DataFrame (one motion) or a list of DataFrames with t_s, theta_deg, h_m, rates, the
            outputs, and ``out_of_range``.
        """
        if start not in ("steady", "rest", "impulsive"):
            raise ValueError(f"start must be 'steady' or 'rest' ('impulsive'), got {start!r}")
        if mach is not None:
            if condition is not None:
                raise ValueError("give condition or mach, not both")
            condition = self.at_mach(mach)
        start = "rest" if start == "impulsive" else start
        single = not isinstance(motions, (list, tuple))
        items = [motions] if single else list(motions)
        conds, ms = [], []
        for it in items:
            c = condition or self.condition
            if isinstance(it, History) and "mach" in it.meta:
                c = it.condition()
            m = self._motion(it, c)
            mismatch = self.mach_mismatch(c, it.path if isinstance(it, History) and it.path else f"motion {m.name!r}")
            if warn and mismatch:
                warnings.warn(mismatch, stacklevel=2)
            self.check_length(len(m), it.path if isinstance(it, History) and it.path else f"motion {m.name!r}")
            if start == "rest" and (m.theta_dot[0] != 0 or m.h_dot[0] != 0):
                m = m.with_rest()
            ms.append(m)
            conds.append(c)
        u = [self.base_inputs(m, c) for m, c in zip(ms, conds)]
        flags = []
        for m, ub in zip(ms, u):
            msg = self.range_report(ub, m.name)
            flags.append(msg is not None)
            if warn and msg:
                warnings.warn(msg, stacklevel=2)
        if y0 is not None:
            y0 = np.asarray(y0, dtype=float)
            y0 = [y0] * len(u) if y0.ndim == 1 else list(y0)
        ys = self.predict_inputs(u, y0)
        frames = []
        for m, y, flag in zip(ms, ys, flags):
            df = pd.DataFrame(
                {
                    "t_s": m.t,
                    "theta_deg": np.degrees(m.theta),
                    "h_m": m.h,
                    "theta_dot_degps": np.degrees(m.theta_dot),
                    "h_dot_mps": m.h_dot,
                }
            )
            for j, o in enumerate(self.outputs):
                df[o] = y[:, j]
            df["out_of_range"] = int(flag)
            df.attrs["name"] = m.name
            frames.append(df)
        return frames[0] if single else frames

    def stepper(
        self, condition: Condition | None = None, y0: np.ndarray | None = None, mach: float | None = None
    ) -> Stepper:
        """A step-by-step predictor for use inside a simulator (see :class:`Stepper`), at
        ``condition`` or at the training condition at Mach ``mach`` (not both); it warns once, at
        construction, when that Mach number is outside what the ROM was trained on."""
        if mach is not None and condition is not None:
            raise ValueError("give condition or mach, not both")
        c = self.at_mach(mach) if mach is not None else (condition or self.condition)
        msg = self.mach_mismatch(c, "stepper") or (
            self.range_report(np.full((1, 1), c.mach), "stepper", only="mach") if self.with_mach else None
        )
        if msg:
            warnings.warn(msg, stacklevel=2)
        return Stepper(self, c, y0)


class Stepper:
    """Step-by-step free run: call :meth:`step` once per ROM time step with the motion state at the
    new instant; it returns the loads there. Equals :meth:`ROM.predict` on the same motion.

    The first call sets the lag buffers to steady flow at that motion state, with loads ``y0``
    ((p,) physical) or the map's fixed point, and returns the loads there. For use inside a
    simulator loop: one C call a step where the ROM's step compiles (:func:`rbfnet.native.step_library`:
    the FMU's C, the whole cascade and a physics model's chain in one call, microseconds a step),
    else float64 NumPy (:class:`rbfnet.narx.NumpyMap`, tens of microseconds a step): with
    ``RBFNET_KERNEL=0``, without a C compiler, for an input set or a flight condition the C does not
    carry (another speed than the ROM's own, for a ROM of one condition). On the NumPy path a ROM
    with a physics model's states (``model.states``) runs that model beside the map, one sample at
    a time, on the same motion states: the compiled chain (:func:`rbfnet.chain.native_stream`) where
    it builds, else :func:`rbfnet.aero.states.stream`. Both paths equal :meth:`ROM.predict` to
    rounding (``tests/test_states.py``, ``tests/test_fmu.py``).
    """

    def __init__(self, rom: ROM, condition: Condition, y0: np.ndarray | None = None, _fed: bool = False):
        self.rom, self.condition = rom, condition
        #: the ROM step at this condition (s): call step() once per dt
        self.dt = rom.dt_at(condition)
        self.k = -1
        self._bound = rom.divergence_bound()
        # the compiled step: the FMU's arithmetic on this run's own buffer (a fed stage is the
        # compiled primary's business)
        self._c = None if _fed else self._compile(y0)
        if self._c is not None:
            return
        # a cascade's earlier stages read their inputs from this stage's base inputs by channel
        # name, as ROM.predict feeds them (rbfnet.fusion.low_fidelity): the input formula, the
        # memory and the physics model's states run once a step, here, whatever the stages
        self.low = Stepper(rom.secondary, condition, _fed=True) if rom.fused else None
        self._low_cols = fusion.columns(rom.base_names(), rom.secondary.base_names()) if rom.fused else None
        self._y0 = y0
        # a Mach-scheduled head (rbfnet.narx): the map at this condition's Mach number
        net = rom.net.specialise(condition.mach - rom.condition.mach) if rom.net.n_powers else rom.net
        self._map = net.numpy_map()
        self._n, self._p, self._lead = rom.net.n_lags, rom.net.n_out, rom.net.lead
        self._u_mean, self._u_std = rom.u_norm.mean, rom.u_norm.std
        self._y_mean, self._y_std = rom.y_norm.mean, rom.y_norm.std
        self._fac = rom.load_factor(condition.mach)  # 1 without a load scaling
        self._gains = self._states = None
        if not _fed:
            # the memory channels' lags, carried in physical units from step to step
            self._gains = inp.memory_gains(rom.memory, self.dt, condition) if rom.memory else None
            # the physics model's hidden states, run beside the map on the same motion samples: the
            # compiled chain where it builds (rbfnet.chain.native_stream), else the Python one
            if rom.states is not None:
                k = rom.state_constants
                fast = chain.native_stream(rom.states, condition, self.dt, k)
                self._states = fast or aero_states.stream(rom.states, condition, self.dt, k)
        self._mem = None  # (J,) the memory channels at the last step
        self._x = None  # (n p + (n + lead) m,) the map's regressor, standardised (set at the first step)

    def _compile(self, y0) -> _CompiledRun | None:
        """The compiled step's run, reset (y0: trim loads), or None where it does not build or
        the C does not carry this condition: fmu.c runs a ROM of one condition at its own, one
        across Mach numbers at ``rom.at_mach(M)``."""
        rom, c = self.rom, self.condition
        if c != (rom.at_mach(c.mach) if rom.across_mach else rom.condition):
            return None
        lib = native.step_library(rom)
        if lib is None:
            return None
        run = _CompiledRun(lib.rbfnet_stepper_step, lib.rbfnet_stepper_size(), rom.net.n_out)
        trim = None if y0 is None else np.ascontiguousarray(y0, dtype=np.float64).reshape(rom.net.n_out)
        lib.rbfnet_stepper_reset(run.buf.ctypes.data, float(c.mach), None if trim is None else trim.ctypes.data)
        return run

    def _inputs(self, theta, theta_dot, h, h_dot, theta_ddot, h_ddot) -> np.ndarray:
        """(m0,) physical base inputs of one motion state: the input set's own formula on scalars."""
        state = _MotionState(float(theta), float(theta_dot), float(h), float(h_dot), float(theta_ddot), float(h_ddot))
        u = own = inp.instant(self.rom.inputs, state, self.condition)
        if self._gains is not None:
            # a_j[k] = e_j a_j[k-1] + (1 - e_j) angle[k]; the first call starts them steady
            angle = u[0]
            mem = (
                np.full(len(self._gains), angle)
                if self._mem is None
                else self._gains * self._mem + (1 - self._gains) * angle
            )
            self._mem = mem
            u = np.concatenate([u, mem])
        if self._states is not None:  # after the memory, as rbfnet.inputs.compute places them
            u = np.concatenate(
                [u, self._states(state.theta, state.theta_dot, state.h_dot, state.theta_ddot, state.h_ddot)]
            )
        if self.rom.mach_order:
            u = np.concatenate(
                [u, inp.scheduled(own, self.condition.mach, self.rom.condition.mach, self.rom.mach_order)]
            )
        return np.append(u, self.condition.mach) if self.rom.with_mach else u

    def step(
        self,
        theta: float,
        theta_dot: float,
        h: float = 0.0,
        h_dot: float = 0.0,
        theta_ddot: float = 0.0,
        h_ddot: float = 0.0,
    ) -> np.ndarray:
        """Loads (p,) at the new instant from the motion there (SI units, radians). The accelerations
        matter where the effective input set (its alpha_e rate) or a physics model's states (the
        rate of alpha_34 in the B-L chain) read them: pass the motion's own, not the zero default.

        Raises:
            PredictionDiverged: the loads left the training-derived bound (or are not finite).
        """
        if self._c is None:
            return self._advance(self._inputs(theta, theta_dot, h, h_dot, theta_ddot, h_ddot))
        run = self._c
        run.mo[:] = (theta, theta_dot, h, h_dot, theta_ddot, h_ddot)
        self.k += 1
        bad = run.call(*run.addresses)
        if bad:  # the index + 1 of the stage whose loads left its bound
            raise self._diverged(self.rom.stages()[bad - 1].divergence_bound())
        return run.out.copy()

    def _diverged(self, bound: float) -> PredictionDiverged:
        """The error of a run stopped at step ``self.k``, both paths' (step 0: no finite steady start)."""
        if self.k == 0:
            return PredictionDiverged(
                "prediction diverged at step 0: the ROM has no finite steady state at this motion state"
            )
        return PredictionDiverged(
            f"prediction diverged at step {self.k} (t = {self.k * self.dt:.4g} s): the free run left "
            f"{bound:g} standard deviations of the training loads"
        )

    def _advance(self, u: np.ndarray) -> np.ndarray:
        """Loads (p,) from this stage's (m0,) physical base inputs at the new instant; the earlier
        stages first, on their columns of them."""
        low = 0.0  # y~ of a residual ROM (its loads are y~ + d)
        if self.low is not None:
            y_low = self.low._advance(u[self._low_cols])
            u = np.concatenate([u, y_low])
            if self.rom.residual:
                low = y_low
        us = (u - self._u_mean) / self._u_std
        n, lead, ny, m = self._n, self._lead, self._n * self._p, len(u)
        self.k += 1
        if self._x is None:
            if self._y0 is None:
                y0 = self._map.steady_state(us[None])[0]
            else:
                y0 = ((np.asarray(self._y0, dtype=float) - low) * self._fac - self._y_mean) / self._y_std
            if not np.isfinite(y0).all():
                raise self._diverged(self._bound)
            # the regressor buffer, steady: [y[0] x n, u[0] x (n + lead)] (NARX's layout)
            self._x = np.concatenate([np.tile(y0, n), np.tile(us, n + lead)])
            return (y0 * self._y_std + self._y_mean) / self._fac + low
        x = self._x  # [y[k-1] ... y[k-n], u[k-1+lead] ... u[k-n]], newest first, shifted in place
        if lead == 1:  # x_k sees the new input u[k]: shift it in first
            x[ny + m :] = x[ny:-m]
            x[ny : ny + m] = us
        with np.errstate(all="ignore"):  # runaway loads are reported just below
            y = self._map(x)
        if lead != 1:
            x[ny + m :] = x[ny:-m]
            x[ny : ny + m] = us
        # one reduction for both guards: a NaN fails the comparison (the same guard as ROM.predict:
        # a simulator must not fly on runaway loads)
        if not np.abs(y).max() <= self._bound:
            raise self._diverged(self._bound)
        x[self._p : ny] = x[: ny - self._p]
        x[: self._p] = y
        return (y * self._y_std + self._y_mean) / self._fac + low


class _CompiledRun:
    """The memory of one compiled run (fmu.c's ``rbfnet_stepper``, position-free: arrays, no
    pointers) and its argument arrays, with their raw addresses for the call a step; a deep copy
    (a simulator's rollback) copies the memory and keeps the compiled function."""

    __slots__ = ("call", "buf", "mo", "out", "addresses")

    def __init__(self, call, size: int, p: int, buf: np.ndarray | None = None):
        self.call = call
        # (size / 8 + 1,) float64: the run's memory, aligned for the struct's doubles
        self.buf = np.zeros(size // 8 + 1) if buf is None else buf
        self.mo, self.out = np.zeros(6), np.zeros(p)  # (6,) the motion state, (p,) the loads
        self.addresses = (self.buf.ctypes.data, self.mo.ctypes.data, self.out.ctypes.data)

    def __deepcopy__(self, memo) -> _CompiledRun:
        return _CompiledRun(self.call, 0, len(self.out), self.buf.copy())


class _MotionState:
    """One instant of a motion, with the attribute names of :class:`rbfnet.maneuvers.Motion`, so
    that the input sets' formulas apply to it unchanged."""

    __slots__ = ("theta", "theta_dot", "h", "h_dot", "theta_ddot", "h_ddot")

    def __init__(self, theta: float, theta_dot: float, h: float, h_dot: float, theta_ddot: float, h_ddot: float):
        self.theta, self.theta_dot, self.h, self.h_dot = theta, theta_dot, h, h_dot
        self.theta_ddot, self.h_ddot = theta_ddot, h_ddot
