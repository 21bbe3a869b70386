"""The main job: the quickstart ROM, trained as `python train.py` trains it, meets its acceptance.

Trains configs/quickstart.yaml (the paper's six chirps of the viscous level; about half a minute)
and checks it against the paper's RMSE table on the paper's four test motions, and against the
1 % envelope criterion on motions it never saw (Schroeder, spiral, doublet, step, ramp, other
harmonics, pitch + plunge).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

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
    # the kept model is never worse than what came before it
    kept = [p["best_score"] for p in res.phase_scores]
    assert kept == sorted(kept, reverse=True)
    # (its training time, about 27 s on 2 cores, is measured by scripts/ablation.py, not asserted here)
