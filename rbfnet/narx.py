"""The recurrent RBF network: the one-step NARX map of Eq. (4) and its closed-loop rollout.

    y[k+1] = W phi(s(x_k)) + L x_k + b,      x_k = [y[k..k-n+1], u[k+lead..k-n+1]]   (windowing)

phi is the Gaussian RBF layer (:mod:`rbfnet.rbf`); ``L x_k`` is the linear term on the regressor
(on by default: in attached flow the linear part carries most of the map, and without it free
runs drift). ``s`` selects what the RBF layer sees: the newest ``rbf_lags`` output lags and
``rbf_lags + lead`` input lags (all n by default, as in the paper). With fewer, the Gaussians
live in a low-dimensional space (the current loads and motion) that a few dozen centres cover,
while the linear term still sees every lag. With ``rbf_lags = 0`` the RBF sees no output at all,
only the newest ``lead`` inputs: the nonlinear part is then driven by the motion alone (with the
input memory channels of :mod:`rbfnet.inputs` it still sees the motion's past), and the fed-back
loads enter the map only linearly. In the stall range, with input memory, that measured better
than Gaussians on the loads (reports/stall.md). Everything here is in standardised units and
knows nothing of files.

A ROM across Mach numbers may schedule the head in M (``head_order`` q >= 1): the RBF weights and
the bias become polynomials in dM = M - M_ref,

    W(dM) = W_0 + sum_j dM^j W_j,   b(dM) = b_0 + sum_j dM^j b_j,   j = 1 ... q,

and the linear term may follow (``linear_order`` r >= 1): L(dM) = L_0 + sum_j dM^j L_j, j = 1 ... r,
its feedback part too, so that the map's poles move with M (the non-circulatory and circulatory
time constants of attached flow do, whatever the time base), which fixed poles and Mach-scheduled
input gains (``mach_order``) cannot follow. Either way every Gaussian's share of the loads varies
smoothly with M: with one head for every M the Gaussians must tell the Mach numbers apart by their
own width along the Mach channel, shared with every other dimension. Gaussians that see M are each
active near one trained Mach number, which leaves their scheduled weights free between
(scripts/mach_probes.py measures both). dM is read off the standardised Mach input channel
(``mach_index``, mapped back by ``mach_scale`` and ``mach_offset``: dM = a u + b). M is constant
over a maneuver, so the fast paths run :meth:`NARX.specialise` (a plain network with the head and
the linear term at that M).
The Gaussians may be blind to some input channels (``blind_inputs``, :class:`RBFLayer` ``blind``):
a ROM across Mach numbers (config ``model.mach_rbf: false``) keeps them off the Mach channel and the
Mach-scheduled inputs, so that they live in the motion and the loads and one Gaussian serves every
Mach number, while M enters through the scheduled head and the linear term.

Closed loop: the prediction y^[k+1] becomes the newest output lag of the next regressor. The
rollout is warm-started with the first n outputs (given, or the steady state of the map) and then
for k = n-1, ..., T-2 computes y^[k+1] = step(x^_k). Because the input part of every regressor is
known in advance, its share of the RBF distances and of the linear term is computed for all k in
one batched product before the loop; the loop only handles the n p output lags.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn

from . import kernel
from .rbf import RBFLayer
from .windowing import regressor_dim, regressors

__all__ = ["NARX", "RolloutDiverged"]


class RolloutDiverged(RuntimeError):
    """A free run left its bound or produced NaN."""

    def __init__(self, step: int, message: str):
        self.step = step
        super().__init__(message)


class NARX(nn.Module):
    """One-step map and closed-loop rollout.

    Args:
        n_out: outputs p (2: CN, Cm).
        n_in: inputs m per time step.
        n_lags: n.
        n_centers: K RBF centres.
        width: "center" or "dim" (see :class:`RBFLayer`).
        linear: include the linear term L x.
        lead: 1 to give the map u[k+1] as well (default), 0 for the paper's Eq. (4).
        rbf_lags: lags the RBF layer sees (0 ... n_lags; None = n_lags; 0 needs lead = 1).
        head_order: q, the head's polynomial order in dM = M - M_ref (0: one head for every M).
        mach_index: with q >= 1 or r >= 1, the input channel that holds M (standardised).
        mach_scale, mach_offset: a, b of dM = a u + b for that channel's u (:meth:`set_mach_affine`).
        blind_inputs: input channels (indices in [0, m)) the Gaussians do not see.
        linear_order: r, the linear term's polynomial order in dM (needs ``linear``).
    """

    # compile-time constants of TorchScript (rbfnet.export): the scheduled branches of a plain
    # network, whose head_s / bias_s / lin_s do not exist, are never compiled
    __constants__ = ["scheduled", "lin_scheduled", "mach_scheduled"]

    def __init__(
        self,
        n_out: int,
        n_in: int,
        n_lags: int = 4,
        n_centers: int = 32,
        width: str = "center",
        linear: bool = True,
        lead: int = 1,
        rbf_lags: int | None = None,
        head_order: int = 0,
        mach_index: int = -1,
        mach_scale: float = 1.0,
        mach_offset: float = 0.0,
        blind_inputs: tuple[int, ...] = (),
        linear_order: int = 0,
    ):
        super().__init__()
        self.n_out, self.n_in, self.n_lags, self.lead = n_out, n_in, n_lags, lead
        self.n_centers, self.width, self.linear = n_centers, width, linear
        self.rbf_lags = n_lags if rbf_lags is None else int(rbf_lags)
        if not (0 if lead else 1) <= self.rbf_lags <= n_lags:
            raise ValueError(
                f"rbf_lags must lie in [{0 if lead else 1}, n_lags = {n_lags}] (lead = {lead}), got {rbf_lags}"
            )
        self.dim = regressor_dim(n_lags, n_out, n_in, lead)
        # regressor entries the RBF sees: y[k .. k-r+1] then u[k+lead .. k-r+1]
        self._ry = self.rbf_lags * n_out
        self._ru = (self.rbf_lags + lead) * n_in
        self.rbf_dim = self._ry + self._ru
        self.head_order, self.mach_index, self.linear_order = int(head_order), int(mach_index), int(linear_order)
        if self.head_order < 0 or self.linear_order < 0 or (self.linear_order and not linear):
            raise ValueError(
                f"head_order and linear_order must be >= 0 (linear_order with a linear term), got "
                f"{head_order}, {linear_order}"
            )
        # Q: the highest power of dM the map reads
        self.n_powers = max(self.head_order, self.linear_order)
        if self.n_powers and not 0 <= self.mach_index < n_in:
            raise ValueError(
                f"head_order {head_order} / linear_order {linear_order} needs the Mach input channel's index "
                f"in [0, {n_in}), got {mach_index}"
            )
        self.blind_inputs = tuple(sorted({int(i) for i in blind_inputs}))
        if any(not 0 <= i < n_in for i in self.blind_inputs):
            raise ValueError(f"blind_inputs {blind_inputs} must be input channels in [0, {n_in})")
        # the RBF part's entries of channel i, u[k + lead .. k - r + 1]: s[ry + j m + i]
        blind = tuple(self._ry + j * n_in + i for j in range(self.rbf_lags + lead) for i in self.blind_inputs)
        self.rbf = RBFLayer(self.rbf_dim, n_centers, width, blind)
        self.head = nn.Linear(n_centers, n_out)
        self.lin = nn.Linear(self.dim, n_out, bias=False) if linear else None
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)
        if self.lin is not None:
            nn.init.zeros_(self.lin.weight)
        self.scheduled, self.lin_scheduled = self.head_order > 0, self.linear_order > 0
        self.mach_scheduled = self.n_powers > 0
        if self.head_order:
            self.head_s = nn.Parameter(torch.zeros(self.head_order, n_out, n_centers))  # W_j, j = 1 .. q
            self.bias_s = nn.Parameter(torch.zeros(self.head_order, n_out))  # b_j
        if self.linear_order:
            self.lin_s = nn.Parameter(torch.zeros(self.linear_order, n_out, self.dim))  # L_j, j = 1 .. r
        # dM = mach_scale u + mach_offset: plain floats, exact whatever the network's dtype
        self.mach_scale, self.mach_offset = float(mach_scale), float(mach_offset)

    # -- the Mach schedule of the head ---------------------------------------------------------
    def set_mach_affine(self, scale: float, offset: float) -> None:
        """dM = scale * u + offset for the standardised Mach channel u (scale = its std, offset =
        its mean - M_ref)."""
        self.mach_scale, self.mach_offset = float(scale), float(offset)

    def _powers(self, u_mach: torch.Tensor) -> torch.Tensor:
        """(...,) standardised M -> (..., Q): dM^1 ... dM^Q, Q = max(q, r)."""
        dm = u_mach * self.mach_scale + self.mach_offset
        return torch.stack([dm**j for j in range(1, self.n_powers + 1)], dim=-1)

    def _powers_x(self, x: torch.Tensor) -> torch.Tensor:
        """(..., D) regressors -> (..., Q): M from the newest input block u[k + lead]."""
        return self._powers(x[..., self.n_lags * self.n_out + self.mach_index])

    def dmach(self, u: np.ndarray) -> np.ndarray:
        """(..., m) standardised inputs -> (...,) dM = M - M_ref (float64)."""
        return np.asarray(u, dtype=np.float64)[..., self.mach_index] * self.mach_scale + self.mach_offset

    @torch.no_grad()
    def specialise(self, dmach: float) -> NARX:
        """A plain network (``head_order`` and ``linear_order`` 0) with this one's head and linear
        term at dM = ``dmach``: the same map for every input whose Mach channel says dM, on this
        one's device and dtype."""
        out = NARX(
            self.n_out,
            self.n_in,
            self.n_lags,
            self.n_centers,
            self.width,
            self.linear,
            self.lead,
            self.rbf_lags,
            blind_inputs=self.blind_inputs,
        )
        p = self.rbf.centers
        out.to(device=p.device, dtype=p.dtype)
        keep = {k: v for k, v in self.state_dict().items() if k.split(".")[0] in ("rbf", "head", "lin")}
        out.load_state_dict(keep)
        pw = torch.tensor([float(dmach) ** j for j in range(1, self.n_powers + 1)], dtype=p.dtype, device=p.device)
        if self.head_order:
            q = self.head_order
            out.head.weight.add_(torch.einsum("j,jpk->pk", pw[:q], self.head_s))
            out.head.bias.add_(pw[:q] @ self.bias_s)
        if self.linear_order:
            out.lin.weight.add_(torch.einsum("j,jpd->pd", pw[: self.linear_order], self.lin_s))
        return out.requires_grad_(False)

    def _by_mach(self, u_first: np.ndarray):
        """Rows of a batch grouped by their dM (from (B, m) standardised inputs): [(dM, rows)]."""
        dm = self.dmach(u_first)
        key = np.round(dm, 12)  # rows of one Mach number, whatever the last bits of their standardisation
        return [(float(dm[rows[0]]), rows) for rows in (np.nonzero(key == v)[0] for v in np.unique(key))]

    # -- the map ------------------------------------------------------------------------------
    def rbf_input(self, x: torch.Tensor) -> torch.Tensor:
        """(..., D) -> (..., D_rbf): the part of the regressor the RBF layer sees."""
        if self.rbf_lags == self.n_lags:
            return x
        ny = self.n_lags * self.n_out
        return torch.cat([x[..., : self._ry], x[..., ny : ny + self._ru]], dim=-1)

    def features(self, x: torch.Tensor, schedule: bool = True) -> torch.Tensor:
        """(..., D) -> (..., K (q + 1) [+ D (r + 1)] + q + 1): what the head combines linearly (for
        ridge fits): phi, phi dM^j (j = 1 .. q), x, x dM^j (j = 1 .. r), dM^j (j = 1 .. q), 1.
        ``schedule=False``: those of one head for every M, (..., K [+ D] + 1)."""
        phi = self.rbf(self.rbf_input(x))
        pw = self._powers_x(x) if schedule and self.n_powers else None  # (..., Q)
        return self.columns(phi, x if self.linear else None, pw)

    def columns(self, phi: torch.Tensor, linear: torch.Tensor | None, pw: torch.Tensor | None) -> torch.Tensor:
        """The head's columns in the one order :meth:`load_columns` reads: phi (..., K), phi dM^j
        (j = 1 .. q), the linear term's entries (..., L) if any, those times dM^j (j = 1 .. r),
        dM^j (j = 1 .. q), 1; the scheduled ones only if ``pw`` (..., Q) is given."""
        q, r = (self.head_order, self.linear_order) if pw is not None else (0, 0)
        parts = [phi] + [phi * pw[..., j : j + 1] for j in range(q)]
        if linear is not None:
            parts += [linear] + [linear * pw[..., j : j + 1] for j in range(r)]
        if q:
            parts.append(pw[..., :q])
        return torch.cat([*parts, torch.ones_like(phi[..., :1])], dim=-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """One step: regressors (..., D) -> next outputs (..., p)."""
        phi = self.rbf(self.rbf_input(x))
        y = self.head(phi)
        if self.lin is not None:
            y = y + self.lin(x)
        if self.mach_scheduled:
            pw = self._powers_x(x)  # (..., Q)
            if self.scheduled:
                pq = pw[..., : self.head_order]
                y = y + torch.einsum("...k,jpk,...j->...p", phi, self.head_s, pq) + pq @ self.bias_s
            if self.lin_scheduled:
                y = y + torch.einsum("...d,jpd,...j->...p", x, self.lin_s, pw[..., : self.linear_order])
        return y

    @torch.no_grad()
    def set_head(self, coef: torch.Tensor) -> None:
        """Load head weights from a coefficient matrix (F, p) of :meth:`features`."""
        self.load_columns(coef, 0)

    @torch.no_grad()
    def load_columns(self, coef: torch.Tensor, lin_from: int) -> None:
        """Write coefficients (F, p) of :meth:`columns` into the head, their linear-term entries
        into ``lin.weight[:, lin_from:]`` (0: the whole regressor; n p: its input part alone)."""
        k, q = self.n_centers, self.head_order
        self.head.weight.copy_(coef[:k].T)
        for j in range(q):
            self.head_s[j].copy_(coef[k * (j + 1) : k * (j + 2)].T)
        o = k * (q + 1)
        if self.linear:
            d = self.dim - lin_from
            self.lin.weight[:, lin_from:] = coef[o : o + d].T
            o += d
            for j in range(self.linear_order):
                self.lin_s[j, :, lin_from:] = coef[o : o + d].T
                o += d
        if q:
            self.bias_s.copy_(coef[o : o + q])
        self.head.bias.copy_(coef[-1])

    def head_coef(self) -> torch.Tensor:
        """The (F, p) coefficient matrix of :meth:`features` that :meth:`set_head` takes."""
        parts = [self.head.weight.T]
        if self.head_order:
            parts += [w.T for w in self.head_s]
        if self.linear:
            parts += [self.lin.weight.T] + [w.T for w in (self.lin_s if self.linear_order else ())]
        if self.head_order:
            parts.append(self.bias_s)
        return torch.cat(parts + [self.head.bias[None]])

    # -- closed loop --------------------------------------------------------------------------
    def _input_part(self, u: torch.Tensor) -> torch.Tensor:
        """(B, T, m) -> (B, T - n, (n + lead) m): the input lags of every regressor."""
        B, T, _ = u.shape
        dummy = u.new_zeros(B, T, self.n_out)
        x, _ = regressors(dummy, u, self.n_lags, self.lead)
        return x[..., self.n_lags * self.n_out :]

    def rollout(
        self,
        u: torch.Tensor,
        y_init: torch.Tensor | None = None,
        bound: float | None = None,
        y0: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Free run over the whole input sequence.

        Args:
            u: (B, T, m) standardised inputs.
            y_init: (B, n, p) the first n outputs. If ``None``, the run starts from steady flow: the
                past is taken as steady at u[:, 0] with loads ``y0`` (or, without ``y0``, the map's
                fixed point there), so that only row 0 is given and rows 1 ... are predictions.
            bound: stop with :class:`RolloutDiverged` if |y| exceeds it (standardised units) or NaN.
            y0: (B, p) the steady initial outputs (e.g. the trim loads), used when y_init is None.

        Returns:
            (B, T, p): rows [0, n) equal to ``y_init`` (if given) and row k + 1 = step(x^_k).
        """
        B, T, m = u.shape
        n, p = self.n_lags, self.n_out
        if T <= n:
            raise ValueError(f"a rollout needs more than n_lags = {n} steps, got {T}")
        if y_init is None:
            # the infinite past was steady at u[0]: pad n - 1 copies of u[0] in front, start every
            # lag at the map's fixed point, and drop the padding from the result
            pad = u[:, :1].expand(B, n - 1, m)
            start = self.steady_state(u[:, 0]) if y0 is None else y0
            ys = start.unsqueeze(1).expand(B, n, p)
            try:
                return self.rollout(torch.cat([pad, u], dim=1), ys, bound)[:, n - 1 :]
            except RolloutDiverged as exc:  # report the step of the caller's sequence, not of the padded one
                k = exc.step - (n - 1)
                raise RolloutDiverged(k, f"free run diverged at step {k} of {T}: |y| > {bound:g} or NaN") from None
        ui = self._input_part(u)  # (B, T - n, (n + lead) m)
        d_y = n * p
        ry = self._ry  # output lags the RBF sees: y_hist[:, :ry]
        ur = ui[..., : self._ru]  # input lags the RBF sees
        c = self.rbf.seen_centers()  # (K, D_rbf)
        if self.rbf.masked:  # blind entries are inputs' (blind_inputs): zeroed like the centres'
            ur = ur * self.rbf.sees[ry:]
        inv2 = torch.exp(-2.0 * self.rbf.log_beta)  # (K, 1 | D_rbf)
        if self.width == "center":
            w2y = inv2[:, 0]  # (K,)
            cy = c[:, :ry]  # (K, r p)
            # input share of ||s(x) - c||^2 / beta^2 for every step: (B, T - n, K)
            du = ((ur * ur).sum(-1, keepdim=True) - 2.0 * ur @ c[:, ry:].T + (c[:, ry:] ** 2).sum(-1)) * w2y
            c2y = (cy * cy).sum(-1)  # (K,)
        else:
            w2 = self.rbf.inv_width2()  # (K, D_rbf), 0 along blind entries
            w2y, w2u = w2[:, :ry], w2[:, ry:]
            cy, cu = c[:, :ry], c[:, ry:]
            du = (ur * ur) @ w2u.T - 2.0 * ur @ (cu * w2u).T + (cu * cu * w2u).sum(-1)
            c2y = (cy * cy * w2y).sum(-1)
        bias, wh = self.head.bias, self.head.weight  # (p,), (p, K)
        lw = self.lin.weight if self.linear else None  # (p, D)
        pw = self._powers(u[:, 0, self.mach_index]) if self.n_powers else None  # (B, Q): M is constant per run
        if self.head_order:  # each maneuver's head at its own M: (B, 1, p), (B, p, K)
            pq = pw[:, : self.head_order]
            bias = (bias + pq @ self.bias_s)[:, None]
            wh = wh + torch.einsum("bj,jpk->bpk", pq, self.head_s)
        if self.linear_order:  # and its own linear term: (B, p, D)
            lw = lw + torch.einsum("bj,jpd->bpd", pw[:, : self.linear_order], self.lin_s)
        if lw is None:
            base = bias + ui.new_zeros(B, T - n, p)  # (B, T - n, p)
        elif lw.dim() == 2:
            base = bias + ui @ lw[:, d_y:].T
        else:
            base = bias + torch.einsum("btd,bpd->btp", ui, lw[:, :, d_y:])
        ly = lw[..., :d_y] if lw is not None else None  # (p, n p) or (B, p, n p)
        # y_hist[:, j] = y[k - j]: newest first
        y_hist = y_init.flip(1).reshape(B, d_y)  # (B, n p)
        outs = [y_init[:, j] for j in range(n)]
        # per-step views by unbind, not du[:, r]: the backward of T indexings would scatter T
        # full-size zero gradients (O(T^2 K)), the one of unbind stacks them once
        du_r, base_r = du.unbind(1), base.unbind(1)  # T - n tensors of (B, K) and (B, p)
        for r in range(T - n):  # r = k - (n - 1): predicts y[k + 1] = y[r + n]
            yr = y_hist[:, :ry]
            if self.width == "center":
                dy = ((yr * yr).sum(-1, keepdim=True) - 2.0 * yr @ cy.T + c2y) * w2y
            else:
                dy = (yr * yr) @ w2y.T - 2.0 * yr @ (cy * w2y).T + c2y
            phi = torch.exp(-(dy + du_r[r]).clamp_min(0.0))  # (B, K)
            y_next = (phi @ wh.T if wh.dim() == 2 else torch.einsum("bk,bpk->bp", phi, wh)) + base_r[r]
            if ly is not None:
                y_next = y_next + (y_hist @ ly.T if ly.dim() == 2 else torch.einsum("bd,bpd->bp", y_hist, ly))
            if bound is not None and not bool(torch.isfinite(y_next).all() and y_next.abs().max() <= bound):
                raise RolloutDiverged(r + n, f"free run diverged at step {r + n} of {T}: |y| > {bound:g} or NaN")
            outs.append(y_next)
            y_hist = torch.cat([y_next, y_hist[:, :-p]], dim=-1)  # shift in the newest output
        return torch.stack(outs, dim=1)  # (B, T, p)

    @torch.no_grad()
    def rollout_fast(self, u: np.ndarray, y0: np.ndarray | None = None, bound: float | None = None) -> np.ndarray:
        """The same free run as :meth:`rollout` (steady start) in float64, for inference.

        Runs in the compiled kernel (:func:`rbfnet.kernel.rollout`, one C loop per maneuver, the
        batch over threads), or without it in :meth:`NumpyMap.rollout`: the one fast path and the
        one fallback of the reference map :meth:`forward`, both tested equal to :meth:`rollout`.

        Args:
            u: (B, T, m) standardised inputs.
            y0: (B, p) steady initial outputs, or None for the map's fixed point at u[:, 0].
            bound: as in :meth:`rollout`.

        Returns:
            (B, T, p) standardised outputs; row 0 is the steady start.
        """
        B, T, m = u.shape
        n = self.n_lags
        u = np.asarray(u, dtype=np.float64)
        if self.n_powers:  # one plain network per Mach number of the batch
            out = np.empty((B, T, self.n_out))
            for dm, rows in self._by_mach(u[:, 0]):
                out[rows] = self.specialise(dm).rollout_fast(
                    u[rows], None if y0 is None else np.asarray(y0)[rows], bound
                )
            return out
        arrays = self._kernel_arrays() if kernel.available() else None  # once, for the start and the run
        fallback = None if arrays is not None else self.numpy_map()
        if y0 is not None:
            start = np.asarray(y0, dtype=np.float64)
        elif arrays is not None:
            start = self._steady_numpy(u[:, 0], arrays=arrays)
        else:
            start = fallback.steady_state(u[:, 0])
        # u_pad[:, j] = u[:, j - (n - 1)]: the steady past, n - 1 copies of u[:, 0], then the motion
        u_pad = np.concatenate([np.broadcast_to(u[:, :1], (B, n - 1, m)), u], axis=1)  # (B, T + n - 1, m)
        if fallback is not None:
            return fallback.rollout(u_pad, start, bound)
        out, _ = kernel.rollout(
            np.ascontiguousarray(u_pad),
            start,
            n=n,
            lead=self.lead,
            ry=self._ry,
            ru=self._ru,
            bound=bound,
            threads=torch.get_num_threads(),
            **arrays,
        )
        if bound is not None:  # the kernel stops a maneuver beyond the bound; NaN is found here
            _check(out[:, 1:], 1, T, bound)
        return out

    def _plain(self, what: str) -> None:
        if self.n_powers:
            raise ValueError(
                f"{what}: a network with a Mach-scheduled head or linear term has one map per Mach number; "
                "specialise(dM) first"
            )

    def _kernel_arrays(self) -> dict[str, np.ndarray]:
        """The weights as :func:`rbfnet.kernel.rollout` takes them, float64."""
        self._plain("the kernel's arrays")
        c = self.rbf.seen_centers().detach().cpu().double()  # (K, D_rbf)
        w = self.rbf.inv_width2().detach().cpu().double()  # (K, D_rbf): 1 / beta^2, 0 along blind entries
        lin = (
            self.lin.weight.detach().cpu().double()
            if self.lin is not None
            else torch.zeros(self.n_out, self.dim, dtype=torch.float64)
        )  # (p, D)
        return {
            "c": c.T.numpy(),
            "w": w.T.numpy(),
            "W": self.head.weight.detach().cpu().double().numpy(),
            "L": lin.numpy(),
            "bias": self.head.bias.detach().cpu().double().numpy(),
        }

    def _quadratic(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``G`` and the head ``wh`` (K, p) of the fast rollout, float64 on the CPU.

        With s = the RBF part of the regressor, output lags y_r (ry entries) then input lags u_r (ru),
        and w = 1 / beta^2 (per centre, or per centre and dimension)::

            -d_k = -sum_j w_kj s_j^2 + 2 sum_j w_kj c_kj s_j - sum_j w_kj c_kj^2

        ``G`` ((ry + n p + ru + (n + lead) m + 1), (K + p)) maps ``f = [y_r^2, y_hist, u_r^2,
        u_lags, 1]`` to ``(-d_1, ..., -d_K, L x + b)``: y_hist and u_lags begin with y_r and u_r.
        """
        self._plain("the quadratic form")
        n, p, ry, ru = self.n_lags, self.n_out, self._ry, self._ru
        c = self.rbf.seen_centers().detach().cpu().double()  # (K, D_rbf)
        w = self.rbf.inv_width2().detach().cpu().double()  # (K, D_rbf), 0 along blind entries
        K, ny = c.shape[0], n * p
        nu = self.dim - ny  # (n + lead) m
        lin = (
            self.lin.weight.detach().cpu().double()
            if self.lin is not None
            else torch.zeros(p, self.dim, dtype=torch.float64)
        )
        G = torch.zeros(ry + ny + ru + nu + 1, K + p, dtype=torch.float64)
        o = 0
        G[o : o + ry, :K] = -w[:, :ry].T  # y_r^2
        o += ry
        G[o : o + ry, :K] = 2.0 * (w[:, :ry] * c[:, :ry]).T  # y_hist (y_r first)
        G[o : o + ny, K:] = lin[:, :ny].T
        o += ny
        G[o : o + ru, :K] = -w[:, ry:].T  # u_r^2
        o += ru
        G[o : o + ru, :K] = 2.0 * (w[:, ry:] * c[:, ry:]).T  # u_lags (u_r first)
        G[o : o + nu, K:] = lin[:, ny:].T
        o += nu
        G[o, :K] = -(w * c * c).sum(-1)  # 1
        G[o, K:] = self.head.bias.detach().cpu().double()
        return G, self.head.weight.detach().cpu().double().T.contiguous()

    def numpy_map(self) -> NumpyMap:
        """The one-step map as float64 NumPy arrays (for step-by-step inference; see NumpyMap)."""
        return NumpyMap(self)

    def one_step(self, y: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """Teacher-forced predictions (B, T - n, p) of y[:, n:] from the true lags."""
        x, _ = regressors(y, u, self.n_lags, self.lead)
        return self(x)

    @torch.no_grad()
    def steady_state(self, u0: torch.Tensor, iterations: int = 50, tol: float = 1e-12) -> torch.Tensor:
        """Fixed point y* = step([y*, ..., y*, u0, ..., u0]) for each row of u0 (B, m) -> (B, p).

        Solved in float64 by :meth:`NumpyMap.steady_state` (the C kernel, or :class:`FixedPoint`),
        returned on u0's device and dtype.
        """
        u0n = u0.detach().cpu().double().numpy()
        if self.n_powers:  # each row at its own Mach number
            y = np.empty((u0n.shape[0], self.n_out))
            for dm, rows in self._by_mach(u0n):
                y[rows] = self.specialise(dm)._steady_numpy(u0n[rows], iterations, tol)
        else:
            y = self._steady_numpy(u0n, iterations, tol)
        return torch.as_tensor(y, dtype=u0.dtype, device=u0.device)

    def _steady_numpy(self, u0: np.ndarray, iterations: int = 50, tol: float = 1e-12, arrays=None) -> np.ndarray:
        """:meth:`steady_state` of (B, m) float64 inputs: in C where the kernel is (on ``arrays``,
        the :meth:`_kernel_arrays` when already made), else :class:`FixedPoint` in float64."""
        if kernel.available():
            arrays = arrays if arrays is not None else self._kernel_arrays()
            return kernel.steady(
                u0, n=self.n_lags, lead=self.lead, ry=self._ry, ru=self._ru, iterations=iterations, tol=tol, **arrays
            )
        p = next(self.parameters())
        net = self if (p.dtype, p.device.type) == (torch.float64, "cpu") else _float64_copy(self)
        return _fixed_point_numpy(net, u0, iterations, tol)


class FixedPoint(nn.Module):
    """Steady outputs of a one-step map: the fixed point y* = F(y*) of F(y) = step([y, ..., y], u_hist).

    The one steady-state solve of the package: the loaded ROM's without the C kernel (which runs
    the same steps, ``kernel.c``; :meth:`NumpyMap.steady_state`) and the exported step
    (:mod:`rbfnet.export`, TorchScript and ONNX, so elementwise ops and a fixed loop): 10 plain
    iterations y <- F(y) from 0, then Newton on g(y) = F(y) - y with g's (p, p) Jacobian by central
    differences. The plain iteration alone contracts by the sum of the lag coefficients, close to 1
    for a slowly varying system: after 200 iterations a trained ROM can still be 3e-3 standard
    deviations from its fixed point; Newton converges quadratically.

    Args:
        step: module, regressors (B, D) -> next outputs (B, p), D = n p + (n + lead) m.
        n_lags: n; n_out: p.
        iterations: Newton steps at most.
        tol: stop once max |g| < tol (standardised) or g is not finite; 0 runs every step (a graph
            of fixed size, as ONNX needs).
    """

    def __init__(self, step: nn.Module, n_lags: int, n_out: int, iterations: int, tol: float = 0.0):
        super().__init__()
        self.step = step
        self.n, self.p = int(n_lags), int(n_out)
        self.iterations, self.tol = int(iterations), float(tol)

    def forward(self, u_hist: torch.Tensor) -> torch.Tensor:
        """(B, (n + lead) m) standardised input lags (a steady past: u0 repeated) -> (B, p)
        standardised outputs; a singular Jacobian takes the plain step y <- F(y), and rows whose
        plain iteration runs off are not finite (an unstable map: the rollout's bound reports it)."""
        B, p, n = u_hist.shape[0], self.p, self.n
        y = u_hist.new_zeros(B, p)
        for _ in range(10):
            y = self.step(torch.cat([y.repeat(1, n), u_hist], dim=-1))
        # central differences: h ~ eps^(1/3) of the dtype keeps the Jacobian's error near eps^(2/3)
        # (1e-12 in float64), so convergence stays quadratic
        h = 1e-6 if u_hist.dtype == torch.float64 else 3e-3
        eye = torch.eye(p, dtype=u_hist.dtype, device=u_hist.device)
        # one step call per Newton step: y, then y + h e_q and y - h e_q for q = 1 .. p, of each row
        shifts = torch.cat([torch.zeros_like(eye[:1]), h * eye, -h * eye], dim=0)  # (2p + 1, p)
        u_probe = u_hist.unsqueeze(1).expand(B, 2 * p + 1, u_hist.shape[1]).reshape(B * (2 * p + 1), -1)
        for _ in range(self.iterations):
            probe = (y.unsqueeze(1) + shifts.unsqueeze(0)).reshape(B * (2 * p + 1), p)  # (B (2p + 1), p)
            fp = self.step(torch.cat([probe.repeat(1, n), u_probe], dim=-1)).reshape(B, 2 * p + 1, p)
            g = fp[:, 0] - y  # (B, p)
            if self.tol > 0.0:
                if not bool(torch.isfinite(g).all()) or float(g.abs().max()) < self.tol:
                    break
            jac = ((fp[:, 1 : p + 1] - fp[:, p + 1 :]) / (2 * h)).transpose(1, 2) - eye  # (B, p, p): dg_i/dy_q
            dy = solve(jac, g)
            y = torch.where(torch.isfinite(dy), y - dy, y + g)  # singular: the plain step y <- F(y)
        return y


def _float64_copy(net: NARX) -> NARX:
    """A frozen float64 CPU copy of ``net`` (the steady solve's without the kernel)."""
    return copy.deepcopy(net).to("cpu", torch.float64).requires_grad_(False)


@torch.no_grad()
def _fixed_point_numpy(net: NARX, u0: np.ndarray, iterations: int, tol: float) -> np.ndarray:
    """:class:`FixedPoint` of a float64 CPU ``net`` at (B, m) standardised inputs -> (B, p)."""
    u_hist = torch.from_numpy(np.tile(u0, (1, net.n_lags + net.lead)))  # (B, (n + lead) m): a steady past
    return FixedPoint(net, net.n_lags, net.n_out, iterations, tol)(u_hist).numpy()


def solve(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """x (B, p) with a x = b for a (B, p, p), b (B, p): Gauss-Jordan elimination with partial
    pivoting in elementwise ops and gathers (ONNX has no linear solve); a singular ``a`` gives
    rows that are not finite."""
    B, p = b.shape[0], b.shape[1]
    m = torch.cat([a, b.unsqueeze(-1)], dim=-1)  # (B, p, p + 1)
    rows = torch.arange(p, device=b.device).unsqueeze(0).expand(B, p)  # (B, p)
    for k in range(p):
        piv = torch.argmax(m[:, k:, k].abs(), dim=1).unsqueeze(1) + k  # (B, 1): the pivot row
        kk = torch.full_like(rows, k)
        perm = torch.where(rows == kk, piv.expand(B, p), torch.where(rows == piv, kk, rows))  # swap rows k, piv
        m = torch.gather(m, 1, perm.unsqueeze(-1).expand(B, p, p + 1))
        pivot_row = m[:, k : k + 1, :] / m[:, k : k + 1, k : k + 1]  # (B, 1, p + 1)
        m = m - m[:, :, k : k + 1] * pivot_row  # clears column k, row k too
        m = torch.where((rows == kk).unsqueeze(-1), pivot_row.expand(B, p, p + 1), m)
    return m[:, :, p]


def _check(block, first: int, T: int, bound: float) -> None:
    """RolloutDiverged at the first step of ``block`` (B, b, p) that is not finite or beyond ``bound``."""
    a = np.asarray(block)
    with np.errstate(invalid="ignore"):
        bad = ~(np.isfinite(a) & (np.abs(a) <= bound))
    if bad.any():
        step = first + int(np.nonzero(bad.any(axis=(0, 2)))[0][0])
        raise RolloutDiverged(step, f"free run diverged at step {step} of {T}: |y| > {bound:g} or NaN")


class NumpyMap:
    """The one-step map ``y = W^T phi(x_rbf) + b + L x`` of a :class:`NARX` in float64 NumPy: the
    fallback of the compiled kernel (the stepper's per-call map, and the free run and steady solve
    where no kernel is built).

    A copy of the weights at construction, arranged as in :meth:`NARX._quadratic`: one product
    ``f @ G`` with ``f = [y_r^2, y_hist, u_r^2, u_lags, 1]`` gives minus every centre's squared
    distance and the linear term together (y_r, u_r: the RBF part of the regressor x = [y_hist,
    u_lags]). One call on a (D,) regressor costs a few microseconds, where the torch module pays
    its dispatch overhead on every small op: what a simulator calling the ROM once per step needs.
    """

    def __init__(self, net: NARX):
        G, wh = net._quadratic()
        self.G, self.w_head = G.numpy(), wh.numpy()  # (ry + n p + ru + (n + lead) m + 1, K + p), (K, p)
        self.K = self.w_head.shape[0]
        self.n_lags, self.lead, self.p = net.n_lags, net.lead, net.n_out
        self.ny, self.ry, self.ru = net.n_lags * net.n_out, net._ry, net._ru
        # the per-call form: rows [y_r^2, u_r^2 | y_hist, u_lags | 1], so that f = [s^2, x, 1] with
        # s = (y_r, u_r) and x the regressor, in one concatenation of three parts
        ny, ry, ru = self.ny, self.ry, self.ru
        sq = np.r_[0:ry, ry + ny : ry + ny + ru]
        lin = np.r_[ry : ry + ny, ry + ny + ru : self.G.shape[0] - 1]
        self._G_call = np.concatenate([self.G[sq], self.G[lin], self.G[-1:]])  # (D_rbf + D + 1, K + p)
        self._full = net.rbf_lags == net.n_lags  # s = x
        self._one = np.ones(1)
        # the steady solve: in C on the kernel's arrays, or without the kernel FixedPoint on a
        # float64 copy of the network (each form only where it is used)
        self._in_c = kernel.available()
        self._arrays = net._kernel_arrays() if self._in_c else None
        self._net = None if self._in_c else _float64_copy(net)

    def steady_state(self, u0: np.ndarray, iterations: int = 50, tol: float = 1e-12) -> np.ndarray:
        """Steady outputs: the fixed point y* = F(y*) of F(y) = map([y, ..., y], [u0, ..., u0]),
        by the same solve in C (:func:`rbfnet.kernel.steady`), or without the kernel by
        :class:`FixedPoint` on a float64 copy of the network taken at construction.

        Args:
            u0: (B, m) standardised inputs.
            iterations: Newton steps at most; the iterate is returned if |g| stays above ``tol``.
            tol: max |F(y) - y| (standardised) to stop at.

        Returns:
            (B, p) standardised outputs; rows whose iteration runs off are not finite (an
            unstable map: the rollout's bound reports it).
        """
        u0 = np.asarray(u0, dtype=np.float64)
        if self._in_c:  # the same solve in C (rbfnet_steady_one, the FMU's too)
            return kernel.steady(
                u0,
                n=self.n_lags,
                lead=self.lead,
                ry=self.ry,
                ru=self.ru,
                iterations=iterations,
                tol=tol,
                **self._arrays,
            )
        return _fixed_point_numpy(self._net, u0, iterations, tol)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """(..., D) regressors (standardised) -> (..., p) next outputs (standardised)."""
        s = x if self._full else np.concatenate((x[..., : self.ry], x[..., self.ny : self.ny + self.ru]), axis=-1)
        one = self._one if x.ndim == 1 else np.ones(x.shape[:-1] + (1,))
        z = np.concatenate((s * s, x, one), axis=-1) @ self._G_call  # (..., K + p): (-d, L x + b)
        return np.exp(z[..., : self.K]) @ self.w_head + z[..., self.K :]

    def rollout(self, u_pad: np.ndarray, start: np.ndarray, bound: float | None = None) -> np.ndarray:
        """The free run of :meth:`NARX.rollout_fast` from ``start``.

        The inputs' share of ``f @ G`` is one matrix product per block of steps; each step adds the
        outputs' share (two small products), then one exp and one product with the head. The
        bound is checked once per block.

        Args:
            u_pad: (B, T + n - 1, m) standardised inputs, u_pad[:, j] = u[:, j - (n - 1)] (the
                first n - 1 rows: the steady past).
            start: (B, p) standardised outputs at step 0.
            bound: as in :meth:`NARX.rollout`.

        Returns:
            (B, T, p) standardised outputs; row 0 is ``start``.
        """
        n, lead, p, K, ry, ru, ny = self.n_lags, self.lead, self.p, self.K, self.ry, self.ru, self.ny
        B, m = u_pad.shape[0], u_pad.shape[2]
        T = u_pad.shape[1] - (n - 1)
        lags = n + lead
        # windows[:, r] = u_pad[:, r ... r + n + lead - 1] (a view): step r + 1 predicts y[r + 1]
        # from the input lags u[r + lead], ..., u[r - n + 1] = windows[:, r] newest first
        windows = np.lib.stride_tricks.sliding_window_view(u_pad, lags, axis=1)  # (B, T - lead, m, n + lead)
        g_sq, g_hist, g_u = self.G[:ry], self.G[ry : ry + ny], self.G[ry + ny :]
        S = T - 1
        out = np.empty((B, T, p))
        out[:, 0] = start
        y_hist = np.tile(start, (1, n))  # (B, n p): y[k], ..., y[k - n + 1], newest first
        block = max(1, min(S, int(2**23 // max(B * (K + p), 1))))  # bounds the (B, b, K + p) buffer
        for r0 in range(0, S, block):
            # (B, b, (n + lead) m): the input part of the regressors of steps r0 + 1 ... r0 + b
            blk = windows[:, r0 : r0 + block, :, ::-1].transpose(0, 1, 3, 2).reshape(B, -1, lags * m)
            b = blk.shape[1]
            f_u = np.concatenate([blk[..., :ru] * blk[..., :ru], blk, np.ones((B, b, 1))], axis=2)
            z_u = f_u @ g_u  # (B, b, K + p): the inputs' share
            with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is caught by the bound
                for i in range(b):
                    # step r0 + 1 + i: z = y_r^2 g_sq + y_hist g_hist + z_u[:, i] = (-d_1 ... -d_K, L x + b)
                    yr = y_hist[:, :ry]
                    z = (yr * yr) @ g_sq + y_hist @ g_hist + z_u[:, i]  # (B, K + p)
                    y = np.exp(z[:, :K]) @ self.w_head + z[:, K:]  # (B, p)
                    out[:, r0 + 1 + i] = y
                    y_hist = np.concatenate((y, y_hist[:, :-p]), axis=1)
            if bound is not None:
                _check(out[:, r0 + 1 : r0 + 1 + b], r0 + 1, T, bound)
        return out
