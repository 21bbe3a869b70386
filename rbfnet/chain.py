"""A physics model's hidden states (``model.states``) as a torch step, for the exports.

:func:`rbfnet.aero.states.stream` runs the states of the causal Leishman-Beddoes chain one sample at
a time in Python floats; :class:`BeddoesStep` is the same chain for a batch of motions in torch, with
no data-dependent control flow (every branch of :class:`rbfnet.aero.beddoes._Chain` is a
``torch.where``, every per-case time constant a table lookup), so that it scripts (TorchScript) and
traces (ONNX) inside :class:`rbfnet.export.StepModule`. Its memory is an explicit (B, 15) state:

    state = [ X1, X2        deficiencies of alpha_34 (the circulatory lag, rad),
              D_a, D_q      deficiencies of alpha_c4 and q (the impulsive terms),
              D_p           deficiency of CN_pot (the leading-edge pressure lag),
              alpha_34, alpha_c4, q, CN_pot   at the previous sample,
              f', f'', D_f  separation point and its boundary-layer lag at the previous sample,
              tau_v, CN_v   vortex clock (semichords) and vortex lift at the previous sample,
              C_V           the vortex-lift driver at the previous sample ]

Row k of a run started at the first sample (:meth:`BeddoesStep.start`) and continued with
:meth:`BeddoesStep.forward` equals :func:`rbfnet.aero.states.compute` of the motion, to round-off
(``tests/test_export.py``). One flight condition: a ROM across Mach numbers with states is not
exported (its constants would follow M at every step).

``chain.c`` is the same chain in C (the FMU's, ``rbfnet/fmu.c`` includes it). :func:`native` runs it
over a whole motion, compiled on first use as the rollout kernel is (:func:`rbfnet.kernel.build`,
without -ffast-math): what :meth:`rbfnet.rom.ROM.predict` computes the states with, where the Python
chain of :mod:`rbfnet.aero.states` costs more than the free run itself. Without a compiler, or with
``RBFNET_KERNEL=0``, :func:`native` returns None and the Python chain runs: the same states to
round-off (``tests/test_states.py``).
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from torch import nn

from . import kernel
from .aero import states as aero_states
from .aero.beddoes import BeddoesLeishman
from .aero.indicial import A1, A2, B1, B2, time_constants
from .aero.lag import ramp_gain
from .aero.model import quarter_chord, rate_34
from .ccode import formulas_header
from .conditions import Condition
from .inputs import STATE_CHANNELS
from .maneuvers import Motion

__all__ = ["BeddoesStep", "CONSTANTS", "N_OUT", "STATE_SIZE", "step_module", "native", "native_stream", "C_SOURCE"]

#: the chain in C (the FMU includes it; :func:`native` compiles it alone)
C_SOURCE = Path(__file__).with_name("chain.c")

#: width of :class:`BeddoesStep`'s state (module docstring)
STATE_SIZE = 15
#: channels the chain computes (f'', tau_v, CN_v, f', CN'; chain.c's BL_OUT): a state model of
#: :data:`rbfnet.inputs.STATE_CHANNELS` reads a leading run of them
N_OUT = 5
#: :meth:`BeddoesStep.constants`: these attributes in this order, then the tables E_f, G_f (7 each,
#: sigma1's cases k) and E_v, G_v (4 each, sigma3's cases j); the FMU's C chain reads them so
#: (``BL_*`` in rbfnet/fmu.c)
CONSTANTS = (
    "e1", "g1", "e2", "g2", "ea", "ga", "eq", "gq", "ep", "gp", "cna", "alpha0", "cn1", "da1", "dal",
    "s1", "s2", "w_start", "w_span", "ds", "tvl", "st_sh", "cap", "inv_m", "V", "chord", "pivot",
)  # fmt: skip


def _gains(decay: float, gain: float, rule: str) -> tuple[float, float]:
    """(E, A G) of a Duhamel recurrence D_n = E D_{n-1} + A G (x_n - x_{n-1}) (rbfnet.aero.lag)."""
    e, g = ramp_gain(decay, rule)
    return float(e), float(gain) * float(g)


class BeddoesStep(nn.Module):
    """The causal B-L chain of ``model`` at ``condition``, one ROM step ``dt_s`` (s) at a time.

    Both methods take the motion at the new instant as the exports do, (B, 6): theta (rad),
    theta_dot (rad/s), h (m), h_dot (m/s), theta_ddot (rad/s^2), h_ddot (m/s^2) (the accelerations
    give the rate of alpha_34 of the "toward alpha0" test), and ``atan_hv`` (B,) = atan(h_dot / V)
    (rad, computed by the caller: numpy's, or the export's ONNX-safe one); they return the (B, n)
    states, the first ``n`` of f'', min(tau_v, 15) (semichords), CN_v, f', CN' (the order of
    :data:`rbfnet.inputs.STATE_CHANNELS`), with the (B, 15) state.
    """

    def __init__(self, model: BeddoesLeishman, condition: Condition, dt_s: float, n: int = 3):
        super().__init__()
        if not 1 <= n <= N_OUT:
            raise ValueError(f"chain.BeddoesStep: n = {n} of the chain's {N_OUT} channels")
        self.n = int(n)
        if not model.causal:
            raise ValueError("chain.BeddoesStep: the states' model must be causal (its chain must not look ahead)")
        p, r, rule = model.params(condition), model.rules, model.rule
        V, c = condition.velocity_mps, condition.chord_m
        self.V, self.chord, self.pivot = V, c, condition.pivot_xc
        self.inv_m = 1.0 / condition.mach
        ds = 2.0 * V * dt_s / c
        b2 = condition.beta**2
        tc = time_constants(condition)
        self.e1, self.g1 = _gains(B1 * b2 * ds, A1, rule)
        self.e2, self.g2 = _gains(B2 * b2 * ds, A2, rule)
        self.ea, self.ga = _gains(dt_s / tc["T_alpha"], 1.0, rule)
        self.eq, self.gq = _gains(dt_s / tc["T_q"], 1.0, rule)
        self.ep, self.gp = _gains(ds / p.tp, 1.0, rule)
        self.cna, self.alpha0, self.cn1 = p.cna, p.alpha0, p.cn1
        self.da1, self.dal, self.s1, self.s2 = p.alpha1 - p.alpha0, p.dalpha1, p.s1, p.s2
        self.w_start, self.w_span = r.delay_start, r.delay_start - r.delay_full
        self.ds, self.tvl, self.st_sh = ds, p.tvl, p.st_sh
        self.cap = aero_states.TAU_V_CAP_SEMICHORDS
        e_f, g_f, e_v, g_v = model._tables(p, ds)  # sigma1 cases k = 0..6, sigma3 cases j = 0..3
        self.register_buffer("e_f", torch.as_tensor(e_f, dtype=torch.float64))
        self.register_buffer("g_f", torch.as_tensor(g_f, dtype=torch.float64))
        self.register_buffer("e_v", torch.as_tensor(e_v, dtype=torch.float64))
        self.register_buffer("g_v", torch.as_tensor(g_v, dtype=torch.float64))

    @torch.jit.ignore
    def constants(self) -> list[float]:
        """Every constant of the chain as floats, in the order of :data:`CONSTANTS` (the FMU's)."""
        tables = [float(x) for t in (self.e_f, self.g_f, self.e_v, self.g_v) for x in t.tolist()]
        return [float(getattr(self, name)) for name in CONSTANTS] + tables

    def _f(self, d: torch.Tensor, a1: torch.Tensor) -> torch.Tensor:
        """Static separation point f'(|alpha_f - alpha0| = d) with break angle a1 - alpha0 (step 4)."""
        zero = torch.zeros_like(d)
        below = 1.0 - 0.3 * torch.exp(torch.minimum(d - a1, zero) / self.s1)
        above = 0.04 + 0.66 * torch.exp(torch.minimum(a1 - d, zero) / self.s2)
        return torch.where(d <= a1, below, above)

    def _cv(self, c: torch.Tensor, f2: torch.Tensor) -> torch.Tensor:
        kn = 0.5 * (1.0 + torch.sqrt(f2))
        return c * (1.0 - kn * kn)

    def _out(
        self, f2: torch.Tensor, tau: torch.Tensor, cnv: torch.Tensor, fp: torch.Tensor, cnp: torch.Tensor
    ) -> torch.Tensor:
        cols = [f2, torch.clamp(tau, max=self.cap), cnv, fp, cnp]
        return torch.stack(cols[: self.n], dim=-1)  # (B, n)

    @torch.jit.export
    def start(self, motion: torch.Tensor, atan_hv: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Steady flow at the first sample: the lags in equilibrium with it (deficiencies zero)."""
        alpha_c4, q, a34 = quarter_chord(motion[:, 0], motion[:, 1], -atan_hv, self.V, self.chord, self.pivot)
        # in equilibrium alpha_E = alpha_34 and the impulsive terms and the pressure lag are zero
        c = self.cna * (a34 - self.alpha0)
        d = torch.abs(c / self.cna + self.alpha0 - self.alpha0)
        fp = self._f(d, torch.full_like(d, self.da1))
        zero = torch.zeros_like(d)
        tau = torch.where(torch.abs(c) > self.cn1, torch.full_like(d, self.ds), zero)
        # the order of the module docstring's state
        state = torch.stack(
            [zero, zero, zero, zero, zero, a34, alpha_c4, q, c, fp, fp, zero, tau, zero, self._cv(c, fp)], dim=-1
        )
        return self._out(fp, tau, zero, fp, c), state

    def forward(
        self, motion: torch.Tensor, atan_hv: torch.Tensor, state: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One sample: the chain of :class:`rbfnet.aero.beddoes._Chain`, every branch a where."""
        theta, theta_dot, h_dot = motion[:, 0], motion[:, 1], motion[:, 3]
        theta_ddot, h_ddot = motion[:, 4], motion[:, 5]
        x1, x2, d_a, d_q, d_p = state[:, 0], state[:, 1], state[:, 2], state[:, 3], state[:, 4]
        a34_o, ac4_o, q_o, cnp_o = state[:, 5], state[:, 6], state[:, 7], state[:, 8]
        f_prev, fpp, d_f, tau, cnv, cv_o = (
            state[:, 9],
            state[:, 10],
            state[:, 11],
            state[:, 12],
            state[:, 13],
            state[:, 14],
        )
        alpha_c4, q, a34 = quarter_chord(theta, theta_dot, -atan_hv, self.V, self.chord, self.pivot)
        # attached flow (rbfnet.aero.indicial.AttachedStream) and the pressure lag
        x1 = self.e1 * x1 + self.g1 * (a34 - a34_o)
        x2 = self.e2 * x2 + self.g2 * (a34 - a34_o)
        alpha_e = a34 - x1 - x2
        d_a = self.ea * d_a + self.ga * (alpha_c4 - ac4_o)
        d_q = self.eq * d_q + self.gq * (q - q_o)
        cn_pot = self.cna * (alpha_e - self.alpha0) + (4.0 * self.inv_m * d_a + d_q * self.inv_m)
        d_p = self.ep * d_p + self.gp * (cn_pot - cnp_o)
        cn_prime = cn_pot - d_p
        d = torch.abs(cn_prime / self.cna + self.alpha0 - self.alpha0)
        # moving back toward alpha0
        tw = (a34 - self.alpha0) * rate_34(theta_dot, theta_ddot, h_dot, h_ddot, self.V, self.chord, self.pivot) < 0.0
        le = torch.abs(cn_prime) > self.cn1
        c = self.cna * (alpha_e - self.alpha0)
        # step 4: f' with the downstroke delay of reattachment
        w = torch.clamp((self.w_start - fpp) / self.w_span, 0.0, 1.0)
        fp = self._f(d, self.da1 - self.dal * torch.where(tw, w, torch.zeros_like(w)))
        # step 5: the case k of sigma1 (rbfnet.aero.beddoes._Chain)
        one = torch.ones_like(fp)
        k_sep = torch.where(tw, 3.0 * one, torch.where(le, torch.where(fpp <= 0.7, one, 2.0 * one), 0.0 * one))
        on_chord = (tau > 0.0) & (tau <= self.tvl)
        k_att = torch.where(on_chord, 4.0 * one, torch.where(tw, 5.0 * one, 6.0 * one))
        k = torch.where(fp < fpp, k_sep, k_att).long()
        d_f = self.e_f[k] * d_f + self.g_f[k] * (fp - f_prev)
        f2 = torch.clamp(fp - d_f, 0.0, 1.0)
        # step 7: the vortex clock, a new vortex shed every T_vl + T_sh under LE separation
        running = le | ((tau > 0.0) & (tau < 2.0 * self.tvl))
        tau = torch.where(running, tau + self.ds, torch.zeros_like(tau))
        tau = torch.where(le & (tau > self.tvl + 2.0 * (1.0 - f2) / self.st_sh), torch.zeros_like(tau), tau)
        cv = self._cv(c, f2)
        wake = tau > self.tvl
        j = (wake.long() * 2 + tw.long()).long()
        building = (tau > 0.0) & ~wake
        cnv = self.e_v[j] * cnv + torch.where(building, self.g_v[j] * (cv - cv_o), torch.zeros_like(cnv))
        cnv = torch.where(cnv * c < 0.0, torch.zeros_like(cnv), cnv)
        new = torch.stack([x1, x2, d_a, d_q, d_p, a34, alpha_c4, q, cn_pot, fp, f2, d_f, tau, cnv, cv], dim=-1)
        return self._out(f2, tau, cnv, fp, cn_prime), new


def step_module(
    name: str, condition: Condition, dt_s: float, constants: Mapping[str, float] | None = None
) -> BeddoesStep:
    """The torch step of the state model ``name`` (:data:`rbfnet.aero.states.STATE_MODELS`), with
    ``constants`` overriding the published table's (``ROM.state_constants``)."""
    aero_states.check_states(name)
    if not name.startswith("beddoes-leishman"):  # pragma: no cover - the B-L chain's names only today
        raise ValueError(f"chain: no torch step for the state model {name!r}")
    model = aero_states.STATE_MODELS[name].model_for(constants)
    return BeddoesStep(model, condition, float(dt_s), len(STATE_CHANNELS[name]))


# the compiled chain: tried once a process; None where it cannot be built (no compiler, or disabled)
_lib: ctypes.CDLL | None = None
_tried = False
# (condition, dt_s, overrides) -> the chain's constants, a float64 array
_constants: dict = {}


def _library() -> ctypes.CDLL | None:
    global _lib, _tried
    if os.environ.get("RBFNET_KERNEL", "1") == "0":
        return None
    if not _tried:
        _tried = True
        cc = kernel.compiler()
        if cc is not None:
            main = '#include <math.h>\n#include <string.h>\n#include "formulas.h"\n#include "chain.c"\n'
            files = {"main.c": main, "formulas.h": formulas_header(), "chain.c": C_SOURCE.read_text()}
            try:
                lib = ctypes.CDLL(str(kernel.build("chain", files, "main.c", cc, ["-O2", "-fPIC", "-shared"])))
            except OSError:  # the Python chain runs instead (the kernel's own build warns about compilers)
                return None
            d = ctypes.POINTER(ctypes.c_double)
            lib.rbfnet_bl_run.restype = ctypes.c_int
            lib.rbfnet_bl_run.argtypes = [d, ctypes.c_long, d, d]
            vp = ctypes.c_void_p  # the stepper's call passes raw addresses: no conversion a step
            lib.rbfnet_bl_one.restype = ctypes.c_int
            lib.rbfnet_bl_one.argtypes = [vp, ctypes.c_long, vp, vp, vp, vp]
            _lib = lib
    return _lib


def _chain_constants(name: str, condition: Condition, dt: float, constants: Mapping[str, float] | None) -> np.ndarray:
    key = (condition, dt, tuple(sorted((constants or {}).items())))
    if key not in _constants:
        _constants[key] = np.asarray(step_module(name, condition, dt, constants).constants(), dtype=np.float64)
    return _constants[key]


def native_stream(name: str, condition: Condition, dt_s: float, constants: Mapping[str, float] | None = None):
    """The compiled chain one sample a call, as :func:`rbfnet.aero.states.stream` (the same
    arguments, the same (n,) states to round-off), for :class:`rbfnet.rom.Stepper`; None where the
    chain is not compiled (the caller streams the Python chain)."""
    aero_states.check_states(name)
    lib = _library()
    if lib is None or not name.startswith("beddoes-leishman"):
        return None
    n = len(STATE_CHANNELS[name])
    k = _chain_constants(name, condition, float(dt_s), constants)
    state, mo, out = np.zeros(STATE_SIZE), np.zeros(6), np.zeros(N_OUT)
    # raw addresses of arrays that the closure holds (buffers), so that they live as long as it;
    # the steady start on the first call
    buffers = (k, state, mo, out)
    ka, sa, ma, oa = (a.ctypes.data for a in buffers)
    first = [1]
    call = lib.rbfnet_bl_one

    def step(theta: float, theta_dot: float, h_dot: float, theta_ddot: float, h_ddot: float) -> np.ndarray:
        k, state, mo, out = buffers
        mo[0], mo[1], mo[3], mo[4], mo[5] = theta, theta_dot, h_dot, theta_ddot, h_ddot
        call(ka, first[0], sa, ma, oa, sa)
        first[0] = 0
        return out[:n].copy()

    return step


def native(
    name: str, motion: Motion, condition: Condition, constants: Mapping[str, float] | None = None
) -> np.ndarray | None:
    """(time, n) the states of :func:`rbfnet.aero.states.compute` (f'', min(tau_v, 15), CN_v[, f',
    CN']) by the compiled chain, at the motion's own sample interval; None where the chain is not compiled or
    the motion's samples are not evenly spaced (the caller runs the Python chain)."""
    aero_states.check_states(name)
    lib = _library()
    t = np.asarray(motion.t, dtype=float)
    if lib is None or not name.startswith("beddoes-leishman") or len(t) < 2:
        return None
    dt = float(t[1] - t[0])
    if not np.allclose(np.diff(t), dt, rtol=1e-9, atol=0.0):
        return None
    k = _chain_constants(name, condition, dt, constants)
    # (T, 6) rows of the motion, C order
    mo = np.ascontiguousarray(
        np.stack([motion.theta, motion.theta_dot, motion.h, motion.h_dot, motion.theta_ddot, motion.h_ddot], axis=-1),
        dtype=np.float64,
    )
    out = np.empty((len(t), N_OUT))  # every channel of the chain; the model reads the first n
    ptr = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
    lib.rbfnet_bl_run(ptr(k), len(t), ptr(mo), ptr(out))
    return np.ascontiguousarray(out[:, : len(STATE_CHANNELS[name])])
