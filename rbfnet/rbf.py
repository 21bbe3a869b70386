"""A differentiable Gaussian radial-basis-function layer with learnable centres and widths.

    phi_k(x) = exp(-|| (x - c_k) / beta_k ||^2)          (Ghoreyshi et al. 2013, Eq. 12)

with one width per centre (``width="center"``, Eq. 12 with beta per node) or one per centre and
input dimension (``width="dim"``, an axis-aligned ellipsoid). Input dimensions named ``blind``
are left out of every distance (a width of infinity along them): a ROM across Mach numbers may
keep its Gaussians in the motion and loads and bring M in elsewhere (rbfnet.narx). Widths are positive by
parameterisation, beta = exp(log_beta). Centres are initialised by seeded k-means++ on training
regressors, widths from the distance to the nearest other centres.

Shapes: inputs (..., D), outputs (..., K).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

__all__ = ["RBFLayer", "kmeans_pp", "neighbour_widths", "WIDTH_MODES"]

WIDTH_MODES = ("center", "dim")


class RBFLayer(nn.Module):
    """Gaussian RBF features.

    Args:
        n_in: input dimension D.
        n_centers: number of centres K.
        width: "center" (beta_k) or "dim" (beta_kd).
        blind: input dimensions the distances leave out.
    """

    # TorchScript (rbfnet.export) compiles the blind branches only where ``sees`` exists
    __constants__ = ["masked"]

    def __init__(self, n_in: int, n_centers: int, width: str = "center", blind: tuple[int, ...] = ()):
        super().__init__()
        if width not in WIDTH_MODES:
            raise ValueError(f"width must be one of {WIDTH_MODES}, got {width!r}")
        if n_in < 1 or n_centers < 1:
            raise ValueError(f"RBFLayer needs n_in >= 1 and n_centers >= 1, got {n_in}, {n_centers}")
        self.n_in, self.n_centers, self.width = n_in, n_centers, width
        self.centers = nn.Parameter(torch.zeros(n_centers, n_in))
        shape = (n_centers, 1) if width == "center" else (n_centers, n_in)
        self.log_beta = nn.Parameter(torch.zeros(shape))
        self.blind = tuple(sorted({int(d) for d in blind}))
        if any(not 0 <= d < n_in for d in self.blind) or len(self.blind) == n_in:
            raise ValueError(f"RBFLayer: blind dimensions {blind} must lie in [0, {n_in}) and leave one seen")
        self.masked = bool(self.blind)
        if self.masked:
            sees = torch.ones(n_in)
            sees[list(self.blind)] = 0.0
            # 1 where the distances see the dimension, 0 where blind: rebuilt from ``blind``, so
            # not saved; absent from a layer that sees everything, whose buffers stay as before
            self.register_buffer("sees", sees, persistent=False)

    @property
    def beta(self) -> torch.Tensor:
        """Widths, (K, 1) or (K, D), positive."""
        return torch.exp(self.log_beta)

    def seen_centers(self) -> torch.Tensor:
        """(K, D) centres with their blind coordinates zeroed (which no distance reads)."""
        return self.centers * self.sees if self.masked else self.centers

    def inv_width2(self) -> torch.Tensor:
        """(K, D) 1 / beta^2 along each dimension, 0 along the blind ones."""
        w = torch.exp(-2.0 * self.log_beta).expand_as(self.centers)
        return w * self.sees if self.masked else w

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(..., D) -> (..., K)."""
        inv = torch.exp(-self.log_beta)  # (K, 1 | D)
        centers = self.seen_centers()
        if self.masked:  # sum over seen d of (x_d - c_d)^2 = || sees x - sees c ||^2 (sees in {0, 1})
            x = x * self.sees
        # || (x - c) / beta ||^2 = sum_d (x_d w_kd - c_kd w_kd)^2, w = 1/beta; expanded so that a
        # batch of N inputs costs one (N, D) x (D, K) product instead of an (N, K, D) tensor
        if self.width == "center":
            x2 = (x * x).sum(-1, keepdim=True)  # (..., 1)
            c2 = (centers * centers).sum(-1)  # (K,)
            cross = x @ centers.T  # (..., K)
            d2 = (x2 - 2.0 * cross + c2).clamp_min(0.0) * (inv[:, 0] ** 2)  # (..., K)
        else:
            w2 = inv * inv  # (K, D)
            x2 = (x * x) @ w2.T  # (..., K)
            cross = x @ (centers * w2).T  # (..., K)
            c2 = (centers * centers * w2).sum(-1)  # (K,)
            d2 = (x2 - 2.0 * cross + c2).clamp_min(0.0)
        return torch.exp(-d2)

    @torch.no_grad()
    def initialise(
        self,
        x: np.ndarray | torch.Tensor,
        seed: int = 0,
        width_scale: float = 1.0,
        neighbours: int = 3,
        lloyd_steps: int = 10,
    ) -> None:
        """Centres by k-means++ seeding plus ``lloyd_steps`` Lloyd steps on ``x`` (N, D); widths from
        the mean distance to the ``neighbours`` nearest other centres, times ``width_scale``."""
        xs = x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x, dtype=float)
        if self.masked:  # clusters of what the distances see; the blind coordinates stay 0
            xs = xs * self.sees.cpu().numpy()
        c = kmeans_pp(xs, self.n_centers, seed=seed, lloyd_steps=lloyd_steps)
        b = neighbour_widths(c, neighbours) * width_scale
        self.centers.copy_(torch.as_tensor(c, dtype=self.centers.dtype))
        lb = torch.as_tensor(np.log(b), dtype=self.log_beta.dtype)[:, None]
        self.log_beta.copy_(lb.expand_as(self.log_beta))


def kmeans_pp(x: np.ndarray, k: int, seed: int = 0, lloyd_steps: int = 10, max_points: int = 20000) -> np.ndarray:
    """k-means++ seeding (Arthur & Vassilvitskii 2007) and Lloyd refinement; (N, D) -> (k, D).

    Deterministic for a given seed. Large inputs are subsampled to ``max_points`` rows first.
    """
    rng = np.random.default_rng(seed)
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or len(x) == 0:
        raise ValueError(f"kmeans_pp needs a non-empty (N, D) array, got shape {x.shape}")
    if len(x) > max_points:
        x = x[rng.choice(len(x), max_points, replace=False)]
    if k >= len(x):
        raise ValueError(f"kmeans_pp: {k} centres need more than {len(x)} distinct training points")
    centers = np.empty((k, x.shape[1]))
    centers[0] = x[rng.integers(len(x))]
    d2 = ((x - centers[0]) ** 2).sum(1)
    for i in range(1, k):
        total = d2.sum()
        j = rng.choice(len(x), p=d2 / total) if total > 0 else rng.integers(len(x))
        centers[i] = x[j]
        d2 = np.minimum(d2, ((x - centers[i]) ** 2).sum(1))
    for _ in range(lloyd_steps):
        # assignment by the expanded distance; empty clusters keep their centre
        dist = (x * x).sum(1)[:, None] - 2 * x @ centers.T + (centers * centers).sum(1)[None, :]
        lab = dist.argmin(1)
        counts = np.bincount(lab, minlength=k)
        sums = np.zeros_like(centers)
        np.add.at(sums, lab, x)
        nz = counts > 0
        centers[nz] = sums[nz] / counts[nz, None]
    return centers


def neighbour_widths(centers: np.ndarray, neighbours: int = 3) -> np.ndarray:
    """Mean distance from each centre to its ``neighbours`` nearest others, (K, D) -> (K,).

    A lone centre (K = 1) gets width 1 (inputs are standardised).
    """
    k = len(centers)
    if k == 1:
        return np.ones(1)
    d = np.sqrt(np.maximum(((centers[:, None, :] - centers[None, :, :]) ** 2).sum(-1), 0.0))
    np.fill_diagonal(d, np.inf)
    p = min(neighbours, k - 1)
    near = np.sort(d, axis=1)[:, :p]
    w = near.mean(1)
    floor = max(1e-3, float(np.median(w)) * 1e-2) if np.isfinite(w).all() else 1e-3
    return np.maximum(w, floor)
