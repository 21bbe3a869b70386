"""Validate the model hierarchy against McAlister et al. (1982) NACA 0012 loops at M ~ 0.3.

For every frame of ``SPLIT.csv`` (45 calibration, 21 validation), the frame's harmonic pitch
alpha = alpha0 + alpha1 sin(omega t) is simulated for several cycles from steady flow; the last
cycle is compared with the measured cycle on a uniform 360-point phase grid (periodic linear
interpolation of the digitized points, no smoothing). Reported per frame: RMSE of CL and Cm
(about c/4) vs omega t; medians per split. CL-alpha and Cm-alpha loops are plotted over the
measurements (PNG). Constants were tuned on calibration frames only (see ``--tune``).

    python scripts/validate_hierarchy.py [--out reports/hierarchy] [--models beddoes-leishman,indicial]
    python scripts/validate_hierarchy.py --tune     # the calibration-only search behind the defaults
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import pandas as pd

from rbfnet import aero, cycles
from rbfnet.data import mcalister

simulate_cycle, compare = cycles.simulate_cycle, cycles.compare_frames


def score(table: pd.DataFrame) -> float:
    """One number to minimise: median CL RMSE / 0.10 + median Cm RMSE / 0.03 (the targets)."""
    return float(table["rmse_CL"].median() / 0.10 + table["rmse_Cm"].median() / 0.03)


def plot_loops(models: dict, frames, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for split in ("calibration", "validation"):
        sel = [f for f in frames if f.split == split]
        ncol = 4
        for page in range(0, len(sel), 12):
            chunk = sel[page : page + 12]
            nrow = math.ceil(len(chunk) / ncol)
            fig, axes = plt.subplots(2 * nrow, ncol, figsize=(4 * ncol, 3.2 * 2 * nrow), squeeze=False)
            for i, fr in enumerate(chunk):
                r, c = 2 * (i // ncol), i % ncol
                meas = mcalister.cycle(fr)
                for row, key, lab in ((r, "CL", "CL"), (r + 1, "CM", "Cm (c/4)")):
                    ax = axes[row][c]
                    ax.plot(meas["alpha_deg"], meas[key], "k.", ms=2.5, label="McAlister 1982")
                    for (name, model), style in zip(models.items(), ("C0-", "C1--", "C2:")):
                        sim = simulate_cycle(model, fr)
                        ax.plot(sim["alpha_deg"], sim[key], style, lw=1.2, label=name)
                    ax.set_title(f"{fr.frame_id}: {fr.alpha0_deg:g}±{fr.alpha1_deg:g}°, k={fr.k:g}", fontsize=8)
                    ax.set_ylabel(lab, fontsize=8)
                    ax.tick_params(labelsize=7)
                    if i == 0:
                        ax.legend(fontsize=6)
            for j in range(len(chunk), nrow * ncol):
                axes[2 * (j // ncol)][j % ncol].axis("off")
                axes[2 * (j // ncol) + 1][j % ncol].axis("off")
            for ax in axes[-1]:
                ax.set_xlabel("alpha (deg)", fontsize=8)
            fig.tight_layout()
            p = out / f"loops_{split}_{page // 12 + 1}.png"
            fig.savefig(p, dpi=70)
            plt.close(fig)
            paths.append(p)
    return paths


#: constants searched by --tune, with the multiplicative steps tried around the current value
TUNE_KEYS = ("tvl", "tf", "tp", "tv", "x_v", "dalpha1", "s1", "s2", "cn1", "k1", "k2")
TUNE_STEPS = (0.7, 0.85, 1.15, 1.3)


def tune(frames_cal, sweeps: int = 2) -> dict:
    """Coordinate descent of B-L constants on calibration frames only (validation is never seen).

    Starts from set (A) at M = 0.3; for each constant in turn tries the steps of TUNE_STEPS and keeps
    the best if it lowers :func:`score`. Prints the path and returns the overrides found.
    """
    from rbfnet.aero.beddoes import params_at

    base = params_at(0.3, "published")
    cur: dict[str, float] = {}
    best = score(compare(aero.get("beddoes-leishman", constants="published"), frames_cal))
    print(f"start (set A): calibration score {best:.4f}")
    for sweep in range(sweeps):
        for key in TUNE_KEYS:
            v0 = cur.get(key, getattr(base, key))
            trial_best = None
            for step in TUNE_STEPS:
                trial = {**cur, key: v0 * step}
                sc = score(compare(aero.get("beddoes-leishman", constants="published", params=trial), frames_cal))
                if sc < best - 1e-4 and (trial_best is None or sc < trial_best[0]):
                    trial_best = (sc, v0 * step)
            if trial_best:
                best, cur[key] = trial_best[0], trial_best[1]
                print(f"  sweep {sweep + 1}: {key} = {cur[key]:.5g} -> score {best:.4f}", flush=True)
    tab = compare(aero.get("beddoes-leishman", constants="published", params=cur), frames_cal)
    print(f"calibration medians: CL {tab.rmse_CL.median():.4f}, Cm {tab.rmse_Cm.median():.4f}")
    print("overrides:", {k: round(v, 6) for k, v in cur.items()})
    return cur


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="reports/hierarchy", help="folder for the table and plots")
    ap.add_argument("--models", default="beddoes-leishman,indicial")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--tune", action="store_true", help="run the calibration-frame search instead")
    args = ap.parse_args(argv)
    all_frames = mcalister.frames()
    frames = [f for f in all_frames if f.split in ("calibration", "validation")]
    if args.tune:
        tune([f for f in frames if f.split == "calibration"])
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    models = {name: aero.get(name) for name in args.models.split(",")}
    tables = []
    for name, model in models.items():
        t0 = time.perf_counter()
        tab = compare(model, frames)
        tab.insert(0, "model", name)
        tables.append(tab)
        print(f"{name}: {len(frames)} frames in {time.perf_counter() - t0:.1f} s")
    table = pd.concat(tables, ignore_index=True)
    table.to_csv(out / "mcalister_rmse.csv", index=False, float_format="%.5f")
    print("\nper frame (validation frames are held out; constants tuned on calibration frames only):")
    with pd.option_context("display.width", 200, "display.max_rows", 500):
        print(table.round(4).to_string(index=False))
    summary = (
        table.groupby(["model", "split"])[["rmse_CL", "rmse_Cm"]]
        .median()
        .rename(columns={"rmse_CL": "median_rmse_CL", "rmse_Cm": "median_rmse_Cm"})
    )
    summary["frames"] = table.groupby(["model", "split"]).size()
    if "beddoes-leishman" in models:
        # the table as printed (Leishman & Crouse 1989, set A), beside the calibrated M = 0.3 row
        pub = compare(aero.get("beddoes-leishman", constants="published"), frames)
        pub_sum = pub.groupby("split")[["rmse_CL", "rmse_Cm"]].median()
        pub_sum.columns = ["median_rmse_CL", "median_rmse_Cm"]
        pub_sum["frames"] = pub.groupby("split").size()
        pub_sum.index = pd.MultiIndex.from_product([["beddoes-leishman (published)"], pub_sum.index])
        summary = pd.concat([summary, pub_sum])
        summary.index.names = ["model", "split"]
    by_regime = table.groupby(["model", "split", "regime"])[["rmse_CL", "rmse_Cm"]].median()
    print("\nmedian RMSE by split:\n" + summary.round(4).to_string())
    print("\nmedian RMSE by split and regime:\n" + by_regime.round(4).to_string())
    print(
        "\nbeddoes-leishman (published): the same model with constants='published' (set A as printed, "
        "no calibration); by split only"
    )
    print("\ntarget on validation frames (beddoes-leishman): median RMSE CL <= 0.10, Cm <= 0.03")
    summary.to_csv(out / "mcalister_summary.csv", float_format="%.5f")
    if not args.no_plots:
        for p in plot_loops(models, frames, out):
            print(f"plot: {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
