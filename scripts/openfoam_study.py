"""The OpenFOAM levels validated, and the paper's multi-fidelity study on them: reports/openfoam.md.

1. Mesh convergence: steady alpha = 5 deg at both fidelities on three O-grids (coarse 140 x 64,
   the default 200 x 90, fine 280 x 126).
2. Steady polars, alpha = -10 ... 16 deg, M = 0.15, Re = 6e6 (Ladson's conditions): RANS (SA)
   against Ladson (1988, three trip grits) and CFL3D's SA on a 897 x 257 grid (NASA TMR); Euler
   against thin-airfoil theory, 2 pi alpha / beta.
3. Pitching, alpha = 5 deg sin(omega t) at k = 0.1, M = 0.3, the last cycle's CL against
   Theodorsen: both fidelities on two meshes at dt = 0.04 c/V, and each level's own mesh at
   0.02 c/V (the time-step study). The levels' meshes are chosen from it.
4. The real-CFD dataset committed in data/openfoam (``scripts/openfoam_dataset.py`` writes it):
   what each run is and what it cost.
5. Ghoreyshi et al. section 4.3 on it: low only, high only, fused and the expensive reference,
   on a held-out RANS harmonic, with the data cost from the runs' measured CPU seconds.

Section 6 (campaigns on a Dask cluster, MPI ranks, the paper-size campaign projected) is written by
``scripts/campaign_study.py``; this script keeps it.

Cases are cached (``--cache``, default ``~/.cache/rbfnet``): a rerun reads finished cases and only
runs what is missing. From nothing, sections 1-2 take about 10 minutes on 2 cores (``--jobs 2``,
one case per core), section 3 about 1.5 CPU-hours (``--no-pitch`` skips it); section 5 trains
four ROMs from the committed files (a few minutes; ``--no-fusion`` skips it).

    python scripts/openfoam_study.py [--jobs 2] [--out reports/openfoam.md] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from rbfnet.aero import openfoam as of
from rbfnet.aero.ogrid import OGrid, polymesh, quality
from rbfnet.conditions import Condition
from rbfnet.data.tmr import MEASUREMENTS, read_zones

ROOT = Path(__file__).resolve().parents[1]
MESHES = {
    "coarse 140 x 64": OGrid(n_around=140, n_radial=64),
    "default 200 x 90": OGrid(),
    "fine 280 x 126": OGrid(n_around=280, n_radial=126, first_cell=1.4e-4),
}
ITERATIONS = {"rans": 1000, "euler": 1500}
#: each level's own mesh (``default_grid``): the inviscid one needs no boundary-layer resolution
LEVEL_MESH = {
    fid: next(k for k, g in MESHES.items() if g == lvl.default_grid)
    for fid, lvl in (("rans", of.OpenFOAMRANS), ("euler", of.OpenFOAMEuler))
}


def _re(reynolds: float | None = None) -> str:
    """The Reynolds number as the report writes it (the levels' setting unless given)."""
    r = of.Settings().reynolds if reynolds is None else reynolds
    return f"{r / 1e6:g}e6"


def _ladson() -> dict[str, np.ndarray]:
    _, zones = read_zones(MEASUREMENTS / "CLCD_Ladson_expdata.dat")
    return zones


def _cfl3d() -> np.ndarray:
    _, zones = read_zones(MEASUREMENTS / "n0012clcd_cfl3d_sa.dat")
    return next(iter(zones.values()))


def study_mesh(lines: list[str], cond: Condition, args) -> None:
    lines += [
        "## 1. Mesh convergence (steady, alpha = 5 deg)",
        "",
        f"M = {cond.mach}, Re = {_re()}, simpleFoam; loads averaged over the last fifth of the iterations, converged "
        "when CL stays within 0.1 % there (or SIMPLE's residual control stops the run). Max non-orthogonality "
        "from the mesh generator.",
        "",
        "| mesh | cells | max non-orth. deg | fidelity | CL | CD | Cm c/4 | iterations | CPU s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    res = {}
    for label, grid in MESHES.items():
        q = quality(polymesh(grid), grid.cells)
        for fid in ("rans", "euler"):
            (r,) = of.polar([5.0], fid, cond, grid, of.Settings(), args.cache, 1, ITERATIONS[fid])
            res[(label, fid)] = r
            lines.append(
                f"| {label} | {grid.cells} | {q['max_non_orthogonality_deg']:.1f} | {fid} | {r['CL']:.4f} | "
                f"{r['CD']:.5f} | {r['Cm']:.4f} | {r['iterations']}{'' if r['converged'] else ' (not converged)'} "
                f"| {r['cpu_s']:.0f} |"
            )
            print(label, fid, f"CL {r['CL']:.4f}", flush=True)
    keys = list(MESHES)
    for fid in ("rans", "euler"):
        d_def = abs(res[(keys[1], fid)]["CL"] - res[(keys[2], fid)]["CL"]) / abs(res[(keys[2], fid)]["CL"])
        d_coarse = abs(res[(keys[0], fid)]["CL"] - res[(keys[2], fid)]["CL"]) / abs(res[(keys[2], fid)]["CL"])
        lines.append("")
        lines.append(
            f"{fid}: CL of the default mesh differs from the fine one by {100 * d_def:.2f} % (coarse: "
            f"{100 * d_coarse:.2f} %)."
        )
    lines.append("")


def study_polar(lines: list[str], cond: Condition, args) -> dict[str, float]:
    alphas = np.arange(-10, 17, 2 if not args.quick else 6)
    rows = {
        fid: of.polar(alphas, fid, cond, OGrid(), of.Settings(), args.cache, args.jobs, ITERATIONS[fid])
        for fid in ("rans", "euler")
    }
    lad = _ladson()
    cfl = _cfl3d()
    beta = math.sqrt(1 - cond.mach**2)
    lines += [
        f"## 2. Steady polars (M = {cond.mach:g}, Re = {_re()})",
        "",
        f"RANS against Ladson (1988; the {len(lad)} grit zones interpolated at each angle, mean and spread) and "
        "CFL3D's SA solution on a 897 x 257 grid (NASA TMR, at "
        f"{', '.join(f'{a:g}' for a in cfl[:, 0])} deg); Euler against thin-airfoil "
        f"theory 2 pi alpha / beta (beta = {beta:.4f}). Loads are Prandtl-Glauert scaled, as the levels do.",
        "",
        "| alpha deg | RANS CL | Ladson CL | RANS CD | Ladson CD | RANS Cm | Euler CL | thin-airfoil CL | Euler Cm |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    errs_cl, errs_cd = [], []
    for i, a in enumerate(alphas):
        r, e = rows["rans"][i], rows["euler"][i]
        lcl = [np.interp(a, z[:, 0], z[:, 1], left=np.nan, right=np.nan) for z in lad.values()]
        lcd = [np.interp(a, z[:, 0], z[:, 2], left=np.nan, right=np.nan) for z in lad.values()]
        lcl, lcd = (
            np.nanmean(lcl) if np.isfinite(lcl).any() else np.nan,
            np.nanmean(lcd) if np.isfinite(lcd).any() else np.nan,
        )
        thin = 2 * math.pi * math.radians(a) / beta
        if np.isfinite(lcl):
            errs_cl.append(r["CL"] - lcl)
            errs_cd.append(r["CD"] - lcd)
        flag = lambda x: "" if x["converged"] else "*"  # noqa: E731
        lines.append(
            f"| {a:g} | {r['CL']:.4f}{flag(r)} | {lcl:.4f} | {r['CD']:.5f} | {lcd:.5f} | {r['Cm']:.4f} | "
            f"{e['CL']:.4f}{flag(e)} | {thin:.4f} | {e['Cm']:.4f} |"
        )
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
        lines += [
            f"The inviscid level finds no steady solution at {', '.join(bad)} deg on this mesh: SIMPLE does not "
            "settle (most likely numerical separation at the leading-edge suction peak; not investigated). "
            "Those rows are not data; use the Euler level in attached flow.",
            "",
        ]
    lines += [
        f"- RANS against Ladson over {len(errs_cl)} angles inside its range: CL mean difference "
        f"{errs_cl.mean():+.4f} (RMS {np.sqrt(np.mean(errs_cl**2)):.4f}), CD mean difference {errs_cd.mean():+.5f}.",
        f"- Against CFL3D SA: {'; '.join(cfl_lines) or 'no common angle'}.",
        f"- Lift slope over |alpha| <= 4 deg: RANS {slope['rans']:.3f} /rad, Euler {slope['euler']:.3f} /rad; "
        f"thin airfoil / beta {2 * math.pi / beta:.3f} /rad (thickness raises the inviscid slope by about "
        f"(1 + 0.8 t/c): {2 * math.pi / beta * (1 + 0.8 * OGrid().thickness):.2f} /rad at t/c = {OGrid().thickness:g}).",
        f"- CPU per case: RANS median {np.median([r['cpu_s'] for r in rows['rans']]):.0f} s, Euler "
        f"{np.median([r['cpu_s'] for r in rows['euler']]):.0f} s.",
        "",
    ]
    # the slopes without the Prandtl-Glauert factor of this Mach number: the pitching study rescales
    return {fid: v * beta for fid, v in slope.items()}


def _harmonic(t: np.ndarray, y: np.ndarray, omega: float) -> tuple[float, float, float]:
    """Least-squares c0 + A sin(omega t + phi) over the samples: (c0, A, phi in deg)."""
    M = np.stack([np.ones_like(t), np.sin(omega * t), np.cos(omega * t)], axis=1)
    c0, a, b = np.linalg.lstsq(M, y, rcond=None)[0]
    return float(c0), float(np.hypot(a, b)), float(np.degrees(np.arctan2(b, a)))


def study_pitch(lines: list[str], args, slopes: dict[str, float]) -> None:
    """alpha = 5 deg sin(omega t), k = 0.1, M = 0.3, pitch about c/4: the last cycle's CL against
    Theodorsen scaled to each level's own steady lift slope; two meshes and two time steps."""
    from rbfnet import aero
    from rbfnet import maneuvers as mv

    cond = Condition(mach=0.3)
    k, cycles, amp = 0.1, 2, 5
    omega = 2 * k * cond.velocity_mps / cond.chord_m
    spec = f"harmonic-pitch:amp_deg={amp},k={k},cycles={cycles}"
    th_lvl = aero.get("theodorsen")
    lines += [
        f"## 3. Pitching against Theodorsen (alpha = {amp} deg sin(omega t), k = {k:g}, M = {cond.mach:g})",
        "",
        f"`{spec}` about c/4, {cycles} cycles after {of.Settings().spinup_cv:g} c/V at the initial pose; the last "
        "cycle of CL fitted as "
        "c0 + A sin(omega t + phi) (phi: the lead over alpha). Theodorsen (the `theodorsen` level) is scaled to "
        "each level's steady lift slope from section 2 (x 1/beta, as the CFD loads are).",
        "",
        "| level | mesh | dt (c/V) | CL amplitude | phase deg | Theodorsen amplitude | Theodorsen phase deg | CPU s | "
        "CPU s per c/V |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    beta = math.sqrt(1 - cond.mach**2)
    # (fidelity, dt c/V, mesh): the time-step study on the default mesh, the mesh study at dt 0.04.
    # New cases first, so that the two cores stay busy; the long dt = 0.02 ones run beside the rest.
    runs = [
        ("euler", 0.04, "default 200 x 90"),
        ("rans", 0.04, "coarse 140 x 64"),
        ("euler", 0.04, "coarse 140 x 64"),
        ("rans", 0.04, "default 200 x 90"),
    ]
    if not args.quick:
        runs += [
            ("rans", 0.02, "default 200 x 90"),
            ("euler", 0.02, "coarse 140 x 64"),
            ("euler", 0.08, "coarse 140 x 64"),
        ]

    def simulate(run):
        fid, dtc, mesh = run
        dt = dtc * cond.chord_m / cond.velocity_mps
        m = mv.parse(spec, cond).sample(dt, name=f"pitch_k01_{fid}")
        level = aero.get(
            f"openfoam-{fid}", grid=MESHES[mesh], settings=of.Settings(dt_cv=dtc), cache_dir=args.cache, progress=False
        )
        return m, level, level.simulate([m], cond, start="impulsive")

    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max(1, args.jobs)) as pool:  # one case per core
        results = list(pool.map(simulate, runs))
    fits = {}
    order = sorted(
        range(len(runs)), key=lambda i: (runs[i][0] != "rans", runs[i][2] != LEVEL_MESH[runs[i][0]], -runs[i][1])
    )
    for i in order:
        (fid, dtc, mesh), (m, level, loads) = runs[i], results[i]
        t = m.t
        last = t >= t[-1] - 2 * math.pi / omega
        cl = loads.CL[0, 1:][: len(t)]  # the rest sample in front (impulsive) is dropped
        _, A, ph = _harmonic(t[last], cl[last], omega)
        ref = th_lvl.simulate([m], cond, start="steady")
        _, At, pt = _harmonic(t[last], ref.CL[0][last], omega)
        At *= slopes[fid] / (2 * math.pi) / beta  # theodorsen is incompressible with slope 2 pi
        cpu = sum(level.cpu_s.values())
        simulated_cv = t[-1] * cond.velocity_mps / cond.chord_m + level.settings.spinup_cv  # spin-up too
        lines.append(
            f"| {fid} | {mesh} | {dtc:g} | {A:.4f} | {ph:+.1f} | {At:.4f} | {pt:+.1f} | {cpu:.0f} | "
            f"{cpu / simulated_cv:.1f} |"
        )
        print(fid, mesh, dtc, f"A {A:.4f} phase {ph:+.1f}, Theodorsen {At:.4f} {pt:+.1f}", flush=True)
        fits[(fid, dtc, mesh)] = (A, ph, At, pt)
    lines.append("")
    from rbfnet.aero.theodorsen import harmonic_response

    cl_exact, _ = harmonic_response(k, cond.pivot_xc, cond.moment_ref_xc, pitch_rad=math.radians(amp))
    a_exact, p_exact = abs(cl_exact) / beta, math.degrees(np.angle(cl_exact))
    for (fid, dtc, mesh), (A, ph, At, pt) in fits.items():
        lines.append(
            f"- {fid}, {mesh}, dt {dtc:g}: amplitude {100 * (A / At - 1):+.1f} % against Theodorsen scaled to the "
            f"level's slope, {pt - ph:+.1f} deg more lag; against the exact Theodorsen function (slope 2 pi, x 1/beta: "
            f"{a_exact:.4f}, {p_exact:+.1f} deg) {100 * (A / a_exact - 1):+.1f} %, {p_exact - ph:+.1f} deg more lag."
        )
    d = "default 200 x 90"
    for fid in ("rans", "euler"):
        own = LEVEL_MESH[fid]
        for dtc, what in ((0.02, "halving dt"), (0.08, "doubling dt to 0.08 c/V")):
            if (fid, dtc, own) in fits:
                (a1, p1), (a2, p2) = fits[(fid, 0.04, own)][:2], fits[(fid, dtc, own)][:2]
                lines.append(
                    f"- Time step ({fid}, {own}): {what} changes the amplitude by {100 * (a2 / a1 - 1):+.2f} % "
                    f"and the phase by {p2 - p1:+.1f} deg" + ("; dt = 0.04 c/V is kept." if dtc < 0.04 else ".")
                )
        (a1, p1), (a0, p0) = fits[(fid, 0.04, d)][:2], fits[(fid, 0.04, "coarse 140 x 64")][:2]
        lines.append(
            f"- Mesh ({fid}): the coarse mesh's amplitude differs from the default one's by "
            f"{100 * (a0 / a1 - 1):+.2f} %, its phase by {p0 - p1:+.1f} deg. The level's mesh: {own}."
        )
    (ra, rp), (ea, ep) = fits[("rans", 0.04, d)][:2], fits[("euler", 0.04, d)][:2]
    lines.append(
        f"- The two levels against each other: the inviscid amplitude is {100 * (ea / ra - 1):+.1f} % above the "
        f"viscous one (the steady slopes differ by {100 * (slopes['euler'] / slopes['rans'] - 1):+.1f} %), with "
        f"{rp - ep:+.1f} deg more lag. They lag Theodorsen by {fits[('rans', 0.04, d)][3] - rp:.1f} (RANS) and "
        f"{fits[('euler', 0.04, d)][3] - ep:.1f} (Euler) deg more than the flat plate does on the {d} mesh; a thick "
        "section with a wake that rolls up is not Theodorsen's flat plate and flat wake."
    )
    lines.append(
        "- The inviscid wall moves with the mesh (`fixedNormalInletOutletVelocity` with a `movingWallVelocity` "
        "normal component, `fixedFluxPressure`). OpenFOAM's plain `slip` holds U.n = 0 in the absolute frame, so "
        "fluid crosses the pitching wall and the pitch-rate and added-mass effects are lost; the level no longer "
        "runs that case (its extra lag was measured before the fix, commit 56010c9)."
    )


DATA = ROOT / "data" / "openfoam"
CENTRES = (8, 16, 32, 96)  # the candidates each ROM of section 5 picks from by validation


def _cpu_s(h) -> float:
    return float(h.meta["cpu_s"])


def study_dataset(lines: list[str], data: Path) -> dict[str, dict]:
    """The committed dataset (scripts/openfoam_dataset.py): what each file is and what it cost."""
    from rbfnet.data.history import read_dataset

    hists = {fid: {h.name: h for h in read_dataset(data / fid)} for fid in ("euler", "rans")}
    every = [h for by_name in hists.values() for h in by_name.values()]

    def one(values) -> str:
        vals = sorted(set(values))
        return "/".join(f"{v:g}" for v in vals)

    sets = [json.loads(h.meta["settings"]) for h in every]
    lines += [
        "## 4. The real-CFD dataset",
        "",
        "`data/openfoam/{euler,rans}/*.csv`, written by `python scripts/openfoam_dataset.py` (each file's header "
        "holds the command, the solver, mesh, settings, case hash and the CPU seconds of its run). From the "
        f"headers: M = {one(float(h.meta['mach']) for h in every)}, c = {one(float(h.meta['chord_m']) for h in every)} m, "
        f"Re = {'/'.join(_re(r) for r in sorted({x['reynolds'] for x in sets}))}, "
        f"{one(x['spinup_cv'] for x in sets)} c/V at the initial pose before each motion (counted in the cost).",
        "",
        "| fidelity | file | maneuver | c/V | CPU s | CPU s per c/V |",
        "|---|---|---|---|---|---|",
    ]
    for fid, by_name in hists.items():
        for name, h in by_name.items():
            tc = float(h.meta["chord_m"]) / float(h.meta["velocity_mps"])
            cv = (h.frame["t_s"].iloc[-1] - h.frame["t_s"].iloc[0]) / tc + json.loads(h.meta["settings"])["spinup_cv"]
            lines.append(
                f"| {fid} | `{name}.csv` | `{h.meta.get('maneuver', '')}` | {cv:.1f} | {_cpu_s(h):.0f} | "
                f"{_cpu_s(h) / cv:.1f} |"
            )
    lines += [
        "",
        "The test harmonics against Theodorsen: the last cycle of CL fitted as c0 + A sin(omega t + phi), against "
        "the `theodorsen` level (R.T. Jones's fit of Wagner's function, lift slope 2 pi) and the exact Theodorsen "
        "function (Hankel functions), both x 1/beta as the files are; no rescaling to the levels' lift slopes.",
        "",
        "| fidelity | file | CL amplitude | vs `theodorsen` level | vs exact Theodorsen | lag behind the level, deg | "
        "lag behind exact, deg |",
        "|---|---|---|---|---|---|---|",
    ]
    for fid, by_name in hists.items():
        for name, h in by_name.items():
            if name.startswith("test_"):
                A, ph, At, pt, Ae, pe = dataset_theodorsen(h)
                lines.append(
                    f"| {fid} | `{name}.csv` | {A:.4f} | {100 * (A / At - 1):+.1f} % | {100 * (A / Ae - 1):+.1f} % | "
                    f"{pt - ph:.1f} | {pe - ph:.1f} |"
                )
    lines.append("")
    return hists


def dataset_theodorsen(h) -> tuple[float, float, float, float, float, float]:
    """A harmonic file of the dataset against Theodorsen: (A, phase) of the last cycle of its CL, of
    the ``theodorsen`` level on the same motion, and of the exact closed form, all x 1/beta
    (phases in deg, the lead over the motion). tests/test_readme_numbers.py uses it too."""
    from rbfnet import aero
    from rbfnet import maneuvers as mv
    from rbfnet.aero.theodorsen import harmonic_response

    m = h.meta
    cond = Condition(
        mach=float(m["mach"]),
        chord_m=float(m["chord_m"]),
        speed_of_sound_mps=float(m["speed_of_sound_mps"]),
        pivot_xc=float(m["pivot_xc"]),
        moment_ref_xc=float(m["moment_ref_xc"]),
    )
    motion = mv.parse(m["maneuver"], cond)
    keys = dict(kv.split("=") for kv in m["maneuver"].split(":", 1)[1].split(","))
    k = float(keys["k"])
    omega = 2 * k * cond.velocity_mps / cond.chord_m
    beta = math.sqrt(1 - cond.mach**2)
    t = h.frame["t_s"].to_numpy()[1:]  # the rest sample in front (impulsive) is dropped
    last = t >= t[-1] - 2 * math.pi / omega
    _, A, ph = _harmonic(t[last], h.frame["CL"].to_numpy()[1:][last], omega)
    ref = aero.get("theodorsen").simulate([motion.sample(float(m["dt_s"]))], cond, start="steady")
    _, At, pt = _harmonic(t[last], ref.CL[0][last] / beta, omega)
    if "amp_deg" in keys:
        cl, _ = harmonic_response(k, cond.pivot_xc, cond.moment_ref_xc, pitch_rad=math.radians(float(keys["amp_deg"])))
    else:  # sin(omega t) in both: the phase is the lead over the motion
        cl, _ = harmonic_response(
            k, cond.pivot_xc, cond.moment_ref_xc, pitch_rad=0.0, plunge_over_b=float(keys["amp_m"]) / (cond.chord_m / 2)
        )
    return A, ph, At, pt, abs(cl) / beta, math.degrees(np.angle(cl))


def study_fusion(lines: list[str], hists: dict[str, dict], args) -> None:
    """Ghoreyshi et al. section 4.3 on the OpenFOAM levels: low only, high only, fused, reference."""
    import tempfile

    from reproduce_paper import _strategy_sentence  # the same verdict sentence as the paper's studies

    from rbfnet import config, evaluation, plots, training

    data = Path(args.data)

    def train(name: str, extra: list[str], work: Path):
        fid = "euler" if name == "openfoam_euler" else "rans"
        where = [f"data.{split}.0.folder={data / fid}" for split in ("train", "validation", "test")]
        cfg = config.load(ROOT / "configs" / f"{name}.yaml", where + extra + ["tracking.tensorboard=false"])
        t0 = time.perf_counter()
        res = training.train(cfg, work, quiet=True)
        return res, time.perf_counter() - t0

    def select(name: str, extra: list[str], work: Path):
        """Each ROM picks its number of centres by its validation score (the RANS ROMs have 400 to
        1200 samples; 96 centres over-fit the 400): the best run, its n_centers and the time for all."""
        t0, best = time.perf_counter(), None
        for nc in CENTRES:
            res, _ = train(name, extra + [f"model.n_centers={nc}"], work / f"n{nc}")
            if best is None or res.best_score < best[0].best_score:
                best = (res, nc)
        return best[0], best[1], time.perf_counter() - t0

    def rmse(rom, hs):
        """RMSE by maneuver and channel, and the (name, t, truth, prediction) curves."""
        df, curves = evaluation.evaluate(rom, hs)
        return {m: {r.channel: r.rmse for r in g.itertuples()} for m, g in df.groupby("maneuver")}, curves

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        # the secondary keeps its config's 96 centres: picked by its Euler validation, 8 of them
        # diverge on the short RANS maneuvers' impulsive start, which it must predict for the primary
        low, t_low = train("openfoam_euler", [], work / "low")
        nc_low = low.rom.net.n_centers
        low_ckpt = work / "low" / "best.pt"
        from rbfnet.data.source import resample_to

        rans = {n: resample_to(h, low.rom.dt_s) for n, h in hists["rans"].items()}
        euler = {n: resample_to(h, low.rom.dt_s) for n, h in hists["euler"].items()}
        test_names, val_names = ["test_pitch_k015"], ["test_plunge_k018"]
        variants = {
            "high": ("high only (2 short RANS maneuvers)", ["fusion.secondary=null"]),
            "fused": ("fused (Eq. 7)", [f"fusion.secondary={low_ckpt}"]),
            # the other fusion strategies (rbfnet.fusion.STRATEGIES), on the same data
            "residual": ("fused (residual)", [f"fusion.secondary={low_ckpt}", "fusion.strategy=residual"]),
            "warm-start": ("fused (warm-start)", [f"fusion.secondary={low_ckpt}", "fusion.strategy=warm-start"]),
            "ref": (
                "high on the 2 RANS chirps (reference)",
                ["fusion.secondary=null", "data.train.0.files=[chirp_*.csv]"],
            ),
        }
        roms, secs, chosen = {"low": low.rom}, {"low": t_low}, {"low": nc_low}
        for key, (_, extra) in variants.items():
            if key == "warm-start":  # the secondary's network, its centres included: nothing to pick
                res, secs[key] = train("openfoam_fusion", extra, work / key)
                chosen[key] = res.rom.net.n_centers
            else:
                res, chosen[key], secs[key] = select("openfoam_fusion", extra, work / key)
            roms[key] = res.rom
        errs, curves = {}, {}
        for k, r in roms.items():  # curves[k][0]: the test motion (first in the list)
            errs[k], curves[k] = rmse(r, [rans[n] for n in test_names + val_names])
        own, _ = rmse(low.rom, [euler[n] for n in test_names])
        # data cost: the measured CPU seconds of every training and validation file of each ROM
        cpu = {fid: {n: _cpu_s(h) for n, h in hs.items()} for fid, hs in hists.items()}
        e, rr = cpu["euler"], cpu["rans"]
        train_cost = {
            "low": e["chirp_pitch"] + e["chirp_plunge"],
            "high": rr["short_pitch"] + rr["short_plunge"],
            "ref": rr["chirp_pitch"] + rr["chirp_plunge"],
        }
        train_cost["fused"] = train_cost["high"] + train_cost["low"]
        val_cost = {"low": e["test_plunge_k018"], "high": rr["test_plunge_k018"], "ref": rr["test_plunge_k018"]}
        val_cost["fused"] = val_cost["high"] + val_cost["low"]
        for k in ("residual", "warm-start"):
            train_cost[k], val_cost[k] = train_cost["fused"], val_cost["fused"]
        costs = {k: train_cost[k] + val_cost[k] for k in train_cost}
        spin = json.loads(hists["rans"]["short_pitch"].meta["settings"])["spinup_cv"]
        short_spin = []
        for n in ("short_pitch", "short_plunge"):
            h = hists["rans"][n]
            tc = float(h.meta["chord_m"]) / float(h.meta["velocity_mps"])
            short_spin.append(spin / ((h.frame["t_s"].iloc[-1] - h.frame["t_s"].iloc[0]) / tc + spin))
        labels = {"low": "low only (Euler ROM of the 2 Euler chirps)", **{k: v[0] for k, v in variants.items()}}
        lines += [
            "## 5. Multi-fidelity on real CFD (Ghoreyshi et al. section 4.3)",
            "",
            "The secondary ROM learns the `openfoam-euler` chirps (`configs/openfoam_euler.yaml`); the primary "
            "learns `openfoam-rans` from the two short maneuvers only, with the secondary's predictions as extra "
            "inputs (`configs/openfoam_fusion.yaml`). Each RANS ROM picks its number of centres from "
            f"{', '.join(map(str, CENTRES))} by its validation score on the RANS plunge harmonic (the secondary "
            f"keeps its config's, validated on the Euler one); the test is the held-out RANS pitch harmonic "
            f"`{test_names[0]}` (`{hists['rans'][test_names[0]].meta.get('maneuver', '')}`). Free-run RMSE from the "
            "first sample. Cost: the measured CPU seconds of each "
            "ROM's training runs, and with its validation runs (the fused ROM pays for the Euler runs too).",
            "",
            "| ROM | centres | test CN | test Cm | validation CN | validation Cm | CPU s, training data | "
            "+ validation | vs reference (with validation) | train s |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for k in ("low", "high", "fused", "residual", "warm-start", "ref"):
            te, va = errs[k][test_names[0]], errs[k][val_names[0]]
            lines.append(
                f"| {labels[k]} | {chosen[k]} | {te['CN']:.2e} | {te['Cm']:.2e} | {va['CN']:.2e} | {va['Cm']:.2e} | "
                f"{train_cost[k]:.0f} | {costs[k]:.0f} | {train_cost[k] / train_cost['ref']:.0%} "
                f"({costs[k] / costs['ref']:.0%}) | {secs[k]:.0f} |"
            )
        f, r, hi = errs["fused"][test_names[0]], errs["ref"][test_names[0]], errs["high"][test_names[0]]
        below = all(f[c] < min(errs["low"][test_names[0]][c], hi[c]) for c in ("CN", "Cm"))
        lines += [
            "",
            f"- The Euler ROM on its own Euler test harmonic: CN {own[test_names[0]]['CN']:.2e}, "
            f"Cm {own[test_names[0]]['Cm']:.2e}.",
            f"- Fused below both single-fidelity ROMs on the test: **{'yes' if below else 'no'}** (fused over high "
            f"only: CN {f['CN'] / hi['CN']:.2f}x, Cm {f['Cm'] / hi['Cm']:.2f}x); fused over the reference: "
            f"CN {f['CN'] / r['CN']:.2f}x, Cm {f['Cm'] / r['Cm']:.2f}x.",
            f"- Data cost saved against the reference: **{1 - train_cost['fused'] / train_cost['ref']:.0%}** of the "
            f"training runs, {1 - costs['fused'] / costs['ref']:.0%} with the validation runs (the paper: 63 %). "
            f"An Euler run costs {e['chirp_pitch'] / rr['chirp_pitch']:.0%} of the RANS run of the same chirp "
            "here: the saving is bounded by that ratio, and the "
            f"{spin:g} c/V spin-up is {', '.join(f'{f:.0%}' for f in short_spin)} of the short runs.",
            "- " + _strategy_sentence({k: errs[k][test_names[0]] for k in errs}, r, "RANS", each=True),
            "",
        ]
        # the test motion, CFD against the four ROMs
        preds = {labels[k].split(" (")[0]: curves[k][0][3] for k in ("low", "high", "fused", "ref")}
        t, y = curves["ref"][0][1], curves["ref"][0][2]
        fig = plots.fidelity_comparison(t, y, preds, title=f"OpenFOAM RANS, {test_names[0]}")
        png = Path(args.out).parent / "openfoam" / "fusion.png"
        plots.save(fig, png)
        lines += [f"![fusion on real CFD](openfoam/{png.name})", ""]


def main(argv: list[str] | None = None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "reports" / "openfoam.md"))
    ap.add_argument("--cache", help="case cache (default: $RBFNET_CACHE or ~/.cache/rbfnet)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument(
        "--quick", action="store_true", help="five polar angles, no dt study (a smoke run; not for the report)"
    )
    ap.add_argument("--no-pitch", action="store_true", help="skip the pitching cases (about 40 minutes of CPU)")
    ap.add_argument("--no-fusion", action="store_true", help="skip the ROMs trained on the dataset (section 5)")
    ap.add_argument("--data", default=str(DATA), help="the dataset folder (default data/openfoam)")
    ap.add_argument(
        "--fusion-only",
        action="store_true",
        help="sections 4-5 alone (the committed dataset, no CFD case runs), written to reports/openfoam_fusion.md "
        "unless --out says otherwise",
    )
    args = ap.parse_args(argv)
    if args.fusion_only and args.out == str(ROOT / "reports" / "openfoam.md"):
        args.out = str(ROOT / "reports" / "openfoam_fusion.md")
    of.bashrc()
    t0 = time.perf_counter()
    cond = Condition(mach=0.15)
    lines = [
        "# rbfnet's OpenFOAM levels: validation",
        "",
        "Written by `python scripts/openfoam_study.py`" + (" --quick" if args.quick else "") + f". OpenFOAM from "
        f"`{of.bashrc()}`; NACA 0012 O-grid (`rbfnet.aero.ogrid`), incompressible simpleFoam for these steady "
        "cases (the unsteady levels use pimpleFoam with the same schemes).",
        "",
    ]
    if args.fusion_only:
        lines[0] = "# rbfnet on the real-CFD dataset: sections 4-5 of reports/openfoam.md, rerun"
        lines[2] = (
            "Written by `python scripts/openfoam_study.py --fusion-only`: the committed dataset and the ROMs "
            "trained on it, without the validation cases of sections 1-3 (those are in reports/openfoam.md)."
        )
    else:
        study_mesh(lines, cond, args)
        slopes = study_polar(lines, cond, args)
        if not args.no_pitch:
            study_pitch(lines, args, slopes)
    data = Path(args.data)
    if (data / "rans").is_dir() and (data / "euler").is_dir():
        hists = study_dataset(lines, data)
        if not args.no_fusion:
            study_fusion(lines, hists, args)
    else:
        lines += [f"No dataset in {data} (`python scripts/openfoam_dataset.py` writes it): sections 4-5 skipped.", ""]
    lines += [f"Whole study: {time.perf_counter() - t0:.0f} s (cached cases are read, not rerun)."]
    # section 6 is scripts/campaign_study.py's: kept as it is, between its markers
    old = Path(args.out).read_text() if Path(args.out).is_file() else ""
    begin, end = "<!-- campaign:begin -->", "<!-- campaign:end -->"
    if begin in old and end in old:
        lines += ["", old[old.index(begin) : old.index(end) + len(end)]]
    from rbfnet.atomic import write_text

    out = write_text(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return out


if __name__ == "__main__":
    main()
