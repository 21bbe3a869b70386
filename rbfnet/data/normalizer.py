"""Standardisation of inputs and outputs with training statistics (Ghoreyshi et al. 2013, §4.1:
"normalized using the mean and standard deviation of each input")."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import torch

__all__ = ["Normalizer"]


@dataclass
class Normalizer:
    """x_std = (x - mean) / std per channel; std of a constant channel is set to 1.

    Attributes:
        mean, std: (channels,) float64 arrays.
        names: channel names, for messages and checkpoints.
    """

    mean: np.ndarray
    std: np.ndarray
    names: tuple[str, ...] = ()

    @classmethod
    def fit(cls, arrays: Iterable[np.ndarray], names: Iterable[str] = ()) -> Normalizer:
        """Statistics over every row of a list of (time, channels) arrays."""
        x = np.concatenate([np.asarray(a, dtype=float) for a in arrays], axis=0)
        mean = x.mean(0)
        std = x.std(0)
        # a channel that never varies in training (h/c of pitch-only data) carries no scale
        std = np.where(std > 1e-12 * np.maximum(1.0, np.abs(mean)), std, 1.0)
        return cls(mean, std, tuple(names))

    def __call__(self, x):
        """Standardise a numpy array or tensor (..., channels)."""
        if isinstance(x, torch.Tensor):
            return (x - x.new_tensor(self.mean)) / x.new_tensor(self.std)
        return (np.asarray(x, dtype=float) - self.mean) / self.std

    def inverse(self, x):
        """Back to physical units."""
        if isinstance(x, torch.Tensor):
            return x * x.new_tensor(self.std) + x.new_tensor(self.mean)
        return np.asarray(x, dtype=float) * self.std + self.mean

    def to_dict(self) -> dict:
        """Plain types and tensors only (checkpoint-safe)."""
        return {
            "mean": torch.tensor(self.mean, dtype=torch.float64),
            "std": torch.tensor(self.std, dtype=torch.float64),
            "names": list(self.names),
        }

    @classmethod
    def from_dict(cls, d: dict) -> Normalizer:
        return cls(np.asarray(d["mean"], dtype=float), np.asarray(d["std"], dtype=float), tuple(d.get("names", ())))
