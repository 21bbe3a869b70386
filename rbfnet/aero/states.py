"""Hidden states of a model of the hierarchy as input channels of the ROM (``model.states``).

In the stall range the loads follow states that the motion's recent past sets only through a
nonlinear, history-dependent chain: how far the trailing-edge separation point has moved (f''),
how long ago the leading-edge vortex formed (tau_v, semichords) and how much vortex lift has built
up (CN_v). The input memory channels (:mod:`rbfnet.inputs`) are linear lags of the angle and cannot
switch on at stall onset; the Gaussians of the ROM can place centres on these states instead. A
physics model run beside the ROM on the same motion gives them, from the motion alone (never from
the ROM's own free run, so they carry no feedback error).

- ``beddoes-leishman``: the Leishman-Beddoes dynamic-stall model (:mod:`rbfnet.aero.beddoes`)
  with the NACA 0012 constants of the *published* table (``constants="published"``, Leishman &
  Crouse 1989), not the calibrated ones of the built-in hierarchy's truth: a model a user can run
  on any motion, whose time constants differ from the data's (T_vl 7 against 5.95, T_f 3 against
  2.1 semichords). Channels ``bl_f2`` (f'', 0 ... 1), ``bl_tau_v`` (min(tau_v, 15), semichords:
  the vortex clock, 0 in attached flow, counting from the leading-edge separation; past the
  vortex's passage, about 2 T_vl, its value no longer matters) and ``bl_cn_v`` (the vortex normal
  force, nondimensional).
- ``beddoes-leishman-sep``: the same chain, and ``bl_f1``, f' (0 ... 1): the static separation
  point at the lagged angle of attack, before the boundary-layer lag T_f that makes f'' of it. The
  data's T_f (2.1) is shorter than the printed table's (3): f'' lags the truth's separation, and
  f' lets the Gaussians re-time it.
- ``beddoes-leishman-sep-cn``: and ``bl_cn_prime``, CN' (the potential normal force after the
  leading-edge pressure lag T_p, whose crossing of CN1 starts the vortex clock).

Constants: each function takes ``constants``, overrides of the published table's (a
:class:`rbfnet.aero.beddoes.Params` field -> value, radians and semichords), None or empty for the
table as printed; ``model.states_fit`` fits them on the training loads
(:mod:`rbfnet.aero.calibration`) and the ROM keeps them (``ROM.state_constants``).

The names are :data:`rbfnet.inputs.STATE_CHANNELS` (the config checks them there); the model is
simulated on the motion at the motion's own sample interval, started from steady flow, at the
motion's flight condition, with the causal chain (``causal=True``: the "moving back toward alpha0"
test takes the rate of the angle from the motion's rates and accelerations at the same instant,
where the hierarchy's level takes a centred difference that looks one sample ahead; the two agree
but for samples at a turning point). So the states at t[k] depend on the motion up to t[k] only, and
:func:`stream` gives them one sample at a time, equal to :func:`compute` to round-off: the
step-by-step run (:meth:`rbfnet.rom.ROM.stepper`) of a ROM with states uses it. The exports
(TorchScript, ONNX, FMU) carry the same chain (:mod:`rbfnet.chain`). Arrays are
(time, channel) for one motion.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from ..conditions import Condition
from ..inputs import STATE_CHANNELS, check_states
from ..maneuvers import Motion
from .beddoes import BeddoesLeishman

__all__ = ["STATE_MODELS", "TAU_V_CAP_SEMICHORDS", "compute", "model_for", "stream"]

# overrides (_key) -> its model: one per set of fitted constants a process meets
_MODELS: dict[tuple[tuple[str, float], ...], BeddoesLeishman] = {}

#: the vortex clock tau_v is capped here (semichords): past about 2 T_vl the vortex has left
TAU_V_CAP_SEMICHORDS = 15.0


def _key(constants: Mapping[str, float] | None) -> tuple[tuple[str, float], ...]:
    """A hashable, ordered form of ``constants`` (empty: the published table)."""
    return tuple(sorted((str(k), float(v)) for k, v in (constants or {}).items()))


class _Beddoes:
    """``beddoes-leishman`` and its longer runs of channels: the published constants (with the
    overrides ``constants``), the causal chain; ``n`` of the chain's channels f'', tau_v, CN_v, f',
    CN' (STATE_CHANNELS' order)."""

    #: the published table's model (no overrides)
    model = BeddoesLeishman(constants="published", causal=True)

    def __init__(self, n: int):
        self.n = int(n)

    @classmethod
    def model_for(cls, constants: Mapping[str, float] | None, keep: bool = True) -> BeddoesLeishman:
        """The causal model of the published table with ``constants`` overriding its values (kept
        for the next call unless ``keep`` is false: a fit tries many)."""
        key = _key(constants)
        if not key:
            return cls.model
        if key in _MODELS:
            return _MODELS[key]
        model = BeddoesLeishman(params=dict(key), constants="published", causal=True)
        if keep:
            _MODELS[key] = model
        return model

    def compute(self, motion: Motion, condition: Condition, constants: Mapping[str, float] | None = None) -> np.ndarray:
        st = self.model_for(constants).simulate([motion], condition).states
        tau = np.minimum(st["tau_v"][0], TAU_V_CAP_SEMICHORDS)
        # (batch = 1, time) each -> (time, n), in the order of STATE_CHANNELS
        cols = (st["f2"][0], tau, st["cn_v"][0], st["f1"][0], st["cn_prime"][0])
        return np.stack(cols[: self.n], axis=-1)

    def stream(self, condition: Condition, dt_s: float, constants: Mapping[str, float] | None = None):
        chain, n = self.model_for(constants).stream(condition, dt_s), self.n

        def step(theta: float, theta_dot: float, h_dot: float, theta_ddot: float, h_ddot: float) -> np.ndarray:
            f2, tau, cnv, fp, cnp = chain.step(theta, theta_dot, h_dot, theta_ddot, h_ddot)
            return np.array([f2, min(tau, TAU_V_CAP_SEMICHORDS), cnv, fp, cnp][:n])

        return step


#: name -> the model's states: ``compute(motion, condition)`` -> (time, channels) and
#: ``stream(condition, dt_s)`` -> a function of one sample; the names' channels are STATE_CHANNELS
STATE_MODELS = {name: _Beddoes(len(ch)) for name, ch in STATE_CHANNELS.items() if name.startswith("beddoes-leishman")}
if set(STATE_MODELS) != set(STATE_CHANNELS):  # one list of names, two homes: keep them one
    raise ImportError(f"rbfnet.aero.states: models {sorted(STATE_MODELS)} but channels for {sorted(STATE_CHANNELS)}")


def model_for(constants: Mapping[str, float] | None = None, keep: bool = True) -> BeddoesLeishman:
    """The states' B-L model (causal, the published table) with ``constants`` overriding its values
    (kept for later calls unless ``keep`` is false)."""
    return _Beddoes.model_for(constants, keep)


def compute(
    name: str, motion: Motion, condition: Condition, constants: Mapping[str, float] | None = None
) -> np.ndarray:
    """(time, channels) hidden states of the model ``name`` on ``motion`` at ``condition``, one row
    per sample of the motion (row k the states at t[k], after the step that reaches it); with
    ``constants`` overriding the published table's (module docstring)."""
    check_states(name)
    if name is None:
        raise ValueError("aero.states.compute: no state model named")
    out = STATE_MODELS[name].compute(motion, condition, constants)[: len(motion)]
    if out.shape[1] != len(STATE_CHANNELS[name]):
        raise RuntimeError(f"state model {name!r}: {out.shape[1]} columns for {len(STATE_CHANNELS[name])} channels")
    return out


def stream(
    name: str, condition: Condition, dt_s: float, constants: Mapping[str, float] | None = None
) -> Callable[..., np.ndarray]:
    """The states of the model ``name`` one sample at a time, every ``dt_s`` seconds: a function of
    the motion at the new instant (theta rad, theta_dot rad/s, h_dot m/s, theta_ddot rad/s^2,
    h_ddot m/s^2) that returns the (channels,)
    states there; its n-th call equals row n of :func:`compute` of the motion sampled at those
    instants, to round-off (the first call starts from steady flow)."""
    check_states(name)
    if name is None:
        raise ValueError("aero.states.stream: no state model named")
    return STATE_MODELS[name].stream(condition, float(dt_s), constants)
