"""Periodic cycles of the aerodynamic levels and of ROMs, compared with measured dynamic-stall loops.

Sits above :mod:`rbfnet.aero` and :mod:`rbfnet.data`: simulates a McAlister frame's motion with a
model and compares the periodic cycle with the measurement on a uniform phase grid.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import maneuvers as mv
from .aero.model import AeroModel
from .data import mcalister

__all__ = ["simulate_cycle", "rom_cycle", "last_cycle", "compare_frames", "rmse", "CYCLES", "DS"]

#: cycles simulated from steady flow; the last one is compared (start transients have decayed:
#: the slowest attached-flow lag, 1/(b1 beta^2) ~ 8 semichords, is short of one cycle even at k = 0.2)
CYCLES = 4
#: step in semichords (aero-models.md pitfall 4: ds <= 0.05)
DS = 0.02


def rmse(a, b) -> float:
    """Root-mean-square difference of two equal-length arrays."""
    return float(np.sqrt(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2)))


def simulate_cycle(
    model: AeroModel, frame: mcalister.Frame, n: int = 360, cycles: int = CYCLES, ds: float = DS
) -> pd.DataFrame:
    """The model's last cycle of the frame's motion, on the phase grid of :func:`mcalister.cycle`.

    Returns columns ``wt_deg, alpha_deg, CL, CM, CN`` (+ ``CD`` where the model has drag).
    """
    cond = frame.condition
    m = mv.parse(frame.maneuver_spec(cycles, cond)).sample(ds * cond.semichord_time_s)
    lo = model.simulate([m], cond, start="steady")  # the last cycle is periodic either way
    period = 1.0 / frame.freq_hz(cond)
    wt = -90.0 + 360.0 * np.arange(n) / n
    # the motion starts at omega t = -90 deg: phase wt is reached at t = (wt + 90) / 360 * period
    t_last = (cycles - 1) * period + (wt + 90.0) / 360.0 * period
    out = {"wt_deg": wt, "alpha_deg": frame.alpha0_deg + frame.alpha1_deg * np.sin(np.radians(wt))}
    for ch, key in (("CL", "CL"), ("Cm", "CM"), ("CN", "CN"), ("CD", "CD")):
        arr = getattr(lo, ch)
        if arr is not None:
            out[key] = np.interp(t_last, m.t, arr[0])
    return pd.DataFrame(out)


def rom_cycle(rom, frame: mcalister.Frame, n: int = 360, cycles: int = CYCLES) -> pd.DataFrame:
    """A ROM's last cycle of the frame's motion, from the motion alone, on the phase grid of
    :func:`mcalister.cycle`.

    The free run starts from the ROM's own steady state at the first sample (omega t = -90 deg)
    and runs ``cycles`` cycles at the ROM step; no measured load enters the prediction. Returns
    columns ``wt_deg, alpha_deg`` and the ROM's outputs under the measurement's names (CM for Cm).
    """
    cond = frame.condition
    pred = rom.predict(frame.maneuver_spec(cycles, cond), condition=cond, warn=False)
    t = pred["t_s"].to_numpy()
    period = 1.0 / frame.freq_hz(cond)
    wt = -90.0 + 360.0 * np.arange(n) / n
    t_last = (cycles - 1) * period + (wt + 90.0) / 360.0 * period  # the index formula of simulate_cycle
    out = {"wt_deg": wt, "alpha_deg": frame.alpha0_deg + frame.alpha1_deg * np.sin(np.radians(wt))}
    for ch in rom.outputs:
        out["CM" if ch == "Cm" else ch] = np.interp(t_last, t, pred[ch].to_numpy())
    return pd.DataFrame(out)


def last_cycle(model, frame: mcalister.Frame) -> pd.DataFrame:
    """The last cycle of an aerodynamic model (:func:`simulate_cycle`) or a ROM (:func:`rom_cycle`)."""
    return simulate_cycle(model, frame) if isinstance(model, AeroModel) else rom_cycle(model, frame)


def compare_frames(model, frames: list[mcalister.Frame]) -> pd.DataFrame:
    """Per-frame RMSE of CL and Cm (c/4) over the last cycle, against the measurement: ``model``
    is an aerodynamic model (:class:`AeroModel`) or a trained ROM with outputs CL and Cm."""
    rows = []
    for fr in frames:
        meas = mcalister.cycle(fr)
        sim = last_cycle(model, fr)
        rows.append(
            {
                "frame": fr.frame_id,
                "split": fr.split,
                "regime": fr.regime,
                "M": fr.mach,
                "k": fr.k,
                "alpha0_deg": fr.alpha0_deg,
                "alpha1_deg": fr.alpha1_deg,
                "rmse_CL": rmse(sim["CL"], meas["CL"]),
                "rmse_Cm": rmse(sim["CM"], meas["CM"]),
            }
        )
    return pd.DataFrame(rows)
