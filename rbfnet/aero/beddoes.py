"""Level 2, ``beddoes-leishman``: the Leishman-Beddoes dynamic-stall model (the paper's RANS).

A semi-empirical surrogate for viscous effects, *not* a RANS solution: it adds to the compressible
attached-flow model (:mod:`rbfnet.aero.indicial`) trailing-edge separation through a Kirchhoff
separation point with boundary-layer and pressure lags, leading-edge separation at a critical
normal force, and the lift and moment of the shed leading-edge vortex (Leishman & Beddoes 1989,
J. AHS 34(3); discrete chain after OpenFAST UAMod=3). Time constants are in semichords
(s = 2 V t / c). With NACA 0012 constants of set (A) (:data:`NACA0012_TABLE`, Leishman & Crouse 1989).

The chain, per time step n:

1. Attached flow: CN_pot = CN_c + CN_nc (indicial model with the airfoil's slope CNa and alpha0).
2. Leading-edge pressure lag: CN' = CN_pot - D_p, D_p the deficiency of CN_pot with T_p.
3. Effective separation angle: alpha_f = CN' / CNa + alpha0.
4. Static separation point (Kirchhoff), mirrored about alpha0:
   f = 1 - 0.3 exp((|alpha_f - alpha0| - da1) / S1) below da1 = alpha1 - alpha0,
   f = 0.04 + 0.66 exp((da1 - |alpha_f - alpha0|) / S2) above; alpha1 is lowered by dalpha1 while the
   angle moves back toward alpha0 (L-B 1989's downstroke delay of reattachment) once the flow has
   separated: by w dalpha1, w rising from 0 at f'' = 0.85 to 1 at f'' = 0.7 (the break), so that
   attached flow has no hysteresis and the loads stay continuous at the turning points.
5. Boundary-layer lag: f'' = f' - D_f, D_f the deficiency of f' with T_f = T_f0 / sigma1.
6. CN_f = CNa (alpha_E - alpha0) ((1 + sqrt f'') / 2)^2 + CN_nc.
7. Leading-edge separation when |CN'| > CN1 starts the vortex clock tau_v (semichords); while
   0 < tau_v <= T_vl the vortex lift accumulates the increments of
   C_V = CNa (alpha_E - alpha0) (1 - ((1 + sqrt f'') / 2)^2), decaying with T_v / sigma3; afterwards
   it only decays. A new vortex is shed every T_vl + T_sh while LE separation persists,
   T_sh = 2 (1 - f'') / St_sh.
8. Moments about c/4: Cm_f = Cm0 + [K0 + K1 (1 - f'') + K2 sin(pi f''^m)] CN_fc (CN_fc the separated
   circulatory normal force), Cm_v = -x_v (1 - cos(pi min(tau_v / T_vl, 1))) CN_v, plus the impulsive
   and pitch-rate moments of the attached model.
9. Chord force CC = eta CNa (alpha_E - alpha0) tan(alpha_E) sqrt(f'') (+ CD0 in drag).

The time-constant modifiers are one documented rule set (:class:`Rules`, after OpenFAST UAMod=3;
aero-models.md §1c.9): while f'' falls (separation) sigma1 = 1, or 1.75 / 2 (f'' above / below 0.7)
under LE separation, and 2 when moving toward alpha0; while f'' rises (reattachment) sigma1 = 0.5,
0.25 with a vortex on the chord, 0.75 when moving away from alpha0. sigma3 = 1 (2 toward alpha0)
with the vortex on the chord, 3 (4 toward alpha0) once it has passed the trailing edge.

The "moving back toward alpha0" test (steps 4, 5, 7) takes the sign of (alpha_34 - alpha0) times
the angle's rate. By default the rate is the centred difference of alpha_34, which looks one sample
ahead; ``causal=True`` takes it from the motion's own rates and accelerations at the same instant
(:func:`rbfnet.aero.model.rate_34`), so that the chain runs one sample at a time
(:class:`Stream`; the states of ``model.states``, :mod:`rbfnet.aero.states`). On pitch cycles the
two agree to the bit; where they part, at a turning point, by first order in the step.

Mach dependence: rows of set (A) at M = 0.3 ... 0.8 are interpolated linearly; below 0.3 the M = 0.3
row is used. The table's constant CNa = 0.113/deg is replaced by the Prandtl-Glauert-consistent
0.113 beta(0.3) / beta(M) per degree (aero-models.md §1c.5); rows at M >= 0.5 are unverified.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, replace

import numpy as np

from ..conditions import Condition
from ..maneuvers import Kinematics
from .indicial import AttachedStream, attached_flow, body_to_wind
from .lag import Deficiency, deficiency, ramp_gain
from .model import AeroModel, Loads, rate_34, transfer_moment

__all__ = ["BeddoesLeishman", "Params", "Rules", "Stream", "NACA0012_TABLE", "params_at", "static_separation"]

_DEG = math.pi / 180.0

#: NACA 0012 set (A) (Leishman & Crouse 1989, as transcribed in laurapla/BLcode2.0; aero-models.md
#: §1c.5). Angles in degrees, time constants in semichords. CNa column: per degree, as printed.
NACA0012_TABLE = {
    #      CNa    alpha0 Cm0     alpha1 dalpha1 S1    S2    K0      K1      K2     Tp   Tf   eta    CN1   Tv   Tvl
    0.30: (0.113, 0.17, -0.0037, 15.25, 2.1, 3.0, 2.3, 0.0025, -0.135, 0.04, 1.7, 3.0, 0.965, 1.45, 6.0, 7.0),
    0.40: (0.113, 0.17, -0.0037, 12.5, 2.0, 3.25, 1.6, 0.006, -0.135, 0.05, 1.8, 2.5, 0.96, 1.2, 6.0, 9.0),
    0.50: (0.113, 0.17, -0.0037, 10.5, 1.45, 3.5, 1.2, 0.02, -0.125, 0.04, 2.0, 2.2, 0.96, 1.05, 6.0, 9.0),
    0.60: (0.113, 0.17, -0.0037, 8.5, 1.0, 4.0, 0.7, 0.038, -0.12, 0.04, 2.5, 2.0, 0.96, 0.92, 6.0, 9.0),
    0.70: (0.113, 0.17, -0.0037, 5.6, 0.8, 4.5, 0.5, 0.03, -0.09, 0.15, 3.0, 2.0, 0.96, 0.68, 6.0, 9.0),
    0.75: (0.113, 0.17, -0.0037, 3.5, 0.2, 3.5, 0.8, 0.001, -0.13, -0.02, 3.3, 2.0, 0.955, 0.5, 6.0, 9.0),
    0.80: (0.113, 0.17, -0.0037, 0.7, 0.1, 0.7, 0.18, -0.01, 0.02, -0.01, 4.3, 2.0, 0.955, 0.18, 4.0, 9.0),
}
#: the M = 0.3 row re-tuned on the 45 *calibration* frames of McAlister et al. (1982)
#: (``python scripts/validate_hierarchy.py --tune``: coordinate descent of the median RMSE of CL
#: and Cm; the 21 validation frames were never used). Table units; x_v is not a table column.
#: Median calibration RMSE CL / Cm: published row 0.113 / 0.0285, calibrated 0.099 / 0.0207
#: (``python scripts/validate_hierarchy.py`` prints both; reports/hierarchy/mcalister_summary.csv).
CALIBRATED_M03 = {
    "tvl": 5.95,
    "tf": 2.1,
    "tp": 1.445,
    "tv": 6.9,
    "s1": 3.9,
    "s2": 1.61,
    "k1": -0.11475,
    "k2": 0.034,
    "x_v": 0.119,
}
CONSTANT_SETS = ("calibrated", "published")
_COLUMNS = (
    "cna",
    "alpha0",
    "cm0",
    "alpha1",
    "dalpha1",
    "s1",
    "s2",
    "k0",
    "k1",
    "k2",
    "tp",
    "tf",
    "eta",
    "cn1",
    "tv",
    "tvl",
)
_ANGLES = {"alpha0", "alpha1", "dalpha1", "s1", "s2"}
VERIFIED_MAX_MACH = 0.45


@dataclass(frozen=True)
class Params:
    """Airfoil constants of the B-L model; angles in radians, times in semichords, cna per radian."""

    cna: float
    alpha0: float
    cm0: float
    alpha1: float
    dalpha1: float
    s1: float
    s2: float
    k0: float
    k1: float
    k2: float
    tp: float
    tf: float
    eta: float
    cn1: float
    tv: float
    tvl: float
    m: float = 2.0  # exponent of f'' in the centre-of-pressure law (L-B 1989)
    st_sh: float = 0.19  # Strouhal number of vortex shedding
    x_v: float = 0.2  # travel of the vortex centre of pressure (fraction of chord) over T_vl
    cd0: float = 0.0  # drag at zero lift added to CD (0: pressure drag, as in McAlister's CD)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class Rules:
    """Time-constant modifiers sigma1 (T_f = T_f0 / sigma1) and sigma3 (T_v = T_v0 / sigma3)."""

    sep: float = 1.0  # f'' falling, no LE separation
    sep_le_attached: float = 1.75  # f'' falling, LE separated, f'' > 0.7
    sep_le_separated: float = 2.0  # f'' falling, LE separated, f'' <= 0.7
    sep_toward: float = 2.0  # f'' falling while the angle moves toward alpha0
    reattach: float = 0.5  # f'' rising
    reattach_vortex: float = 0.25  # f'' rising, vortex over the chord
    reattach_away: float = 0.75  # f'' rising while moving away from alpha0
    vortex_on_chord: float = 1.0  # sigma3, 0 < tau_v <= T_vl
    vortex_on_chord_toward: float = 2.0
    vortex_wake: float = 3.0  # sigma3 otherwise
    vortex_wake_toward: float = 4.0
    delay_start: float = 0.85  # f'' below which the downstroke delay of reattachment (dalpha1) sets in
    delay_full: float = 0.7  # f'' at which all of dalpha1 applies
    moment_force: str = "separated"  # CN in the Kirchhoff moment law: "separated" or "attached"

    def to_dict(self) -> dict:
        return asdict(self)


def params_at(mach: float, constants: str = "calibrated", **overrides: float) -> Params:
    """Set (A) at Mach ``mach`` (rows interpolated, see module docstring), with overrides in SI/rad.

    ``constants``: "calibrated" (the M = 0.3 row tuned on McAlister calibration frames,
    :data:`CALIBRATED_M03`) or "published" (the table as printed).
    """
    if constants not in CONSTANT_SETS:
        raise ValueError(f"beddoes-leishman: constants must be one of {CONSTANT_SETS}, got {constants!r}")
    machs = sorted(NACA0012_TABLE)
    if mach > machs[-1] + 1e-9:
        raise ValueError(f"beddoes-leishman: no NACA 0012 constants above M = {machs[-1]}, got M = {mach}")
    m = min(max(mach, machs[0]), machs[-1])
    table = dict(NACA0012_TABLE)
    extra = {}
    if constants == "calibrated":
        row = list(table[0.30])
        for key, v in CALIBRATED_M03.items():
            if key in _COLUMNS:
                row[_COLUMNS.index(key)] = v
            else:
                extra[key] = v
        table[0.30] = tuple(row)
    rows = np.array([table[k] for k in machs])
    vals = {c: float(np.interp(m, machs, rows[:, j])) for j, c in enumerate(_COLUMNS)}
    beta = lambda x: math.sqrt(1.0 - x * x)  # noqa: E731
    vals["cna"] = vals["cna"] * beta(0.3) / beta(mach)  # Prandtl-Glauert-consistent slope, per degree
    vals["cna"] /= _DEG
    for c in _ANGLES:
        vals[c] *= _DEG
    for key, v in extra.items():
        # non-table constants calibrated at M = 0.3 fade out linearly by the next row (M = 0.4)
        w = float(np.clip((0.4 - m) / 0.1, 0.0, 1.0))
        vals[key] = w * v + (1 - w) * Params.__dataclass_fields__[key].default
    unknown = set(overrides) - set(Params.__dataclass_fields__)
    if unknown:
        raise ValueError(f"beddoes-leishman: unknown constants {sorted(unknown)}")
    vals.update({k: float(v) for k, v in overrides.items()})
    return Params(**vals)


def static_separation(alpha: np.ndarray, p: Params, alpha1: np.ndarray | float | None = None) -> np.ndarray:
    """Kirchhoff separation point f(alpha) in [0.04, 1], mirrored about alpha0 (step 4)."""
    a1 = p.alpha1 if alpha1 is None else alpha1
    d = np.abs(alpha - p.alpha0)
    da1 = a1 - p.alpha0
    below = 1.0 - 0.3 * np.exp(np.minimum(d - da1, 0.0) / p.s1)
    above = 0.04 + 0.66 * np.exp(np.minimum(da1 - d, 0.0) / p.s2)
    return np.where(d <= da1, below, above)


def static_normal_force(alpha: np.ndarray, p: Params) -> np.ndarray:
    """Steady CN(alpha) of the model: CNa (alpha - alpha0) ((1 + sqrt f) / 2)^2."""
    f = static_separation(alpha, p)
    return p.cna * (alpha - p.alpha0) * (0.5 * (1.0 + np.sqrt(f))) ** 2


#: batches up to this size run the sequential chain as a plain Python loop per motion (about
#: 2 us per step); larger ones as a NumPy loop over time vectorised across the batch
PYTHON_CHAIN_MAX_BATCH = 24


def _delay_weight(fpp_prev, start: float, full: float):
    """Share of dalpha1 applied on the way back toward alpha0: 0 while f'' > start (attached flow
    has no hysteresis), 1 once f'' <= full (the flow is past the Kirchhoff break at f = 0.7)."""
    return np.clip((start - fpp_prev) / (start - full), 0.0, 1.0)


class _Chain:
    """Steps 4, 5 and 7 of one motion, one sample at a time (scalar Python): the sequential core of
    :func:`_chain_python` and of a step-by-step run (:class:`Stream`).

    Inputs of a sample: ``d`` = |alpha_f - alpha0| (rad), ``tw`` moving toward alpha0, ``le``
    leading-edge separation, ``c`` the attached circulatory normal force. The static separation
    point f' uses alpha1 lowered by w dalpha1 with w = :func:`_delay_weight` of the previous f''
    while moving toward alpha0. sigma1 index k: 0 sep, 1 sep + LE separated (f'' <= 0.7), 2 sep + LE
    (f'' > 0.7), 3 sep toward alpha0, 4 reattach with vortex on chord, 5 reattach toward alpha0,
    6 reattach away. sigma3 index j: 0 on chord, 1 on chord toward alpha0, 2 wake, 3 wake toward
    alpha0. :meth:`step` returns (f', f'', tau_v, CN_v) of the sample; the first one starts the lags
    in equilibrium with it.
    """

    __slots__ = ("ds", "tvl", "two_tvl", "st_sh", "da1", "dal", "s1", "s2", "w_start", "w_span")
    __slots__ += ("e_f", "g_f", "e_v", "g_v", "started", "f_prev", "fpp", "d_f", "tau", "cnv", "cv_prev")

    def __init__(self, ds: float, p: Params, r: Rules, e_f, g_f, e_v, g_v):
        self.ds, self.tvl, self.two_tvl, self.st_sh = ds, p.tvl, 2.0 * p.tvl, p.st_sh
        self.da1, self.dal, self.s1, self.s2 = p.alpha1 - p.alpha0, p.dalpha1, p.s1, p.s2
        self.w_start, self.w_span = r.delay_start, r.delay_start - r.delay_full
        self.e_f, self.g_f, self.e_v, self.g_v = (list(map(float, x)) for x in (e_f, g_f, e_v, g_v))
        self.started = False

    def step(self, d: float, tw: bool, le: bool, c: float) -> tuple[float, float, float, float]:
        exp, s1, s2 = math.exp, self.s1, self.s2
        if not self.started:
            da1 = self.da1
            fp = 1.0 - 0.3 * exp((d - da1) / s1) if d <= da1 else 0.04 + 0.66 * exp((da1 - d) / s2)
            self.started = True
            self.f_prev = self.fpp = fp
            self.d_f, self.cnv = 0.0, 0.0
            self.tau = self.ds if le else 0.0
            kn = 0.5 * (1.0 + math.sqrt(fp))
            self.cv_prev = c * (1.0 - kn * kn)
            return fp, fp, self.tau, 0.0
        fpp, tau, tvl = self.fpp, self.tau, self.tvl
        a1 = self.da1
        if tw:
            w = (self.w_start - fpp) / self.w_span
            a1 = a1 - self.dal * (0.0 if w < 0.0 else (1.0 if w > 1.0 else w))
        fp = 1.0 - 0.3 * exp((d - a1) / s1) if d <= a1 else 0.04 + 0.66 * exp((a1 - d) / s2)
        if fp < fpp:
            k = 3 if tw else ((1 if fpp <= 0.7 else 2) if le else 0)
        else:
            k = 4 if 0.0 < tau <= tvl else (5 if tw else 6)
        d_f = self.e_f[k] * self.d_f + self.g_f[k] * (fp - self.f_prev)
        f2 = fp - d_f
        f2 = 0.0 if f2 < 0.0 else (1.0 if f2 > 1.0 else f2)
        if le or 0.0 < tau < self.two_tvl:
            tau += self.ds
            if le and tau > tvl + 2.0 * (1.0 - f2) / self.st_sh:
                tau = 0.0
        else:
            tau = 0.0
        kn = 0.5 * (1.0 + math.sqrt(f2))
        cv = c * (1.0 - kn * kn)
        cnv = self.cnv
        if tau > tvl:
            cnv = self.e_v[3 if tw else 2] * cnv
        else:
            j = 1 if tw else 0
            cnv = self.e_v[j] * cnv
            if tau > 0.0:
                cnv += self.g_v[j] * (cv - self.cv_prev)
        if cnv * c < 0.0:
            cnv = 0.0
        self.f_prev, self.fpp, self.d_f, self.tau, self.cnv, self.cv_prev = fp, f2, d_f, tau, cnv, cv
        return fp, f2, tau, cnv


def _chain_python(d_f_arr, toward, lesf, cn_circ, ds, p, r, e_f, g_f, e_v, g_v):
    """:class:`_Chain` for each motion in turn (fast for small batches). Returns (f', f'', tau_v,
    CN_v), (batch, time) each. Must equal :func:`_chain_numpy`."""
    B, N = d_f_arr.shape
    out = np.empty((B, N, 4))
    for b in range(B):
        chain = _Chain(ds, p, r, e_f, g_f, e_v, g_v)
        step = chain.step
        out[b] = [step(*x) for x in zip(d_f_arr[b].tolist(), toward[b].tolist(), lesf[b].tolist(), cn_circ[b].tolist())]
    # (batch, time, 4) -> four (batch, time)
    return out[..., 0], out[..., 1], out[..., 2], out[..., 3]


def _chain_numpy(d_f_arr, toward, lesf, cn_circ, ds, p, r, e_f, g_f, e_v, g_v):
    """Steps 4, 5 and 7 as a loop over time vectorised across the batch (see :func:`_chain_python`)."""
    B, N = d_f_arr.shape
    fpr, fpp, tau, cnv = np.empty((B, N)), np.empty((B, N)), np.empty((B, N)), np.empty((B, N))
    tvl, st_sh = p.tvl, p.st_sh
    da1, dal, s1, s2 = p.alpha1 - p.alpha0, p.dalpha1, p.s1, p.s2

    def f_of(d, a1):
        return np.where(
            d <= a1,
            1.0 - 0.3 * np.exp(np.minimum(d - a1, 0.0) / s1),
            0.04 + 0.66 * np.exp(np.minimum(a1 - d, 0.0) / s2),
        )

    sgn = np.sign(cn_circ)
    f_prev = f_of(d_f_arr[:, 0], da1)
    fpp_prev = f_prev.copy()
    d_f = np.zeros(B)
    tau_n = np.where(lesf[:, 0], ds, 0.0)
    cnv_n = np.zeros(B)
    kn = 0.5 * (1.0 + np.sqrt(fpp_prev))
    cv_prev = cn_circ[:, 0] * (1.0 - kn * kn)
    fpr[:, 0], fpp[:, 0], tau[:, 0], cnv[:, 0] = f_prev, fpp_prev, tau_n, cnv_n
    tw_i = toward.astype(np.int64)
    k_sep0 = np.where(toward, 3, np.where(lesf, 1, 0))
    le_free = lesf & ~toward  # where f'' > 0.7 turns index 1 into 2
    k_att0 = 6 - tw_i
    for n in range(1, N):
        tw = toward[:, n]
        a1 = da1 - dal * np.where(tw, _delay_weight(fpp_prev, r.delay_start, r.delay_full), 0.0)
        fp = f_of(d_f_arr[:, n], a1)
        on_chord = (tau_n > 0.0) & (tau_n <= tvl)
        k_sep = k_sep0[:, n] + (le_free[:, n] & (fpp_prev > 0.7))
        k = np.where(fp < fpp_prev, k_sep, np.where(on_chord, 4, k_att0[:, n]))
        d_f = e_f[k] * d_f + g_f[k] * (fp - f_prev)
        fpp_n = np.clip(fp - d_f, 0.0, 1.0)
        le = lesf[:, n]
        tau_n = np.where(le | ((tau_n > 0.0) & (tau_n < 2.0 * tvl)), tau_n + ds, 0.0)
        tau_n[le & (tau_n > tvl + 2.0 * (1.0 - fpp_n) / st_sh)] = 0.0  # shed the next vortex
        kn = 0.5 * (1.0 + np.sqrt(fpp_n))
        cv = cn_circ[:, n] * (1.0 - kn * kn)
        wake = tau_n > tvl
        j = 2 * wake + tw_i[:, n]
        cnv_n = e_v[j] * cnv_n + (g_v[j] * (cv - cv_prev)) * ((tau_n > 0.0) & ~wake)
        cnv_n[cnv_n * sgn[:, n] < 0.0] = 0.0
        fpr[:, n], fpp[:, n], tau[:, n], cnv[:, n] = fp, fpp_n, tau_n, cnv_n
        f_prev, fpp_prev, cv_prev = fp, fpp_n, cv
    return fpr, fpp, tau, cnv


class BeddoesLeishman(AeroModel):
    """Leishman-Beddoes dynamic stall, NACA 0012 constants (a semi-empirical viscous surrogate)."""

    name = "beddoes-leishman"
    relative_cost = 5.0
    fidelity = "high"
    description = "Leishman-Beddoes dynamic-stall model, NACA 0012 (stands in for RANS CFD; semi-empirical)"
    min_mach = 0.05
    max_mach = 0.8
    revision = "2"  # 2: the downstroke delay (dalpha1) applies only once the flow has separated

    def __init__(
        self,
        params: Params | dict | None = None,
        rules: Rules | dict | None = None,
        rule: str = "exact",
        constants: str = "calibrated",
        causal: bool = False,
    ):
        if constants not in CONSTANT_SETS:
            raise ValueError(f"beddoes-leishman: constants must be one of {CONSTANT_SETS}, got {constants!r}")
        self.constants = constants
        self._params = params if isinstance(params, Params) else None
        self._overrides = dict(params) if isinstance(params, dict) else {}
        self.rules = rules if isinstance(rules, Rules) else Rules(**(rules or {}))
        if self.rules.moment_force not in ("separated", "attached"):
            raise ValueError(f"moment_force must be 'separated' or 'attached', got {self.rules.moment_force!r}")
        self.rule = rule
        self.causal = bool(causal)

    def cache_key(self) -> dict:
        key = super().cache_key()
        key.update(
            constants=self.constants,
            rules=self.rules.to_dict(),
            params=self._params.to_dict() if self._params is not None else dict(sorted(self._overrides.items())),
        )
        if self.causal:  # only when set, so that the default's cached simulations keep their keys
            key["causal"] = True
        return key

    def params(self, cond: Condition) -> Params:
        """The constants used at this condition."""
        if self._params is not None:
            return self._params
        if cond.mach > VERIFIED_MAX_MACH:
            warnings.warn(
                f"beddoes-leishman: NACA 0012 constants at M = {cond.mach:.2f} are unverified "
                "(no dynamic-stall measurements above M = 0.3 back them)",
                stacklevel=3,
            )
        return params_at(cond.mach, self.constants, **self._overrides)

    def run(self, kin: Kinematics, cond: Condition) -> Loads:
        p = self.params(cond)
        r = self.rules
        att = attached_flow(kin, cond, cna=p.cna, alpha0=p.alpha0, rule=self.rule)
        fr = att.frame
        ds = fr.ds
        B = kin.batch

        # steps 2-4, all linear or memoryless: vectorised over (batch, time)
        cn_pot = att.cn_pot
        cn_prime = cn_pot - deficiency(cn_pot, ds / p.tp, rule=self.rule)
        alpha_f = cn_prime / p.cna + p.alpha0
        rel = fr.alpha_34 - p.alpha0
        # moving back toward alpha0: the centred difference of the angle looks one sample ahead; the
        # causal chain takes the rate of alpha_34 from the motion's own rates and accelerations at
        # the same instant (which the centred difference approximates to second order)
        if self.causal:
            V, c, x_p = cond.velocity_mps, cond.chord_m, cond.pivot_xc
            rate = rate_34(kin.theta_dot, kin.theta_ddot, kin.h_dot, kin.h_ddot, V, c, x_p)
        else:
            rate = np.gradient(fr.alpha_34, axis=1)
        toward = rel * rate < 0.0
        lesf = np.abs(cn_prime) > p.cn1
        cn_circ = p.cna * (att.alpha_e - p.alpha0)  # attached circulatory normal force

        # steps 5 and 7: the state-dependent lags, one step at a time
        chain = _chain_python if B <= PYTHON_CHAIN_MAX_BATCH else _chain_numpy
        tables = self._tables(p, ds)
        f_prime, fpp, tau, cnv = chain(np.abs(alpha_f - p.alpha0), toward, lesf, cn_circ, ds, p, r, *tables)

        # steps 6, 8, 9: outputs, vectorised
        kn = (0.5 * (1.0 + np.sqrt(fpp))) ** 2
        cn_fc = cn_circ * kn
        cn = cn_fc + att.cn_nc + cnv
        xcp = p.k0 + p.k1 * (1.0 - fpp) + p.k2 * np.sin(math.pi * fpp**p.m)
        cm_f = p.cm0 + xcp * (cn_fc if r.moment_force == "separated" else cn_circ)
        cm_v = -p.x_v * (1.0 - np.cos(math.pi * np.minimum(tau / p.tvl, 1.0))) * cnv
        cm_c4 = cm_f + cm_v + att.cm_nc + att.cm_qc
        cc = p.eta * cn_circ * np.tan(att.alpha_e) * np.sqrt(fpp)
        cl, cd = body_to_wind(cn, cc, kin.theta)
        cd = cd + p.cd0
        cm = transfer_moment(cm_c4, cn, 0.25, cond.moment_ref_xc)
        return Loads(
            CN=cn,
            Cm=cm,
            CL=cl,
            CD=cd,
            CC=cc,
            lengths=kin.lengths.copy(),
            states={"f2": fpp, "f1": f_prime, "tau_v": tau, "cn_v": cnv, "cn_prime": cn_prime, "alpha_e": att.alpha_e},
        )

    def _tables(self, p: Params, ds: float) -> tuple:
        """(E_f, G_f, E_v, G_v): sigma1 and sigma3 take a few values (:class:`Rules`), so their
        ramp gains are tabulated once and indexed per step (:class:`_Chain`'s k and j)."""
        r = self.rules
        s1_vals = np.array(
            [r.sep, r.sep_le_separated, r.sep_le_attached, r.sep_toward, r.reattach_vortex, r.reattach, r.reattach_away]
        )
        s3_vals = np.array([r.vortex_on_chord, r.vortex_on_chord_toward, r.vortex_wake, r.vortex_wake_toward])
        return ramp_gain(s1_vals * (ds / p.tf), self.rule) + ramp_gain(s3_vals * (ds / p.tv), self.rule)

    def stream(self, cond: Condition, dt: float) -> Stream:
        """The states f'', tau_v, CN_v, f', CN' one sample at a time (:class:`Stream`); needs a
        causal model, whose chain does not look ahead."""
        return Stream(self, cond, dt)

    def with_params(self, **changes) -> BeddoesLeishman:
        """A copy with some constants replaced (for tuning on calibration data)."""
        if self._params is not None:
            return BeddoesLeishman(replace(self._params, **changes), self.rules, self.rule, self.constants, self.causal)
        return BeddoesLeishman({**self._overrides, **changes}, self.rules, self.rule, self.constants, self.causal)


class Stream:
    """The chain of a causal :class:`BeddoesLeishman` one sample at a time, for a step-by-step run.

    :meth:`step` takes the motion at t_n (theta rad, theta_dot rad/s, h_dot m/s, theta_ddot
    rad/s^2, h_ddot m/s^2) and returns (f'', tau_v, CN_v, f', CN') there: the ``states`` of
    :meth:`BeddoesLeishman.run` on the motion sampled every ``dt`` seconds from the first call
    (steady start), to round-off. The "toward alpha0" test takes the rate of alpha_34 from the
    motion's accelerations, not from the next sample, which is why the model must be causal.
    """

    def __init__(self, model: BeddoesLeishman, cond: Condition, dt: float):
        if not model.causal:
            raise ValueError(
                "beddoes-leishman: a step-by-step run needs the causal chain (BeddoesLeishman(causal=True)); "
                "the default one takes a centred difference of the angle, which looks one sample ahead"
            )
        p = self.p = model.params(cond)
        ds = 2.0 * cond.velocity_mps * dt / cond.chord_m
        self._att = AttachedStream(cond, dt, cna=p.cna, alpha0=p.alpha0, rule=model.rule)
        self._dp = Deficiency(ds / p.tp, rule=model.rule)
        self._chain = _Chain(ds, p, model.rules, *model._tables(p, ds))
        self._frame = (cond.velocity_mps, cond.chord_m, cond.pivot_xc)  # rate_34's V, chord, pivot

    def step(
        self, theta: float, theta_dot: float, h_dot: float, theta_ddot: float, h_ddot: float
    ) -> tuple[float, float, float, float, float]:
        p = self.p
        a34, alpha_e, cn_pot = self._att.step(theta, theta_dot, h_dot)
        cn_prime = cn_pot - self._dp.step(cn_pot)
        alpha_f = cn_prime / p.cna + p.alpha0  # the batch's arithmetic, for the same round-off
        tw = (a34 - p.alpha0) * rate_34(theta_dot, theta_ddot, h_dot, h_ddot, *self._frame) < 0.0
        fp, f2, tau, cnv = self._chain.step(
            abs(alpha_f - p.alpha0), tw, abs(cn_prime) > p.cn1, p.cna * (alpha_e - p.alpha0)
        )
        return f2, tau, cnv, fp, cn_prime
