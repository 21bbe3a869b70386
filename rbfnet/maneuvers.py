"""Pitch and plunge maneuvers with analytic first and second derivatives.

A maneuver is chosen by name from :data:`REGISTRY` and parameterised in physical units (degrees,
metres, seconds, Hz) at its boundary; inside, everything is SI and radians. On the command line a
maneuver is a spec string ``KIND:key=value,key=value``, and ``SPEC+SPEC`` sums motions (pitch of
one plus plunge of another, say)::

    chirp-pitch:alpha0_deg=0,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3
    harmonic-pitch:alpha0_deg=0,amp_deg=5,k=0.1,cycles=4+harmonic-plunge:amp_m=0.1,k=0.1,cycles=4

Where a frequency is asked for, the reduced frequency ``k = omega c / (2 V)`` may be given instead
(``k`` for ``freq_hz``, ``k0``/``k1`` for ``f0_hz``/``f1_hz``); converting it needs a
:class:`~rbfnet.conditions.Condition`.

The training maneuvers of Ghoreyshi et al. (2013), Table 1 and Eq. (8):
linear-frequency chirp, spiral and Schroeder sweeps; the paper's test motions are harmonic
pitch/plunge and a ramp. Motions start from steady flow at their initial state (the aerodynamic
models initialise their lag states at equilibrium with the first sample).
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import limits
from .conditions import Condition

__all__ = [
    "ManeuverError",
    "Maneuver",
    "Motion",
    "Kinematics",
    "REGISTRY",
    "parse",
    "describe",
    "smoothstep",
    "parse_list",
]

_DEG = math.pi / 180.0
_REQUIRED = object()


#: the default of the most samples one sampled motion (and so one history) may have; the bound in
#: force is ``limits.get("samples")`` (:mod:`rbfnet.limits`, ``RBFNET_MAX_SAMPLES``)
MAX_SAMPLES = limits.DEFAULTS["samples"]


class ManeuverError(ValueError):
    """A maneuver spec that cannot be built; the message names the spec and the key."""


# ----------------------------------------------------------------------------------------------
# Sampled motions
# ----------------------------------------------------------------------------------------------


@dataclass
class Motion:
    """One sampled motion, SI units, radians.

    Attributes:
        t: (time,) sample times (s), uniform step, starting at 0.
        theta, theta_dot, theta_ddot: (time,) pitch (rad), rate (rad/s), acceleration (rad/s^2).
        h, h_dot, h_ddot: (time,) plunge, positive up (m), (m/s), (m/s^2).
        name: a label for files and plots.
        spec: the spec string that built it ("" for a motion read from a file).
    """

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    h: np.ndarray
    h_dot: np.ndarray
    h_ddot: np.ndarray
    name: str = "motion"
    spec: str = ""

    CHANNELS: ClassVar[tuple[str, ...]] = ("theta", "theta_dot", "theta_ddot", "h", "h_dot", "h_ddot")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        """Time step (s)."""
        return float(self.t[1] - self.t[0]) if len(self) > 1 else 0.0

    def with_rest(self) -> Motion:
        """The motion with a rest sample in front, at t[0] - dt: same angle and plunge, zero rates
        (the airfoil at rest before the motion starts)."""
        dt = self.dt
        out = {"t": np.concatenate([[self.t[0] - dt], self.t])}
        for ch in self.CHANNELS:
            x = getattr(self, ch)
            first = x[0] if ch in ("theta", "h") else 0.0
            out[ch] = np.concatenate([[first], x])
        return Motion(**out, name=self.name, spec=self.spec)

    @classmethod
    def from_samples(
        cls,
        t: np.ndarray,
        theta: np.ndarray,
        h: np.ndarray,
        theta_dot: np.ndarray | None = None,
        h_dot: np.ndarray | None = None,
        name: str = "motion",
        spec: str = "",
    ) -> Motion:
        """A motion from sampled angle and plunge (e.g. a motion file); missing rates and all
        accelerations come from second-order finite differences (``np.gradient``)."""
        t = np.asarray(t, dtype=float)
        theta = np.asarray(theta, dtype=float)
        h = np.asarray(h, dtype=float)
        if len(t) < 3:
            raise ManeuverError(f"motion {name!r}: needs at least 3 samples, got {len(t)}")
        theta_dot = np.gradient(theta, t, edge_order=2) if theta_dot is None else np.asarray(theta_dot, float)
        h_dot = np.gradient(h, t, edge_order=2) if h_dot is None else np.asarray(h_dot, float)
        theta_ddot = np.gradient(theta_dot, t, edge_order=2)
        h_ddot = np.gradient(h_dot, t, edge_order=2)
        return cls(t, theta, theta_dot, theta_ddot, h, h_dot, h_ddot, name=name, spec=spec)


@dataclass
class Kinematics:
    """A batch of motions padded to a common length, (batch, time) arrays, SI units, radians.

    ``lengths[b]`` is the number of valid samples of motion b; samples past it repeat the last
    valid sample and carry no meaning. All motions share one time step ``dt``.
    """

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    h: np.ndarray
    h_dot: np.ndarray
    h_ddot: np.ndarray
    lengths: np.ndarray
    dt: float
    names: list[str] = field(default_factory=list)

    @property
    def batch(self) -> int:
        return int(self.t.shape[0])

    @property
    def steps(self) -> int:
        return int(self.t.shape[1])

    def with_rest(self) -> Kinematics:
        """Every motion with a rest sample in front (see :meth:`Motion.with_rest`)."""
        out = {"t": np.concatenate([self.t[:, :1] - self.dt, self.t], axis=1)}
        for ch in Motion.CHANNELS:
            x = getattr(self, ch)
            first = x[:, :1] if ch in ("theta", "h") else np.zeros_like(x[:, :1])
            out[ch] = np.concatenate([first, x], axis=1)
        return Kinematics(**out, lengths=self.lengths + 1, dt=self.dt, names=list(self.names))

    @classmethod
    def stack(cls, motions: list[Motion] | Motion) -> Kinematics:
        """Pad a list of motions with a common time step into one batch."""
        if isinstance(motions, Motion):
            motions = [motions]
        if not motions:
            raise ManeuverError("no motions to simulate")
        dts = [m.dt for m in motions]
        dt = dts[0]
        for m, d in zip(motions, dts):
            if len(m) < 2:
                raise ManeuverError(f"motion {m.name!r}: needs at least 2 samples")
            if not math.isclose(d, dt, rel_tol=1e-9, abs_tol=1e-15):
                raise ManeuverError(
                    f"motion {m.name!r}: time step {d:.6g} s differs from {dt:.6g} s of {motions[0].name!r}; "
                    "resample to one step before batching"
                )
        n = max(len(m) for m in motions)
        out = {}
        for ch in ("t",) + Motion.CHANNELS:
            arr = np.empty((len(motions), n))
            for b, m in enumerate(motions):
                x = getattr(m, ch)
                arr[b, : len(x)] = x
                if ch == "t":  # keep time uniform past the end
                    arr[b, len(x) :] = x[-1] + dt * np.arange(1, n - len(x) + 1)
                else:
                    arr[b, len(x) :] = x[-1]
            out[ch] = arr
        lengths = np.array([len(m) for m in motions], dtype=int)
        return cls(**out, lengths=lengths, dt=dt, names=[m.name for m in motions])


# ----------------------------------------------------------------------------------------------
# Smooth step (C2): used by the smoothed step, doublet and ramp corners
# ----------------------------------------------------------------------------------------------


def smoothstep(x: np.ndarray, order: int = 0) -> np.ndarray:
    """The C2 'smootherstep' s(x) = 6x^5 - 15x^4 + 10x^3 on [0, 1] (0 below, 1 above).

    ``order`` = -1 gives the integral from 0 (x^6 - 3x^5 + 2.5x^4, then x - 1/2 above 1), 1 and 2
    the first and second derivatives with respect to x.
    """
    x = np.asarray(x, dtype=float)
    xc = np.clip(x, 0.0, 1.0)
    if order == 0:
        return xc**3 * (10.0 - 15.0 * xc + 6.0 * xc**2)
    if order == 1:
        return 30.0 * xc**2 * (1.0 - xc) ** 2
    if order == 2:
        return 60.0 * xc * (2.0 * xc - 1.0) * (xc - 1.0)
    if order == -1:
        inner = xc**4 * (2.5 - 3.0 * xc + xc**2)
        return np.where(x > 1.0, x - 0.5, inner)
    raise ValueError(f"smoothstep: order must be -1, 0, 1 or 2, got {order}")


# ----------------------------------------------------------------------------------------------
# Maneuvers
# ----------------------------------------------------------------------------------------------


#: factor from a key's file unit to SI, radians for angles ("Hz" keys are converted by Maneuver._freq)
_TO_SI = {"": 1.0, "deg": _DEG, "deg/s": _DEG, "m": 1.0, "s": 1.0, "Hz": 1.0}


@dataclass(frozen=True)
class Param:
    """One key of a maneuver spec, declared once: default, meaning, unit, constraint, SI attribute.

    :class:`Maneuver` converts and checks every key that names an ``attr``, in ``PARAMS`` order and
    before :meth:`Maneuver._resolve`, so an ``auto`` default may use the keys resolved before it.

    Attributes:
        default: the value when the key is not given; ``_REQUIRED`` if none, ``None`` for ``auto``.
        doc: what the key means and its unit, as the missing-key error shows it.
        integer: a count, a whole number >= 1, resolved as an int.
        unit: the file unit: "deg" or "deg/s" (to rad, rad/s), "m", "s", "" (a pure number), or "Hz"
            (the frequency, or its reduced frequency ``alt`` converted with the flight condition).
        check: "positive" (finite and > 0, an ``auto`` value too) or "" (none).
        attr: the attribute that holds the SI value; "" for a key resolved with another (k, cycles).
        alt: the key that may be given instead of this one; exactly one of the two must be
            (the pairs make :attr:`Maneuver.ONE_OF`).
        auto: with default ``None``: the SI value when the key is not given, from the maneuver.
    """

    default: object
    doc: str
    integer: bool = False
    unit: str = ""
    check: str = ""
    attr: str = ""
    alt: str = ""
    auto: Callable[[Maneuver], float] | None = None

    def __post_init__(self) -> None:
        # a misspelt unit or check would otherwise pass silently as "no conversion" or "no check"
        if self.unit not in _TO_SI or self.check not in ("", "positive"):
            raise ValueError(f"Param {self.doc!r}: unknown unit {self.unit!r} or check {self.check!r}")


class Maneuver:
    """A motion defined in closed form over ``[0, duration_s]``.

    Subclasses declare ``kind``, ``PARAMS`` (spec keys in file units, each with its unit, check and SI
    attribute, see :class:`Param`) and implement :meth:`evaluate`; :meth:`_resolve` holds only what
    the declarations cannot say.
    """

    kind: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    PARAMS: ClassVar[dict[str, Param]] = {}
    #: groups of keys of which exactly one must be given (e.g. freq_hz | k); unless a class sets
    #: its own, the pairs of ``alt`` in its PARAMS
    ONE_OF: ClassVar[tuple[tuple[str, ...], ...]] = ()

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if "ONE_OF" not in vars(cls):
            cls.ONE_OF = tuple((key, par.alt) for key, par in cls.PARAMS.items() if par.alt)

    def __init__(self, params: Mapping[str, float], condition: Condition | None = None, spec: str = ""):
        self.given = dict(params)
        self.spec = spec or _format_spec(self.kind, self.given)
        p = {}
        for key, par in self.PARAMS.items():
            if key in params:
                p[key] = params[key]
            elif par.default is not _REQUIRED:
                p[key] = par.default
        grouped = {k for g in self.ONE_OF for k in g}
        for key, par in self.PARAMS.items():
            if par.default is _REQUIRED and key not in p and key not in grouped:
                raise ManeuverError(f"maneuver {self.spec!r}: missing required key {key!r} ({par.doc})")
        for group in self.ONE_OF:
            present = [k for k in group if k in params]
            if len(present) != 1:
                how = "missing" if not present else "conflicting"
                raise ManeuverError(
                    f"maneuver {self.spec!r}: {how} keys, give exactly one of {' | '.join(group)}"
                    + (f" (got {', '.join(present)})" if present else "")
                )
        self.p = p
        self.condition = condition
        for key, par in self.PARAMS.items():
            # a frequency given as its reduced frequency alone still sets its attribute
            if par.attr and (key in p or par.alt in p):
                setattr(self, par.attr, self._si(key, par, p, condition))
        self._resolve(p, condition)
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ManeuverError(f"maneuver {self.spec!r}: duration must be positive, got {self.duration_s}")

    # -- to implement --------------------------------------------------------------------------
    duration_s: float = 0.0

    def _resolve(self, p: dict, condition: Condition | None) -> None:
        """What ``PARAMS`` cannot declare (a derived duration, bounds between keys); runs after every
        declared key is resolved, with ``p`` the keys in file units, defaults filled in."""

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, ...]:  # pragma: no cover
        """(theta, theta_dot, theta_ddot, h, h_dot, h_ddot) at times t (s), SI and radians."""
        raise NotImplementedError

    # -- shared --------------------------------------------------------------------------------
    def _si(self, key: str, par: Param, p: dict, condition: Condition | None) -> float | int:
        """The SI value of key ``key``, converted and checked as ``par`` declares."""
        if par.unit == "Hz":
            return self._freq(p, key, par.alt, condition)
        value = p[key]
        if par.integer:
            if value != int(value) or value < 1:
                raise ManeuverError(f"maneuver {self.spec!r}: {key} must be a positive integer, got {value}")
            return int(value)
        value = par.auto(self) if value is None else float(value) * _TO_SI[par.unit]
        return self._positive(key, value) if par.check == "positive" else value

    def _freq(self, p: dict, hz_key: str, k_key: str, condition: Condition | None) -> float:
        if hz_key in p:
            f = float(p[hz_key])
        else:
            if condition is None:
                raise ManeuverError(
                    f"maneuver {self.spec!r}: {k_key!r} (reduced frequency) needs a flight condition "
                    "(Mach, chord) to convert to Hz; give --mach/--chord-m or use " + repr(hz_key)
                )
            f = condition.frequency_hz(float(p[k_key]))
        if not (math.isfinite(f) and f >= 0):
            raise ManeuverError(f"maneuver {self.spec!r}: frequency must be >= 0 Hz, got {f}")
        return f

    def _positive(self, key: str, value: float) -> float:
        if not (math.isfinite(value) and value > 0):
            raise ManeuverError(f"maneuver {self.spec!r}: {key} must be positive, got {value}")
        return value

    def sample(self, dt_s: float, name: str | None = None) -> Motion:
        """Sample on t = 0, dt, ..., N dt with N = round(duration / dt); refused (before any
        allocation) beyond ``limits.get("samples")`` samples."""
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise ManeuverError(f"time step must be positive, got {dt_s}")
        steps = self.duration_s / dt_s
        cap = limits.get("samples")
        if not steps < cap:
            raise ManeuverError(
                f"maneuver {self.spec!r}: {self.duration_s:g} s at dt = {dt_s:g} s is {steps:.3g} samples, more than "
                f"the {cap:,} one history may hold (a shorter duration or a larger step; "
                f"{limits.variable('samples')} raises the bound)"
            )
        n = int(round(steps)) + 1
        if n < 3:
            raise ManeuverError(
                f"maneuver {self.spec!r}: duration {self.duration_s} s with dt {dt_s} s gives {n} samples; need >= 3"
            )
        t = np.arange(n) * dt_s
        return Motion(t, *self.evaluate(t), name=name or self.kind, spec=self.spec)

    def __add__(self, other: Maneuver) -> Maneuver:
        return Sum([self, other])

    def __repr__(self) -> str:
        return f"<maneuver {self.spec}>"


def _zeros(t: np.ndarray) -> np.ndarray:
    return np.zeros_like(np.asarray(t, dtype=float))


class _Periodic:
    """Mixin: the angular frequency of a motion at one frequency ``freq_hz`` (Hz)."""

    freq_hz: float

    @property
    def omega(self) -> float:
        """Angular frequency 2 pi freq_hz (rad/s)."""
        return 2 * math.pi * self.freq_hz


def _alpha0(doc: str) -> Param:
    """The ``alpha0_deg`` key: the pitch angle a motion starts from or holds, ``alpha0`` (rad)."""
    return Param(0.0, doc, unit="deg", attr="alpha0")


def _duration(doc: str = "duration (s)") -> Param:
    """A required, positive ``duration_s`` key (s)."""
    return Param(_REQUIRED, doc, unit="s", check="positive", attr="duration_s")


def _auto_s(doc: str, attr: str, auto: Callable[[Maneuver], float], check: str = "") -> Param:
    """An optional time key (s) whose default, ``auto`` of the maneuver, follows from the keys before it."""
    return Param(None, doc, unit="s", check=check, attr=attr, auto=auto)


def _axis_params(axis: str, amp_doc: str, alpha_doc: str, timing: dict[str, Param]) -> dict[str, Param]:
    """The keys of a motion on one axis, "pitch" (``amp_deg``) or "plunge" (``amp_m``): the pitch
    angle held, the amplitude ``amp`` (rad or m), then its timing."""
    amp_key, unit = ("amp_deg", "deg") if axis == "pitch" else ("amp_m", "m")
    return {"alpha0_deg": _alpha0(alpha_doc), amp_key: Param(_REQUIRED, amp_doc, unit=unit, attr="amp"), **timing}


_HARMONIC_TIMING = {
    "freq_hz": Param(_REQUIRED, "frequency (Hz)", unit="Hz", attr="freq_hz", alt="k"),
    "k": Param(_REQUIRED, "reduced frequency omega c / 2V"),
    "cycles": Param(_REQUIRED, "number of cycles", alt="duration_s"),
    # no check of its own: given or derived from cycles, the duration is checked once, in Maneuver.__init__
    "duration_s": Param(_REQUIRED, "duration (s)", unit="s", attr="duration_s"),
    "phase_deg": Param(0.0, "phase (deg)", unit="deg", attr="phase"),
}
_CHIRP_TIMING = {
    "f0_hz": Param(_REQUIRED, "start frequency (Hz)", unit="Hz", attr="f0", alt="k0"),
    "k0": Param(_REQUIRED, "start reduced frequency"),
    "f1_hz": Param(_REQUIRED, "end frequency (Hz)", unit="Hz", attr="f1", alt="k1"),
    "k1": Param(_REQUIRED, "end reduced frequency"),
    "duration_s": _duration("duration T (s)"),
}


class _Harmonic(_Periodic, Maneuver):
    """x = A sin(omega t + phase) on one axis (pitch or plunge) at pitch alpha0."""

    axis: ClassVar[str] = "pitch"

    def _resolve(self, p, condition):
        if "duration_s" not in p:
            if self.freq_hz <= 0:
                raise ManeuverError(f"maneuver {self.spec!r}: cycles needs a positive frequency")
            self.duration_s = float(p["cycles"]) / self.freq_hz

    def evaluate(self, t):
        ph = self.omega * t + self.phase
        w = self.omega
        s, c = np.sin(ph), np.cos(ph)
        x = (self.amp * s, self.amp * w * c, -self.amp * w * w * s)
        return _on_axis(self.axis, self.alpha0, x, t)


class HarmonicPitch(_Harmonic):
    kind = "harmonic-pitch"
    summary = "theta = alpha0 + A sin(omega t + phase)"
    PARAMS = _axis_params("pitch", "amplitude A (deg)", "mean angle (deg)", _HARMONIC_TIMING)


class HarmonicPlunge(_Harmonic):
    kind = "harmonic-plunge"
    summary = "h = H sin(omega t + phase) at pitch alpha0"
    PARAMS = _axis_params(
        "plunge", "plunge amplitude H (m)", "pitch angle held during the plunge (deg)", _HARMONIC_TIMING
    )
    axis = "plunge"


def _on_axis(axis: str, alpha0: float, x: tuple, t: np.ndarray) -> tuple:
    """(x, x', x'') of one axis -> (theta, theta', theta'', h, h', h''): the other axis still, pitch at alpha0."""
    z = _zeros(t)
    if axis == "pitch":
        return alpha0 + x[0], x[1], x[2], z, z.copy(), z.copy()
    return z + alpha0, z.copy(), z.copy(), x[0], x[1], x[2]


class _Chirp(Maneuver):
    """Linear-frequency sweep f0 -> f1 over the duration on one axis (pitch or plunge) at pitch
    alpha0: phase 2 pi (f0 t + (f1 - f0) t^2 / 2T).

    With f0 = 0 this is Table 1's ``A sin(omega t^2)``; Eq. (8) of the paper uses the cosine,
    we use the sine so that the motion starts at its initial state (alpha0, h = 0).
    """

    axis: ClassVar[str] = "pitch"

    def _phase(self, t):
        """(time,) -> the phase (rad), its rate (rad/s) and its acceleration (rad/s^2)."""
        rate = (self.f1 - self.f0) / self.duration_s  # Hz/s
        ph = 2 * math.pi * (self.f0 * t + 0.5 * rate * t * t)
        return ph, 2 * math.pi * (self.f0 + rate * t), 2 * math.pi * rate + _zeros(t)

    def evaluate(self, t):
        ph, d, dd = self._phase(t)
        s, c = np.sin(ph), np.cos(ph)
        x = (self.amp * s, self.amp * c * d, self.amp * (c * dd - s * d * d))
        return _on_axis(self.axis, self.alpha0, x, t)


class ChirpPitch(_Chirp):
    kind = "chirp-pitch"
    summary = "theta = alpha0 + A sin(2 pi (f0 t + (f1 - f0) t^2 / 2T))"
    PARAMS = _axis_params("pitch", "amplitude (deg)", "starting angle (deg)", _CHIRP_TIMING)


class ChirpPlunge(_Chirp):
    kind = "chirp-plunge"
    summary = "h = H sin(2 pi (f0 t + (f1 - f0) t^2 / 2T)) at pitch alpha0"
    PARAMS = _axis_params("plunge", "plunge amplitude (m)", "pitch angle held (deg)", _CHIRP_TIMING)
    axis = "plunge"


class SpiralPitch(_Periodic, Maneuver):
    kind = "spiral-pitch"
    summary = "theta = alpha0 + A t sin(omega t)  (Table 1)"
    PARAMS = {
        "alpha0_deg": _alpha0("starting angle (deg)"),
        "rate_deg_per_s": Param(_REQUIRED, "amplitude growth rate A (deg/s)", unit="deg/s", attr="rate"),
        "freq_hz": Param(_REQUIRED, "frequency (Hz)", unit="Hz", attr="freq_hz", alt="k"),
        "k": Param(_REQUIRED, "reduced frequency"),
        "duration_s": _duration(),
    }

    def evaluate(self, t):
        w, a = self.omega, self.rate
        s, c = np.sin(w * t), np.cos(w * t)
        z = _zeros(t)
        th = self.alpha0 + a * t * s
        thd = a * (s + w * t * c)
        thdd = a * (2 * w * c - w * w * t * s)
        return th, thd, thdd, z, z.copy(), z.copy()


class SchroederPitch(Maneuver):
    kind = "schroeder-pitch"
    summary = "theta = alpha0 + A sum_j sqrt(1/2N) cos(2 pi j t / T - pi j^2 / N)  (Table 1)"
    PARAMS = {
        "alpha0_deg": _alpha0("mean angle (deg)"),
        "amp_deg": Param(_REQUIRED, "amplitude A (deg)", unit="deg", attr="amp"),
        "n_freq": Param(_REQUIRED, "number of harmonics N", integer=True, attr="n"),
        "period_s": Param(_REQUIRED, "fundamental period T (s)", unit="s", check="positive", attr="period"),
        "duration_s": _duration(),
    }

    def sample(self, dt_s: float, name: str | None = None) -> Motion:
        # the top harmonic N / T must lie below the Nyquist frequency 1 / (2 dt), or the sampled
        # sweep is aliased into lower frequencies than the spec says
        if math.isfinite(dt_s) and dt_s > 0 and self.n / self.period >= 0.5 / dt_s:
            raise ManeuverError(
                f"maneuver {self.spec!r}: the top harmonic, n_freq / period_s = {self.n / self.period:g} Hz, is at or "
                f"above the Nyquist frequency {0.5 / dt_s:g} Hz of dt = {dt_s:g} s"
            )
        return super().sample(dt_s, name)

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        g = self.amp * math.sqrt(1.0 / (2 * self.n))
        z = _zeros(t)
        th, thd, thdd = z + self.alpha0, z.copy(), z.copy()
        # harmonics summed in blocks: an (N, time) array at once would take N x time x 8 bytes
        block = max(1, 2_000_000 // max(len(t), 1))
        for j0 in range(1, self.n + 1, block):
            j = np.arange(j0, min(j0 + block, self.n + 1), dtype=float)[:, None]  # (J, 1)
            w = 2 * math.pi * j / self.period  # (J, 1) rad/s
            ph = w * t[None, :] - math.pi * j * j / self.n  # (J, time)
            th += g * np.cos(ph).sum(0)
            thd -= g * (w * np.sin(ph)).sum(0)
            thdd -= g * (w * w * np.cos(ph)).sum(0)
        return th, thd, thdd, z, z.copy(), z.copy()


class RampPitch(Maneuver):
    kind = "ramp-pitch"
    summary = "theta = alpha0 + rate t, then an optional hold (corner rounded over smooth_s)"
    PARAMS = {
        "alpha0_deg": _alpha0("starting angle (deg)"),
        "rate_deg_per_s": Param(_REQUIRED, "pitch rate (deg/s)", unit="deg/s", attr="rate"),
        "duration_s": _duration("total duration, ramp plus hold (s)"),
        "hold_s": Param(0.0, "hold at the final angle for the last hold_s seconds", unit="s", attr="hold"),
        "smooth_s": Param(0.0, "round the ramp-to-hold corner over this time (s); 0 = sharp", unit="s", attr="smooth"),
    }

    def _resolve(self, p, condition):
        if not 0 <= self.hold < self.duration_s:
            raise ManeuverError(f"maneuver {self.spec!r}: hold_s must lie in [0, duration_s), got {self.hold}")
        self.t_end = self.duration_s - self.hold  # end of the ramp (s)
        if self.hold > 0 and not 0 <= self.smooth <= min(self.t_end, self.hold):
            raise ManeuverError(f"maneuver {self.spec!r}: smooth_s must lie in [0, min(ramp, hold)], got {self.smooth}")

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        z = _zeros(t)
        if self.hold == 0:
            return self.alpha0 + self.rate * t, z + self.rate, z.copy(), z.copy(), z.copy(), z.copy()
        if self.smooth == 0:
            te = self.t_end
            th = self.alpha0 + self.rate * np.minimum(t, te)
            return th, np.where(t < te, self.rate, 0.0), z.copy(), z.copy(), z.copy(), z.copy()
        # rate(t) = R (1 - s((t - ta)/tau)), ta = t_end - tau/2, so the final angle equals the sharp ramp's
        tau = self.smooth
        ta = self.t_end - 0.5 * tau
        x = (t - ta) / tau
        th = self.alpha0 + self.rate * (t - tau * smoothstep(x, -1))
        thd = self.rate * (1.0 - smoothstep(x))
        thdd = -self.rate * smoothstep(x, 1) / tau
        return th, thd, thdd, z.copy(), z.copy(), z.copy()


class _Steps(Maneuver):
    """theta = alpha0 + A sum_i w_i s((t - t_i) / rise): a weighted sum of C2 smooth steps."""

    def _steps(self) -> list[tuple[float, float]]:  # pragma: no cover
        """(weight, start time) of each step."""
        raise NotImplementedError

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        z = _zeros(t)
        out = [z.copy(), z.copy(), z.copy()]
        for w, t0 in self._steps():
            x = (t - t0) / self.rise
            for order in range(3):
                out[order] += w * self.amp * smoothstep(x, order) / self.rise**order
        return self.alpha0 + out[0], out[1], out[2], z, z.copy(), z.copy()


class StepPitch(_Steps):
    kind = "step-pitch"
    summary = "theta = alpha0 + A s((t - t_step)/rise), s the C2 smooth step"
    PARAMS = {
        "alpha0_deg": _alpha0("initial angle (deg)"),
        "amp_deg": Param(_REQUIRED, "step size (deg)", unit="deg", attr="amp"),
        "duration_s": _duration(),
        "t_step_s": _auto_s("start of the step (s); default 10% of the duration", "t0", lambda m: 0.1 * m.duration_s),
        "rise_s": _auto_s(
            "rise time (s); default 5% of the duration", "rise", lambda m: 0.05 * m.duration_s, check="positive"
        ),
    }

    def _resolve(self, p, condition):
        if self.t0 < 0 or self.t0 + self.rise > self.duration_s:
            raise ManeuverError(f"maneuver {self.spec!r}: the step must fit inside the duration")

    def _steps(self):
        return [(1.0, self.t0)]


class DoubletPitch(_Steps):
    kind = "doublet-pitch"
    summary = "alpha0 + A for pulse_s, then alpha0 - A for pulse_s, then alpha0 (smoothed steps)"
    PARAMS = {
        "alpha0_deg": _alpha0("trim angle (deg)"),
        "amp_deg": Param(_REQUIRED, "doublet amplitude (deg)", unit="deg", attr="amp"),
        "duration_s": _duration(),
        "t_start_s": _auto_s("start of the doublet (s); default duration/8", "t0", lambda m: m.duration_s / 8),
        "pulse_s": _auto_s(
            "length of each half (s); default duration/4", "pulse", lambda m: m.duration_s / 4, check="positive"
        ),
        "rise_s": _auto_s(
            "rise time of each step (s); default pulse/5", "rise", lambda m: m.pulse / 5, check="positive"
        ),
    }

    def _resolve(self, p, condition):
        if self.rise > self.pulse:
            raise ManeuverError(f"maneuver {self.spec!r}: rise_s must not exceed pulse_s")
        if self.t0 < 0 or self.t0 + 2 * self.pulse + self.rise > self.duration_s:
            raise ManeuverError(f"maneuver {self.spec!r}: the doublet must fit inside the duration")

    def _steps(self):
        return [(1.0, self.t0), (-2.0, self.t0 + self.pulse), (1.0, self.t0 + 2 * self.pulse)]


class Sum(Maneuver):
    """The sum of motions: pitch angles add, plunges add; lasts as long as the longest part."""

    kind = "sum"

    def __init__(self, parts: list[Maneuver]):
        flat: list[Maneuver] = []
        for p in parts:
            flat.extend(p.parts if isinstance(p, Sum) else [p])
        self.parts = flat
        self.given = {}
        self.p = {}
        self.spec = "+".join(p.spec for p in flat)
        self.duration_s = max(p.duration_s for p in flat)
        self.condition = flat[0].condition

    def evaluate(self, t):
        acc = [np.zeros_like(np.asarray(t, dtype=float)) for _ in range(6)]
        for p in self.parts:
            for a, x in zip(acc, p.evaluate(t)):
                a += x
        return tuple(acc)


#: kind name -> maneuver class
REGISTRY: dict[str, type[Maneuver]] = {
    cls.kind: cls
    for cls in (
        HarmonicPitch,
        HarmonicPlunge,
        ChirpPitch,
        ChirpPlunge,
        SpiralPitch,
        SchroederPitch,
        RampPitch,
        StepPitch,
        DoubletPitch,
    )
}


# ----------------------------------------------------------------------------------------------
# Spec strings
# ----------------------------------------------------------------------------------------------

_SPLIT = re.compile(r"\+(?=\s*[A-Za-z][A-Za-z0-9_-]*\s*:)")


def _format_spec(kind: str, params: Mapping[str, object]) -> str:
    return kind + ":" + ",".join(f"{k}={_fmt(v)}" for k, v in params.items())


def _fmt(v: object) -> str:
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return repr(v) if isinstance(v, float) else str(v)


def _suggest(word: str, choices) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _parse_one(text: str, condition: Condition | None) -> Maneuver:
    text = text.strip()
    if ":" not in text:
        kind, body = text, ""
    else:
        kind, body = text.split(":", 1)
    kind = kind.strip()
    if kind not in REGISTRY:
        raise ManeuverError(
            f"maneuver {text!r}: unknown kind {kind!r}{_suggest(kind, REGISTRY)} (kinds: {', '.join(REGISTRY)})"
        )
    cls = REGISTRY[kind]
    params: dict[str, float] = {}
    for item in filter(None, (s.strip() for s in body.split(","))):
        if "=" not in item:
            raise ManeuverError(f"maneuver {text!r}: expected key=value, got {item!r}")
        key, value = (s.strip() for s in item.split("=", 1))
        if key not in cls.PARAMS:
            raise ManeuverError(
                f"maneuver {text!r}: unknown key {key!r} for {kind}{_suggest(key, cls.PARAMS)} "
                f"(keys: {', '.join(cls.PARAMS)})"
            )
        if key in params:
            raise ManeuverError(f"maneuver {text!r}: key {key!r} given twice")
        try:
            num = float(value)
        except ValueError:
            raise ManeuverError(f"maneuver {text!r}: {key}={value!r} is not a number") from None
        if not math.isfinite(num):
            raise ManeuverError(f"maneuver {text!r}: {key}={value!r} must be finite")
        params[key] = num
    return cls(params, condition, spec=text)


def parse(spec: str | Mapping, condition: Condition | None = None) -> Maneuver:
    """Build a maneuver from ``KIND:key=value,...`` (``+`` sums several) or a mapping
    ``{"kind": KIND, key: value, ...}``.

    Raises:
        ManeuverError: unknown kind or key (with a suggestion), missing or conflicting keys,
            non-numeric values, or a reduced frequency without a condition.
    """
    if isinstance(spec, Mapping):
        d = dict(spec)
        kind = d.pop("kind", None)
        if kind is None:
            raise ManeuverError(f"maneuver {spec!r}: mapping needs a 'kind' key")
        spec = _format_spec(str(kind), {k: float(v) if isinstance(v, (int, float)) else v for k, v in d.items()})
    if not isinstance(spec, str) or not spec.strip():
        raise ManeuverError(f"maneuver spec must be a non-empty string, got {spec!r}")
    parts = [_parse_one(s, condition) for s in _SPLIT.split(spec)]
    return parts[0] if len(parts) == 1 else Sum(parts)


def describe() -> str:
    """A help text listing every kind with its keys (for ``rbfnet simulate --help``)."""
    lines = []
    for kind, cls in REGISTRY.items():
        keys = []
        for key, par in cls.PARAMS.items():
            keys.append(
                key if par.default is _REQUIRED else f"{key}={_fmt(par.default) if par.default is not None else 'auto'}"
            )
        lines.append(f"  {kind}: {cls.summary}\n      keys: {', '.join(keys)}")
    return "\n".join(lines)


_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def parse_list(items, condition: Condition | None = None, where: str = "maneuvers") -> list[tuple[str, Maneuver]]:
    """Named maneuvers from a list (e.g. a YAML file's content).

    Each item is a spec string, a mapping ``{name: ..., spec: ...}``, or a mapping with ``kind`` and
    keys; a mapping ``{name: spec, ...}`` is accepted too, and so is a maneuver file's
    ``{maneuvers: [...]}``. Unnamed maneuvers are named ``NN_kind``.

    Raises:
        ManeuverError: naming ``where`` and the item index for anything malformed or duplicated.
    """
    if isinstance(items, Mapping) and set(items) == {"maneuvers"}:  # a maneuver file's top level
        items = items["maneuvers"]
    if isinstance(items, Mapping) and "kind" not in items and "spec" not in items:
        items = [{"name": k, "spec": v} for k, v in items.items()]
    if isinstance(items, (str, Mapping)):
        items = [items]
    if not isinstance(items, (list, tuple)) or not items:
        raise ManeuverError(f"{where}: expected a non-empty list of maneuvers, got {type(items).__name__}")
    out: list[tuple[str, Maneuver]] = []
    for i, item in enumerate(items):
        label = f"{where}: item {i + 1}"
        name = None
        if isinstance(item, Mapping):
            item = dict(item)
            name = item.pop("name", None)
            if "spec" in item:
                spec = item.pop("spec")
                if item:
                    raise ManeuverError(f"{label}: unexpected keys {sorted(item)} beside 'spec'")
            else:
                spec = item
        else:
            spec = item
        try:
            m = parse(spec, condition)
        except ManeuverError as exc:
            raise ManeuverError(f"{label}: {exc}") from None
        if name is None:
            kind = m.kind if not isinstance(m, Sum) else "+".join(p.kind for p in m.parts)
            name = f"{i + 1:02d}_{kind.replace('+', '_')}"
        name = str(name)
        if not _NAME.match(name):
            raise ManeuverError(f"{label}: name {name!r} must be letters, digits, '_', '-', '.' (it names a file)")
        if any(name == n for n, _ in out):
            raise ManeuverError(f"{label}: name {name!r} used twice")
        out.append((name, m))
    return out
