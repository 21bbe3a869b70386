"""Figures of ROM predictions, hysteresis loops and training progress.

Every function returns a :class:`matplotlib.figure.Figure` and never shows it: the caller saves
it (:func:`save`), logs it (e.g. TensorBoard ``add_figure``) or displays it (in a notebook: the
figure as a cell's last value, or ``IPython.display.display(fig)``). The figures are made with
matplotlib's object API, outside ``pyplot``: plotting never selects or changes the backend.

Histories are dicts ``channel -> (time,)`` arrays; time is in s, angles in rad (plotted in deg),
load coefficients are dimensionless.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import atomic
from .metrics import CHANNELS, rmse

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["time_history", "loops", "training_curves", "fidelity_comparison", "save"]

#: axis labels with units; coefficients are dimensionless
_LABELS = {"CN": "CN (-)", "Cm": "Cm (-)", "CL": "CL (-)", "CD": "CD (-)", "CM": "Cm (-)"}
#: line styles cycled over predictions, so they stay distinguishable in greyscale prints
_STYLES = ("--", "-.", ":", (0, (5, 1, 1, 1)), (0, (3, 1, 1, 1, 1, 1)))


def _label(channel: str) -> str:
    return _LABELS.get(channel, f"{channel} (-)")


def _subplots(nrows: int, ncols: int, **kw):
    # a Figure of its own, outside pyplot: no backend is chosen or changed (a notebook keeps its
    # inline figures, a script its window), and nothing holds the figure once the caller drops it
    from matplotlib.figure import Figure

    grid = {k: kw.pop(k) for k in ("sharex", "sharey", "subplot_kw", "gridspec_kw") if k in kw}
    fig = Figure(**kw)  # figure keywords: figsize, dpi, layout
    return fig, fig.subplots(nrows, ncols, squeeze=False, **grid)


def _series(h: Mapping[str, np.ndarray], c: str, n: int, what: str) -> np.ndarray:
    """Channel ``c`` of history ``h`` as a float (n,) array; ValueError naming ``what`` otherwise."""
    if c not in h:
        raise ValueError(f"{what} has no channel {c!r} (has {sorted(h)})")
    a = np.asarray(h[c], dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{what}, channel {c!r}: shape {a.shape} != ({n},)")
    return a


def _moment_label(c: str, moment_ref_xc: float | None) -> str:
    if moment_ref_xc is not None and c in ("Cm", "CM"):
        return f"Cm (-) about {moment_ref_xc:g}c"
    return _label(c)


def _time_panels(t, truth, preds, channels, title, truth_label, label_of, residual=False, moment_ref_xc=None) -> Figure:
    """Shared body of :func:`time_history` and :func:`fidelity_comparison`."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t: expected a 1-D (time,) array, got shape {t.shape}")
    channels = tuple(channels)
    rows = 2 * len(channels) if residual else len(channels)
    ratios = {"gridspec_kw": {"height_ratios": [3, 1] * len(channels)}} if residual else {}
    fig, axes = _subplots(rows, 1, sharex=True, figsize=(7.0, 3.3 * len(channels) + 0.4), **ratios)
    for k, c in enumerate(channels):
        ax = axes[2 * k if residual else k, 0]
        y = _series(truth, c, t.size, "truth")
        ax.plot(t, y, color="k", lw=1.6, label=truth_label)
        for i, (name, p) in enumerate(preds.items()):
            yp = _series(p, c, t.size, f"prediction {name!r}")
            ax.plot(t, yp, ls=_STYLES[i % len(_STYLES)], lw=1.3, label=label_of(name, yp, y))
        ax.set_ylabel(_moment_label(c, moment_ref_xc))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
        if residual:
            # where truth and prediction overlap on the panel above, the error still shows here
            rax = axes[2 * k + 1, 0]
            for i, (name, p) in enumerate(preds.items()):
                rax.plot(t, _series(p, c, t.size, f"prediction {name!r}") - y, ls=_STYLES[i % len(_STYLES)], lw=1.0)
            rax.axhline(0.0, color="k", lw=0.8)
            rax.set_ylabel(f"error {c} (-)")
            rax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def time_history(
    t: np.ndarray,
    truth: Mapping[str, np.ndarray],
    preds: Mapping[str, Mapping[str, np.ndarray]],
    channels: Iterable[str] = CHANNELS,
    title: str = "",
    residual: bool = True,
    moment_ref_xc: float | None = None,
) -> Figure:
    """Per channel a subplot of truth (black) and each named prediction vs time and, with
    ``residual``, beneath it a smaller one of prediction - truth.

    Parameters: ``t`` — (time,) time (s); ``truth`` — ``channel -> (time,)`` (-); ``preds`` —
    ``label -> channel -> (time,)`` (-); ``channels`` — channels to plot; ``moment_ref_xc`` — the
    moment reference point (chord fraction) named on the Cm axis.
    Returns: Figure with ``2 len(channels)`` axes (``len(channels)`` without the residuals); the
    value axes have a legend (truth + one entry per prediction).
    """
    return _time_panels(t, truth, preds, channels, title, "truth", lambda name, yp, y: name, residual, moment_ref_xc)


def fidelity_comparison(
    t: np.ndarray,
    truth: Mapping[str, np.ndarray],
    preds: Mapping[str, Mapping[str, np.ndarray]],
    channels: Iterable[str] = CHANNELS,
    title: str = "",
) -> Figure:
    """Truth ('time-marching') and several ROMs vs time, each ROM's RMSE in its legend label.

    The style of Ghoreyshi et al.'s Fig. 12, comparing e.g. ``'low only'``, ``'high only'`` and
    ``'fused'`` ROMs. Parameters as :func:`time_history`; the RMSE is over the whole plotted history.
    Returns: Figure with ``len(channels)`` axes, each with a legend (truth + one entry per ROM).
    """
    return _time_panels(
        t, truth, preds, channels, title, "time-marching", lambda name, yp, y: f"{name} (RMSE {rmse(yp, y):.3g})"
    )


def loops(
    alpha: np.ndarray,
    truth: Mapping[str, np.ndarray],
    preds: Mapping[str, Mapping[str, np.ndarray]],
    channels: Iterable[str] = CHANNELS,
    title: str = "",
    angle_label: str = "alpha (deg)",
    moment_ref_xc: float | None = None,
) -> Figure:
    """Hysteresis loops, load vs angle of attack (CN-alpha, Cm-alpha), side by side.

    Parameters: ``alpha`` — (time,) angle of attack (rad, plotted in deg); ``truth`` —
    ``channel -> (time,)`` (-); ``preds`` — ``label -> channel -> (time,)`` (-); ``angle_label``
    — what the angle is (e.g. the effective angle of a pitching and plunging airfoil);
    ``moment_ref_xc`` — the moment reference point named on the Cm axis.
    Pass the cycles to show (e.g. the last one): earlier cycles carry the start transient.
    Returns: Figure with ``len(channels)`` axes, each with a legend (truth + one entry per prediction).
    """
    a = np.asarray(alpha, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"alpha: expected a 1-D (time,) array, got shape {a.shape}")
    deg = np.degrees(a)
    channels = tuple(channels)
    fig, axes = _subplots(1, len(channels), figsize=(4.2 * len(channels), 3.8))
    for ax, c in zip(axes[0], channels):
        ax.plot(deg, _series(truth, c, a.size, "truth"), color="k", lw=1.6, label="truth")
        for i, (name, p) in enumerate(preds.items()):
            ax.plot(
                deg, _series(p, c, a.size, f"prediction {name!r}"), ls=_STYLES[i % len(_STYLES)], lw=1.3, label=name
            )
        ax.set_xlabel(angle_label)
        ax.set_ylabel(_moment_label(c, moment_ref_xc))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def training_curves(history: Mapping[str, Sequence[tuple[int, float]]], title: str = "") -> Figure:
    """Loss/error curves vs optimisation step on a log y axis.

    Parameters: ``history`` — series name -> [(step, value)], e.g. ``"teacher/loss"``,
    ``"val/rmse_CN"``; values are losses or errors (units of the series). Non-positive and
    non-finite values cannot go on a log axis and are skipped; a series left empty is not drawn.
    Returns: Figure with one axes; its legend has one entry per series with a drawable point.
    """
    fig, axes = _subplots(1, 1, figsize=(7.0, 4.0))
    ax = axes[0, 0]
    drawn = 0
    for name, pts in history.items():
        pts = [(s, v) for s, v in pts if _finite(s) and _finite(v) and float(v) > 0]
        if not pts:
            continue
        s, v = zip(*sorted(pts, key=lambda sv: float(sv[0])))
        # markers make a single-point series (e.g. one validation so far) visible
        ax.plot(s, v, marker="." if len(pts) < 50 else None, lw=1.2, label=str(name))
        drawn += 1
    ax.set_yscale("log")
    ax.set_xlabel("step (-)")
    ax.set_ylabel("loss / error (log scale)")
    ax.grid(True, which="both", alpha=0.3)
    if drawn:
        ax.legend(fontsize="small", loc="best")
    else:
        ax.text(0.5, 0.5, "no positive finite values", ha="center", va="center", transform=ax.transAxes)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig


def _finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix, dpi 100, tight box).

    The parent folder is created if missing; the file is replaced atomically (a reader never sees
    half an image). A figure made with pyplot is closed afterwards (pyplot keeps a reference to
    every open figure otherwise); this module's own figures are not pyplot's and need no closing.
    Returns: the path written, as a :class:`pathlib.Path`.
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    try:
        atomic.replace(path, lambda fh: fig.savefig(fh, format=fmt, dpi=100, bbox_inches="tight"), binary=True)
    finally:
        _close_if_pyplot(fig)
    return path


def _close_if_pyplot(fig: Figure) -> None:
    import sys

    plt = sys.modules.get("matplotlib.pyplot")  # never imported here: that would pick a backend
    if plt is not None and getattr(fig.canvas, "manager", None) is not None:
        plt.close(fig)
