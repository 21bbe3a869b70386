"""Cost-accuracy curves of fidelity fusion (issue 16): reports/fusion_curves.md.

For the paper's study at M = 0.3 and for the stall range (the two studies of reports/paper.md on
the built-in levels), the expensive level's training data grow step by step: the fused config's
one, then its two short maneuvers, then the first 1, 2, 3 ... maneuvers of the expensive
reference. At each step it trains a ROM of the expensive data alone ("high only") and one fused
ROM per strategy of ``fusion.strategy`` (rbfnet.fusion.STRATEGIES) on the same data, with each of
two secondary ROMs (the config's, and a cheaper one of two of its maneuvers), and measures the free-run RMSE on the study's held-out expensive-level test motions
(averaged over them). Cost: simulated seconds of training and validation data x each level's
declared relative cost; a fused ROM pays for the cheap data too. The reference is the high-only
ROM on all the expensive maneuvers.

Per study: a table (RMSE CN and Cm of each ROM at each step, and its cost relative to the
reference's), a figure (reports/fusion_curves/STUDY.png: each ROM's RMSE over the reference's
against the data cost) and the verdict against issue 16's target, computed: the best fusion
strategy at no more than 40 % of the reference's cost within 1.5x of the reference's RMSE in both
channels and at least 1.5x better than high only on the same expensive data.

    python scripts/fusion_curves.py [--studies m03 stall] [--quick] [--out reports/fusion_curves.md]

About 15 minutes on 2 cores (--quick: fewer epochs, a smoke run).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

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
TARGET_COST, TARGET_RATIO = 0.40, 1.5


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
    truth = rp._test_histories(fused_cfg, "beddoes-leishman", st.work)
    names = [h.name for h in truth]

    def mean_rmse(rom) -> dict[str, float]:
        err = rp._rmse(rom, truth)
        return {c: float(sum(err[m][c] for m in names) / len(names)) for c in ("CN", "Cm")}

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
    # the verdict: fused points at <= 40 % of the reference's cost
    meets, best = [], None
    for r in rows:
        for skey, sec in secondaries.items():
            fc = (r["high_cost"] + sec["cost"]) / ref_cost
            for s in STRATEGIES:
                e = r[(skey, s)]
                to_ref = max(e[c] / ref[c] for c in ("CN", "Cm"))
                gain = min(r["high"][c] / e[c] for c in ("CN", "Cm"))
                where = f"{s} with the {skey} secondary on {r['step']} ({fc:.0%} of the cost)"
                if fc <= TARGET_COST and (best is None or to_ref < best[0]):
                    best = (to_ref, gain, where)
                if fc <= TARGET_COST and to_ref <= TARGET_RATIO and gain >= TARGET_RATIO:
                    meets.append(where)
    if best is None:
        verdict = f"No fused ROM costs {TARGET_COST:.0%} of the reference's or less."
    elif meets:
        verdict = f"Issue 16's target is met by: {'; '.join(meets)}."
    else:
        to_ref, gain, where = best
        verdict = (
            f"Issue 16's target is not met: at {TARGET_COST:.0%} of the reference's cost or less the closest is "
            f"{where}, {to_ref:.2f}x the reference's RMSE in its worse channel and {gain:.2f}x better than high only "
            "in its worse channel (targets: 1.5x and 1.5x)."
        )
    lines += ["", verdict, "", f"![{key}](fusion_curves/{key}.png)", ""]
    _figure(rows, secondaries, ref, ref_cost, figs / f"{key}.png", title)
    return {"rows": rows, "ref": ref}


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
    ap.add_argument("--studies", nargs="+", choices=list(STUDIES), default=list(STUDIES))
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
            study(st, key, lines, figs)
    lines.append(f"Whole report: {time.perf_counter() - t0:.0f} s.")
    path = write_text(out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return path


if __name__ == "__main__":
    main()
