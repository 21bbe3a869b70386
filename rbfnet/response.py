"""The free run as a linear function of the head: an exact output-error fit when the RBF sees no loads.

With ``rbf_lags = 0`` the one-step map (:mod:`rbfnet.narx`) splits into a part driven by the
motion alone and a linear feedback of the past outputs:

    y[k+1] = Ly h_k + Theta^T z_k,     h_k = [y[k], y[k-1], ..., y[k-n+1]]     (newest first)
    z_k    = [phi(u[k+1] with its memory), u[k+lead] ... u[k-n+1], 1]           (F features)

Theta (F, p) holds the head: the RBF weights, the input part of the linear term and the bias. In a
free run the outputs fed back are the ROM's own, but z_k never depends on them, so for a fixed Ly
the free run is *linear* in Theta:

    y^[k] = y_hom[k] + sum_{f, i} Theta[f, i] R[k, (i, f), :]

where ``y_hom`` is the loop's response to its steady start alone and R[:, (i, f)] the loop's
response to feature f injected into output i. The Theta that minimises the free-run error of whole
training maneuvers (the output-error objective of system identification, what the free phase's
gradient steps approach over windows) is then one ridge solve. The feedback Ly keeps the value the
teacher phase gave it: an output-error Gauss-Newton on (Ly, Theta) moved the stall ROM's training
error by under 1 % (reports/stall.md), and fixing Ly keeps the loop's poles, hence its stability.

Runs start as :meth:`NARX.rollout` does without ``y_init``: the past steady at u[0] with the loads
y[0]. Row k of every array here is sample k of the run. Standardised units throughout.
"""

from __future__ import annotations

import torch

from .narx import NARX

__all__ = ["features", "loop_responses", "steady_response", "normal_equations", "ridge_solve", "solve", "set_head"]


def features(net: NARX, u: torch.Tensor) -> torch.Tensor:
    """(T, m) standardised inputs -> (T - 1, F) z_r, r = 0 ... T - 2, driving y[r + 1].

    F = K (q + 1) + (n + lead) m (r + 1) + q + 1: the Gaussians of u[r + lead] (``rbf_lags = 0``),
    with a Mach-scheduled head (``head_order`` q) the Gaussians times dM^j, the input lags (with the
    linear term only), with a scheduled linear term (``linear_order`` r) those times dM^j, dM^j, 1
    (the order of :meth:`NARX.columns`).
    """
    if net.rbf_lags != 0:
        raise ValueError(f"the free run is linear in the head only with rbf_lags = 0 (this network: {net.rbf_lags})")
    n = net.n_lags
    # the steady past: n - 1 copies of u[0] in front, as the rollout pads (regressor r then predicts
    # sample r + 1 of the unpadded run)
    up = torch.cat([u[:1].expand(n - 1, -1), u])[None]  # (1, T + n - 1, m)
    ui = net._input_part(up)[0]  # (T - 1, (n + lead) m)
    phi = net.rbf(ui[:, : net._ru])  # (T - 1, K)
    # M is constant over a run: dM^j of its first sample, (T - 1, q)
    pw = net._powers(u[0, net.mach_index]).expand(ui.shape[0], -1) if net.n_powers else None
    return net.columns(phi, ui if net.linear else None, pw)  # (T - 1, F)


def _feedback(net: NARX, u: torch.Tensor) -> torch.Tensor:
    """(p, n p) Ly of a run with inputs u (T, m): at its Mach number with a scheduled linear term,
    zeros without a linear term (then the free run is the map itself)."""
    d_y = net.n_lags * net.n_out
    if net.lin is None:
        return u.new_zeros(net.n_out, d_y)
    ly = net.lin.weight[:, :d_y]
    if net.linear_order:  # M is constant over a run: Ly + sum_j dM^j Ly_j
        pw = net._powers(u[0, net.mach_index])[: net.linear_order]  # (r,)
        ly = ly + torch.einsum("j,jpd->pd", pw, net.lin_s[:, :, :d_y])
    return ly


def loop_responses(ly: torch.Tensor, drive: torch.Tensor, n: int) -> torch.Tensor:
    """Responses of y[k+1] = Ly h_k + g_k (from rest) to every column of ``drive`` in every output.

    Args:
        ly: (p, n p) feedback of the newest-first output history.
        drive: (T - 1, C) g_r for r = 0 ... T - 2 of one column c into one output i.
        n: lag order.

    Returns:
        (T, p C, p): [k, i C + c, :] is y[k] when column c drives output i; row 0 is zero.
    """
    p = ly.shape[0]
    steps, C = drive.shape
    out = drive.new_zeros(steps + 1, p * C, p)
    hist = drive.new_zeros(p * C, n * p)  # newest first, as h_k
    lt = ly.T.contiguous()  # (n p, p)
    for r in range(steps):
        nxt = hist @ lt  # (p C, p)
        for i in range(p):
            nxt[i * C : (i + 1) * C, i] += drive[r]
        out[r + 1] = nxt
        hist = torch.cat([nxt, hist[:, :-p]], dim=1)  # shift in the newest output
    return out


def steady_response(ly: torch.Tensor, y0: torch.Tensor, T: int, n: int) -> torch.Tensor:
    """(T, p) the loop's response to its steady start alone: y[0] = y0, every lag y0, no drive."""
    p = ly.shape[0]
    hist = y0.repeat(n)  # (n p,)
    out = [y0]
    for _ in range(T - 1):
        nxt = ly @ hist
        out.append(nxt)
        hist = torch.cat([nxt, hist[:-p]])
    return torch.stack(out)


@torch.no_grad()
def normal_equations(
    net: NARX, runs: list[tuple[torch.Tensor, torch.Tensor]], channel_weight: torch.Tensor, run_weight=None
) -> tuple[torch.Tensor, torch.Tensor, float]:
    """Gram matrix and right-hand side of the free-run least squares in Theta.

    Args:
        net: the network (its centres, widths and feedback Ly are kept).
        runs: per training maneuver (u (T, m), y (T, p)), standardised; each run starts steady at
            u[0] with the loads y[0].
        channel_weight: (p,) weight of each output's error (e.g. std / envelope: the validation
            score's units).
        run_weight: per run a weight of all its samples (None: 1).

    Returns:
        G (p F, p F), b (p F,) with Theta flattened output by output (Theta[:, 0] first), and the
        weighted sum of squares of the steady responses' errors (the loss at Theta = 0).
    """
    n = net.n_lags
    G = b = None
    base = 0.0
    for j, (u, y) in enumerate(runs):
        w = 1.0 if run_weight is None else float(run_weight[j])
        ly = _feedback(net, u)
        z = features(net, u)  # (T - 1, F)
        R = loop_responses(ly, z, n)[1:] * channel_weight  # (T - 1, p F, p): y[0] is given
        hom = steady_response(ly, y[0], len(y), n)[1:]
        target = (y[1:] - hom) * channel_weight  # (T - 1, p)
        A = R.permute(0, 2, 1).reshape(-1, R.shape[1])  # ((T - 1) p, p F)
        g, r = w * (A.T @ A), w * (A.T @ target.reshape(-1))
        G, b = (g, r) if G is None else (G + g, b + r)
        base += w * float((target**2).sum())
    return G, b, base


def ridge_solve(gram: torch.Tensor, rhs: torch.Tensor, shrink, unshrunk) -> torch.Tensor:
    """The ridge solve of the project, every head's: x = (gram + shrink D)^-1 rhs for gram (F, F)
    and rhs (F,) or (F, p), D the identity with zeros at the indices ``unshrunk`` (the biases,
    which no penalty pulls to 0). ``shrink`` a number or a 0-d tensor; differentiable in gram,
    rhs and shrink."""
    d = torch.ones(gram.shape[0], dtype=gram.dtype, device=gram.device) * shrink
    d = d.index_fill(0, torch.as_tensor(unshrunk, device=gram.device).reshape(-1), 0.0)
    return torch.linalg.solve(gram + torch.diag(d), rhs)


@torch.no_grad()
def solve(G: torch.Tensor, b: torch.Tensor, ridge: float, n_features: int) -> torch.Tensor:
    """(F, p) Theta = argmin of the free-run error + ridge * mean(diag G) |Theta|^2 (biases not shrunk)."""
    biases = torch.arange(n_features - 1, G.shape[0], n_features)  # the bias of each output
    theta = ridge_solve(G, b, float(ridge) * float(torch.diagonal(G).mean()), biases)
    return theta.reshape(-1, n_features).T  # (F, p): block i is output i's column


@torch.no_grad()
def set_head(net: NARX, theta: torch.Tensor) -> None:
    """Write Theta (F, p) into the head, the input part of the linear term (scheduled too) and the
    bias; Ly (and its schedule) stays."""
    net.load_columns(theta, net.n_lags * net.n_out)
