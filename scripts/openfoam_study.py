"""The OpenFOAM levels validated: mesh convergence and steady polars, written to reports/openfoam.md.

1. Mesh convergence: steady alpha = 5 deg at both fidelities on three O-grids (coarse 140 x 64,
   the default 200 x 90, fine 280 x 126); the levels' mesh is chosen from it.
2. Steady polars, alpha = -10 ... 16 deg, M = 0.15, Re = 6e6 (Ladson's conditions): RANS (SA)
   against Ladson (1988, three trip grits) and CFL3D's SA on a 897 x 257 grid (NASA TMR); Euler
   against thin-airfoil theory, 2 pi alpha / beta.

Cases are cached (``--cache``, default ``~/.cache/rbfnet``): a rerun reads finished cases and only
runs what is missing. Sections 1-2 take about 10 minutes on 2 cores from nothing (``--jobs 2``, one case per core), section 3 about
40 minutes of CPU (``--no-pitch`` skips it).
3. Pitching, alpha = 5 deg sin(omega t) at k = 0.1, M = 0.3: both fidelities at dt = 0.04 c/V and
   RANS at 0.02 c/V (the time-step study), the last cycle's CL against Theodorsen.

Not yet here (issue 8): the CFD dataset and the multi-fidelity study on it.

    python scripts/openfoam_study.py [--jobs 2] [--out reports/openfoam.md] [--quick]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from rbfnet.aero import openfoam as of
from rbfnet.aero.ogrid import OGrid, polymesh, quality
from rbfnet.conditions import Condition
from rbfnet.data.tmr import MEASUREMENTS, read_zones

ROOT = Path(__file__).resolve().parents[1]
MESHES = {"coarse 140 x 64": OGrid(n_around=140, n_radial=64), "default 200 x 90": OGrid(),
          "fine 280 x 126": OGrid(n_around=280, n_radial=126, first_cell=1.4e-4)}
ITERATIONS = {"rans": 1000, "euler": 1500}


def _ladson() -> dict[str, np.ndarray]:
    _, zones = read_zones(MEASUREMENTS / "CLCD_Ladson_expdata.dat")
    return zones


def _cfl3d() -> np.ndarray:
    _, zones = read_zones(MEASUREMENTS / "n0012clcd_cfl3d_sa.dat")
    return next(iter(zones.values()))


def study_mesh(lines: list[str], cond: Condition, args) -> None:
    lines += ["## 1. Mesh convergence (steady, alpha = 5 deg)", "",
              f"M = {cond.mach}, Re = 6e6, simpleFoam; loads averaged over the last fifth of the iterations, converged "
              "when CL stays within 0.1 % there (or SIMPLE's residual control stops the run). Max non-orthogonality "
              "from the mesh generator.", "",
              "| mesh | cells | max non-orth. deg | fidelity | CL | CD | Cm c/4 | iterations | CPU s |",
              "|---|---|---|---|---|---|---|---|---|"]
    res = {}
    for label, grid in MESHES.items():
        q = quality(polymesh(grid), grid.cells)
        for fid in ("rans", "euler"):
            (r,) = of.polar([5.0], fid, cond, grid, of.Settings(), args.cache, 1, ITERATIONS[fid])
            res[(label, fid)] = r
            lines.append(f"| {label} | {grid.cells} | {q['max_non_orthogonality_deg']:.1f} | {fid} | {r['CL']:.4f} | "
                         f"{r['CD']:.5f} | {r['Cm']:.4f} | {r['iterations']}{'' if r['converged'] else ' (not converged)'} "
                         f"| {r['cpu_s']:.0f} |")
            print(label, fid, f"CL {r['CL']:.4f}", flush=True)
    keys = list(MESHES)
    for fid in ("rans", "euler"):
        d_def = abs(res[(keys[1], fid)]["CL"] - res[(keys[2], fid)]["CL"]) / abs(res[(keys[2], fid)]["CL"])
        d_coarse = abs(res[(keys[0], fid)]["CL"] - res[(keys[2], fid)]["CL"]) / abs(res[(keys[2], fid)]["CL"])
        lines.append("")
        lines.append(f"{fid}: CL of the default mesh differs from the fine one by {100 * d_def:.2f} % (coarse: "
                     f"{100 * d_coarse:.2f} %).")
    lines.append("")


def study_polar(lines: list[str], cond: Condition, args) -> dict[str, float]:
    alphas = np.arange(-10, 17, 2 if not args.quick else 6)
    rows = {fid: of.polar(alphas, fid, cond, OGrid(), of.Settings(), args.cache, args.jobs, ITERATIONS[fid])
            for fid in ("rans", "euler")}
    lad = _ladson()
    cfl = _cfl3d()
    beta = math.sqrt(1 - cond.mach ** 2)
    lines += ["## 2. Steady polars (M = 0.15, Re = 6e6)", "",
              "RANS against Ladson (1988; the three grit zones interpolated at each angle, mean and spread) and "
              "CFL3D's SA solution on a 897 x 257 grid (NASA TMR, at 0, 10, 15 deg); Euler against thin-airfoil "
              f"theory 2 pi alpha / beta (beta = {beta:.4f}). Loads are Prandtl-Glauert scaled, as the levels do.", "",
              "| alpha deg | RANS CL | Ladson CL | RANS CD | Ladson CD | RANS Cm | Euler CL | thin-airfoil CL | Euler Cm |",
              "|---|---|---|---|---|---|---|---|---|"]
    errs_cl, errs_cd = [], []
    for i, a in enumerate(alphas):
        r, e = rows["rans"][i], rows["euler"][i]
        lcl = [np.interp(a, z[:, 0], z[:, 1], left=np.nan, right=np.nan) for z in lad.values()]
        lcd = [np.interp(a, z[:, 0], z[:, 2], left=np.nan, right=np.nan) for z in lad.values()]
        lcl, lcd = np.nanmean(lcl) if np.isfinite(lcl).any() else np.nan, np.nanmean(lcd) if np.isfinite(lcd).any() else np.nan
        thin = 2 * math.pi * math.radians(a) / beta
        if np.isfinite(lcl):
            errs_cl.append(r["CL"] - lcl)
            errs_cd.append(r["CD"] - lcd)
        flag = lambda x: "" if x["converged"] else "*"  # noqa: E731
        lines.append(f"| {a:g} | {r['CL']:.4f}{flag(r)} | {lcl:.4f} | {r['CD']:.5f} | {lcd:.5f} | {r['Cm']:.4f} | "
                     f"{e['CL']:.4f}{flag(e)} | {thin:.4f} | {e['Cm']:.4f} |")
    errs_cl, errs_cd = np.array(errs_cl), np.array(errs_cd)
    small = np.abs(alphas) <= 4
    a_rad = np.radians(alphas[small])
    slope = {fid: float(np.polyfit(a_rad, [rows[fid][i]["CL"] for i in np.nonzero(small)[0]], 1)[0]) for fid in rows}
    cfl_lines = []
    for a, cl, cd in cfl:
        if a in alphas:
            r = rows["rans"][list(alphas).index(a)]
            cfl_lines.append(f"alpha {a:g}: CL {r['CL']:.4f} vs {cl:.4f}, CD {r['CD']:.5f} vs {cd:.5f}")
    bad = [f"{a:g}" for a, e in zip(alphas, rows["euler"]) if not e["converged"]]
    lines += ["", "`*`: not converged in the iteration budget (CL moving by more than 0.1 % over the last fifth).", ""]
    if bad:
        lines += [f"The inviscid level finds no steady solution at {', '.join(bad)} deg on this mesh: SIMPLE does not "
                  "settle (most likely numerical separation at the leading-edge suction peak; not investigated). "
                  "Those rows are not data; use the Euler level in attached flow.", ""]
    lines += [
              f"- RANS against Ladson over {len(errs_cl)} angles inside its range: CL mean difference "
              f"{errs_cl.mean():+.4f} (RMS {np.sqrt(np.mean(errs_cl ** 2)):.4f}), CD mean difference {errs_cd.mean():+.5f}.",
              f"- Against CFL3D SA: {'; '.join(cfl_lines) or 'no common angle'}.",
              f"- Lift slope over |alpha| <= 4 deg: RANS {slope['rans']:.3f} /rad, Euler {slope['euler']:.3f} /rad; "
              f"thin airfoil / beta {2 * math.pi / beta:.3f} /rad (thickness raises the inviscid slope by about "
              "(1 + 0.8 t/c): 6.9 /rad).",
              f"- CPU per case: RANS median {np.median([r['cpu_s'] for r in rows['rans']]):.0f} s, Euler "
              f"{np.median([r['cpu_s'] for r in rows['euler']]):.0f} s.", ""]
    # the slopes without the Prandtl-Glauert factor of this Mach number: the pitching study rescales
    return {fid: v * beta for fid, v in slope.items()}


def _harmonic(t: np.ndarray, y: np.ndarray, omega: float) -> tuple[float, float, float]:
    """Least-squares c0 + A sin(omega t + phi) over the samples: (c0, A, phi in deg)."""
    M = np.stack([np.ones_like(t), np.sin(omega * t), np.cos(omega * t)], axis=1)
    c0, a, b = np.linalg.lstsq(M, y, rcond=None)[0]
    return float(c0), float(np.hypot(a, b)), float(np.degrees(np.arctan2(b, a)))


def study_pitch(lines: list[str], args, slopes: dict[str, float]) -> None:
    """alpha = 5 deg sin(omega t), k = 0.1, M = 0.3, pitch about c/4: the last cycle's CL against
    Theodorsen scaled to each level's own steady lift slope; RANS at two time steps."""
    from rbfnet import aero
    from rbfnet import maneuvers as mv

    cond = Condition(mach=0.3)
    k, cycles = 0.1, 2
    omega = 2 * k * cond.velocity_mps / cond.chord_m
    spec = f"harmonic-pitch:amp_deg=5,k={k},cycles={cycles}"
    th_lvl = aero.get("theodorsen")
    lines += ["## 3. Pitching against Theodorsen (alpha = 5 deg sin(omega t), k = 0.1, M = 0.3)", "",
              f"`{spec}` about c/4, {cycles} cycles after 10 c/V at the initial pose; the last cycle of CL fitted as "
              "c0 + A sin(omega t + phi) (phi: the lead over alpha). Theodorsen (the `theodorsen` level) is scaled to "
              "each level's steady lift slope from section 2 (x 1/beta, as the CFD loads are).", "",
              "| level | dt (c/V) | CL amplitude | phase deg | Theodorsen amplitude | Theodorsen phase deg | CPU s | CPU s per c/V |",
              "|---|---|---|---|---|---|---|---|"]
    beta = math.sqrt(1 - cond.mach ** 2)
    # the long dt = 0.02 run first: it runs beside the other two, one after the other
    runs = ([] if args.quick else [("rans", 0.02)]) + [("rans", 0.04), ("euler", 0.04)]

    def simulate(run):
        fid, dtc = run
        dt = dtc * cond.chord_m / cond.velocity_mps
        m = mv.parse(spec, cond).sample(dt, name=f"pitch_k01_{fid}")
        level = aero.get(f"openfoam-{fid}", settings=of.Settings(dt_cv=dtc), cache_dir=args.cache, progress=False)
        return m, level, level.simulate([m], cond, start="impulsive")

    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max(1, args.jobs)) as pool:  # one case per core
        results = list(pool.map(simulate, runs))
    fits = {}
    for (fid, dtc), (m, level, loads) in zip(runs, results):
        t = m.t
        last = t >= t[-1] - 2 * math.pi / omega
        cl = loads.CL[0, 1:][: len(t)]  # the rest sample in front (impulsive) is dropped
        _, A, ph = _harmonic(t[last], cl[last], omega)
        ref = th_lvl.simulate([m], cond, start="steady")
        _, At, pt = _harmonic(t[last], ref.CL[0][last], omega)
        At *= slopes[fid] / (2 * math.pi) / beta   # theodorsen is incompressible with slope 2 pi
        cpu = sum(level.cpu_s.values())
        simulated_cv = (t[-1] + 10.0 * cond.chord_m / cond.velocity_mps) * cond.velocity_mps / cond.chord_m  # spin-up too
        lines.append(f"| {fid} | {dtc:g} | {A:.4f} | {ph:+.1f} | {At:.4f} | {pt:+.1f} | {cpu:.0f} | {cpu / simulated_cv:.1f} |")
        print(fid, dtc, f"A {A:.4f} phase {ph:+.1f}, Theodorsen {At:.4f} {pt:+.1f}", flush=True)
        fits[(fid, dtc)] = (A, ph, At, pt)
    lines.append("")
    for (fid, dtc), (A, ph, At, pt) in fits.items():
        lines.append(f"- {fid} at dt {dtc:g}: amplitude {100 * (A / At - 1):+.1f} % against Theodorsen, "
                     f"{pt - ph:+.1f} deg more lag.")
    if ("rans", 0.02) in fits:
        a1, p1 = fits[("rans", 0.04)][:2]
        a2, p2 = fits[("rans", 0.02)][:2]
        lines.append(f"- Time step: halving dt changes the RANS amplitude by {100 * (a2 / a1 - 1):+.2f} % and the phase by "
                     f"{p2 - p1:+.1f} deg; dt = 0.04 c/V is kept.")
    ea, ep, eat, ept = fits[("euler", 0.04)]
    if abs(ep - ept) > 3:
        lines.append(f"- The inviscid level lags {ept - ep:.1f} deg more than Theodorsen, although its amplitude agrees. "
                     "The project's probe saw the same on its coarse-wall mesh (-12.8 deg). Not explained yet: until it "
                     "is, the Euler level's unsteady loads are not trustworthy as data.")
    lines.append("")


def main(argv: list[str] | None = None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "reports" / "openfoam.md"))
    ap.add_argument("--cache", help="case cache (default: $RBFNET_CACHE or ~/.cache/rbfnet)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="five polar angles, no dt study (a smoke run; not for the report)")
    ap.add_argument("--no-pitch", action="store_true", help="skip the pitching cases (about 40 minutes of CPU)")
    args = ap.parse_args(argv)
    of.bashrc()
    t0 = time.perf_counter()
    cond = Condition(mach=0.15)
    lines = ["# rbfnet's OpenFOAM levels: validation", "",
             "Written by `python scripts/openfoam_study.py`" + (" --quick" if args.quick else "") + f". OpenFOAM from "
             f"`{of.bashrc()}`; NACA 0012 O-grid (`rbfnet.aero.ogrid`), incompressible simpleFoam for these steady "
             "cases (the unsteady levels use pimpleFoam with the same schemes).", ""]
    study_mesh(lines, cond, args)
    slopes = study_polar(lines, cond, args)
    if not args.no_pitch:
        study_pitch(lines, args, slopes)
    lines += ["Not yet here: the CFD dataset of chirps and harmonics at both fidelities, and the multi-fidelity "
              "study on it.", "",
              f"Whole study: {time.perf_counter() - t0:.0f} s (cached cases are read, not rerun)."]
    from rbfnet.atomic import write_text

    out = write_text(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return out


if __name__ == "__main__":
    main()
