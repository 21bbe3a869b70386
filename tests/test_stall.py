"""The stall range's held-out motions are held out, and cover what issue 15 asks of them."""

from __future__ import annotations

import re

import numpy as np
import yaml
from conftest import ROOT, seed_lists

from rbfnet import maneuvers

MAN = ROOT / "configs" / "maneuvers"
TRAINING = ("stall_training.yaml", "stall_training_wide.yaml")
VALIDATION = ("stall_validation.yaml", "stall_validation_wide.yaml")


def _items(name: str) -> list[dict]:
    return yaml.safe_load((MAN / name).read_text())["maneuvers"]


def _max_frequency_hz(spec: str) -> float:
    """The highest frequency a spec's motion sweeps or holds (chirp ends, harmonic, Schroeder's top line)."""
    top = 0.0
    for part in spec.split("+"):
        kind, _, args = part.partition(":")
        kv = {k: float(v) for k, v in (a.split("=") for a in args.split(","))}
        if kind.startswith("chirp"):
            top = max(top, kv["f0_hz"], kv["f1_hz"])
        elif kind.startswith("harmonic") or kind.startswith("spiral"):
            top = max(top, kv["freq_hz"])
        elif kind.startswith("schroeder"):
            top = max(top, kv["n_freq"] / kv["period_s"])
    return top


def test_the_generalisation_set_is_never_trained_or_validated_on():
    held = {m["spec"] for m in _items("stall_generalisation.yaml")} | {m["spec"] for m in _items("stall_tests.yaml")}
    seen = {m["spec"] for f in (*TRAINING, *VALIDATION) for m in _items(f)}
    assert len(held) == len(_items("stall_generalisation.yaml")) + len(_items("stall_tests.yaml"))
    assert not held & seen


def test_the_generalisation_set_has_what_issue_15_asks_for():
    gen = {m["name"]: m["spec"] for m in _items("stall_generalisation.yaml")}
    assert len(gen) >= 6
    kinds = {s.split(":")[0] for spec in gen.values() for s in spec.split("+")}
    assert {"harmonic-pitch", "harmonic-plunge", "schroeder-pitch", "ramp-pitch"} <= kinds
    assert any("+" in s for s in gen.values()), "a pitch + plunge mix"
    ramps = [maneuvers.parse(s).sample(4e-3) for s in gen.values() if s.startswith("ramp-pitch")]
    assert max(np.degrees(m.theta).max() for m in ramps) >= 20.0 - 1e-9
    # one motion at a rate outside every training set's rates
    top_train = max(_max_frequency_hz(m["spec"]) for f in TRAINING for m in _items(f))
    assert max(_max_frequency_hz(s) for s in gen.values()) > 1.2 * top_train


def test_the_wide_training_set_keeps_the_eight_and_adds_others():
    narrow = [m["spec"] for m in _items("stall_training.yaml")]
    wide = [m["spec"] for m in _items("stall_training_wide.yaml")]
    assert wide[: len(narrow)] == narrow
    assert len(set(wide)) == len(wide) > len(narrow)


def _quoted(first_words: str, report: str, pattern: str, at_least: int) -> str:
    """The README paragraph that starts with ``first_words``; every figure in it (``pattern``) must
    appear in ``reports/<report>``. Returns the paragraph."""
    readme = (ROOT / "README.md").read_text()
    para = readme[readme.index(first_words) :].split("\n\n")[0]
    text = " ".join((ROOT / "reports" / report).read_text().split())
    figures = re.findall(pattern, para)
    assert len(figures) >= at_least
    for fig in figures:
        assert fig in text, f"README figure {fig!r} is not in reports/{report}"
    return " ".join(para.split())


def test_the_readme_quotes_the_stall_study_as_the_committed_report_has_it():
    _quoted("Where the stall-range ROM misses", "stall.md", r"\d+\.\d+ %|\d\.\d+e-\d+|0\.\d+", 6)


def test_the_readme_quotes_the_stall_peers_as_the_committed_report_has_them():
    para = _quoted(
        "Without a physics model's states rbfnet is not the best model in the stall range",
        "stall_peers.md",
        r"\d+\.\d+ %|\b\d{4,}\b",
        5,
    )
    report = " ".join((ROOT / "reports" / "stall_peers.md").read_text().split())
    wins = re.search(r"CN error is lower on (\d+) of (\d+) motions, its Cm error on (\d+)", para)
    assert wins, para
    cn, n, cm = wins.groups()
    assert f"lower CN error on {cn} of {n} motions, lower Cm error on {cm}," in report


def test_the_cascade_is_two_stages_of_the_stall_rom_on_the_stall_data():
    from rbfnet import config

    stall, cas = config.load(ROOT / "configs" / "stall.yaml"), config.load(ROOT / "configs" / "stall_cascade.yaml")
    first = cas["fusion"]["secondary"]
    assert cas["fusion"]["strategy"] == "inputs" and isinstance(first, dict)
    for key in ("data", "training", "condition"):
        assert cas[key] == stall[key] == config.resolve(first, "secondary")[key], key
    # each stage is the stall ROM with half its centres (the same cost per step for the two)
    for model in (cas["model"], config.resolve(first, "secondary")["model"]):
        assert {**model, "n_centers": stall["model"]["n_centers"]} == stall["model"]
        assert 2 * model["n_centers"] == stall["model"]["n_centers"]
    # an override reaches one stage only, though the file writes the stages' settings once
    over = config.load(ROOT / "configs" / "stall_cascade.yaml", ["model.n_centers=200"])
    assert over["model"]["n_centers"] == 200 and over["fusion"]["secondary"]["model"]["n_centers"] == 300


def test_the_readme_quotes_the_cascade_as_the_committed_report_has_it():
    _quoted("Two stages do better", "stall.md", r"\d+\.\d+ %|\d\.\d+e-\d+|0\.\d+", 10)


def test_the_readme_quotes_the_cascade_speed_as_the_benchmarks_have_it():
    para = _quoted("Two stages do better", "stall.md", r"\d+\.\d+ %", 8)

    def figures(name: str) -> tuple[str, str, str, str]:
        text = (ROOT / "reports" / name).read_text()
        one, many = (re.search(rf"^\s+{b}\s+rbfnet\s+\S+\s+(\S+)", text, flags=re.M).group(1) for b in (1, 64))
        step = (re.search(rf"rom\.stepper\(\){w}: ([0-9.]+) us", text).group(1) for w in ("", " on NumPy"))
        return one, many, *step

    cas, one = figures("bench_rollout_cascade.txt"), figures("bench_rollout_stall.txt")
    assert f"{cas[0]} against {one[0]} us a step for one maneuver, {cas[1]} against {one[1]} for 64" in para
    # more or less for one maneuver and for 64, as the figures go
    more = lambda a, b: "more" if float(a) > float(b) else "less"  # noqa: E731
    words = f"cost {more(cas[0], one[0])} than the one stage's 600 for one maneuver"
    if more(cas[1], one[1]) == more(cas[0], one[0]):
        words += " and for 64 at once"
    else:
        words += f" and {more(cas[1], one[1])} for 64 at once"
    assert words in para, words
    # rom.predict from the motion
    pred = [
        re.search(r"rom\.predict of one maneuver: ([0-9.]+) us", (ROOT / "reports" / n).read_text()).group(1)
        for n in ("bench_rollout_cascade.txt", "bench_rollout_stall.txt")
    ]
    assert f"`rom.predict`, {pred[0]} against {pred[1]};" in para
    # the stepper compiled (where it builds) and on NumPy
    assert f"takes {cas[2]} against {one[2]} us" in para
    assert f"on NumPy, without a compiler, {cas[3]} against {one[3]}" in para


def test_stall_physics_is_the_stall_rom_with_the_states_of_a_fitted_b_l_model():
    from rbfnet import config

    stall, phys = config.load(ROOT / "configs" / "stall.yaml"), config.load(ROOT / "configs" / "stall_physics.yaml")
    assert phys["model"]["states"] == "beddoes-leishman-sep-cn" and stall["model"]["states"] is None
    # the nine constants the built-in level calibrated (rbfnet.aero.beddoes.CALIBRATED_M03), fitted
    # here on the training loads
    from rbfnet.aero.beddoes import CALIBRATED_M03

    assert sorted(phys["model"]["states_fit"]) == sorted(CALIBRATED_M03)
    for key in ("training", "condition"):
        assert phys[key] == stall[key], key
    # and anisotropic widths, measured from eight seeds (reports/stall_seeds.md)
    assert phys["model"]["width"] == "dim" and stall["model"]["width"] == "center"
    same = {"states": None, "states_fit": [], "n_centers": stall["model"]["n_centers"], "width": "center"}
    assert {**phys["model"], **same} == stall["model"]
    # and two stages, validated across the stall envelope: its data differ in the validation set alone
    assert {**phys["data"], "validation": stall["data"]["validation"]} == stall["data"]
    assert phys["data"]["validation"][0]["maneuvers"].endswith("stall_validation_wide.yaml")
    assert {**phys["fusion"], "stages": 1} == stall["fusion"] and phys["fusion"]["stages"] == 2


def _peak_angle_deg(spec: str, V: float) -> float:
    """The largest angle theta - atan(h_dot / V) a maneuver reaches (deg), sampled at 4 ms."""
    m = maneuvers.parse(spec).sample(4e-3)
    return float(np.degrees(np.max(m.theta - np.arctan(m.h_dot / V))))


def test_the_wide_validation_set_reaches_as_deep_into_stall_as_the_training_maneuvers():
    from rbfnet import config
    from rbfnet.conditions import Condition

    V = Condition(**config.load(ROOT / "configs" / "stall_physics.yaml")["condition"]).velocity_mps
    train = [_peak_angle_deg(m["spec"], V) for m in _items("stall_training_wide.yaml")]
    narrow = {m["name"]: _peak_angle_deg(m["spec"], V) for m in _items("stall_validation.yaml")}
    wide = {m["name"]: (m["spec"], _peak_angle_deg(m["spec"], V)) for m in _items("stall_validation_wide.yaml")}
    # the wide set holds the narrow one, whose Schroeder sweep and plunge stay below 14 deg while
    # the training maneuvers reach 20 deg
    assert {k: v[1] for k, v in wide.items() if k in narrow} == narrow
    assert sorted(narrow.values())[1] < 14.0 and max(train) > 20.0
    # each kind of the set (pitch, plunge, Schroeder sweep) has a maneuver past 16 deg, the pitch
    # to within a degree of the training maneuvers' deepest angle
    deepest = {}
    for spec, peak in wide.values():
        kind = spec.split(":")[0]
        deepest[kind] = max(deepest.get(kind, -90.0), peak)
    assert set(deepest) == {"harmonic-pitch", "harmonic-plunge", "schroeder-pitch"}
    assert min(deepest.values()) > 16.0 and deepest["harmonic-pitch"] > max(train) - 1.0


def test_stall_physics_centres_are_the_best_on_validation_of_the_states_peers_report():
    text = (ROOT / "configs" / "stall_physics.yaml").read_text()
    comment = re.search(
        r"on validation 2 x ([\d, ]+) centres score ([\d., ]+?),? (?:one fit each )?\(reports/stall_peers_states\.md\)",
        " ".join(ln.strip().lstrip("#").strip() for ln in text.splitlines()),
    )
    assert comment, "the config's comment on its centres"
    sizes = [int(x) for x in comment.group(1).split(",")]
    scores = [x.strip() for x in comment.group(2).split(",")]
    report = (ROOT / "reports" / "stall_peers_states.md").read_text()
    rows = dict(re.findall(r"^\| rbfnet \(2 x (\d+) centres\)(?: \(chosen\))? \| \d+ \| ([\d.]+) \|", report, re.M))
    assert {int(k): v for k, v in rows.items()} == dict(zip(sizes, scores))
    # the best of the sizes that evaluate no more Gaussians a step than configs/stall.yaml (issue 15's
    # prediction speed), two stages each
    from rbfnet import config

    budget = config.load(ROOT / "configs" / "stall.yaml")["model"]["n_centers"]
    eligible = {k: v for k, v in rows.items() if 2 * int(k) <= budget}
    best = min(eligible, key=lambda k: float(eligible[k]))
    phys = config.load(ROOT / "configs" / "stall_physics.yaml")
    k = phys["model"]["n_centers"]
    assert phys["fusion"]["stages"] == 2 and str(k) in eligible
    if k != int(best):
        # another size kept only where the seed study (reports/stall_seeds.md) has the best one as a
        # variant whose mean validation score over the seeds is not lower than the config's, and
        # the comment says so
        seeds = seed_lists((ROOT / "reports" / "stall_seeds.md").read_text())
        mean = lambda label: round(float(np.mean([r[1] for r in seeds[label]])), 6)  # noqa: E731
        variant = f"{best} centres"
        assert variant in seeds and mean(variant) >= mean("the config"), "the seeds do not back the kept size"
        said = (
            f"from the same 8 seeds {best} scored a mean of {mean(variant):g} against {k}'s {mean('the config'):g} "
            f"(variant {variant} of reports/stall_seeds.md)"
        )
        assert said in _comments("stall_physics.yaml")
        assert f"{best} scores lower in one fit by less than the seed moves {k}" in _comments("stall_physics.yaml")
        val = [r[1] for r in seeds["the config"]]
        assert float(eligible[str(k)]) - float(eligible[best]) < max(val) - min(val)
    assert f"| rbfnet (2 x {best} centres) (chosen) |" in report
    assert f"no more than {budget} Gaussians a step" in " ".join(report.split())


def _comments(name: str) -> str:
    """The config ``configs/<name>`` as one line, comment marks dropped (its comments' sentences whole)."""
    return " ".join(ln.strip().lstrip("#").strip() for ln in (ROOT / "configs" / name).read_text().splitlines())


#: a number as the config comments write it
_NUM = r"\d+(?:\.\d+)?"


def _comment_against_seeds(pattern: str, what: str):
    """(match of ``pattern`` in configs/stall_physics.yaml's comments, reports/stall_seeds.md's seed lines)."""
    m = re.search(pattern, _comments("stall_physics.yaml"))
    assert m, f"the config's comment on {what}"
    return m, seed_lists((ROOT / "reports" / "stall_seeds.md").read_text())


def test_stall_physics_widths_are_the_better_of_the_seed_studys_two_on_validation():
    # the config's comment on model.width against reports/stall_seeds.md's seed-by-seed lines: the
    # config (one width per centre and input channel) and its variant with one width per centre
    num = _NUM
    m, seeds = _comment_against_seeds(
        rf"one width per centre on (\d) of (\d) \(mean ({num}) against ({num})\) and held the held-out Cm at "
        rf"({num})-({num}) % against ({num})-({num}) % \(variant one width per centre of reports/stall_seeds\.md\)",
        "its widths",
    )
    seeds = {label: [(r[1], r[4]) for r in seeds[label]] for label in ("the config", "one width per centre")}
    dim, iso = seeds["the config"], seeds["one width per centre"]
    assert len(dim) == len(iso) == int(m.group(2)) == 8
    assert sum(a[0] < b[0] for a, b in zip(dim, iso)) == int(m.group(1))
    val = lambda rows: np.mean([r[0] for r in rows])  # noqa: E731
    assert val(dim) < val(iso), "anisotropic widths are kept for a lower mean validation score"
    assert [float(x) for x in m.group(3, 4)] == [round(val(dim), 6), round(val(iso), 6)]
    spans = [min(r[1] for r in dim), max(r[1] for r in dim), min(r[1] for r in iso), max(r[1] for r in iso)]
    assert [float(x) for x in m.group(5, 6, 7, 8)] == spans


def test_the_stall_studys_vortex_timing_finds_a_known_shift_and_no_shift_in_amplitude_errors():
    # reports/stall.md section 0: around each passage of the truth's vortex the best time shift
    # of the free run (negative: early) and the share of the window's error it removes
    from conftest import load_script

    study = load_script("stall_study")
    dt = 0.004
    t = np.arange(500) * dt
    drop = lambda t: np.tanh((np.mod(t, 0.5) - 0.25) / 0.01)  # noqa: E731 - a stall break every 0.5 s
    tau = np.mod(t, 0.5) / 0.5 * 10.0  # the clock crosses T_vl = 5 at each break
    y = drop(t)[:, None]
    early = study.vortex_timing(y, drop(t + 0.012)[:, None], tau, 5.0, dt)  # 12 ms ahead of the truth
    assert len(early) == 4 and (early["shift_ms"] == -12.0).all()
    np.testing.assert_allclose(early["timing_share"], 1.0, atol=1e-12)
    late = study.vortex_timing(y, drop(t - 0.008)[:, None], tau, 5.0, dt)
    assert (late["shift_ms"] == 8.0).all()
    # an amplitude error only: no shift helps
    scaled = study.vortex_timing(y, 1.1 * y, tau, 5.0, dt)
    assert (scaled["shift_ms"] == 0.0).all() and (scaled["timing_share"] == 0.0).all()


def test_stall_physics_state_model_is_the_best_of_the_seed_studys_three_on_validation():
    # the config's comment on model.states against reports/stall_seeds.md's seed-by-seed lines: the
    # config (f'', tau_v, CN_v, f', CN') and its variants with the first three and the first four
    num = _NUM
    m, seeds = _comment_against_seeds(
        rf"lower on validation than f'', tau_v, CN_v alone on (\d) of (\d) seeds \(mean ({num}) against ({num})\) "
        rf"and than f' without CN' on (\d) of 8 \(mean ({num})\)",
        "its states",
    )
    labels = ("the config", "the states of beddoes-leishman", "the states of beddoes-leishman-sep")
    cfg, three, four = ([r[1] for r in seeds[label]] for label in labels)
    assert len(cfg) == len(three) == len(four) == int(m.group(2)) == 8
    assert sum(a < b for a, b in zip(cfg, three)) == int(m.group(1))
    assert sum(a < b for a, b in zip(cfg, four)) == int(m.group(5))
    val = lambda xs: round(float(np.mean(xs)), 6)  # noqa: E731
    assert val(cfg) < min(val(three), val(four)), "the state model is kept for the lowest mean validation score"
    assert [float(x) for x in m.group(3, 4, 6)] == [val(cfg), val(three), val(four)]


def test_stall_physics_fits_its_state_constants_for_a_lower_validation_score_from_every_seed():
    # the config's comment on model.states_fit against reports/stall_seeds.md's seed-by-seed lines:
    # the config (the nine constants fitted) and its variant with the published table
    num = _NUM
    m, seeds = _comment_against_seeds(
        rf"lower on validation than the published constants on (\d) of (\d) seeds \(mean ({num}) against ({num})\) "
        rf"and held the held-out mean CN at ({num})-({num}) % against ({num})-({num}) %, Cm at ({num})-({num}) % "
        rf"against ({num})-({num}) % \(variant the published constants of reports/stall_seeds\.md\)",
        "its fitted constants",
    )
    fit, table = seeds["the config"], seeds["the published constants"]
    assert len(fit) == len(table) == int(m.group(2)) == 8
    assert sum(a[1] < b[1] for a, b in zip(fit, table)) == int(m.group(1))
    val = lambda rows: round(float(np.mean([r[1] for r in rows])), 6)  # noqa: E731
    assert val(fit) < val(table), "the constants are fitted for a lower mean validation score"
    assert [float(x) for x in m.group(3, 4)] == [val(fit), val(table)]
    span = lambda rows, j: [min(r[j] for r in rows), max(r[j] for r in rows)]  # noqa: E731
    assert [float(x) for x in m.group(5, 6, 7, 8)] == span(fit, 3) + span(table, 3)
    assert [float(x) for x in m.group(9, 10, 11, 12)] == span(fit, 4) + span(table, 4)
