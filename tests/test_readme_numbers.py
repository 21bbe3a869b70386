"""The README's result figures against the committed reports (issue 19: no number in the README
that the code in the same commit does not produce).

Every table and figure of the README's result paragraphs is compared with the report that the
named script writes (reports/quickstart.md, paper.md, peers.md, mcalister.md, openfoam.md,
hierarchy/, free_vs_teacher_stall.txt, ablation_quickstart.txt, bench_rollout.txt), to the
precision the README writes it: "4.6e-4" must be a report value in [4.55e-4, 4.65e-4]. Timings
depend on the machine and are only required to exist in a report, within a factor of two. The
figures that no report states (the exact-Theodorsen comparison of the committed CFD files) are
computed here from the committed data. Regenerate a report, and this test says which README
figures to update.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import seed_lists

ROOT = Path(__file__).resolve().parents[1]
REPORTS = ROOT / "reports"
NUM = r"[-−+]?\d+(?:\.\d+)?(?:e[-−+]?\d+)?"


def _readme() -> str:
    return (ROOT / "README.md").read_text()


def _report(name: str) -> str:
    return (REPORTS / name).read_text()


def _value(tok: str) -> float:
    return float(tok.replace("−", "-"))


def _unit(tok: str) -> float:
    """The place value of the last digit written: "4.6e-4" -> 1e-5, "0.0996" -> 1e-4, "27" -> 1;
    an integer's trailing zeros are rounding ("880" -> 10)."""
    tok = tok.replace("−", "-").lstrip("+-")
    mant, _, exp = tok.partition("e")
    if "." in mant:
        place = -len(mant.split(".")[1])
    else:
        place = len(mant) - len(mant.rstrip("0")) if mant.strip("0") else 0
    return 10.0 ** ((int(exp) if exp else 0) + place)


def agrees(tok: str, value: float) -> bool:
    """The README's ``tok`` is ``value`` rounded to the digits the README writes."""
    return abs(_value(tok) - value) <= 0.5 * _unit(tok) * (1 + 1e-9) + 1e-15


def _check(tok: str, value: float, what: str) -> None:
    assert agrees(tok, value), f"README says {tok} for {what}; the committed report says {value:.6g}"


def _find(pattern: str, text: str, where: str) -> re.Match:
    m = re.search(pattern, text, re.S)
    assert m, f"{where}: nothing matches {pattern!r} (the text changed: update the README or this test)"
    return m


def _section(text: str, title: str) -> str:
    """From the heading that starts with ``title`` to the next heading of the same or a higher level."""
    m = re.search(rf"^(#+) {re.escape(title)}.*$", text, re.M)
    assert m, f"no heading {title!r} in the README"
    level = len(m.group(1))
    rest = text[m.end() :]
    end = re.search(rf"^#{{1,{level}}} ", rest, re.M)
    return rest[: end.start()] if end else rest


def _table(text: str, header_start: str) -> list[dict[str, str]]:
    """The markdown table whose header row starts with ``header_start``: one dict per row."""
    lines = text.splitlines()  # the header row, then |---|, then the rows
    i = next((i for i, ln in enumerate(lines) if ln.startswith(header_start)), None)
    assert i is not None, f"no table starting with {header_start!r}"
    cols = [c.strip() for c in lines[i].strip("|").split("|")]
    rows = []
    for ln in lines[i + 2 :]:
        if not ln.startswith("|"):
            break
        rows.append(dict(zip(cols, (c.strip() for c in ln.strip("|").split("|")))))
    return rows


def _numbers(text: str) -> list[str]:
    """The numbers of a README passage, without code spans, links, identifiers and section signs."""
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    return re.findall(rf"(?<![\w.§/=^-]){NUM}(?![\w.]*[_/])", text)


def _report_numbers(*names: str) -> list[float]:
    vals = []
    for name in names:
        for tok in re.findall(NUM, _report(name)):
            vals.append(abs(_value(tok)))
    return vals


def _every_number_is_reported(
    passage: str, reports: tuple[str, ...], exempt: set[str], where: str, extra: list[float] = ()
) -> None:
    """Each number of the passage equals a number of the reports (or ``extra``) to the README's
    precision (percentages also as fractions), unless exempt (a setting, not a result)."""
    vals = _report_numbers(*reports) + list(extra)
    missing = []
    for tok in _numbers(passage):
        if tok in exempt or tok.lstrip("+-−") in exempt:
            continue
        v = abs(_value(tok))
        unit = _unit(tok)
        if not any(abs(r - v) <= 0.5 * unit * (1 + 1e-9) or abs(100 * r - v) <= 0.5 * unit * (1 + 1e-9) for r in vals):
            missing.append(tok)
    assert not missing, f"{where}: README numbers found in none of {reports}: {missing}"


# -- the quickstart ------------------------------------------------------------------------------


def _quickstart_report() -> dict:
    text = _report("quickstart.md")
    out = {"text": text}
    m = _find(rf"`python train\.py`: \*\*({NUM}) s\*\* wall time", text, "quickstart.md")
    out["wall"] = _value(m.group(1))
    m = _find(
        rf"initialisation ({NUM}) s, teacher forcing ({NUM}) s, free-running fine-tuning ({NUM}) s",
        text,
        "quickstart.md",
    )
    out["init"], out["teacher"], out["free"] = (_value(g) for g in m.groups())
    m = _find(
        rf"({NUM}) centres\. Kept: \*\*(\w+) epoch (\d+)\*\*, validation score \*\*({NUM})\*\*", text, "quickstart.md"
    )
    out["centres"], out["kept_phase"], out["kept_epoch"], out["kept_score"] = (
        int(m.group(1)),
        m.group(2),
        int(m.group(3)),
        _value(m.group(4)),
    )
    m = _find(rf"Best before the free phase: \w+ epoch \d+, ({NUM})", text, "quickstart.md")
    out["teacher_score"] = _value(m.group(1))
    out["test"] = {r["test motion"]: r for r in _table(text, "| test motion | kept CN")}
    m = _find(rf"Worst NRMSE \(RMSE over the training envelope\): \*\*({NUM})%\*\*", text, "quickstart.md")
    out["generalisation_worst"] = _value(m.group(1)) / 100
    return out


#: README row label -> the reports' maneuver name
MOTIONS = {
    "plunge 1 Hz": "plunge_1hz",
    "ramp 10 °/s": "ramp_10dps",
    "pitch 0.5 Hz": "pitch_0p5hz",
    "pitch 2.5 Hz": "pitch_2p5hz",
}


def _motion(label: str) -> str:
    return next(v for k, v in MOTIONS.items() if label.startswith(k))


def test_quickstart_table_follows_the_committed_reports():
    """rbfnet: reports/quickstart.md (the kept model); paper: reports/paper.md §1; RBFInterpolator:
    reports/peers.md."""
    qs = _quickstart_report()
    paper = {r["test motion"]: r for r in _table(_report("paper.md"), "| test motion | paper CN")}
    peers = _table(_report("peers.md"), "| model | fit s")
    rbfi = next(r for r in peers if r["model"].startswith("scipy RBFInterpolator"))
    rows = _table(_section(_readme(), "Results (quickstart"), "| test motion | rbfnet CN")
    assert len(rows) == len(qs["test"]) == 4
    for r in rows:
        name = _motion(r["test motion"])
        for ch in ("CN", "Cm"):
            _check(r[f"rbfnet {ch}"], float(qs["test"][name][f"kept {ch}"]), f"rbfnet {name} {ch}")
            _check(r[f"paper {ch}"], float(paper[name][f"paper {ch}"]), f"paper {name} {ch}")
            _check(r[f"RBFInterpolator {ch}"], float(rbfi[f"{name} {ch}"]), f"RBFInterpolator {name} {ch}")


def test_quickstart_paragraph_follows_reports_quickstart():
    qs = _quickstart_report()
    text = _section(_readme(), "Results (quickstart")
    m = _find(
        rf"trains in about ({NUM}) s \(initialisation ({NUM}) s, teacher forcing ({NUM}) s, free-running\s+"
        rf"fine-tuning ({NUM}) s\) a ({NUM})-centre ROM",
        text,
        "README results",
    )
    # timings: machine-dependent, so only within a factor of two of the committed report's
    for tok, key in zip(m.groups()[:4], ("wall", "init", "teacher", "free")):
        assert 0.5 <= _value(tok) / max(qs[key], 1e-9) <= 2.0, (key, tok, qs[key])
    assert int(m.group(5)) == qs["centres"]
    m = _find(
        rf"The kept model is the (\w+) phase's epoch (\d+) \(validation score ({NUM}), against\s+({NUM})", text, ""
    )
    assert m.group(1) == qs["kept_phase"] and int(m.group(2)) == qs["kept_epoch"]
    _check(m.group(3), qs["kept_score"], "the kept validation score")
    _check(m.group(4), qs["teacher_score"], "the teacher-forced validation score")
    # every other number of the paragraph is in reports/quickstart.md
    para = text[m.start() : text.index("Free-run RMSE on the paper's four")]
    _every_number_is_reported(para, ("quickstart.md",), {"4", "0.5"}, "README results paragraph")  # maneuvers, a motion
    m = _find(rf"the error stays below ({NUM}) % of the training\s+envelope \(worst ({NUM}) %", text, "")
    assert qs["generalisation_worst"] < _value(m.group(1)) / 100
    _check(m.group(2), 100 * qs["generalisation_worst"], "the worst generalisation NRMSE, %")


def test_lag_order_paragraph_follows_reports_paper():
    paper = _report("paper.md")
    text = _readme()
    m = _find(
        rf"On the\s+quickstart it picks n = (\d+), with initial-fit scores of ({NUM}), ({NUM}), ({NUM}) and ({NUM}) for\s+n = 1-4",
        text,
        "README lag order",
    )
    picked = _find(r"It picks \*\*n = (\d+)\*\*", paper, "paper.md §2")
    assert m.group(1) == picked.group(1)
    row = _table(paper, "| n | 1 | 2")[0]
    for n, tok in zip("1234", m.groups()[1:]):
        _check(tok, float(row[n]), f"initial-fit score n = {n}")
    each = _find(rf"about ({NUM}) s each\)", text, "README lag order").group(1)
    secs = _value(_find(rf"s for all \d+, ({NUM}) s each", paper, "paper.md §2").group(1))
    assert 0.5 <= _value(each) / secs <= 2.0, (each, secs)  # a timing
    rank = _find(r"ranks them ([\d <]+): (the same order|a different order)", paper, "paper.md §2")
    full = _find(r"as ([\d <]+); the initial fit", paper, "paper.md §2").group(1)
    m = _find(r"Fully trained, the ablation ranks ([^.]+)\.", text, "README lag order")
    said = " ".join(m.group(1).split())
    assert said.startswith(f"n = {full.strip()}"), (said, full)
    if rank.group(2) == "a different order":
        assert f"differently from the initial fit ({rank.group(1).strip()})" in said, said
    else:
        assert "the same way" in said, said
    stall = _find(
        r"In the stall range \(`configs/stall_paper\.yaml`\) it picks \*\*n = (\d+)\*\*[^;]*; the initial-fit score ([a-z ]+)",
        paper,
        "",
    )
    m = _find(
        r"For the paper's NARX in the\s+stall range it picks [a-z, ]*?(\d+): there the score ([a-z ]+)\.",
        text,
        "README lag order",
    )
    assert m.group(1) == stall.group(1) and m.group(2).split()[0] == stall.group(2).split()[0]


# -- the model hierarchy -------------------------------------------------------------------------


def test_hierarchy_validation_numbers_follow_reports_hierarchy():
    s = pd.read_csv(REPORTS / "hierarchy" / "mcalister_summary.csv").set_index(["model", "split"])
    text = _readme()
    m = _find(
        rf"the cycle of CL ({NUM}) and Cm ({NUM}) on the (\d+) held-out validation frames \(targets [^;]+;\s+"
        rf"({NUM}) / ({NUM}) with the published constants",
        text,
        "README validation",
    )
    bl, pub = s.loc[("beddoes-leishman", "validation")], s.loc[("beddoes-leishman (published)", "validation")]
    _check(m.group(1), bl.median_rmse_CL, "B-L validation CL")
    _check(m.group(2), bl.median_rmse_Cm, "B-L validation Cm")
    assert int(m.group(3)) == bl.frames
    _check(m.group(4), pub.median_rmse_CL, "B-L published validation CL")
    _check(m.group(5), pub.median_rmse_Cm, "B-L published validation Cm")
    m = _find(rf"The inviscid `indicial` level: ({NUM}) / ({NUM})", text, "README validation")
    ind = s.loc[("indicial", "validation")]
    _check(m.group(1), ind.median_rmse_CL, "indicial validation CL")
    _check(m.group(2), ind.median_rmse_Cm, "indicial validation Cm")
    # the module docstring of the B-L constants quotes the calibration medians
    doc = (ROOT / "rbfnet" / "aero" / "beddoes.py").read_text()
    m = _find(rf"published row ({NUM}) / ({NUM}), calibrated ({NUM}) / ({NUM})", doc, "beddoes.py")
    cal, pub_cal = s.loc[("beddoes-leishman", "calibration")], s.loc[("beddoes-leishman (published)", "calibration")]
    for tok, v in zip(
        m.groups(), (pub_cal.median_rmse_CL, pub_cal.median_rmse_Cm, cal.median_rmse_CL, cal.median_rmse_Cm)
    ):
        _check(tok, v, "beddoes.py calibration medians")


# -- the McAlister study -------------------------------------------------------------------------


_WORDS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight"}


def test_mcalister_table_follows_reports_mcalister():
    from rbfnet import config

    rep = _report("mcalister.md")
    allrow = next(r for r in _table(rep, "| frames | CL B-L") if r["frames"].startswith("all"))
    seeds = {r["seed"]: r for r in _table(rep, "| seed | median CL")}
    rows = {r[""]: r for r in _table(_section(_readme(), "Real measurements"), "| | CL")}
    bl = next(v for k, v in rows.items() if k.startswith("`beddoes-leishman`"))
    _check(bl["CL"], float(allrow["CL B-L"]), "B-L CL")
    _check(bl["Cm (c/4)"], float(allrow["Cm B-L"]), "B-L Cm")
    _check(rows["ROM without fusion"]["CL"], float(allrow["CL ROM (no fusion)"]), "unfused CL")
    _check(rows["ROM without fusion"]["Cm (c/4)"], float(allrow["Cm ROM (no fusion)"]), "unfused Cm")
    _check(rows["fused ROM, seed 0"]["CL"], float(seeds["0"]["median CL"]), "fused CL")
    _check(rows["fused ROM, seed 0"]["Cm (c/4)"], float(seeds["0"]["median Cm"]), "fused Cm")
    for ch, col in (("CL", "median CL"), ("Cm (c/4)", "median Cm")):
        s1, s2 = rows["fused ROM, seeds 1 / 2"][ch].split(" / ")
        _check(s1, float(seeds["1"][col]), f"seed 1 {ch}")
        _check(s2, float(seeds["2"][col]), f"seed 2 {ch}")
    # what the B-L row runs with is what the report says it runs with
    label = next(k for k in rows if k.startswith("`beddoes-leishman`"))
    calibrated = "calibrated on the calibration frames" in rep
    assert calibrated != ("published constants" in rep), "mcalister.md: which constants B-L ran with"
    assert ("calibrated" in label) == calibrated, label
    m = _find(rf"under-predicts the vortex lift\s+peak, by a median of ({NUM}) in CL", _readme(), "README McAlister")
    _check(m.group(1), _value(_find(rf"by a median of ({NUM}):", rep, "mcalister.md").group(1)), "peak CL")
    # how close the unfused ROM comes: the README's bound, and not loose by more than a point
    m = _find(r"the unfused ROM is within (\d+) % of the fused one in CL and (\d+) % in Cm", _readme(), "README")
    for bound, col in zip(m.groups(), ("CL", "Cm")):
        gap = 100 * (float(allrow[f"{col} ROM (no fusion)"]) / float(allrow[f"{col} ROM (fused)"]) - 1)
        assert int(bound) - 1 <= gap <= int(bound), (col, gap, bound)
    # the choice of the secondary and the issue-15 verdict, as the report has them
    readme = " ".join(_readme().split())
    para = readme[readme.index("On the held-out calibration frames the cascade of") :]
    para = para[: para.index("The report has the per-frame table")]
    exempt = {"21", "4", "15", "0.06", "0.02", "8", "09210", "0.01", "10", "0.145"}
    _every_number_is_reported(para, ("mcalister.md",), exempt, "README McAlister")
    met = {
        ch: _find(rf"\*\*{ch}\*\*: .*?issue 15's <= [0-9.]+: (met|NOT met)", rep, "mcalister.md").group(1)
        for ch in ("CL", "Cm")
    }
    assert ("is met in Cm and not in CL" in para) == (met == {"CL": "NOT met", "Cm": "met"}), met
    # the config is the cascade that validation picks, of the depth the README names
    best = _find(r"Lowest validation score: ([^.:]+?)(?: \(the config\))?: (\d+) stages\.", rep, "mcalister.md")
    assert "(the config)" in best.group(0), best.group(0)
    stages = config.load(ROOT / "configs" / "mcalister_fusion.yaml")["fusion"]["stages"]
    assert int(best.group(2)) == stages, (best.group(0), stages)
    assert f"a cascade of {_WORDS[stages]}" in " ".join(_readme().split()), stages


# -- the OpenFOAM levels -------------------------------------------------------------------------


def test_fusion_curves_sentence_follows_reports_fusion_curves():
    readme = " ".join(_readme().split())
    para = readme[readme.index("How each pays as the expensive data grow") :].split("Across flight conditions")[0]
    # the number and target, the study's Mach number: settings, not results
    _every_number_is_reported(para, ("fusion_curves.md",), {"16", "0.3", "1.5x", "40 %"}, "README fusion curves")
    rep = _report("fusion_curves.md")
    verdicts = re.findall(r"^(?:Issue 16's target \(.*?\) is (?:not )?met by|No fused ROM costs)", rep, flags=re.M)
    assert len(verdicts) == 3, verdicts  # one a study
    assert "No study meets issue 16's target yet" in para
    assert all(" is not met by" in v or v.startswith("No fused") for v in verdicts), verdicts
    pays = re.findall(r"^Within 1\.5x of the reference's RMSE in both channels, .*$", rep, flags=re.M)
    assert len(pays) == 3, pays  # M = 0.3 first
    assert ("where no high-only ROM short of all the data gets there" in para) == pays[0].endswith("data: none.")


def test_openfoam_fusion_strategies_follow_reports_openfoam_fusion():
    """The strategies' rerun reproduces the committed table of reports/openfoam.md (test and
    validation columns, row by row) and the README's sentence on it quotes it."""
    head = "| ROM | centres | test CN"
    full = {r["ROM"]: r for r in _table(_report("openfoam.md"), head)}
    rerun = {r["ROM"]: r for r in _table(_report("openfoam_fusion.md"), head)}
    cols = ("centres", "test CN", "test Cm", "validation CN", "validation Cm", "CPU s, training data")
    for name, row in full.items():
        assert all(rerun[name][c] == row[c] for c in cols), name
    assert {"fused (residual)", "fused (warm-start)"} <= set(rerun)
    readme = _readme()
    para = readme[readme.index("The other fusion strategies on the same runs") :].split("\n\n")[0]
    _every_number_is_reported(para, ("openfoam_fusion.md",), {"96"}, "README OpenFOAM fusion strategies")


def test_openfoam_fusion_table_follows_reports_openfoam():
    rep = _report("openfoam.md")
    rows = _table(rep, "| ROM | centres | test CN")
    readme = _section(_readme(), "Real CFD")
    mine = _table(readme, "| ROM | CN | Cm | CPU s")
    assert len(mine) == len(rows) == 4
    for r, m in zip(rows, mine):
        _check(m["CN"], float(r["test CN"]), f"{m['ROM']} CN")
        _check(m["Cm"], float(r["test Cm"]), f"{m['ROM']} Cm")
        _check(m["CPU s of training runs"], float(r["CPU s, training data"]), f"{m['ROM']} CPU s")
    para = readme[readme.index("On real CFD, fusion") :].split("\n\n")[0]
    _every_number_is_reported(para, ("openfoam.md",), {"63"}, "README OpenFOAM fusion")  # 63: the paper's


def test_openfoam_section_follows_reports_openfoam_and_the_dataset():
    """Every number of the README's OpenFOAM text (before the fusion table) is in reports/openfoam.md
    or data/openfoam/README.md, except those the tests below compute."""
    readme = _section(_readme(), "Real CFD")
    text = readme[: readme.index("| ROM | CN | Cm | CPU s")]
    exact = _find(r"Against the exact Theodorsen function, unscaled.*?theory's\.", text, "README pitching").group(0)
    harmonics = _find(r"On the two test harmonics.*?committed files\)\.", text, "README dataset").group(0)
    chirp = _find(rf"a\s+pitch and a plunge chirp \(({NUM}) c/V", text, "README dataset")
    text = text.replace(exact, "").replace(harmonics, "").replace(chirp.group(0), "")
    dataset = [abs(_value(t)) for t in re.findall(NUM, (ROOT / "data" / "openfoam" / "README.md").read_text())]
    _every_number_is_reported(text, ("openfoam.md",), {"56010"}, "README OpenFOAM text", dataset)  # 56010: a commit
    from rbfnet.data.history import read_dataset

    for h in read_dataset(ROOT / "data" / "openfoam" / "rans"):
        if h.name == "chirp_pitch":
            tc = float(h.meta["chord_m"]) / float(h.meta["velocity_mps"])
            _check(chirp.group(1), (h.frame["t_s"].iloc[-1] - h.frame["t_s"].iloc[0]) / tc, "the chirps' length in c/V")


def _exact_pitch_amplitude(k: float, amp_deg: float, mach: float) -> tuple[float, float]:
    from rbfnet.aero.theodorsen import harmonic_response

    cl, _ = harmonic_response(k, pitch_rad=math.radians(amp_deg))
    return abs(cl) / math.sqrt(1 - mach**2), math.degrees(np.angle(cl))


def test_openfoam_pitching_against_exact_theodorsen_is_what_the_readme_says():
    """reports/openfoam.md §3's amplitudes (RANS on its 200 x 90 mesh, Euler on its 140 x 64 one, dt
    0.04 c/V) against the closed form at k = 0.1, alpha = 5 deg, M = 0.3."""
    rep = _report("openfoam.md")
    rows = _table(rep, "| level | mesh | dt (c/V)")
    own = {"rans": "default 200 x 90", "euler": "coarse 140 x 64"}
    amp = {
        r["level"]: float(r["CL amplitude"]) for r in rows if r["dt (c/V)"] == "0.04" and r["mesh"] == own[r["level"]]
    }
    exact, _ = _exact_pitch_amplitude(0.1, 5.0, 0.3)
    m = _find(
        rf"Against the exact Theodorsen function, unscaled \(slope 2π, × 1/β\), it is ({NUM}) % \(RANS\) and ({NUM}) % \(Euler\)",
        _readme(),
        "README pitching",
    )
    _check(m.group(1), 100 * (amp["rans"] / exact - 1), "RANS against exact Theodorsen")
    _check(m.group(2), 100 * (amp["euler"] / exact - 1), "Euler against exact Theodorsen")


def test_openfoam_dataset_against_theodorsen_is_what_the_readme_says():
    """The committed test harmonics (data/openfoam) against the ``theodorsen`` level and the exact
    function, computed as scripts/openfoam_study.py §4 does."""
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import openfoam_study
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    from rbfnet.data.history import read_dataset

    got = {}
    for fid in ("euler", "rans"):
        for h in read_dataset(ROOT / "data" / "openfoam" / fid):
            if h.name.startswith("test_"):
                A, _, At, _, Ae, _ = openfoam_study.dataset_theodorsen(h)
                got[(fid, "pitch" if "pitch" in h.name else "plunge")] = (100 * (A / At - 1), 100 * (A / Ae - 1))
    text = _readme()
    m = _find(
        rf"Euler ({NUM}) % \(pitch\) and ({NUM}) %\s+\(plunge\), RANS ({NUM}) % and ({NUM}) %\. Against the exact Theodorsen "
        rf"function: Euler ({NUM}) % and ({NUM}) %,\s+RANS ({NUM}) % and ({NUM}) %",
        text,
        "README dataset",
    )
    level = [
        got[("euler", "pitch")][0],
        got[("euler", "plunge")][0],
        got[("rans", "pitch")][0],
        got[("rans", "plunge")][0],
    ]
    exact = [
        got[("euler", "pitch")][1],
        got[("euler", "plunge")][1],
        got[("rans", "pitch")][1],
        got[("rans", "plunge")][1],
    ]
    for tok, v in zip(m.groups(), level + exact):
        _check(tok, v, "a test harmonic against Theodorsen")
    bound = _value(_find(rf"within ({NUM}) % of the `theodorsen` level's", text, "README dataset").group(1))
    assert max(abs(v) for v in level) <= bound


# -- the stall range, the paper's studies, the peers, the benchmarks -------------------------------


def test_stall_paragraph_follows_its_reports():
    text = _readme()
    para = text[text.index("Beyond the paper, in the stall range") :].split("\n\n")[0]
    # the stall numbers: free_vs_teacher_stall.txt and paper.md §5; the attached-flow remark: quickstart.md
    _every_number_is_reported(
        para, ("free_vs_teacher_stall.txt", "paper.md", "quickstart.md"), set(), "README stall paragraph"
    )
    flat = " ".join(para.split())
    paper = _report("paper.md")
    lo, hi = _find(rf"Errors are ({NUM})%-({NUM})% of the training envelope", paper, "paper.md §5").groups()
    m = _find(rf"({NUM})-({NUM}) % of the envelope", flat, "README stall paragraph")
    _check(m.group(1), _value(lo), "the stall ROM's smallest NRMSE, %")
    _check(m.group(2), _value(hi), "the stall ROM's largest NRMSE, %")
    top = _find(rf"peaks at {NUM} to ({NUM}) deg", paper, "paper.md §5").group(1)
    _check(_find(rf"up to ({NUM})°", flat, "README stall paragraph").group(1), _value(top), "the stall maneuvers' peak")


def test_the_stall_study_paragraphs_follow_reports_stall():
    # "Where the stall-range ROM misses" and "Two stages do better": every result number is one of
    # reports/stall.md's (the timings of the two stages' free runs: the bench_rollout reports)
    text = " ".join(_readme().split())
    start = text.index("Where the stall-range ROM misses, and why")
    para = text[start : text.index("Without a physics model's states rbfnet is not the best model in the stall range")]
    # settings, not results: sizes, counts, rates, targets, the step, the batch of the timing
    exempt = {"15", "1.00", "1.50", "2.00", "3.00", "0.10", "300", "600", "1000", "8", "10", "14", "64"}
    exempt |= {"2", "5", "7", "1.5"}  # section numbers, a 2 ms step, seven more motions, 1.5 times
    reports = ("stall.md", "bench_rollout_cascade.txt", "bench_rollout_stall.txt")
    _every_number_is_reported(para, reports, exempt, "README stall study")
    rep = _report("stall.md")
    chosen = _find(rf"Trained in ({NUM}) s; validation score ({NUM})\.", rep, "stall.md")
    m = _find(rf"Two stages of 300 centres .*? score ({NUM}) on validation against ({NUM})", para, "README")
    _check(m.group(2), _value(chosen.group(2)), "the chosen model's validation score")
    row = _table(rep, "| variant |")
    cascade = next(r for r in row if r["variant"] == "cascade")
    _check(m.group(1), float(cascade["validation score"]), "the cascade's validation score")
    # the training times, each against the sentence of the report that states it (a number that
    # merely appears somewhere in the report would let a stale timing through)
    flat = " ".join(rep.split())
    t_chosen = _find(
        r"output-error phase in place of the L-BFGS free phase, [^()]*\(trained in (\d+) s\)", para, "README"
    )
    _check(t_chosen.group(1), _value(chosen.group(1)), "the chosen model's training time, s")
    t_cas = _find(r"trained in (\d+) s \(both stages\)", flat, "stall.md")
    _check(
        _find(r"error on the pitch oscillations [0-9.]+\), trained in (\d+) s;", para, "README").group(1),
        _value(t_cas.group(1)),
        "the cascade's training time, s",
    )
    t_bptt = _find(r"`chosen-bptt` [0-9.]+ \([^)]*; (\d+) s\)", flat, "stall.md")
    _check(
        _find(r"\(`chosen-bptt`, (\d+) s\)", para, "README").group(1), _value(t_bptt.group(1)), "chosen-bptt's time, s"
    )


def test_the_cascade_depths_and_the_targets_arithmetic_follow_reports_stall():
    # each number against the sentence of reports/stall.md that states it: the depth study of the
    # cascade and "What would reach the mean targets"
    text = " ".join(_readme().split())
    para = text[
        text.index("Two stages do better") : text.index(
            "Without a physics model's states rbfnet is not the best model in the stall range"
        )
    ]
    flat = " ".join(_report("stall.md").split())
    depth = {
        int(n): v
        for n, v in re.findall(rf"(\d) stages \(`cascade[-a-z]*`\) score ({NUM})", flat[flat.index("By depth") :])
    }
    m = _find(rf"four and five stages score ({NUM}) and ({NUM})", para, "README")
    _check(m.group(1), _value(depth[4]), "four stages' validation score")
    _check(m.group(2), _value(depth[5]), "five stages' validation score")
    would = flat[flat.index("### What would reach the mean targets") :]
    r = _find(
        rf"Across the (\d+) variants .*?rank correlation CN ({NUM}), Cm ({NUM})\)\. The best on validation, `([-a-z]+)`, "
        rf"is off by ({NUM}) times \(CN\) and ({NUM}) times \(Cm\).*?need a training free run of ({NUM}) % / ({NUM}) %\. "
        rf"The lowest of any variant: CN ({NUM}) % \(`[-a-z0-9]+`\), Cm ({NUM}) %",
        would,
        "stall.md",
    )
    m = _find(
        rf"Across the (\d+) variants .*?\(rank correlation ({NUM}) in CN, ({NUM}) in Cm\); at the held-out / training "
        rf"ratio of the best on validation \(`([-a-z]+)`: ({NUM}) and ({NUM})\), the mean targets need a training free "
        rf"run of ({NUM}) % / ({NUM}) %, below every variant's \(lowest ({NUM}) % in CN, ({NUM}) % in Cm",
        para,
        "README",
    )
    assert m.group(4) == r.group(4), f"README names {m.group(4)} the best on validation; the report {r.group(4)}"
    for i, what in zip(
        (1, 2, 3, 5, 6, 7, 8, 9, 10),
        (
            "variants",
            "CN rank correlation",
            "Cm rank correlation",
            "CN ratio",
            "Cm ratio",
            "CN need",
            "Cm need",
            "lowest training CN",
            "lowest training Cm",
        ),
    ):
        _check(m.group(i), _value(r.group(i)), f"the targets' arithmetic: {what}")


def test_the_quickstart_remark_of_the_stall_paragraph_follows_reports_quickstart():
    qs = _report("quickstart.md")
    m = _find(
        rf"In attached flow \(the quickstart\) the free phase improves the validation score by only ({NUM}) %, and the "
        rf"model it keeps is worse than teacher forcing alone on (\d+) of the (\d+) test motion-channels",
        " ".join(_readme().split()),
        "README stall paragraph",
    )
    r = _find(rf"lowers the validation score by ({NUM})%.*?better than teacher forcing alone on (\d+) of (\d+)", qs, "")
    _check(m.group(1), _value(r.group(1)), "the free phase's gain in attached flow, %")
    assert int(m.group(3)) == int(r.group(3)) and int(m.group(2)) == int(r.group(3)) - int(r.group(2))


def test_paper_studies_paragraph_follows_reports_paper():
    text = _section(_readme(), "The paper's studies")
    para = text[text.index("It runs the paper's table") :].split("\n\n")[0]
    _every_number_is_reported(para, ("paper.md",), {"1.5", "0.6", "0.3", "5"}, "README paper studies")


def test_peers_table_follows_reports_peers():
    rep = _report("peers.md")
    ratios = {}
    for m in re.finditer(rf"^- (.+?): ({NUM}x|diverged) / ({NUM}x|diverged); predicts", rep, re.M):
        ratios[m.group(1)] = (m.group(2), m.group(3))
    times = {r["model"]: (float(r["fit s"]), float(r["predict ms"])) for r in _table(rep, "| model | fit s")}
    rows = _table(_section(_readme(), "The paper's studies"), "| model | CN / rbfnet")
    keys = {
        "scipy": "scipy RBFInterpolator",
        "SysIdentPy polynomial NARX, degree 1": "SysIdentPy polynomial NARX (degree 1",
        "SysIdentPy polynomial NARX, degree 2": "SysIdentPy polynomial NARX (degree 2",
        "SysIdentPy neural": "SysIdentPy neural",
        "LSTM, 1094": "LSTM (hidden 14,",  # rbfnet's size
        "LSTM, 4802": "LSTM (hidden 32,",  # sized on validation
        "deepSI": "deepSI",
        "rbfnet": "rbfnet",
    }
    for r in rows:
        key = next(v for k, v in keys.items() if r["model"].startswith(k))
        fit, pred = next(t for name, t in times.items() if name.startswith(key))
        for col, v in (("fit", fit), ("predict (4 motions)", pred / 1e3)):
            tok = r[col].split()[0]
            secs = _value(tok) / (1e3 if r[col].endswith(" ms") else 1)
            assert 0.5 <= secs / v <= 2.0, (r["model"], col, r[col], v)  # timings
        if key == "rbfnet":
            continue
        rc, rm = next(v for name, v in ratios.items() if name.startswith(key))
        for cell, ratio in ((r["CN / rbfnet"], rc), (r["Cm / rbfnet"], rm)):
            if ratio == "diverged":
                assert cell == "diverges", (r["model"], cell)
            else:
                _check(cell.rstrip("x"), _value(ratio.rstrip("x")), f"{r['model']} ratio")


@pytest.mark.parametrize(
    "command,report,pattern",
    [
        ("reproduce_paper.py", "paper.md", rf"Whole report: ({NUM}) s"),
        ("mcalister_study.py", "mcalister.md", rf"--sweep` in ({NUM}) s"),
        ("benchmarks/peers.py", "peers.md", rf"Written by `python benchmarks/peers.py` \(({NUM}) s"),
    ],
)
def test_how_long_a_study_takes_is_what_its_committed_run_took(command, report, pattern):
    """A timing: within a factor of two of the committed run's (the machine and its load vary)."""
    took = _value(_find(pattern, _report(report), report).group(1))
    text = " ".join(_readme().split())
    m = _find(rf"{re.escape(command)}\S*[^.]*?(?:about|took) ({NUM}) minutes", text, f"README, {command}")
    assert 0.5 <= 60 * _value(m.group(1)) / took <= 2.0, (command, m.group(1), took)


def test_rollout_benchmark_figures_follow_reports_bench_rollout():
    rep = _report("bench_rollout.txt")
    rows = {}
    for ln in rep.splitlines():
        parts = ln.split()
        if len(parts) >= 6 and parts[0].isdigit():  # batch, path, seconds, us/step, maneuvers/s, plain/this
            rows[(int(parts[0]), " ".join(parts[1:-4]))] = [float(x) for x in parts[-4:]]
    text = _readme()
    m = _find(
        rf"One maneuver takes ({NUM}) µs a step \(({NUM}) ms in all\),\s+({NUM}) times faster than a plain per-step torch "
        rf"loop\. 1024 maneuvers take ({NUM}) s, ({NUM}) times faster",
        text,
        "README rollout",
    )
    one, many = rows[(1, "rbfnet")], rows[(1024, "rbfnet")]
    _check(m.group(1), one[1], "us a step")
    _check(m.group(2), 1e3 * one[0], "ms for one maneuver")
    _check(m.group(3), one[3], "speed-up, one maneuver")
    _check(m.group(4), many[0], "1024 maneuvers")
    _check(m.group(5), many[3], "speed-up, 1024 maneuvers")


@pytest.mark.parametrize(
    "tok,value,ok",
    [
        ("4.6e-4", 4.64e-4, True),
        ("4.6e-4", 4.66e-4, False),
        ("0.0996", 0.09964, True),
        ("880", 882, True),
        ("27", 28, False),
    ],
)
def test_agreement_is_to_the_digits_written(tok, value, ok):
    assert agrees(tok, value) is ok


def _within_two(readme_tok: str, measured: float, what: str) -> None:
    """A timing: the README's figure within a factor of two of the committed report's."""
    assert 0.5 <= _value(readme_tok) / measured <= 2.0, (
        f"README says {readme_tok} for {what}; the report {measured:.3g}"
    )


def test_simulation_speed_follows_reports_bench_simulate():
    rep = _report("bench_simulate.txt")
    took = _value(_find(rf"(?m)^\s*beddoes-leishman\s+({NUM})\s", rep, "bench_simulate.txt").group(1))
    m = _find(r"take (" + NUM + r") s with `beddoes-leishman`", " ".join(_readme().split()), "README simulate")
    _within_two(m.group(1), took, "six maneuvers with beddoes-leishman (s)")


def test_step_call_latency_follows_reports_bench_rollout():
    rep = _report("bench_rollout.txt")
    stepper = _value(_find(rf"one step call, rom\.stepper\(\): ({NUM}) us", rep, "bench_rollout.txt").group(1))
    numpy = _value(_find(rf"one step call, rom\.stepper\(\) on NumPy: ({NUM}) us", rep, "bench_rollout.txt").group(1))
    module = _value(_find(rf"one step call, TorchScript module: ({NUM}) us", rep, "bench_rollout.txt").group(1))
    text = " ".join(_readme().split())
    m = _find(
        rf"`rom\.stepper\(\)` \(the ROM's step compiled, about ({NUM}) µs a call on this machine; on NumPy, "
        rf"without a compiler, about ({NUM}) µs\)",
        text,
        "README stepper",
    )
    _within_two(m.group(1), stepper, "rom.stepper() call (us)")
    _within_two(m.group(2), numpy, "rom.stepper() call on NumPy (us)")
    m = _find(rf"TorchScript module \(about ({NUM}) µs a call", text, "README TorchScript call")
    _within_two(m.group(1), module, "TorchScript call (us)")


def test_fmu_step_figures_follow_reports_bench_fmu():
    rep, stall = _report("bench_fmu.txt"), _report("bench_fmu_stall.txt")

    def call(text, path, where):
        return _value(_find(rf"one step call, {re.escape(path)}: ({NUM}) us", text, where).group(1))

    text = " ".join(_readme().split())
    m = _find(
        rf"the FMU takes ({NUM}) µs a step, against ({NUM}) µs through `rom\.stepper\(\)` \(the same C through "
        rf"ctypes; ({NUM}) µs on NumPy\) and ({NUM}) µs through FMPy",
        text,
        "README FMU",
    )
    _within_two(m.group(1), call(rep, "FMU, native host", "bench_fmu.txt"), "FMU step in the C host (us)")
    _within_two(m.group(2), call(rep, "rom.stepper()", "bench_fmu.txt"), "rom.stepper() step (us)")
    _within_two(m.group(3), call(rep, "rom.stepper() on NumPy", "bench_fmu.txt"), "NumPy rom.stepper() step (us)")
    _within_two(m.group(4), call(rep, "FMU via FMPy", "bench_fmu.txt"), "FMU step through FMPy (us)")
    m = _find(rf"The 600-centre stall ROM takes ({NUM}) µs a step in the C host", text, "README FMU stall")
    _within_two(m.group(1), call(stall, "FMU, native host", "bench_fmu_stall.txt"), "stall FMU step (us)")
    assert "600 centres" in stall
    # the timed runs computed the ROM's loads
    for name, t in (("bench_fmu.txt", rep), ("bench_fmu_stall.txt", stall)):
        err = _value(_find(rf"last step are ({NUM}) from ROM\.predict", t, name).group(1))
        assert err <= 1e-9, name


def test_training_speed_follows_reports_bench_training():
    rep = _report("bench_training.txt")
    teacher = _value(_find(r"= ([\d,]+) samples/s", rep, "bench_training.txt").group(1).replace(",", ""))
    free = _value(_find(r"= ([\d,]+) rollout steps/s", rep, "bench_training.txt").group(1).replace(",", ""))
    text = " ".join(_readme().split())
    m = _find(rf"teacher forcing runs at ({NUM})k samples/s; free running at ({NUM})k rollout steps/s", text, "README")
    _within_two(str(1e3 * _value(m.group(1))), teacher, "teacher forcing (samples/s)")
    _within_two(str(1e3 * _value(m.group(2))), free, "free running (rollout steps/s)")
    whole = _find(
        r"whole maneuvers: \d+ rollouts of up to (\d+) steps.*= ([\d,]+) rollout steps/s", rep, "bench_training.txt"
    )
    w = _find(rf"backpropagation through whole (\d+)-step maneuvers at ({NUM})k rollout steps/s", text, "README")
    assert w.group(1) == whole.group(1), "README: the whole maneuvers' length"
    _within_two(
        str(1e3 * _value(w.group(2))), _value(whole.group(2).replace(",", "")), "whole maneuvers (rollout steps/s)"
    )


def test_the_independent_channel_sysidentpy_remark_follows_reports_peers():
    rep = _report("peers.md")
    m = _find(
        rf"(?m)^- SysIdentPy polynomial NARX \(degree 1[^\n]*?\)(?!, Cm fed CN): ({NUM})x / ({NUM})x; predicts",
        rep,
        "peers.md, the independent-channel SysIdentPy row",
    )
    said = _find(r"--no-cascade`\), its Cm is (" + NUM + r")x rbfnet's", " ".join(_readme().split()), "README")
    _check(said.group(1), _value(m.group(2)), "independent-channel SysIdentPy Cm ratio")


def test_mach_section_follows_reports_mach():
    """Every result figure of the README's section on one ROM across Mach numbers is a figure of
    reports/mach.md (scripts/mach_study.py); the Mach numbers and the 1.5x target are settings."""
    text = _section(_readme(), "One ROM across Mach numbers")
    settings = {"0.2", "0.3", "0.4", "0.5", "0.35", "0.45", "0.55", "1.5", "17", "13", "2", "0.28", "0.30"}
    _every_number_is_reported(text, ("mach.md",), settings, "README Mach section")


def test_campaign_paragraph_follows_reports_openfoam_section_6():
    """The README's campaign figures (speed-ups, CPU-hours, wall times) are reports/openfoam.md
    section 6's (scripts/campaign_study.py), which the script wrote between its markers."""
    rep = _report("openfoam.md")
    assert rep.count("<!-- campaign:begin -->") == 1 and rep.count("<!-- campaign:end -->") == 1
    section = rep[rep.index("<!-- campaign:begin -->") : rep.index("<!-- campaign:end -->")]
    readme = _readme()
    para = readme[readme.index("**Campaigns beyond one machine.**") : readme.index("The flow is incompressible.")]
    measured = para[para.index("Measured (") :]
    assert len(_numbers(measured)) >= 6, "the README's campaign figures went missing"
    _every_number_is_reported(measured, ("openfoam.md",), {"1", "2", "6", "64"}, "README campaign figures")
    # each figure is section 6's own: the speed-ups and the projection, by name
    speed = _find(r"ran (\S+)x faster on 2 Dask workers than on 1 \((\S+)x in a second run\)", measured, "README")
    _check(speed.group(1), _value(_find(r"over 1: \*\*(\S+)x\*\*", section, "report").group(1)), "the speed-up")
    _check(speed.group(2), _value(_find(r", (\S+)x in the second", section, "report").group(1)), "the second run")
    ranks = _find(r"one RANS case (\S+)x faster on 2 MPI ranks", measured, "README").group(1)
    _check(ranks, _value(_find(r"\*\*(\S+)x\*\* faster for", section, "report").group(1)), "the ranks speed-up")
    hours = _find(r"is (\S+) CPU-hours", measured, "README").group(1)
    _check(hours, _value(_find(r"- (\S+) CPU-hours in all", section, "report").group(1)), "the CPU-hours")
    floor = _find(r"longest case, (\S+) h", measured, "README").group(1)
    _check(floor, _value(_find(r"takes (\S+) h of one core", section, "report").group(1)), "the longest case")
    row64 = next(r for r in _table(section, "| cores |") if r["cores"] == "64")
    two = _find(r"with 2 ranks per case it is (\S+) h", measured, "README").group(1)
    _check(two, _value(list(row64.values())[2]), "64 cores on 2 ranks")


def test_the_gated_and_ensemble_probes_follow_reports_stall():
    # each number against the probes table or the sentence of reports/stall.md that states it
    text = " ".join(_readme().split())
    rep = _report("stall.md")
    rows = {r["probe"]: r for r in _table(rep, "| probe |")}
    gated = rows["gated-13"]
    m = _find(
        rf"probe `gated`\) score ({NUM}) on validation and hold the held-out mean at ({NUM}) % / ({NUM}) %",
        text,
        "README",
    )
    _check(m.group(1), float(gated["validation score"]), "gated-13's validation score")
    _check(m.group(2), _value(gated["mean CN"].rstrip(" %")), "gated-13's held-out mean CN, %")
    _check(m.group(3), _value(gated["mean Cm"].rstrip(" %")), "gated-13's held-out mean Cm, %")
    flat = " ".join(rep.split())
    s = _find(
        rf"`ensemble-3`: validation score {NUM}, held-out mean CN ({NUM}) %, Cm ({NUM}) %, worst motion "
        rf"{NUM} % / {NUM} %; its 3 members alone {NUM}–{NUM}, ({NUM}) %–({NUM}) %, ({NUM}) %–({NUM}) %",
        flat,
        "stall.md",
    )
    r = _find(
        rf"leaves the chosen model at ({NUM}) % / ({NUM}) %, against its members' ({NUM}) %–({NUM}) % / ({NUM}) %–({NUM}) %",
        text,
        "README",
    )
    for i, what in enumerate(("mean CN", "mean Cm", "members' lowest CN", "highest CN", "lowest Cm", "highest Cm")):
        _check(r.group(i + 1), _value(s.group(i + 1)), f"the chosen model's ensemble's {what}, %")


@pytest.mark.parametrize("probe", ["oracle", "physics-alpha", "physics-inputs", "stall-physics"])
def test_the_state_probes_follow_reports_stall(probe):
    # the README's sentence on each against the sentence of the probes section that states it
    text = " ".join(_readme().split())
    flat = " ".join(_report("stall.md").split())
    tail = rf"({NUM}) % / ({NUM}) %, the worst motion at ({NUM}) % / ({NUM}) %, the peak CN error on the pitch oscillations at ({NUM}): (\d) of 5 targets"
    s = _find(rf"`{re.escape(probe)}` holds the held-out mean at {tail}", flat, "stall.md")
    r = _find(
        rf"held-out mean at ({NUM}) % / ({NUM}) %, worst motion ({NUM}) % / ({NUM}) %, peak CN error ({NUM}) on "
        rf"the pitch oscillations, (\d) of 5 targets \(probe `{re.escape(probe)}`\)",
        text,
        "README",
    )
    for i, what in enumerate(("mean CN", "mean Cm", "worst CN", "worst Cm", "peak CN")):
        _check(r.group(i + 1), _value(s.group(i + 1)), f"{probe}'s {what}")
    assert r.group(6) == s.group(6), (probe, "targets met", r.group(6), s.group(6))


# -- a physics model's states as inputs (model.states) -------------------------------------------


def _paragraph(first_words: str) -> str:
    text = _readme()
    return " ".join(text[text.index(first_words) :].split("\n\n")[0].split())


def test_the_states_peers_paragraph_follows_reports_stall_peers_states():
    para = _paragraph("Given a physics model's states with their constants fitted, the families close up")
    # sizes, the motions' count, the win counts (checked below against the report's sentences) and the bound
    exempt = {"2", "200", "48", "96", "400", "600", "10", "9", "7", "6", "5", "3", "1", "0", "8"}
    _every_number_is_reported(para, ("stall_peers_states.md", "stall_peers.md"), exempt, "README states peers")
    rep = _report("stall_peers_states.md")
    flat = " ".join(rep.split())
    assert "with its constants fitted on the training loads (`model.states_fit`" in flat
    rows = _table(rep, "| model |")
    chosen = {r["model"].split(" (")[0]: r for r in rows if r["model"].endswith("(chosen)")}
    ours = next(r for r in rows if r["model"].startswith("rbfnet") and r["model"].endswith("(chosen)"))
    size = _find(r"^rbfnet \(2 x (\d+) centres\) \(chosen\)$", ours["model"], "report").group(1)
    # rbfnet's chosen size is the best of its sizes within the Gaussian bound (which the report names)
    beyond = set(re.findall(r"(rbfnet \(2 x \d+ centres\)) scores [\d.]+ on validation", flat))
    assert beyond and "no more than 600 Gaussians a step" in flat
    ours_rows = [float(r["validation score"]) for r in rows if r["model"].startswith("rbfnet (")]
    assert float(ours["validation score"]) == min(ours_rows)
    m = _find(
        rf"scores best of its sizes at 2 x {size} centres, ({NUM}) \(2 x 48 to 2 x 600 centres: ({NUM})–({NUM})\), "
        rf"the LSTM chosen ({NUM}), the GRU ({NUM})",
        para,
        "README",
    )
    for tok, v, what in zip(
        m.groups(),
        (
            float(ours["validation score"]),
            min(ours_rows),
            max(ours_rows),
            float(chosen["LSTM"]["validation score"]),
            float(chosen["GRU"]["validation score"]),
        ),
        ("rbfnet", "lowest rbfnet", "highest rbfnet", "LSTM", "GRU"),
    ):
        _check(tok, v, f"{what} validation score")
    # "the GRU ..., the lowest score of every fit"
    lowest = min(rows, key=lambda r: float(r["validation score"]))
    assert lowest is chosen["GRU"] and "the GRU " + m.group(5) + ", the lowest score of every fit" in para
    counts = {}
    for f in ("LSTM", "GRU", "RBFInterpolator"):
        counts[f] = _find(
            rf"rbfnet against the {f} [^:]*: lower CN error on (\d+) of (\d+) motions, lower Cm error on (\d+), "
            r"both on (\d+);",
            rep,
            f,
        ).groups()
    lstm, gru, rbf = counts["LSTM"], counts["GRU"], counts["RBFInterpolator"]
    want = (
        f"CN error is lower on {lstm[0]} of {lstm[1]} motions against the LSTM and on {gru[0]} against the GRU, its Cm "
        f"error on {lstm[2]} against the LSTM and on {gru[2]} against the GRU, both on {lstm[3]} against the LSTM and "
        f"on {gru[3]} against the GRU, and on {rbf[3]} against the RBFInterpolator NARX (issue 15 asks for 5 of 6"
    )
    assert want in para
    pct = lambda r, c: float(r[f"held-out mean {c}"].rstrip(" %"))  # noqa: E731
    means = _find(
        rf"rbfnet's mean is ({NUM}) % in CN and ({NUM}) % in Cm, the LSTM's ({NUM}) % and ({NUM}) %, the GRU's "
        rf"({NUM}) % and ({NUM}) %, the RBFInterpolator NARX's ({NUM}) % and ({NUM}) %",
        para,
        "README",
    )
    fams = (ours, chosen["LSTM"], chosen["GRU"], chosen["RBFInterpolator NARX"])
    for tok, v in zip(means.groups(), [pct(r, c) for r in fams for c in ("CN", "Cm")]):
        _check(tok, v, "a chosen model's held-out mean, %")
    # "the families close up": every chosen peer but SysIdentPy within 0.15 % of rbfnet's means
    for r in fams[1:]:
        assert abs(pct(r, "CN") - pct(ours, "CN")) <= 0.15 and abs(pct(r, "Cm") - pct(ours, "Cm")) <= 0.15
    # the config's own size, scored here
    from rbfnet import config

    k = config.load(ROOT / "configs" / "stall_physics.yaml")["model"]["n_centers"]
    here = next(r for r in rows if r["model"].startswith(f"rbfnet (2 x {k} centres)"))
    assert f"The config keeps 2 x {k} centres ({here['validation score']} here" in para
    # "lower the held-out error of every family": each family's chosen model, CN, against stall_peers.md
    without = {
        r["model"].split(" (")[0]: r
        for r in _table(_report("stall_peers.md"), "| model |")
        if r["model"].endswith("(chosen)")
    }
    without["rbfnet"] = next(r for k, r in without.items() if k.startswith("rbfnet"))
    chosen["rbfnet"] = ours
    worse = {f for f in chosen if f in without and pct(chosen[f], "CN") >= pct(without[f], "CN")}
    assert "lower the held-out error of every family," in para and not worse, worse


def test_the_states_speed_follows_the_rollout_benchmarks():
    para = _paragraph("Hidden states of a physics model, beyond the paper")

    def bench(name: str) -> dict:
        rep = _report(name)
        one = next(ln.split() for ln in rep.splitlines() if ln.split()[:2] == ["1", "rbfnet"])
        m = _find(
            rf"rom\.predict of one maneuver: ({NUM}) us a step(?:, of which the \S+ model's states ({NUM}))?", rep, name
        )
        return {"free": float(one[3]), "predict": float(m.group(1)), "states": m.group(2)}

    phys, stall = bench("bench_rollout_stall_physics.txt"), bench("bench_rollout_stall.txt")
    m = _find(
        rf"takes ({NUM}) us a step with `configs/stall_physics\.yaml`, ({NUM}) of them the states, against ({NUM}) with "
        rf"`configs/stall\.yaml`.*?the free run alone ({NUM}) against ({NUM}): 2 x 200 centres against 600",
        para,
        "README states",
    )
    for tok, v, what in zip(
        m.groups(),
        (phys["predict"], float(phys["states"]), stall["predict"], phys["free"], stall["free"]),
        ("predict with states", "the states' share", "predict of stall.yaml", "free run with states", "free run"),
    ):
        _check(tok, v, what)
    assert stall["states"] is None and "3000-step" in para
    # the step calls (stepper compiled and on NumPy, TorchScript) of each, and the FMU's native host
    call = lambda name, path: _find(rf"one step call, {re.escape(path)}: ({NUM}) us", _report(name), name).group(1)  # noqa: E731
    m = _find(
        rf"[Aa] step\s+call takes ({NUM}) against ({NUM}) us in `rom\.stepper\(\)` \(({NUM}) against ({NUM}) on "
        rf"NumPy\) and ({NUM}) against ({NUM}) us\s*in the TorchScript module.*?the\s+FMU's native host takes\s*"
        rf"({NUM}) us a step",
        para,
        "README states",
    )
    want = [
        _value(call(n, p))
        for p in ("rom.stepper()", "rom.stepper() on NumPy", "TorchScript module")
        for n in ("bench_rollout_stall_physics.txt", "bench_rollout_stall.txt")
    ]
    for tok, v in zip(m.groups()[:6], want):
        _check(tok, v, "a step call (us)")
    _check(m.group(7), _value(call("bench_fmu_stall_physics.txt", "FMU, native host")), "the states FMU step (us)")
    # the speed target's verdict follows the figures (20 % slack for one run's noise), path by path:
    # rom.predict, the stepper (compiled, as it runs where it builds), the TorchScript module
    paths = {
        "`rom.predict`": (phys["predict"], stall["predict"]),
        "`rom.stepper()`": (want[0], want[1]),
        "the TorchScript module": (want[4], want[5]),
    }
    kept = [k for k, (a, b) in paths.items() if a <= 1.2 * b]
    lost = [k for k in paths if k not in kept]
    both = lambda names: ", ".join(names[:-1]) + " and " + names[-1] if len(names) > 1 else names[0]  # noqa: E731
    verdict = (
        f'So {both(kept)} {"keeps" if len(kept) == 1 else "keep"} issue 15\'s "prediction as fast as it was"'
        if kept
        else 'So no path keeps issue 15\'s "prediction as fast as it was"'
    )
    if lost:
        verdict += f"; {both(lost)} {'does not' if len(lost) == 1 else 'do not'}"
    assert verdict in para, f"README states: the verdict should read {verdict!r}"


def test_the_seeds_paragraph_follows_reports_stall_seeds():
    para = _paragraph("What the seed moves (`python scripts/stall_seeds.py`")
    # counts, settings (stages, centres, Gaussians, the narrow set's angle)
    exempt = {"8", "5", "1", "3", "96", "600", "14"}
    rep = _report("stall_seeds.md")
    # the means of the seeds' validation scores are the README's, from the report's seed lines
    means = [float(np.mean([r[1] for r in rows])) for rows in seed_lists(rep).values()]
    _every_number_is_reported(para, ("stall_seeds.md",), exempt, "README seeds", extra=means)
    flat = " ".join(rep.split())
    assert "`configs/stall_physics.yaml` from 8 seeds" in flat and "from 8 seeds" in para
    m = _find(r"targets met (\d)–(\d) of 5", flat, "stall_seeds.md")
    assert f"{m.group(1)} to {m.group(2)} of the 5 targets" in para
    rows = {r["run"]: r for r in _table(rep, "| run |")}
    best = min((r for k, r in rows.items() if k.startswith("seed ")), key=lambda r: float(r["validation score"]))
    assert f"would choose holds {best['mean CN']} / {best['mean Cm']}" in para
    seeds = seed_lists(rep)
    variants = {
        "the published constants",
        "one stage",
        "three stages",
        "one width per centre",
        "one stage, the narrow validation set",
        "the states of beddoes-leishman",
        "the states of beddoes-leishman-sep",
        "96 centres",
    }
    assert set(seeds) == variants | {"the config"} and all(len(v) == 8 for v in seeds.values())
    cfg = seeds["the config"]
    mean = lambda rows: round(float(np.mean([r[1] for r in rows])), 6)  # noqa: E731
    span = lambda rows, j: (min(r[j] for r in rows), max(r[j] for r in rows))  # noqa: E731
    lo, hi = span(cfg, 1)
    assert f"scores {lo:.4g}–{hi:.4g} on validation (mean {mean(cfg):g})" in para
    # each variant: its validation span and mean, the seeds it scores higher on, its held-out spans
    for label in variants:
        v = seeds[label]
        higher = sum(a[1] > b[1] for a, b in zip(v, cfg))
        (a, b), (c, d), (e, f) = span(v, 1), span(v, 3), span(v, 4)
        want = f"{a:.4g}–{b:.4g}, mean {mean(v):g}, higher on {higher} of 8, {c:.2f} %–{d:.2f} % / {e:.2f} %–{f:.2f} %"
        assert f"{label} (" in para and want in para, label
    # the fitted constants move it most: every seed lower with them, held-out means about half lower
    table = seeds["the published constants"]
    assert all(a[1] < b[1] for a, b in zip(cfg, table))
    for j in (3, 4):
        ratio = np.mean([r[j] for r in table]) / np.mean([r[j] for r in cfg])
        assert 1.3 < ratio < 1.7, "the held-out means rise by about half"
    # the config has the lowest mean validation score; 96 centres and three stages follow by less
    # than the config's own seed span
    assert all(mean(cfg) < mean(seeds[k]) for k in variants)
    for k in ("96 centres", "three stages"):
        assert mean(seeds[k]) - mean(cfg) < hi - lo, k
    # the narrow validation set: one stage's held-out Cm spans as with the wide one, to 0.02 %
    narrow, wide = span(seeds["one stage, the narrow validation set"], 4), span(seeds["one stage"], 4)
    assert abs(narrow[0] - wide[0]) <= 0.02 and abs(narrow[1] - wide[1]) <= 0.02


def test_the_mcalister_states_paragraph_follows_both_mcalister_reports():
    para = _paragraph("With the published-constants B-L model's states among every ROM's inputs")
    _every_number_is_reported(para, ("mcalister_states.md", "mcalister.md"), {"15"}, "README McAlister states")
    rows = {
        name: {r["secondary"]: r for r in _table(_report(name), "| secondary | validation score")}
        for name in ("mcalister.md", "mcalister_states.md")
    }
    score = lambda name, key: float(rows[name][key]["validation score"])  # noqa: E731
    first = "none (the first stage alone)"
    config = "a cascade of 4 stages (the config): 5 stages"
    assert score("mcalister_states.md", first) < score("mcalister.md", first)  # "the first stage alone improves"
    best_states = min(float(r["validation score"]) for r in rows["mcalister_states.md"].values())
    # "validation keeps the cascade without them"
    assert score("mcalister.md", config) < best_states
    m = _find(rf"the best with the states, three stages,\s*({NUM})", para, "README")
    _check(m.group(1), best_states, "the best validation score with the states")
    assert rows["mcalister_states.md"]["a cascade of 2 stages: 3 stages"]["validation score"] == m.group(1)


def test_where_the_states_rom_misses_follows_section_0_of_reports_stall():
    text = " ".join(_readme().split())
    para = text[text.index("Where the stall ROM with states still misses") :]
    para = para[: para.index("## Install")]
    sec = _section(_report("stall.md"), "0. The stall ROM now")
    flat = " ".join(sec.split())
    live = _find(
        rf"While a leading-edge vortex is active \(({NUM}) % of the samples\) it makes ({NUM}) % of its squared "
        rf"free-run CN error and ({NUM}) % of its Cm error",
        flat,
        "stall.md section 0",
    )
    m = _find(
        rf"leading-edge vortex \(({NUM}) % of the held-out samples\) `configs/stall_physics\.yaml` makes ({NUM}) % of "
        rf"its squared free-run CN error and ({NUM}) % of its Cm error",
        para,
        "README",
    )
    for tok, rep, what in zip(m.groups(), live.groups(), ("vortex samples", "CN error share", "Cm error share")):
        _check(tok, _value(rep), what)
    over = _find(
        rf"CN early on \d+ of \d+ motions \(median shift ({NUM}) ms\), the shifts removing ({NUM}) % .*?"
        rf"Cm early on \d+ of \d+ motions \(median shift ({NUM}) ms\), the shifts removing ({NUM}) % .*?"
        rf"The ROM of section 1 on the same passages: CN median shift {NUM} ms, ({NUM}) % .*?"
        rf"Cm median shift {NUM} ms, ({NUM}) %",
        flat,
        "stall.md section 0",
    )
    m = _find(
        rf"removes a median ({NUM}) % of the CN error there and ({NUM}) % of the Cm error \(the ROM without states: "
        rf"({NUM}) % and ({NUM}) %\), and the best shift is ({NUM}) ms on the median motion",
        para,
        "README",
    )
    for tok, i, what in zip(m.groups()[:4], (2, 4, 5, 6), ("CN timing share", "Cm timing share", "no states CN", "Cm")):
        _check(tok, _value(over.group(i)), what)
    _check(m.group(5), _value(over.group(1)), "the median CN shift (ms)")
    _check(m.group(5), _value(over.group(3)), "the median Cm shift (ms)")
    # "amplitude, not timing" only while the shifts remove a small part of the error in both channels
    assert ("That error is amplitude, not timing" in para) == (max(_value(over.group(2)), _value(over.group(4))) < 25)
    # "the exceptions": every motion whose shifts remove 40 % or more of its CN error there (none:
    # the README says so), and the motion whose shifts remove the most
    rows = [r for r in _table(sec, "| motion | passages") if r["CN error removed by it"] != "nan"]
    big = {r["motion"] for r in rows if _value(r["CN error removed by it"]) >= 0.4}
    if big:
        exc = para[para.index("The exceptions are in CN") :]
        assert big == set(re.findall(r"`(stall_[a-z0-9_]+)`", exc)), big
    else:
        assert "No motion's CN error there is 40 % timing" in para
    top = max(rows, key=lambda r: _value(r["CN error removed by it"]))
    m = _find(
        rf"the most is `{top['motion']}`, where the free run is ({NUM}) ms (late|early) in CN and the shift removes "
        rf"({NUM}) %",
        para,
        "README",
    )
    _check(m.group(1), abs(_value(top["CN shift (ms)"])), "the top motion's CN shift (ms)")
    assert (m.group(2) == "late") == (_value(top["CN shift (ms)"]) > 0)
    _check(m.group(3), 100 * _value(top["CN error removed by it"]), "the top motion's CN timing share (%)")
