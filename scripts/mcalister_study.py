"""Real experiments: a fused ROM trained on the McAlister (1982) calibration frames, validated on
the 21 held-out validation frames against Beddoes-Leishman and an unfused ROM (issue 5).

    python scripts/mcalister_study.py                 # trains the ROMs (~10 min), writes reports/mcalister.md
    python scripts/mcalister_study.py --sweep         # also the settings comparison on held-out calibration frames
    python scripts/mcalister_study.py --states        # every ROM of the study with model.states (the published-
                                                      # constants B-L model's states as inputs): reports/mcalister_states.md

What it does:
1. Trains ``configs/mcalister_fusion.yaml``, a cascade (``fusion.stages``): a first ROM of 37
   calibration frames, then each later one with the previous one's free-run predictions among its
   inputs (Eq. 7); 8 further calibration frames select the model. The same config with
   ``fusion.stages=1`` is the first stage alone, the unfused ROM. With a ROM of the ``indicial``
   level on chirps as the secondary of one stage (``configs/mcalister_secondary.yaml``, attached
   flow) or of the ``beddoes-leishman`` level (``configs/mcalister_secondary_bl.yaml``) it gives the
   two ROMs that "Which secondary, and how many stages" compares on the held-out calibration
   frames with cascades of 2 to ``DEPTH`` stages (each a stage more on the previous one's checkpoint).
2. Predicts every validation frame from its motion alone: a free run from the ROM's own steady
   state at the frame's minimum angle, ``CYCLES`` cycles, the last compared with the measurement
   on a uniform phase grid (360 points). ``beddoes-leishman`` (its default constants: the M = 0.3
   row calibrated on the calibration frames by ``scripts/validate_hierarchy.py --tune``; nothing
   fitted here) and ``indicial`` are simulated the same way.
3. Writes the per-frame RMSE of CL and Cm, medians by regime and by reduced frequency, CL-alpha
   and Cm-alpha loops over the measurements, and times. Every number in the report is computed
   by this run.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rbfnet import aero, checkpoint  # noqa: E402
from rbfnet import config as cfgmod  # noqa: E402
from rbfnet.cycles import CYCLES, DS, last_cycle, rmse  # noqa: E402
from rbfnet.data import mcalister  # noqa: E402
from rbfnet.training import train  # noqa: E402

CONFIG = ROOT / "configs" / "mcalister_fusion.yaml"
#: overrides every load of CONFIG starts with (--states: the B-L model's hidden states as inputs)
BASE: list[str] = []
TARGET = {"CL": 0.08, "Cm": 0.025}
#: issue 15's targets for the fused ROM's median on the validation frames
TARGET_STALL = {"CL": 0.06, "Cm": 0.02}
#: the other secondaries "Which secondary" compares: ROMs of a cheaper level, trained on chirps
LEVELS = {
    "indicial": ROOT / "configs" / "mcalister_secondary.yaml",
    "beddoes-leishman": ROOT / "configs" / "mcalister_secondary_bl.yaml",
}
#: label -> how its last cycle of a frame is computed
LABELS = ("B-L", "ROM (no fusion)", "ROM (fused)")
#: the deepest cascade "Which secondary, and how many stages" trains (one past the config's)
DEPTH = 6

#: settings compared by --sweep on the held-out calibration frames (initial ridge fit only, one
#: seed): label, overrides of the last stage, and what it stands on: "chain" the
#: config's earlier stages as trained, "first" the first stage alone (with overrides, retrained
#: in full with them: a step or the inputs the next stage must share), None nothing or the
#: secondary its overrides name
SWEEP = [
    ("config (4 ms, 256 centres, memory)", [], "chain"),
    ("96 centres", ["model.n_centers=96"], "chain"),
    ("n = 8 lags", ["model.n_lags=8"], "chain"),
    ("two stages, 4 ms", [], "first"),
    ("two stages, no memory (the RBF on the newest loads)", ["model.memory=[]", "model.rbf_lags=1"], "first"),
    ("two stages, 2 ms", ["data.dt_s=2e-3"], "first"),
    ("two stages, 1 ms", ["data.dt_s=1e-3"], "first"),
    ("no fusion", [], None),
    ("indicial secondary (attached flow)", [f"fusion.secondary={LEVELS['indicial']}"], None),
    ("B-L secondary", [f"fusion.secondary={LEVELS['beddoes-leishman']}"], None),
]


def _cycles(model_or_rom, frames) -> dict[str, pd.DataFrame]:
    return {fr.frame_id: last_cycle(model_or_rom, fr) for fr in frames}


def _table(frames, preds: dict[str, dict[str, pd.DataFrame]]) -> pd.DataFrame:
    rows = []
    for fr in frames:
        meas = mcalister.cycle(fr)
        row = {
            "frame": fr.frame_id,
            "regime": fr.regime,
            "k": fr.k,
            "alpha0_deg": fr.alpha0_deg,
            "alpha1_deg": fr.alpha1_deg,
            "alpha_max_deg": fr.alpha0_deg + fr.alpha1_deg,
        }
        for label, cyc in preds.items():
            row[f"CL {label}"] = rmse(cyc[fr.frame_id]["CL"], meas["CL"])
            row[f"Cm {label}"] = rmse(cyc[fr.frame_id]["CM"], meas["CM"])
        rows.append(row)
    return pd.DataFrame(rows)


def _train(overrides: list[str], out: Path | None, quiet: bool = True):
    """(training result, seconds, config) of CONFIG with ``overrides``."""
    cfg = cfgmod.load(CONFIG, BASE + overrides)
    t0 = time.perf_counter()
    res = train(cfg, out, quiet=quiet, tensorboard=out is not None)
    return res, time.perf_counter() - t0, cfg


def sweep(chain_ckpt: Path, first_ckpt: Path) -> pd.DataFrame:
    """Initial (ridge) fits of a few settings of the last stage, on the config's earlier stages as
    trained (their checkpoint ``chain_ckpt``), on the first stage alone (``first_ckpt``; retrained
    in full with a row's settings, which both stages share: y~ comes on the next one's grid, and a
    stage's inputs include its secondary's), or on nothing; scored on the held-out calibration frames."""
    cal = mcalister.frames("calibration")
    init_only = "training.phases=[{kind: teacher, epochs: 0}, {kind: free, epochs: 0}]"
    rows = []
    # the first stages retrained with a row's settings: removed with the folder, also on an error
    with tempfile.TemporaryDirectory() as tmp:
        for i, (label, ov, base) in enumerate(SWEEP):
            t0 = time.perf_counter()
            if base == "chain":
                ov = ov + [f"fusion.secondary={chain_ckpt}"]
            elif base == "first" and not ov:
                ov = ov + [f"fusion.secondary={first_ckpt}"]
            elif base == "first":
                first = train(
                    cfgmod.load(CONFIG, BASE + ov + ["fusion.stages=1"]), None, quiet=True, tensorboard=False
                ).rom
                ov = ov + [f"fusion.secondary={checkpoint.save(first, Path(tmp) / f'first_{i}.pt')}"]
            cfg = cfgmod.load(CONFIG, BASE + ov + [init_only, "fusion.stages=1"])
            rom = train(cfg, None, quiet=True, tensorboard=False).rom
            ids = {str(i).zfill(5) for i in cfg["data"]["validation"][0]["frames"]}
            tune = [f for f in cal if f.frame_id in ids]
            tab = _table(tune, {"ROM": _cycles(rom, tune)})
            rows.append(
                {
                    "setting": label,
                    "median CL": tab["CL ROM"].median(),
                    "median Cm": tab["Cm ROM"].median(),
                    "mean CL": tab["CL ROM"].mean(),
                    "mean Cm": tab["Cm ROM"].mean(),
                    "time_s": time.perf_counter() - t0,
                }
            )
            print(
                f"  sweep {label:28s} median CL {rows[-1]['median CL']:.4f} Cm {rows[-1]['median Cm']:.4f}", flush=True
            )
    return pd.DataFrame(rows)


def depth(first_ckpt: Path, out: Path) -> dict[int, tuple]:
    """Cascades of 2 ... DEPTH stages, each one stage on the previous one's checkpoint (the first:
    ``first_ckpt``), trained in full into ``out/stages_K``: {K: (training result, seconds)}."""
    runs, prev = {}, first_ckpt
    for k in range(2, DEPTH + 1):
        print(f"training a cascade of {k} stages (one on the previous one) ...", flush=True)
        res, t, _ = _train([f"fusion.secondary={prev}", "fusion.stages=1"], out / f"stages_{k}")
        runs[k], prev = (res, t), out / f"stages_{k}" / "best.pt"
    return runs


def _stages_label(k: int, n_config: int) -> str:
    """Row label of a cascade of k stages in "Which secondary, and how many stages"."""
    what = "the first stage" if k == 2 else f"a cascade of {k - 1} stages"
    return f"{what}{' (the config)' if k == n_config else ''}: {k} stages"


def _loops(frames, preds, meas, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rbfnet import atomic

    styles = {
        "B-L": dict(color="0.5", ls="--", lw=1.0),
        "ROM (no fusion)": dict(color="tab:blue", lw=1.0),
        "ROM (fused)": dict(color="tab:red", lw=1.4),
    }
    fig, axes = plt.subplots(len(frames), 2, figsize=(9, 2.1 * len(frames)), squeeze=False)
    for i, fr in enumerate(frames):
        m = meas[fr.frame_id]
        for j, ch in enumerate(("CL", "CM")):
            ax = axes[i, j]
            ax.plot(np.r_[m["alpha_deg"], m["alpha_deg"][:1]], np.r_[m[ch], m[ch][:1]], "k.", ms=2.0, label="measured")
            for label, cyc in preds.items():
                c = cyc[fr.frame_id]
                ax.plot(
                    np.r_[c["alpha_deg"], c["alpha_deg"][:1]], np.r_[c[ch], c[ch][:1]], label=label, **styles[label]
                )
            ax.set_ylabel(ch if ch == "CL" else "Cm (c/4)")
            ax.set_title(
                f"{fr.frame_id}: {fr.alpha0_deg:g} + {fr.alpha1_deg:g} sin wt, k = {fr.k:g} ({fr.regime})", fontsize=8
            )
            ax.tick_params(labelsize=7)
        if i == len(frames) - 1:
            axes[i, 0].set_xlabel("alpha (deg)")
            axes[i, 1].set_xlabel("alpha (deg)")
    axes[0, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    atomic.replace(path, lambda f: fig.savefig(f, dpi=90, format="png"), binary=True)
    plt.close(fig)


def _bl_constants(model) -> str:
    """Which constants the B-L level runs with, in words (from the model, not assumed)."""
    from rbfnet.aero.beddoes import CALIBRATED_M03

    if model.constants == "published":
        return "the published constants (Leishman & Crouse 1989, set A), nothing fitted"
    return (
        f"its default constants: set A with {len(CALIBRATED_M03)} of the M = 0.3 row's constants calibrated on the "
        "calibration frames (`python scripts/validate_hierarchy.py --tune`); nothing fitted in this study"
    )


def _secondary() -> str:
    """The secondary's training maneuvers, in words: kinds, angle range and reduced-frequency range."""
    import yaml

    from rbfnet import maneuvers as mv
    from rbfnet.conditions import Condition

    scfg = cfgmod.load(ROOT / "configs" / "mcalister_secondary.yaml")
    cond = Condition(**scfg["condition"])
    kinds, lo, hi, ks = {}, np.inf, -np.inf, []
    for src in scfg["data"]["train"]:
        items = src["maneuvers"]
        if isinstance(items, str):
            items = yaml.safe_load((ROOT / "configs" / items).read_text())
        for name, m in mv.parse_list(items, cond):
            spec = next(
                i["spec"] for i in (items["maneuvers"] if isinstance(items, dict) else items) if i["name"] == name
            )
            kind = spec.split(":")[0]
            kinds[kind] = kinds.get(kind, 0) + 1
            th = np.degrees(m.sample(scfg["data"]["dt_s"]).theta)
            lo, hi = min(lo, th.min()), max(hi, th.max())
            ks += [float(v) for v in re.findall(r"\bk[01]?=([0-9.eE+-]+)", spec)]
    what = " and ".join(f"{n} {k}" for k, n in kinds.items())
    k_range = f" and k {min(ks):g}...{max(ks):g}" if ks else ""
    return f"{what} maneuvers spanning alpha {lo:.0f}...{hi:.0f} deg{k_range}"


def _md(df: pd.DataFrame, floatfmt: str = "%.4f") -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in df.itertuples(index=False):
        cells = [(floatfmt % v) if isinstance(v, (float, np.floating)) else str(v) for v in r]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", default=None, help="run folders of the ROMs (default runs/mcalister_study[_states])")
    ap.add_argument("--report", default=None, help="default reports/mcalister.md (--states: mcalister_states.md)")
    ap.add_argument(
        "--states",
        action="store_true",
        help="every ROM with model.states=beddoes-leishman (the published-constants B-L model's hidden states)",
    )
    ap.add_argument("--sweep", action="store_true", help="also compare settings on the held-out calibration frames")
    ap.add_argument(
        "--seeds",
        type=int,
        default=3,
        help="seeds of the fused ROM (k-means++ and batching); the report's "
        "tables are seed 0 (the config's), the others show the spread",
    )
    args = ap.parse_args(argv)
    if args.states:
        BASE[:] = ["model.states=beddoes-leishman"]
    tag = "_states" if args.states else ""
    args.out = args.out or str(ROOT / "runs" / f"mcalister_study{tag}")
    args.report = args.report or str(ROOT / "reports" / f"mcalister{tag}.md")
    warnings.filterwarnings("ignore", message=".*outside the training range.*")
    out, report = Path(args.out), Path(args.report)
    figdir = report.with_suffix("")
    figdir.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()

    print("training the fused ROM (secondary first) ...", flush=True)
    res_f, t_fused, cfg = _train([], out / "fused")
    print(f"  {t_fused:.0f} s", flush=True)
    print("training the unfused ROM ...", flush=True)
    res_d, t_direct, _ = _train(["fusion.stages=1"], out / "direct")
    print(f"  {t_direct:.0f} s", flush=True)
    others = {}  # level -> (result, seconds): the ROM with a ROM of that level as its secondary
    for level, path in LEVELS.items():
        print(f"training the ROM with a secondary of the {level} level ...", flush=True)
        res, t_l, _ = _train([f"fusion.secondary={path}", "fusion.stages=1"], out / f"fused_{level}")
        others[level] = (res, t_l)
        print(f"  {t_l:.0f} s", flush=True)
    fused, direct = res_f.rom, res_d.rom
    n_stages = int(cfg["fusion"]["stages"])
    chain = depth(out / "direct" / "best.pt", out)

    val = mcalister.frames("validation")
    meas = {fr.frame_id: mcalister.cycle(fr) for fr in val}
    preds, times = {}, {}
    for label, model in (("B-L", aero.get("beddoes-leishman")), ("ROM (no fusion)", direct), ("ROM (fused)", fused)):
        t0 = time.perf_counter()
        preds[label] = _cycles(model, val)
        times[label] = time.perf_counter() - t0
    t0 = time.perf_counter()
    indicial = _cycles(aero.get("indicial"), val)
    times["indicial"] = time.perf_counter() - t0

    tab = _table(val, preds)
    tab_ind = _table(val, {"indicial": indicial})
    tab.to_csv(figdir / "mcalister_validation_rmse.csv", index=False, float_format="%.5f")

    def med(df):
        return {f"{ch} {lab}": df[f"{ch} {lab}"].median() for ch in ("CL", "Cm") for lab in LABELS}

    summary = pd.DataFrame(
        [{"frames": f"all ({len(tab)})", **med(tab)}]
        + [
            {"frames": f"{reg} ({int((tab.regime == reg).sum())})", **med(tab[tab.regime == reg])}
            for reg in ("attached", "light stall", "deep stall")
            if (tab.regime == reg).any()
        ]
    )

    def band(lo, hi):
        """Label of the frames with lo < k <= hi, from the k values they have."""
        ks = tab.k[(tab.k > lo) & (tab.k <= hi)]
        if lo == 0.0:
            return f"k <= {ks.max():g}"
        return f"k >= {ks.min():g}" if hi >= 1.0 else f"{ks.min():g} <= k <= {ks.max():g}"

    bands = [(0.0, 0.03), (0.03, 0.12), (0.12, 1.0)]
    by_k = pd.DataFrame(
        [
            {
                "frames": f"{band(lo, hi)} ({int(((tab.k > lo) & (tab.k <= hi)).sum())})",
                **med(tab[(tab.k > lo) & (tab.k <= hi)]),
            }
            for lo, hi in bands
        ]
    )
    m_f = {ch: tab[f"{ch} ROM (fused)"].median() for ch in ("CL", "Cm")}
    m_bl = {ch: tab[f"{ch} B-L"].median() for ch in ("CL", "Cm")}
    m_d = {ch: tab[f"{ch} ROM (no fusion)"].median() for ch in ("CL", "Cm")}
    wins = {ch: int((tab[f"{ch} ROM (fused)"] < tab[f"{ch} B-L"]).sum()) for ch in ("CL", "Cm")}

    seed_rows = [
        {
            "seed": 0,
            "median CL": m_f["CL"],
            "median Cm": m_f["Cm"],
            "frames closer than B-L (CL)": wins["CL"],
            "frames closer than B-L (Cm)": wins["Cm"],
        }
    ]
    for seed in range(1, args.seeds):
        print(f"training the fused ROM with seed {seed} ...", flush=True)
        sec = out / "fused" / "secondary" / "best.pt"
        rom_s = _train([f"seed={seed}", f"fusion.secondary={sec}", "fusion.stages=1"], None)[0].rom
        t_s = _table(val, {"s": _cycles(rom_s, val)})
        seed_rows.append(
            {
                "seed": seed,
                "median CL": t_s["CL s"].median(),
                "median Cm": t_s["Cm s"].median(),
                "frames closer than B-L (CL)": int((t_s["CL s"] < tab["CL B-L"]).sum()),
                "frames closer than B-L (Cm)": int((t_s["Cm s"] < tab["Cm B-L"]).sum()),
            }
        )
    seeds = pd.DataFrame(seed_rows)

    # which secondary, and how many stages: the ROMs on the held-out calibration frames (what
    # chooses) and, for information, on the validation frames
    sel_ids = {str(i).zfill(5) for i in cfg["data"]["validation"][0]["frames"]}
    sel = [f for f in mcalister.frames("calibration") if f.frame_id in sel_ids]
    sec_rows = []
    for label, res in (
        ("none (the first stage alone)", res_d),
        *((f"a ROM of `{lv}` on chirps (`{LEVELS[lv].relative_to(ROOT)}`)", others[lv][0]) for lv in LEVELS),
        *((_stages_label(k, n_stages), chain[k][0]) for k in sorted(chain)),
    ):
        t_sel = _table(sel, {"s": _cycles(res.rom, sel)})
        t_val = _table(val, {"s": _cycles(res.rom, val)})
        sec_rows.append(
            {
                "secondary": label,
                "validation score": res.best_score,
                "held-out calibration median CL": t_sel["CL s"].median(),
                "held-out calibration median Cm": t_sel["Cm s"].median(),
                "validation frames median CL": t_val["CL s"].median(),
                "validation frames median Cm": t_val["Cm s"].median(),
            }
        )
    secs = pd.DataFrame(sec_rows)
    best_sec = secs.loc[secs["validation score"].idxmin(), "secondary"]
    # the ROMs whose score is within 1 % of the lowest: what eight held-out frames cannot tell apart
    near = secs[secs["validation score"] <= 1.01 * secs["validation score"].min()]
    spread = (
        f"Within 1 % of the lowest score ({len(near)} ROMs: {', '.join(f'`{r}`' for r in near['secondary'])}), the "
        f"validation frames' median CL is {near['validation frames median CL'].min():.4f} to "
        f"{near['validation frames median CL'].max():.4f} and Cm {near['validation frames median Cm'].min():.4f} to "
        f"{near['validation frames median Cm'].max():.4f}."
    )
    # five digits: the cascades' scores differ in the fourth
    secs_md = secs.assign(**{"validation score": secs["validation score"].map(lambda v: f"{v:.5f}")})
    # the config's cascade, trained nested, against the same stages trained one on another
    same = chain.get(n_stages, (None,))[0]
    nested = (
        f"The config's cascade, its {n_stages} stages trained nested, scores {res_f.best_score:.5g} on validation; "
        + (f"the same stages trained one on another's checkpoint {same.best_score:.5g}." if same else "")
    )

    sw = sweep(out / "fused" / "secondary" / "best.pt", out / "direct" / "best.pt") if args.sweep else None

    # figures: the 21 frames in three sheets of 7, sorted by maximum angle
    order = sorted(val, key=lambda f: (f.alpha0_deg + f.alpha1_deg, f.k))
    figs = []
    for i in range(0, len(order), 7):
        name = f"loops_{i // 7 + 1}.png"
        _loops(
            order[i : i + 7],
            preds,
            meas,
            figdir / name,
            f"McAlister validation frames {i + 1}-{min(i + 7, len(order))} (held out)",
        )
        figs.append(name)

    worst = tab.sort_values("CL ROM (fused)", ascending=False).head(5)
    # the stall events: peak lift (the dynamic-stall vortex) and the moment break, measured - fused
    peaks = pd.DataFrame(
        [
            {
                "frame": fr.frame_id,
                "regime": fr.regime,
                "k": fr.k,
                "CL max measured": meas[fr.frame_id]["CL"].max(),
                "CL max fused": preds["ROM (fused)"][fr.frame_id]["CL"].max(),
                "Cm min measured": meas[fr.frame_id]["CM"].min(),
                "Cm min fused": preds["ROM (fused)"][fr.frame_id]["CM"].min(),
            }
            for fr in val
        ]
    )
    deep = peaks[peaks.regime == "deep stall"]
    under_cl = float((deep["CL max measured"] - deep["CL max fused"]).median())
    hi_k = tab[tab.k > 0.12]
    lo_k = tab[tab.k <= 0.12]
    n_train = len(cfg["data"]["train"][0]["frames"])
    train_ids = {str(i).zfill(5) for i in cfg["data"]["train"][0]["frames"]}
    n_fast_train = sum(1 for fr in mcalister.frames("calibration") if fr.frame_id in train_ids and fr.k > 0.14)
    n_sel = len(cfg["data"]["validation"][0]["frames"])
    all_frames = [f for f in mcalister.frames() if f.split in ("calibration", "validation")]
    n_cal = sum(f.split == "calibration" for f in all_frames)
    dt_ms = 1e3 * cfg["data"]["dt_s"]
    k_fast = float(hi_k.k.max())
    # steps per cycle at the fastest validation frame: period 2 pi / omega, omega = 2 k V / c
    from rbfnet.conditions import Condition

    cond = Condition(**cfg["condition"])
    steps_fast = (np.pi * cond.chord_m / (k_fast * cond.velocity_mps)) / cfg["data"]["dt_s"]
    cycles_train = cfg["data"]["train"][0].get("cycles", 3)
    bl_model = aero.get("beddoes-leishman")
    verdict = []
    for ch in ("CL", "Cm"):
        ok_t = m_f[ch] <= TARGET[ch]
        ok_b = m_f[ch] < m_bl[ch]
        ok_s = m_f[ch] <= TARGET_STALL[ch]
        verdict.append(
            f"- **{ch}**: fused median {m_f[ch]:.4f} (target <= {TARGET[ch]}: {'met' if ok_t else 'NOT met'}; "
            f"issue 15's <= {TARGET_STALL[ch]}: {'met' if ok_s else 'NOT met'}); "
            f"B-L {m_bl[ch]:.4f} ({'beaten' if ok_b else 'NOT beaten'}); unfused ROM {m_d[ch]:.4f}; "
            f"the fused ROM is closer than B-L on {wins[ch]} of {len(tab)} frames."
        )
    title = " (every ROM with `model.states: beddoes-leishman`)" if args.states else ""
    text = f"""# McAlister (1982) NACA 0012 dynamic stall: a fused ROM on real measurements{title}

Generated by `python scripts/mcalister_study.py{" --sweep" if args.sweep else ""}{" --states" if args.states else ""}` in {time.perf_counter() - t_all:.0f} s ({os.cpu_count()} CPU cores).
Every number below is computed by that run. Data: {len(all_frames)} digitized frames at M ~ 0.3 (McAlister, Pucci,
McCroskey & Carr 1982, NASA TM-84245; provenance in `rbfnet/measurements/README.md`), split by
`SPLIT.csv` into {n_cal} calibration and {len(all_frames) - n_cal} validation frames.

## Setup
- **The cascade (`configs/mcalister_fusion.yaml`, `fusion.stages: {n_stages}`):** a first ROM of the
  calibration frames (the unfused ROM below), then {n_stages - 1} more, each with the previous one's free-run
  predictions y~ among its inputs (Eq. 7), all with the settings that follow. "Which secondary, and
  how many stages" sets this beside cascades of other depths and beside one ROM with a secondary of a
  cheaper level: ROMs of `indicial` (attached flow) and of `beddoes-leishman`, each trained on
  {_secondary()}.
- **Primary (real data):** {n_train} calibration frames, each {cycles_train} cycles of the measured loop at a {dt_ms:g} ms
  step (`rbfnet.data.mcalister.to_history`: periodic linear interpolation of the digitized points,
  no smoothing), outputs CL and Cm (c/4), the secondary's predictions y~ as inputs (Eq. 7);
  {n_sel} further calibration frames are the held-out set that selects ridge and epochs
  (`configs/mcalister_fusion.yaml`). The unfused ROM is the same config with `fusion.stages: 1`.
- **Prediction:** every validation frame from its motion alone: the free run starts from the ROM's
  own steady state at the minimum angle and runs {CYCLES} cycles; the last is compared with the
  measurement on 360 phase points. `beddoes-leishman` ({_bl_constants(bl_model)}) and `indicial` are
  simulated the same way.

## Result on the {len(tab)} validation frames
{chr(10).join(verdict)}

Median RMSE over the validation frames (CL, Cm about c/4):

{_md(summary)}

Seeds of the fused ROM's last stage (the {n_stages - 1} before it as trained; seed 0 is the one above; B-L medians CL {m_bl["CL"]:.4f}, Cm {m_bl["Cm"]:.4f}):

{_md(seeds)}

## Which secondary, and how many stages
Each ROM trained in full (seed 0); the validation score is the training's own, on the {n_sel} held-out
calibration frames, as are the next two columns; the validation frames play no part in choosing.
A cascade of k stages is one ROM with the cascade of k - 1 stages as its secondary.

{_md(secs_md)}

Lowest validation score: {best_sec}. {nested} {spread}

By reduced frequency:

{_md(by_k)}

The `indicial` level alone (no stall) has median RMSE CL {tab_ind["CL indicial"].median():.4f}, Cm {tab_ind["Cm indicial"].median():.4f}.

## Where the ROM fails
The five frames with the largest fused CL error:

{_md(worst[["frame", "regime", "k", "alpha0_deg", "alpha1_deg", "CL B-L", "CL ROM (fused)", "Cm B-L", "Cm ROM (fused)"]])}

Why, as measured here:
- **High k.** The {len(hi_k)} frames at k >= {hi_k.k.min():g} have median fused CL error {hi_k["CL ROM (fused)"].median():.4f}
  against {lo_k["CL ROM (fused)"].median():.4f} for the {len(lo_k)} slower ones; B-L's error grows the same way
  ({lo_k["CL B-L"].median():.4f} to {hi_k["CL B-L"].median():.4f}), so these loops are harder, not only for the ROM.
  At k = {k_fast:g} a cycle is {steps_fast:.0f} steps of {dt_ms:g} ms and the stall events (vortex lift, moment break)
  last a few steps; {n_fast_train} of the {n_train} training frames are at k > 0.14.
- **Deep stall.** On the {len(deep)} deep-stall frames the ROM's peak CL falls short of the measured
  one by a median of {under_cl:.3f}: the leading-edge vortex's lift overshoot is a short, sharp
  event that the ROM smooths over (see the loops). The moment minimum (the moment stall) is
  {deep["Cm min fused"].median():.3f} for the ROM against {deep["Cm min measured"].median():.3f} measured (medians):
  {"too deep" if deep["Cm min fused"].median() < deep["Cm min measured"].median() else "too shallow"}, and it comes as a broader dip. The fused ROM is still closer than B-L there
  (median CL {tab[tab.regime == "deep stall"]["CL ROM (fused)"].median():.4f} against {tab[tab.regime == "deep stall"]["CL B-L"].median():.4f}).
- **Secondary vs none.** Each later stage's Gaussians see the previous one's prediction, a state of
  the stalled flow that the motion alone determines: without it (the first stage alone) the median
  CL error is {m_d["CL"]:.4f} instead of {m_f["CL"]:.4f}, Cm {m_d["Cm"]:.4f} instead of {m_f["Cm"]:.4f}.

## Per frame
{_md(tab.drop(columns=["alpha_max_deg"]))}

## Loops
Measured (dots), B-L (grey dashed), unfused ROM (blue), fused ROM (red); sorted by maximum angle.

{chr(10).join(f"![loops]({figdir.name}/{n})" for n in figs)}

## Times
- Training ({os.cpu_count()} cores): fused {t_fused:.0f} s (all {n_stages} stages), unfused {t_direct:.0f} s;
  with a secondary of a cheaper level {", ".join(f"`{lv}` {t:.0f} s" for lv, (_, t) in others.items())} (its secondary included).
- Predicting the {len(val)} validation frames ({CYCLES} cycles each): fused ROM {times["ROM (fused)"]:.2f} s,
  unfused {times["ROM (no fusion)"]:.2f} s, B-L {times["B-L"]:.2f} s (at its own step ds = {DS:g}).
"""
    if sw is not None:
        text += f"""
## Settings compared on the held-out calibration frames
Initial ridge fit of the last stage only, seed 0, on the config's {n_stages - 1} earlier stages as trained; the
"two stages" rows on the first stage alone (retrained in full with the row's settings, which both
stages share), those that name a secondary or none on it alone; median and mean over the {n_sel}
held-out calibration frames (the validation frames play no part in choosing).

{_md(sw, "%.4f")}
"""
    from rbfnet import atomic

    atomic.write_text(report, text)
    print(summary.to_string(index=False, float_format=lambda v: f"{v:.4f}"))
    print("\n".join(verdict))
    print(seeds.to_string(index=False, float_format=lambda v: f"{v:.4f}"))
    print(f"wrote {report}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
