"""NARX lag regressors (Ghoreyshi et al. 2013, Eq. 4) and their alignment.

For outputs y (B, T, p) and inputs u (B, T, m), lag order n and ``lead`` in {0, 1}, the regressor
that predicts y[k+1] is

    x_k = [ y[k], y[k-1], ..., y[k-n+1],  u[k+lead], u[k+lead-1], ..., u[k-n+1] ]      (Eq. 4)

for k = n-1, ..., T-2, i.e. T - n regressors per sequence, of dimension D = n p + (n + lead) m.
Row r of the output corresponds to k = r + n - 1 and target y[r + n]. ``lead = 0`` is the paper's
Eq. (4); ``lead = 1`` also gives the network the input at the predicted instant, u[k+1] (the motion
is prescribed, so it is known; the apparent-mass loads respond to it instantly).

Sequences of different lengths share a padded batch: regressor row r of sequence b is valid when
r + n <= lengths[b] - 1.
"""

from __future__ import annotations

import torch

__all__ = ["regressor_dim", "regressors", "valid_mask", "window"]


def regressor_dim(n_lags: int, n_out: int, n_in: int, lead: int = 1) -> int:
    """D = n p + (n + lead) m."""
    return n_lags * n_out + (n_lags + lead) * n_in


def regressors(y: torch.Tensor, u: torch.Tensor, n_lags: int, lead: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    """All teacher-forced regressors of a batch and their targets.

    Args:
        y: (B, T, p) outputs.
        u: (B, T, m) inputs.
        n_lags: n >= 1.
        lead: 0 (Eq. 4) or 1 (also u[k+1]).

    Returns:
        X (B, T - n, D) and Y (B, T - n, p) with Y[:, r] = y[:, r + n].
    """
    if lead not in (0, 1):
        raise ValueError(f"lead must be 0 or 1, got {lead}")
    B, T, p = y.shape
    if u.shape[:2] != (B, T):
        raise ValueError(f"y {tuple(y.shape)} and u {tuple(u.shape)} must share (batch, time)")
    n = n_lags
    if n < 1 or T <= n:
        raise ValueError(f"need 1 <= n_lags < T, got n_lags = {n}, T = {T}")
    parts = []
    # y[k - j] for k = n-1 .. T-2 is the slice [n-1-j, T-1-j)
    for j in range(n):
        parts.append(y[:, n - 1 - j : T - 1 - j])
    # u[k + lead - j] for j = 0 .. n - 1 + lead
    for j in range(n + lead):
        s = n - 1 + lead - j
        parts.append(u[:, s : s + T - n])
    return torch.cat(parts, dim=-1), y[:, n:]  # (B, T-n, D), (B, T-n, p)


def valid_mask(lengths: torch.Tensor, T: int, n_lags: int) -> torch.Tensor:
    """(B, T - n) bool: row r of sequence b has a real target, r + n <= lengths[b] - 1."""
    r = torch.arange(T - n_lags, device=lengths.device)
    return r[None, :] + n_lags <= (lengths[:, None] - 1)


def window(y_hist: torch.Tensor, u_hist: torch.Tensor) -> torch.Tensor:
    """One regressor from lag buffers, newest first.

    Args:
        y_hist: (B, n, p) with y_hist[:, j] = y[k - j].
        u_hist: (B, n + lead, m) with u_hist[:, j] = u[k + lead - j].

    Returns:
        (B, D) in the order of :func:`regressors`.
    """
    B = y_hist.shape[0]
    return torch.cat([y_hist.reshape(B, -1), u_hist.reshape(B, -1)], dim=-1)  # (B, n p + (n + lead) m)
