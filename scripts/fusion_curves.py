"""Cost-accuracy curves of fidelity fusion (issue 16): reports/fusion_curves.md.

Three studies: the paper's at M = 0.3 and the stall range (reports/paper.md, on the built-in
levels), and real CFD (the committed OpenFOAM runs of data/openfoam, reports/openfoam_fusion.md).
In each, the expensive level's training data grow step by step: on the built-in levels the fused
config's one, then its two short maneuvers, then the first 1, 2, 3 ... maneuvers of the expensive
reference; on real CFD one and two short RANS runs, then one and two RANS chirps. At each step it
trains a ROM of the expensive data alone ("high only") and one fused ROM per strategy of
``fusion.strategy`` (rbfnet.fusion.STRATEGIES) on the same data, with each of two secondary ROMs
(the config's, and a cheaper one), and measures the free-run RMSE on the study's held-out
expensive-level test motions (averaged over them). Cost: simulated seconds of training and
validation data x each level's declared relative cost, or on real CFD the runs' measured CPU
seconds; a fused ROM pays for the cheap data too. The reference is the high-only ROM on all the
expensive maneuvers.

It also compares designs of the expensive runs to buy, fused with the cheaper secondary: on the
built-in levels (DESIGNS) each 3 s of simulated training data, on real CFD (OPENFOAM_DESIGNS, the
RANS runs of data/openfoam/rans-designs) each the RANS time of the two short maneuvers.

Per study: a table (RMSE CN and Cm of each ROM at each step, and its cost relative to the
reference's), a figure (reports/fusion_curves/STUDY.png: each ROM's RMSE over the reference's
against the data cost), how far the two levels' own histories differ on the test motions, and the
verdict against issue 16's target, computed: a fused ROM at no more than 40 % of the reference's
cost within 1.5x of the reference's RMSE in both channels and at least 1.5x better than high only
on the same expensive data. The verdict names the fused ROM that validation picks (the same
validation maneuvers and scale for every ROM of the study) and the one closest on the test; where
the target is missed, what it asks of the nearest fused ROM channel by channel (and by test
motion), and where fusion stops paying (the best fused ROM's gain over high only at each step).

    python scripts/fusion_curves.py [--studies m03 stall openfoam] [--quick] [--out reports/fusion_curves.md]

About half an hour on 2 cores (--quick: fewer epochs, a smoke run).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
import reproduce_paper as rp  # noqa: E402 (its Study, costs and test histories)

from rbfnet import checkpoint, plots  # noqa: E402
from rbfnet.atomic import write_text  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
STRATEGIES = ("inputs", "residual", "warm-start")
#: study -> fused config, secondary config, the expensive reference's maneuvers, the title
STUDIES = {
    "m03": ("paper_m03_fusion", "paper_m03_euler", "paper_training.yaml", "The paper's study at M = 0.3"),
    "stall": ("stall_fusion", "stall_euler", "stall_training.yaml", "The stall range"),
}
#: study -> more held-out test motions beside the config's (one test motion makes a noisy ratio)
MORE_TESTS = {"m03": ["paper_tests.yaml"], "stall": []}
#: study -> design -> (what it is, the maneuver specs): which expensive runs to buy, each 3 s of
#: simulated expensive training data, the budget of the fused config's two short maneuvers
DESIGNS = {
    "m03": {
        "paper": (
            "the paper's (Fig. 11): a 1-s pitch chirp (5 deg) and a 2-s ramp from -10 deg",
            [
                "chirp-pitch:alpha0_deg=0,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=1",
                "ramp-pitch:alpha0_deg=-10,rate_deg_per_s=10,duration_s=2",
            ],
        ),
        "schroeder": (
            "one 3-s Schroeder sweep, 10 deg, 6 harmonics of 1 Hz",
            ["schroeder-pitch:alpha0_deg=0,amp_deg=10,n_freq=6,period_s=1,duration_s=3"],
        ),
        "chirps": (
            "a 1.5-s pitch chirp (10 deg) and a 1.5-s plunge chirp (0.5 m), 1-6 Hz",
            [
                "chirp-pitch:alpha0_deg=0,amp_deg=10,f0_hz=1,f1_hz=6,duration_s=1.5",
                "chirp-plunge:alpha0_deg=0,amp_m=0.5,f0_hz=1,f1_hz=6,duration_s=1.5",
            ],
        ),
        "harmonics": (
            "a 1.5-s pitch harmonic (10 deg, 1 Hz) and a 1.5-s plunge harmonic (0.5 m, 2 Hz)",
            [
                "harmonic-pitch:alpha0_deg=0,amp_deg=10,freq_hz=1,duration_s=1.5",
                "harmonic-plunge:alpha0_deg=0,amp_m=0.5,freq_hz=2,duration_s=1.5",
            ],
        ),
        "ramp-schroeder": (
            "the paper's 2-s ramp and a 1-s Schroeder sweep (5 deg)",
            [
                "ramp-pitch:alpha0_deg=-10,rate_deg_per_s=10,duration_s=2",
                "schroeder-pitch:alpha0_deg=0,amp_deg=5,n_freq=6,period_s=1,duration_s=1",
            ],
        ),
    },
    "stall": {
        "paper": (
            "the config's: a 1-s pitch chirp (10 +- 9 deg) and a 2-s ramp to 20 deg",
            [
                "chirp-pitch:alpha0_deg=10,amp_deg=9,f0_hz=1,f1_hz=6,duration_s=1",
                "ramp-pitch:alpha0_deg=0,rate_deg_per_s=10,duration_s=2",
            ],
        ),
        "schroeder": (
            "one 3-s Schroeder sweep, 10 +- 9 deg, 6 harmonics of 1 Hz",
            ["schroeder-pitch:alpha0_deg=10,amp_deg=9,n_freq=6,period_s=1,duration_s=3"],
        ),
        "chirps": (
            "a 1.5-s pitch chirp (10 +- 9 deg) and a 1.5-s plunge chirp (0.3 m at 10 deg), 1-6 Hz",
            [
                "chirp-pitch:alpha0_deg=10,amp_deg=9,f0_hz=1,f1_hz=6,duration_s=1.5",
                "chirp-plunge:alpha0_deg=10,amp_m=0.3,f0_hz=1,f1_hz=6,duration_s=1.5",
            ],
        ),
        "harmonics": (
            "a 1.5-s pitch harmonic (10 +- 9 deg, 2 Hz) and a 1.5-s plunge harmonic (0.3 m at 11 deg, 2.5 Hz)",
            [
                "harmonic-pitch:alpha0_deg=10,amp_deg=9,freq_hz=2,duration_s=1.5",
                "harmonic-plunge:alpha0_deg=11,amp_m=0.3,freq_hz=2.5,duration_s=1.5",
            ],
        ),
    },
}
TARGET_COST, TARGET_RATIO = 0.40, 1.5
#: the real-CFD study (data/openfoam): the RANS training files of each step, smallest first (the
#: last is the reference), and the Euler training files of each secondary
OPENFOAM_STEPS = (
    ("1 short (short_pitch)", ["short_pitch.csv"]),
    ("2 short", ["short_pitch.csv", "short_plunge.csv"]),
    ("1 chirp (chirp_pitch)", ["chirp_pitch.csv"]),
    ("2 chirps (the reference)", ["chirp_pitch.csv", "chirp_plunge.csv"]),
)
OPENFOAM_SECONDARIES = {"full": ["chirp_pitch.csv", "chirp_plunge.csv"], "cheap": ["chirp_pitch.csv"]}
#: which RANS runs to buy on real CFD: designs at the RANS cost of the two short maneuvers (61 c/V
#: with the spin-ups; configs/maneuvers/openfoam_rans_designs.yaml), each fused with the cheaper
#: secondary: design -> (what it is, the RANS training files)
OPENFOAM_DESIGNS = {
    "short": ("the two short chirps (k = 0.05-0.2, 20 c/V each)", ["short_pitch.csv", "short_plunge.csv"]),
    "schroeder": ("one Schroeder pitch sweep of 2, 4, 6 Hz (k = 0.06-0.18), 51 c/V", ["design_schroeder.csv"]),
    "harmonics": (
        "a pitch and a plunge harmonic at k = 0.12, 20 c/V each",
        ["design_pitch_k012.csv", "design_plunge_k012.csv"],
    ),
}


def _maneuver_files(fused_cfg: str, reference: str, work: Path) -> list[tuple[str, Path]]:
    """(label, maneuver file) of each step of expensive data, smallest first."""
    own = rp.config.load(CONFIGS / f"{fused_cfg}.yaml")["data"]["train"][0]["maneuvers"]
    own_entries = yaml.safe_load(Path(own).read_text())["maneuvers"]
    ref_entries = yaml.safe_load((CONFIGS / "maneuvers" / reference).read_text())["maneuvers"]
    steps = []
    if len(own_entries) > 1:
        steps.append((f"1 short ({own_entries[0]['name']})", own_entries[:1]))
    steps.append((f"{len(own_entries)} short", own_entries))
    for j in sorted({1, 2, 3, len(ref_entries) // 2, len(ref_entries)}):
        if 1 <= j <= len(ref_entries):
            steps.append((f"{j} of the reference's {len(ref_entries)}", ref_entries[:j]))
    out = []
    for i, (label, entries) in enumerate(steps):
        f = work / f"budget{i}.yaml"
        f.write_text(yaml.safe_dump({"maneuvers": entries}, sort_keys=False))
        out.append((label, f))
    return out


def _cheap_maneuvers(euler_cfg: str, work: Path) -> tuple[str, Path]:
    """A cheaper secondary's training maneuvers: two of its config's, spread over the list (a pitch
    and a plunge maneuver where the list alternates them in halves)."""
    own = rp.config.load(CONFIGS / f"{euler_cfg}.yaml")["data"]["train"][0]["maneuvers"]
    entries = yaml.safe_load(Path(own).read_text())["maneuvers"]
    pick = entries[:: max(1, len(entries) // 2)][:2]
    f = work / f"{euler_cfg}_cheap.yaml"
    f.write_text(yaml.safe_dump({"maneuvers": pick}, sort_keys=False))
    return f"2 of its {len(entries)} maneuvers ({', '.join(e['name'] for e in pick)})", f


def study(st: rp.Study, key: str, lines: list[str], figs: Path) -> dict:
    fused_cfg, euler_cfg, reference, title = STUDIES[key]
    truth = _tests(fused_cfg, key, st.work, "beddoes-leishman")
    names = [h.name for h in truth]

    val = _histories(fused_cfg, st.work, "validation")
    span = {c: float(max(h.frame[c].max() for h in val) - min(h.frame[c].min() for h in val)) for c in ("CN", "Cm")}

    def mean_rmse(rom) -> dict[str, float]:
        """Mean test RMSE by channel, and "val": the validation score that picks (mean RMSE over the
        validation maneuvers and channels / each channel's range there: the same scale for every ROM,
        unlike a ROM's own score, which divides by its training envelope)."""
        err, ev = rp._rmse(rom, truth), rp._rmse(rom, val)
        out = {c: float(sum(err[m][c] for m in names) / len(names)) for c in ("CN", "Cm")}
        out["val"] = float(sum(ev[m][c] / span[c] for m in ev for c in span) / (len(ev) * len(span)))
        out["by"] = {m: {c: float(err[m][c]) for c in ("CN", "Cm")} for m in names}
        return out

    # two secondaries: the config's, and one of two of its maneuvers (cheaper: it leaves room under 40 %)
    cheap_label, cheap_file = _cheap_maneuvers(euler_cfg, st.work)
    secondaries = {}
    for skey, label, extra in (
        ("full", "all its maneuvers", []),
        ("cheap", cheap_label, [f"data.train.0.maneuvers={cheap_file}"]),
    ):
        _, out_low, _ = st.train(euler_cfg, extra)
        rom = checkpoint.load(out_low / "best.pt")
        secondaries[skey] = {
            "label": label,
            "ckpt": out_low / "best.pt",
            "cost": rp._cost(euler_cfg, extra, st.work),
            "err": mean_rmse(rom),
        }
    steps = _maneuver_files(fused_cfg, reference, st.work)
    rows = []
    for label, f in steps:
        data = [f"data.train.0.maneuvers={f}"]
        high_cost = rp._cost(fused_cfg, data + ["fusion.secondary=null"], st.work)
        res, _, _ = st.train(fused_cfg, data + ["fusion.secondary=null"])
        row = {"step": label, "high_cost": high_cost, "high": mean_rmse(res.rom)}
        for skey, sec in secondaries.items():
            for name in STRATEGIES:
                extra = [f"fusion.secondary={sec['ckpt']}", f"fusion.strategy={name}"]
                res, _, _ = st.train(fused_cfg, data + extra)
                row[(skey, name)] = mean_rmse(res.rom)
        rows.append(row)
        print(f"{key}: {label} done", flush=True)
    ref = rows[-1]["high"]
    ref_cost = rows[-1]["high_cost"]
    designs = _designs(st, key, fused_cfg, secondaries["cheap"], mean_rmse)
    lines += [
        f"## {title} (`configs/{fused_cfg}.yaml`)",
        "",
        f"Test: {', '.join(f'`{n}`' for n in names)} on `beddoes-leishman` (RMSE averaged over them). Cost: "
        f"simulated seconds x relative cost ({rp._costs_text()}), training and validation data. The reference: high "
        f"only on all {steps[-1][0].split(' of ')[0]} maneuvers of `{reference}` (cost {ref_cost:.1f}). Two "
        f"secondaries of `configs/{euler_cfg}.yaml` on `indicial`:",
        "",
    ]
    for skey, sec in secondaries.items():
        lines.append(
            f"- {skey}: {sec['label']}, data cost {sec['cost']:.1f} ({sec['cost'] / ref_cost:.0%} of the reference's); "
            f"alone it is off by CN {sec['err']['CN']:.2e}, Cm {sec['err']['Cm']:.2e}."
        )
    # how far the two levels are apart on the test motions: the cheap level's own histories
    low = _tests(fused_cfg, key, st.work, "indicial")
    gap = {
        c: float(
            np.mean(
                [np.sqrt(np.mean((lo.frame[c].to_numpy() - hi.frame[c].to_numpy()) ** 2)) for lo, hi in zip(low, truth)]
            )
        )
        for c in ("CN", "Cm")
    }
    lines.append(
        f"- The two levels themselves differ on the test motions by CN {gap['CN']:.2e}, Cm {gap['Cm']:.2e} (RMSE of "
        "`indicial` against `beddoes-leishman`, averaged over them)."
    )
    lines += [
        "",
        "| expensive data | high only: cost, CN, Cm | secondary | fused cost | "
        + " | ".join(f"{s}: CN, Cm" for s in STRATEGIES)
        + " |",
        "|---|---|---|---|" + "---|" * len(STRATEGIES),
    ]
    for r in rows:
        for i, (skey, sec) in enumerate(secondaries.items()):
            fc = (r["high_cost"] + sec["cost"]) / ref_cost
            high = f"{r['high_cost'] / ref_cost:.0%}, {r['high']['CN']:.2e}, {r['high']['Cm']:.2e}"
            cells = [r["step"] if i == 0 else "", high if i == 0 else "", skey, f"{fc:.0%}"]
            cells += [f"{r[(skey, s)]['CN']:.2e}, {r[(skey, s)]['Cm']:.2e}" for s in STRATEGIES]
            lines.append("| " + " | ".join(cells) + " |")
    lines += _design_table(key, designs, ref, ref_cost, secondaries["cheap"])
    # the verdict: fused points at <= 40 % of the reference's cost
    points = []  # (where, cost / the reference's, fused RMSE and "val", high only's on the same data)
    for r in rows:
        for skey, sec in secondaries.items():
            fc = (r["high_cost"] + sec["cost"]) / ref_cost
            for s in STRATEGIES:
                where = f"{s} with the {skey} secondary on {r['step']}"
                points.append((where, fc, r[(skey, s)], r["high"]))
    for d, r in designs.items():
        fc = (r["high_cost"] + secondaries["cheap"]["cost"]) / ref_cost
        for s in STRATEGIES:
            points.append((f"{s} with the cheap secondary on design {d}", fc, r[s], r["high"]))
    # the high-only ROMs short of the reference's data: every step but the last, and the designs
    highs = [(r["step"], r["high_cost"] / ref_cost, r["high"]) for r in rows[:-1]]
    highs += [(f"design {d}", r["high_cost"] / ref_cost, r["high"]) for d, r in designs.items()]
    lines += ["", _verdict(points, ref), "", _where_it_pays(points, highs, ref), "", _why(points, ref)]
    keys = [(k, st) for k in secondaries for st in STRATEGIES]
    lines += ["", _gains(rows, keys, ref_cost)]
    lines += ["", f"![{key}](fusion_curves/{key}.png)", ""]
    _figure(rows, secondaries, ref, ref_cost, figs / f"{key}.png", title)
    return {"rows": rows, "ref": ref}


def _histories(fused_cfg: str, work: Path, split: str, sources: list[dict] | None = None) -> list:
    """Histories of the fused config's condition and step: its ``split`` sources, or ``sources``."""
    cfg = rp.config.load(CONFIGS / f"{fused_cfg}.yaml", [f"data.cache_dir={work / 'cache'}"])
    src = cfg["data"][split] if sources is None else sources
    return rp.load_sources(src, rp.Condition(**cfg["condition"]), cfg["data"]["dt_s"], cfg["data"]["cache_dir"], split)


def _tests(fused_cfg: str, key: str, work: Path, model: str) -> list:
    """The study's held-out test motions on a level: the config's, then MORE_TESTS[key]."""
    cfg = rp.config.load(CONFIGS / f"{fused_cfg}.yaml", [f"data.cache_dir={work / 'cache'}"])
    src = [{**s, "model": model} for s in cfg["data"]["test"]]
    src += [{"model": model, "maneuvers": str(CONFIGS / "maneuvers" / f)} for f in MORE_TESTS[key]]
    return _histories(fused_cfg, work, "test", src)


def _designs(st: rp.Study, key: str, fused_cfg: str, sec: dict, mean_rmse) -> dict:
    """Each expensive design of DESIGNS[key] at the same expensive cost: high only and each strategy
    with the (cheap) secondary; RMSE on the test motions and each ROM's validation score."""
    out = {}
    for d, (_, specs) in DESIGNS[key].items():
        f = st.work / f"design_{key}_{d}.yaml"
        entries = [{"name": f"{d}_{i}", "spec": sp} for i, sp in enumerate(specs)]
        f.write_text(yaml.safe_dump({"maneuvers": entries}, sort_keys=False))
        data = [f"data.train.0.maneuvers={f}"]
        res, _, _ = st.train(fused_cfg, data + ["fusion.secondary=null"])
        r = {"high_cost": rp._cost(fused_cfg, data + ["fusion.secondary=null"], st.work), "high": mean_rmse(res.rom)}
        for s in STRATEGIES:
            res, _, _ = st.train(fused_cfg, data + [f"fusion.secondary={sec['ckpt']}", f"fusion.strategy={s}"])
            r[s] = mean_rmse(res.rom)
        out[d] = r
        print(f"{key}: design {d} done", flush=True)
    return out


def _design_table(key: str, designs: dict, ref: dict, ref_cost: float, sec: dict) -> list[str]:
    """Markdown: which expensive runs to buy, at equal expensive cost."""
    costs = {round(r["high_cost"], 6) for r in designs.values()}
    fc = (next(iter(designs.values()))["high_cost"] + sec["cost"]) / ref_cost
    intro = (
        f"Which expensive runs to buy: {len(designs)} designs of the same expensive cost "
        f"({', '.join(f'{c:.1f}' for c in sorted(costs))}: 3 s of training data and the validation run), each "
        f"fused with the cheap secondary ({fc:.0%} of the reference's cost). RMSE CN, Cm on the test motions over the "
        "reference's, and each ROM's validation score (mean RMSE over the validation maneuvers / each channel's range "
        "there; lower is better; it picks, the test does not):"
    )
    return _designs_markdown(intro, designs, ref, {d: what for d, (what, _) in DESIGNS[key].items()})


def _designs_markdown(intro: str, designs: dict, ref: dict, what: dict[str, str], cpu: bool = False) -> list[str]:
    """The designs' table: per design (``what`` says what it is; ``cpu``: a column of its training
    runs' CPU seconds) each ROM's test RMSE over the reference's and its validation score."""
    lines = [
        "",
        intro,
        "",
        "| design | "
        + ("RANS CPU s | " if cpu else "")
        + "high only | "
        + " | ".join(STRATEGIES)
        + " | validation: high only, "
        + ", ".join(STRATEGIES)
        + " |",
        "|---|" + ("---|" if cpu else "") + "---|" + "---|" * len(STRATEGIES) + "---|",
    ]
    for d, r in designs.items():
        cells = [f"{d}: {what[d]}"] + ([f"{r['train']:.0f}"] if cpu else [])
        cells += [f"{r[k]['CN'] / ref['CN']:.2f}x, {r[k]['Cm'] / ref['Cm']:.2f}x" for k in ("high", *STRATEGIES)]
        cells.append(", ".join(f"{r[k]['val']:.3g}" for k in ("high", *STRATEGIES)))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _verdict(points: list, ref: dict) -> str:
    """Issue 16's target over the fused points at <= 40 % of the reference's cost: the one that
    validation picks, and the closest on the test."""
    cheap = [p for p in points if p[1] <= TARGET_COST]
    if not cheap:
        return f"No fused ROM costs {TARGET_COST:.0%} of the reference's or less."

    def judge(p) -> tuple[float, float, bool]:
        to_ref = max(p[2][c] / ref[c] for c in ("CN", "Cm"))
        gain = min(p[3][c] / p[2][c] for c in ("CN", "Cm"))
        return to_ref, gain, to_ref <= TARGET_RATIO and gain >= TARGET_RATIO

    def say(p) -> str:
        to_ref, gain, _ = judge(p)
        return (
            f"{p[0]} ({p[1]:.0%} of the cost): {to_ref:.2f}x the reference's RMSE in its worse channel, {gain:.2f}x "
            "better than high only on the same expensive data in its worse channel"
        )

    picked = min(cheap, key=lambda p: p[2]["val"])
    closest = min(cheap, key=lambda p: judge(p)[0])
    meets = [p for p in cheap if judge(p)[2]]
    head = "met" if judge(picked)[2] else "not met"
    text = (
        f"Issue 16's target (within {TARGET_RATIO}x of the reference, at least {TARGET_RATIO}x better than high only, "
        f"at {TARGET_COST:.0%} of the reference's cost or less) is {head} by the fused ROM that validation picks "
        f"among those {len(cheap)}: {say(picked)}. The closest to the reference on the test: {say(closest)}."
    )
    if meets:
        text += f" {len(meets)} of the {len(cheap)} meet it on the test: {'; '.join(p[0] for p in meets)}."
    return text


def study_openfoam(lines: list[str], figs: Path, work: Path, quick: bool) -> dict:
    """The curve on real CFD: the committed OpenFOAM runs, cost in their measured CPU seconds."""
    import openfoam_study as ofs  # its centre candidates and the CPU seconds of a file

    from rbfnet import config, training
    from rbfnet.data.history import read_dataset
    from rbfnet.data.source import resample_to

    data = ROOT / "data" / "openfoam"
    hists = {fid: {h.name: h for h in read_dataset(data / fid)} for fid in ("euler", "rans", "rans-designs")}
    cpu = {fid: {n: ofs._cpu_s(h) for n, h in hs.items()} for fid, hs in hists.items()}
    val_name, test_name = "test_plunge_k018", "test_pitch_k015"
    quick_o = ["training.phases.0.epochs=12", "training.phases.1.epochs=2"] if quick else []
    n = [0]

    def train(cfg_name: str, files: list[str], extra: list[str], folder: str | None = None):
        """``folder``: of the training files (default: the level's own)."""
        fid = "euler" if cfg_name == "openfoam_euler" else "rans"
        where = [f"data.{split}.0.folder={data / fid}" for split in ("validation", "test")]
        where.append(f"data.train.0.folder={data / (folder or fid)}")
        o = where + [f"data.train.0.files=[{', '.join(files)}]", "tracking.tensorboard=false"] + extra + quick_o
        n[0] += 1
        return training.train(config.load(CONFIGS / f"{cfg_name}.yaml", o), work / f"of{n[0]:03d}", quiet=True)

    def select(files: list[str], extra: list[str], folder: str | None = None):
        """The best of the centre candidates by validation (as reports/openfoam_fusion.md's ROMs)."""
        runs = [train("openfoam_fusion", files, extra + [f"model.n_centers={nc}"], folder) for nc in ofs.CENTRES]
        return min(runs, key=lambda r: r.best_score).rom

    def rmse(rom) -> dict[str, float]:
        """Test RMSE by channel, and "val": the validation RMSE over each channel's range there."""
        h_te, h_va = (resample_to(hists["rans"][m], rom.dt_s) for m in (test_name, val_name))
        err = rp._rmse(rom, [h_te, h_va])
        out = {c: err[test_name][c] for c in ("CN", "Cm")}
        out["val"] = sum(err[val_name][c] / float(np.ptp(h_va.frame[c])) for c in ("CN", "Cm")) / 2
        return out

    secondaries = {}
    for skey, files in OPENFOAM_SECONDARIES.items():
        res = train("openfoam_euler", files, [])
        own = rp._rmse(res.rom, [resample_to(hists["euler"][test_name], res.rom.dt_s)])[test_name]
        secondaries[skey] = {
            "ckpt": work / f"of{n[0]:03d}" / "best.pt",
            "files": files,
            "train": sum(cpu["euler"][f[:-4]] for f in files),
            "cost": sum(cpu["euler"][f[:-4]] for f in files) + cpu["euler"][val_name],
            "err": rmse(res.rom),
            "own": own,
        }
    rows = []
    for label, files in OPENFOAM_STEPS:
        train_cpu = sum(cpu["rans"][f[:-4]] for f in files)
        row = {"step": label, "train": train_cpu, "high_cost": train_cpu + cpu["rans"][val_name]}
        row["high"] = rmse(select(files, ["fusion.secondary=null"]))
        for skey, sec in secondaries.items():
            for s in STRATEGIES:
                extra = [f"fusion.secondary={sec['ckpt']}", f"fusion.strategy={s}"]
                # warm-start keeps the secondary's network, centres included: nothing to pick
                rom = train("openfoam_fusion", files, extra).rom if s == "warm-start" else select(files, extra)
                row[(skey, s)] = rmse(rom)
        rows.append(row)
        print(f"openfoam: {label} done", flush=True)
    ref, ref_cost, ref_train = rows[-1]["high"], rows[-1]["high_cost"], rows[-1]["train"]
    designs = {}
    sec = secondaries["cheap"]
    steps = {tuple(files): row for (_, files), row in zip(OPENFOAM_STEPS, rows)}
    for d, (_, files) in OPENFOAM_DESIGNS.items():
        # the designs' own runs are in data/openfoam/rans-designs (scripts/openfoam_dataset.py)
        fid = "rans" if all(f[:-4] in cpu["rans"] for f in files) else "rans-designs"
        train_cpu = sum(cpu[fid][f[:-4]] for f in files)
        r = {"train": train_cpu, "high_cost": train_cpu + cpu["rans"][val_name]}
        if tuple(files) in steps:  # a step of the curve already trained these: the same ROMs
            row = steps[tuple(files)]
            designs[d] = {**r, "high": row["high"], **{s: row[("cheap", s)] for s in STRATEGIES}, "step": True}
            continue
        r["high"] = rmse(select(files, ["fusion.secondary=null"], fid))
        for s in STRATEGIES:
            extra = [f"fusion.secondary={sec['ckpt']}", f"fusion.strategy={s}"]
            r[s] = rmse(
                train("openfoam_fusion", files, extra, fid).rom if s == "warm-start" else select(files, extra, fid)
            )
        designs[d] = r
        print(f"openfoam: design {d} done", flush=True)
    # how far the two levels are apart on the test motion: the CFD histories themselves
    e_te, r_te = hists["euler"][test_name].frame, hists["rans"][test_name].frame
    gap = {
        c: float(np.sqrt(np.mean((np.interp(r_te["t_s"], e_te["t_s"], e_te[c]) - r_te[c]) ** 2))) for c in ("CN", "Cm")
    }
    lines += [
        "## Real CFD (`configs/openfoam_fusion.yaml`, `data/openfoam`)",
        "",
        f"Test: `{test_name}` on `openfoam-rans`; validation (which picks each ROM's centres from "
        f"{', '.join(map(str, ofs.CENTRES))}, and the verdict's ROM): `{val_name}`. Cost: the measured CPU seconds of "
        "each ROM's training runs and its validation run (a fused ROM pays for the Euler runs too); the training runs "
        f"alone in brackets. The reference: high only on the 2 RANS chirps (CPU s {ref_cost:.0f}, {ref_train:.0f} "
        "training). Two secondaries of `configs/openfoam_euler.yaml` on `openfoam-euler`:",
        "",
    ]
    for skey, sec in secondaries.items():
        lines.append(
            f"- {skey}: {', '.join(sec['files'])}, CPU s {sec['cost']:.0f} ({sec['cost'] / ref_cost:.0%} of the "
            f"reference's; training {sec['train'] / ref_train:.0%}); on the RANS test it is off by CN "
            f"{sec['err']['CN']:.2e}, Cm {sec['err']['Cm']:.2e}, on its own Euler test by CN {sec['own']['CN']:.2e}, "
            f"Cm {sec['own']['Cm']:.2e}."
        )
    lines += [
        f"- The two levels themselves differ on the test motion by CN {gap['CN']:.2e}, Cm {gap['Cm']:.2e} (RMSE of "
        "the Euler run against the RANS run).",
        "",
        "| RANS data | high only: cost, CN, Cm | secondary | fused cost | "
        + " | ".join(f"{s}: CN, Cm" for s in STRATEGIES)
        + " |",
        "|---|---|---|---|" + "---|" * len(STRATEGIES),
    ]
    points = []
    for r in rows:
        for i, (skey, sec) in enumerate(secondaries.items()):
            fc, ft = (r["high_cost"] + sec["cost"]) / ref_cost, (r["train"] + sec["train"]) / ref_train
            high = f"{r['high_cost'] / ref_cost:.0%} ({r['train'] / ref_train:.0%}), {r['high']['CN']:.2e}, {r['high']['Cm']:.2e}"
            cells = [r["step"] if i == 0 else "", high if i == 0 else "", skey, f"{fc:.0%} ({ft:.0%})"]
            cells += [f"{r[(skey, s)]['CN']:.2e}, {r[(skey, s)]['Cm']:.2e}" for s in STRATEGIES]
            lines.append("| " + " | ".join(cells) + " |")
            for s in STRATEGIES:
                points.append((f"{s} with the {skey} secondary on {r['step']}", fc, r[(skey, s)], r["high"]))
    for d, r in designs.items():
        if r.get("step"):  # its points are the curve's already
            continue
        fc = (r["high_cost"] + sec["cost"]) / ref_cost
        for s in STRATEGIES:
            points.append((f"{s} with the cheap secondary on design {d}", fc, r[s], r["high"]))
    intro = (
        f"Which RANS runs to buy: {len(designs)} designs of 61 c/V with the spin-ups (the two short maneuvers' "
        "RANS time), each fused with the cheap secondary. CPU s of the RANS training runs (their validation run adds "
        f"{cpu['rans'][val_name]:.0f}); RMSE CN, Cm on the test over the reference's; each ROM's validation score "
        "(mean RMSE on the validation run / each channel's range there; it picks, the test does not):"
    )
    lines += _designs_markdown(intro, designs, ref, {d: what for d, (what, _) in OPENFOAM_DESIGNS.items()}, cpu=True)
    highs_d = [(f"design {d}", r["high_cost"] / ref_cost, r["high"]) for d, r in designs.items() if not r.get("step")]
    cheapest = min(points, key=lambda p: p[1])
    highs = [(r["step"], r["high_cost"] / ref_cost, r["high"]) for r in rows[:-1]] + highs_d
    # what every fused ROM pays before its RANS data grow: the RANS validation run, the shortest
    # RANS step's runs, the cheaper Euler secondary (its runs and its own validation run)
    floor = {
        "the RANS validation run": cpu["rans"][val_name] / ref_cost,
        "the shortest RANS step's runs": min(r["train"] for r in rows) / ref_cost,
        "the cheaper Euler secondary": min(x["cost"] for x in secondaries.values()) / ref_cost,
    }
    lines += [
        "",
        _verdict(points, ref),
        f"The cheapest fused ROM costs {cheapest[1]:.0%} of the reference's CPU seconds ({cheapest[0]}).",
        "",
        _where_it_pays(points, highs, ref),
        "",
        _why(points, ref, floor),
        "",
        _gains(rows, [(k, st) for k in secondaries for st in STRATEGIES], ref_cost),
        "",
        "![openfoam](fusion_curves/openfoam.png)",
        "",
    ]
    _figure(rows, secondaries, ref, ref_cost, figs / "openfoam.png", "Real CFD (openfoam-euler -> openfoam-rans)")
    return {"rows": rows, "ref": ref}


def _gains(rows: list, keys: list, ref_cost: float) -> str:
    """Where fusion stops paying: at each step of expensive data, the best fused ROM's gain over
    high only on the same data in its worse channel, min over CN, Cm of high only's RMSE / its RMSE
    (``keys``: the rows' fused entries, (secondary, strategy))."""
    gains = [max(min(r["high"][c] / r[k][c] for c in ("CN", "Cm")) for k in keys) for r in rows]
    each = "; ".join(
        f"{r['step']} (high only {r['high_cost'] / ref_cost:.0%} of the cost) {g:.2f}x" for r, g in zip(rows, gains)
    )
    text = f"The best fused ROM over high only on the same expensive data, in its worse channel: {each}."
    stops = [r["step"] for r, g in zip(rows, gains) if g < TARGET_RATIO]
    if not stops:
        return text + f" Fusion pays {TARGET_RATIO}x or more at every step."
    return text + f" Below {TARGET_RATIO}x (fusion no longer pays as the target asks): {', '.join(stops)}."


def _why(points: list, ref: dict, floor: dict | None = None) -> str:
    """Why a study misses issue 16's target, measured: what the target asks of a fused ROM at no
    more than 40 % of the reference's cost, channel by channel, against the best any reached.

    ``points``: (where, cost / the reference's, RMSE, high only's RMSE on the same expensive data),
    an RMSE a dict of CN, Cm (and "by": test motion -> CN, Cm where there are several). ``floor``:
    the fixed costs every fused ROM pays, name -> cost / the reference's (the validation run, the
    cheapest expensive step, the cheapest secondary), when the points alone do not show why none is
    cheap enough."""
    chans = ("CN", "Cm")
    cheap = [p for p in points if p[1] <= TARGET_COST]
    if not cheap:
        text = (
            f"Why no fused ROM is cheap enough: the cheapest costs {min(p[1] for p in points):.0%} of the reference's"
        )
        if floor:
            parts = ", ".join(f"{k} {v:.0%}" for k, v in floor.items())
            text += f"; every fused ROM here pays {parts} (together {sum(floor.values()):.0%})"
        return text + "."
    # the target, per channel: RMSE <= min(1.5 x the reference's, high only's / 1.5)
    need = [{c: min(TARGET_RATIO * ref[c], p[3][c] / TARGET_RATIO) for c in chans} for p in cheap]
    short = [max(p[2][c] / n[c] for c in chans) for p, n in zip(cheap, need)]
    i = int(np.argmin(short))
    p, n = cheap[i], need[i]
    worst = max(chans, key=lambda c: p[2][c] / n[c])
    text = (
        f"What the target asks at {TARGET_COST:.0%} of the cost or less: the fused ROM nearest to it, {p[0]}, "
        f"needs RMSE CN {n['CN']:.2e}, Cm {n['Cm']:.2e} (the lower of {TARGET_RATIO}x the reference's and high only's "
        f"/ {TARGET_RATIO}) and has CN {p[2]['CN']:.2e}, Cm {p[2]['Cm']:.2e}: {short[i]:.2f}x too high in {worst}."
    )
    # a high-only ROM already near the reference leaves the fused one no room: 1.5x better than it
    # would be better than the reference itself
    above = [c for c in chans if p[3][c] / TARGET_RATIO < ref[c]]
    if above:
        text += (
            f" High only on the same expensive data is already {', '.join(f'{p[3][c] / ref[c]:.2f}x' for c in chans)} "
            f"the reference's RMSE (CN, Cm): {TARGET_RATIO}x better than it is below the reference's own RMSE in "
            f"{' and '.join(above)}."
        )
    if "by" in p[2] and "by" in ref:  # where on the test it misses: each motion against the reference's
        by = ", ".join(f"`{m}` {e[worst] / ref['by'][m][worst]:.1f}x" for m, e in p[2]["by"].items())
        text += f" Its {worst} RMSE over the reference's, by test motion: {by}."
    best = {c: min(q[2][c] for q in cheap) for c in chans}
    text += (
        f" The lowest of any fused ROM there, channel by channel: CN {best['CN'] / ref['CN']:.2f}x, Cm "
        f"{best['Cm'] / ref['Cm']:.2f}x the reference's."
    )
    return text


def _where_it_pays(points: list, highs: list, ref: dict) -> str:
    """Where fusion starts to pay: the cheapest fused ROM, and the cheapest high-only one short of
    the reference's data, within the target ratio of the reference's RMSE in both channels (on the
    test). ``highs``: (where, cost / the reference's, RMSE) of the high-only ROMs."""

    def near(e) -> bool:
        return all(e[c] <= TARGET_RATIO * ref[c] for c in ("CN", "Cm"))

    def say(where, cost, e) -> str:
        return f"{where} at {cost:.0%} of the cost ({e['CN'] / ref['CN']:.2f}x, {e['Cm'] / ref['Cm']:.2f}x)"

    fused = sorted((p for p in points if near(p[2])), key=lambda p: p[1])
    high = sorted((h for h in highs if near(h[2])), key=lambda h: h[1])
    text = f"Within {TARGET_RATIO}x of the reference's RMSE in both channels, the cheapest fused ROM: "
    text += say(*fused[0][:3]) if fused else "none"
    text += "; the cheapest high-only ROM on less than all the expensive data: "
    return text + (say(*high[0]) if high else "none") + "."


def _figure(rows, secondaries, ref, ref_cost, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    for ax, c in zip(axes, ("CN", "Cm")):
        x = [r["high_cost"] / ref_cost for r in rows]
        ax.plot(x, [r["high"][c] / ref[c] for r in rows], "k-o", label="high only")
        for skey, ls in zip(secondaries, ("-", "--")):
            xf = [(r["high_cost"] + secondaries[skey]["cost"]) / ref_cost for r in rows]
            for s, mk, col in zip(STRATEGIES, ("s", "^", "v"), ("C0", "C1", "C2")):
                y = [r[(skey, s)][c] / ref[c] for r in rows]
                ax.plot(xf, y, ls=ls, marker=mk, color=col, label=f"{s}, {skey} secondary")
        ax.axhline(TARGET_RATIO, color="grey", ls=":", lw=1)
        ax.axvline(TARGET_COST, color="grey", ls=":", lw=1)
        ax.set_yscale("log")
        ax.set_xlabel("data cost / the reference's")
        ax.set_ylabel(f"RMSE {c} / the reference's")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    plots.save(fig, path)


def main(argv: list[str] | None = None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--studies", nargs="+", choices=[*STUDIES, "openfoam"], default=[*STUDIES, "openfoam"])
    ap.add_argument("--quick", action="store_true", help="fewer epochs (a smoke run; numbers not for the report)")
    ap.add_argument("--out", default=str(ROOT / "reports" / "fusion_curves.md"))
    ap.add_argument("--work", help="keep the runs here (default: a temporary folder)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    out = Path(args.out)
    figs = out.parent / "fusion_curves"
    lines = [
        "# Fidelity fusion: cost against accuracy",
        "",
        "Written by `python scripts/fusion_curves.py`" + (" --quick (smoke run)" if args.quick else "") + ". "
        "Each row adds expensive (`beddoes-leishman`) training data; each column is a ROM trained on it: the "
        "expensive data alone, or fused with the same secondary ROM of the cheap (`indicial`) level by each "
        "`fusion.strategy` (`inputs`: Eq. 7; `residual`: the primary learns y - y~; `warm-start`: the primary starts "
        "from the secondary's network). Free-run RMSE from steady flow with the initial loads.",
        "",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        st = rp.Study(Path(args.work) if args.work else Path(tmp), args.quick)
        for key in args.studies:
            if key == "openfoam":
                study_openfoam(lines, figs, st.work, args.quick)
            else:
                study(st, key, lines, figs)
    lines.append(f"Whole report: {time.perf_counter() - t0:.0f} s.")
    path = write_text(out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return path


if __name__ == "__main__":
    main()
