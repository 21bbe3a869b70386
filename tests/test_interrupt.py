"""Nothing lost (issue 6): training runs killed with SIGKILL at random points, or stopped with
Ctrl-C (SIGINT), always leave a ``last.pt`` that loads, and ``--resume`` finishes with the same
final model as an uninterrupted run, to the last bit (same seed, CPU, float64, one thread).

Each run is a real ``rbfnet train`` process. The tests synchronise on what the process has done,
never on elapsed time: they read its ``train.log`` and signal once it reports a chosen epoch (seeded
random points over both phases and the boundary between them), at a random moment (seeded) inside
the epoch or checkpoint write that follows. Every chosen point leaves at least ten epochs to run, so
the signal lands mid-run on a fast machine and on one with every core busy.
"""

from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

import rbfnet
from rbfnet import checkpoint

CFG = {
    "name": "interrupt",
    "seed": 3,
    "data": {
        "dt_s": 2e-3,
        "train": [
            {
                "model": "beddoes-leishman",
                "maneuvers": [
                    "chirp-pitch:alpha0_deg=2,amp_deg=4,f0_hz=1,f1_hz=6,duration_s=1.0",
                    "chirp-plunge:amp_m=0.3,f0_hz=1,f1_hz=6,duration_s=1.0",
                ],
            }
        ],
        "validation": [
            {
                "model": "beddoes-leishman",
                "maneuvers": [{"name": "v", "spec": "harmonic-pitch:amp_deg=3,freq_hz=2,duration_s=0.5"}],
            }
        ],
    },
    "model": {"n_lags": 2, "n_centers": 12},
    # a checkpoint every epoch, about 0.1 s an epoch: a kill can land between any two of them
    "training": {
        "validate_every": 1,
        "patience": 100,
        "phases": [
            {"kind": "teacher", "epochs": 25},
            {
                "kind": "free",
                "optimizer": "adam",
                "lr": 3.0e-3,
                "epochs": 25,
                "horizons": [16, 64],
                "windows": 16,
                "steps_per_epoch": 3,
            },
        ],
    },
    "tracking": {"tensorboard": True},
}
SPEC = "harmonic-pitch:amp_deg=3,freq_hz=3,duration_s=0.5"
# epochs before each phase, counted over the run (the phases' kinds are distinct)
PHASES = CFG["training"]["phases"]
OFFSET = {p["kind"]: sum(q["epochs"] for q in PHASES[:i]) for i, p in enumerate(PHASES)}
TOTAL = sum(p["epochs"] for p in PHASES)
EPOCH_LINE = re.compile(r"  (\w+) epoch (\d+)/\d+: validation score")
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def _default_sigint() -> None:
    # as a shell starts a foreground job: Ctrl-C at its default, so that Python turns it into
    # KeyboardInterrupt. A suite run in the background (`pytest &`, nohup) inherits SIGINT ignored,
    # and a child that ignores it finishes its run with exit 0
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(config: Path, out: Path, resume: bool) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "rbfnet.cli", "train", "--config", str(config), "--out", str(out), "--quiet"]
    return subprocess.Popen(
        cmd + (["--resume"] if resume else []),
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,
    )


def _epochs_done(log: Path, since: int) -> int:
    """The run's progress (epochs done over all phases) by the last epoch line written to ``log``
    after byte ``since`` (what this process wrote; a resumed run appends to the killed run's log)."""
    if not log.is_file():
        return 0
    with open(log, "rb") as f:
        f.seek(since)
        text = f.read().decode(errors="replace")
    done = 0
    for m in EPOCH_LINE.finditer(text):
        done = OFFSET[m[1]] + int(m[2])
    return done


def _wait_for_epoch(log: Path, since: int, epoch: int, proc: subprocess.Popen, timeout: float = 300.0) -> None:
    """Return once the process has logged epoch ``epoch`` (counted over all phases) or later."""
    t0 = time.time()
    while _epochs_done(log, since) < epoch:
        assert proc.poll() is None, f"the run ended (exit {proc.returncode}) before epoch {epoch}: {proc.stderr.read()}"
        if time.time() - t0 > timeout:
            raise TimeoutError(f"epoch {epoch} not reached in {timeout} s")
        time.sleep(0.01)


def _log_size(out: Path) -> int:
    log = out / "train.log"
    return log.stat().st_size if log.is_file() else 0


def _weights(path: Path) -> dict:
    return torch.load(path, weights_only=True)["net"]["state"]


def _assert_same_model(a: Path, b: Path) -> None:
    wa, wb = _weights(a), _weights(b)
    assert wa.keys() == wb.keys()
    for k in wa:
        assert torch.equal(wa[k], wb[k]), f"{k} differs"
    pa = rbfnet.load(a).predict(SPEC, warn=False)[["CN", "Cm"]].to_numpy()
    pb = rbfnet.load(b).predict(SPEC, warn=False)[["CN", "Cm"]].to_numpy()
    np.testing.assert_array_equal(pa, pb)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("interrupt")
    config = tmp / "run.yaml"
    # one shared cache: every run reads the same simulated histories
    config.write_text(yaml.safe_dump({**CFG, "data": {**CFG["data"], "cache_dir": str(tmp / "cache")}}))
    ref = tmp / "reference"
    proc = _start(config, ref, resume=False)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return config, ref


def test_sigkill_at_random_points_then_resume_gives_the_same_model(setup, tmp_path):
    config, ref = setup
    out = tmp_path / "killed"
    rng = random.Random(20261212)
    # four kill points: in the teacher phase, late in it, at the boundary between the phases (after
    # the teacher's last epoch or the free phase's first), in the free phase at least ten epochs before the end
    edge = OFFSET["free"]
    points = [
        rng.randint(1, 9),
        rng.randint(10, edge - 1),
        rng.randint(edge, edge + 1),
        rng.randint(edge + 2, TOTAL - 10),
    ]
    kills, loaded = 0, 0
    resume = False
    last = out / "last.pt"
    for point in points:
        since = _log_size(out)
        proc = _start(config, out, resume)
        _wait_for_epoch(out / "train.log", since, point, proc)
        time.sleep(rng.uniform(0.0, 0.05))  # somewhere in the next epoch or its checkpoint write
        assert proc.poll() is None, f"the run ended before its kill after epoch {point}"
        proc.send_signal(signal.SIGKILL)
        kills += 1
        proc.wait(timeout=60)
        # whatever the moment of the kill, last.pt is a whole checkpoint
        d = checkpoint.read(last)
        assert "training" in d
        rbfnet.load(last)
        loaded += 1
        resume = True
    assert kills == len(points)
    proc = _start(config, out, resume=True)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    _assert_same_model(out / "best.pt", ref / "best.pt")
    _assert_same_model(out / "last.pt", ref / "last.pt")
    assert not list(out.rglob("*.tmp")), "a killed write left a temp file behind after the resume"
    assert loaded == kills


def test_ctrl_c_saves_last_pt_and_the_printed_resume_command_finishes_the_run(setup, tmp_path):
    config, ref = setup
    out = tmp_path / "interrupted"
    proc = _start(config, out, resume=False)
    # inside training: the log reports the first epoch, 49 epochs are left (seconds, more on a busy machine)
    _wait_for_epoch(out / "train.log", 0, 1, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    # 130, or killed by SIGINT (what a shell reports as 130 too): CPython re-raises SIGINT at exit
    # when the interrupt passed through C code that ran Python (pythonrun's unhandled-interrupt flag)
    assert proc.returncode in (130, -signal.SIGINT), err
    assert "Traceback" not in err
    assert "interrupted" in err and "--resume" in err
    checkpoint.read(out / "last.pt")
    log = (out / "train.log").read_text().splitlines()
    assert "interrupted: " in log[-1] and "continue with --resume" in log[-1]
    # the command it prints continues from the run folder's own config
    cmd = next(line.strip() for line in err.splitlines() if line.strip().startswith("rbfnet train --config"))
    args = cmd.split()[2:] + ["--quiet"]
    proc = subprocess.run(
        [sys.executable, "-m", "rbfnet.cli", "train", *args], env=ENV, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    _assert_same_model(out / "best.pt", ref / "best.pt")
