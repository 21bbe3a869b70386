"""The main job: the quickstart ROM, trained as `python train.py` trains it, meets its acceptance.

Trains configs/quickstart.yaml (the paper's six chirps of the viscous level; about half a minute)
and checks it against the paper's RMSE table on the paper's four test motions, against the numbers
the README's results table claims for it (within a factor CLAIM_FACTOR either way: the paper's table
alone leaves 6-880 times headroom, so a real regression would pass it), and against the 1 % envelope
criterion on motions it never saw (Schroeder, spiral, doublet, step, ramp, other harmonics,
pitch + plunge).
"""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest
from conftest import revalidate_best

from rbfnet import config, evaluation, training
from rbfnet.data.source import load_sources

ROOT = Path(__file__).resolve().parents[1]
#: Ghoreyshi et al. (2013), §4.2: RMSE of CN and Cm on the test motions
PAPER = {
    "plunge_1hz": (0.0027, 0.0045),
    "ramp_10dps": (0.004, 0.0045),
    "pitch_0p5hz": (0.0069, 0.0042),
    "pitch_2p5hz": (0.012, 0.0159),
}
#: the README's results table: its row labels, the test motions they are
README_ROWS = {
    "plunge 1 Hz": "plunge_1hz",
    "ramp 10 °/s": "ramp_10dps",
    "pitch 0.5 Hz": "pitch_0p5hz",
    "pitch 2.5 Hz": "pitch_2p5hz",
}
#: how far the measured RMSE may lie from the README's, either way. The kept model's test errors
#: vary between machines (other floating-point paths can keep another epoch's model): against the
#: table of another machine's run a run here measured 0.72-1.14 times its numbers; a regression
#: that doubles an error fails.
CLAIM_FACTOR = 1.5


@pytest.fixture(scope="module")
def quickstart(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("qs")
    cfg = config.load(ROOT / "configs" / "quickstart.yaml", [f"data.cache_dir={tmp / 'cache'}"])
    res = training.train(cfg, tmp / "run", quiet=True)
    return tmp, res


def test_quickstart_beats_every_row_of_the_papers_table(quickstart):
    tmp, _ = quickstart
    table = pd.read_csv(tmp / "run" / "summary.csv")
    assert set(table.maneuver) == set(PAPER)
    for row in table.itertuples():
        cn, cm = PAPER[row.maneuver]
        assert row.rmse < (cn if row.channel == "CN" else cm), (row.maneuver, row.channel, row.rmse)


def readme_claims() -> dict[tuple[str, str], float]:
    """(test motion, channel) -> RMSE from the README's results table (the rbfnet columns)."""
    lines = (ROOT / "README.md").read_text().splitlines()
    (head,) = [i for i, line in enumerate(lines) if line.startswith("| test motion |") and "rbfnet CN" in line]
    cols = [c.strip() for c in lines[head].strip("|").split("|")]
    out = {}
    for line in lines[head + 2 :]:
        if not line.startswith("|"):
            break
        cells = dict(zip(cols, (c.strip() for c in line.strip("|").split("|"))))
        (name,) = [m for label, m in README_ROWS.items() if re.match(re.escape(label) + r"\b", cells["test motion"])]
        out[name, "CN"], out[name, "Cm"] = float(cells["rbfnet CN"]), float(cells["rbfnet Cm"])
    return out


def test_quickstart_measures_what_the_readme_claims(quickstart):
    tmp, _ = quickstart
    claims = readme_claims()
    assert {m for m, _ in claims} == set(PAPER)
    table = pd.read_csv(tmp / "run" / "summary.csv")
    off = {}
    for row in table.itertuples():
        off[row.maneuver, row.channel] = row.rmse / claims[row.maneuver, row.channel]
    bad = {k: round(v, 2) for k, v in off.items() if not 1 / CLAIM_FACTOR <= v <= CLAIM_FACTOR}
    assert not bad, f"measured / README RMSE outside 1/{CLAIM_FACTOR}-{CLAIM_FACTOR}: {bad}"


def test_quickstart_generalises_to_motions_it_never_saw(quickstart):
    tmp, res = quickstart
    rom = res.rom
    hists = load_sources(
        [{"model": "beddoes-leishman", "maneuvers": str(ROOT / "configs" / "maneuvers" / "generalisation.yaml")}],
        rom.condition,
        rom.dt_s,
        tmp / "cache",
    )
    assert len(hists) == 8
    df, _ = evaluation.evaluate(rom, hists)
    worst = df.sort_values("nrmse_envelope").iloc[-1]
    assert df.nrmse_envelope.max() <= 0.01, (worst.maneuver, worst.channel, worst.nrmse_envelope)


def test_quickstart_run_folder_and_kept_model(quickstart):
    tmp, res = quickstart
    run = tmp / "run"
    assert (run / "best.pt").is_file() and (run / "tb").is_dir()
    # best.pt validated again from scratch gives the best score the run logged, and the one it returned
    assert revalidate_best(run) == pytest.approx(res.best_score, rel=1e-12)
    # (its training time, about 27 s on 2 cores, is measured by scripts/ablation.py, not asserted here)
