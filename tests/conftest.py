"""Shared fixtures: fixed seeds and dtype, paths to the shipped measurements."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def load_script(name: str):
    """``scripts/<name>.py`` as a module (the scripts are not a package), registered under its name
    so that what it imports of itself resolves to the same module."""
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(name, mod)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(autouse=True)
def _seeds():
    random.seed(0)
    np.random.seed(0)
    try:
        import torch
    except ImportError:  # pragma: no cover
        yield
        return
    torch.manual_seed(0)
    old = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    yield
    torch.set_default_dtype(old)


@pytest.fixture
def m03():
    from rbfnet.conditions import Condition

    return Condition(mach=0.3)


def revalidate_best(run_dir: Path) -> float:
    """The validation score of ``run_dir/best.pt``, computed again from the run's config and data
    alone: each validation maneuver free-run from steady flow with its initial loads, the score the
    mean over maneuvers and channels of RMSE / training envelope (max - min over the training
    histories). Then the score must be the one the run logged for its kept model: the best of the
    TensorBoard ``val/score`` series, the last improvement (``*``) in ``train.log`` and the
    summary's "kept model" line."""
    import re

    from rbfnet import checkpoint, config, training
    from rbfnet.conditions import Condition
    from rbfnet.data.source import load_sources
    from rbfnet.tracking import read_scalars

    cfg = config.load(run_dir / "config.yaml")
    rom = checkpoint.load(run_dir / "best.pt")
    cond, dt, cache = Condition(**cfg["condition"]), float(cfg["data"]["dt_s"]), cfg["data"]["cache_dir"]
    train_h = load_sources(cfg["data"]["train"], cond, dt, cache)
    val_h = load_sources(cfg["data"]["validation"], cond, dt, cache)
    seqs = training.prepare(val_h, rom.inputs, rom.with_mach, rom.outputs, cond)
    preds = rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y], check=False)
    ratios = []
    for o in rom.outputs:
        env = max(h.frame[o].max() for h in train_h) - min(h.frame[o].min() for h in train_h)
        assert env == pytest.approx(rom.envelope[o], rel=1e-12), (o, env, rom.envelope)
        for p, y in zip(preds, seqs.y):
            j = rom.outputs.index(o)
            ratios.append(np.sqrt(np.mean((p[:, j] - y[:, j]) ** 2)) / env)
    score = float(np.mean(ratios))
    log = (run_dir / "train.log").read_text()
    logged = re.findall(r"validation score (\S+) \(.*\)( \*)?$", log, flags=re.M)
    assert logged, "no validation in train.log"
    assert [v for v, star in logged if star][-1] == f"{score:.4g}", (score, logged)
    assert f"kept model (best validation score {score:.4g})" in log
    tb = read_scalars(run_dir).get("val/score") if (run_dir / "tb").is_dir() else None
    if tb:  # float32-rounded
        assert min(v for _, v in tb) == pytest.approx(score, rel=1e-6), (score, tb)
    return score


def seed_lists(report: str) -> dict[str, list[tuple[int, float, float, float, float]]]:
    """reports/stall_seeds.md's seed-by-seed lines: label -> [(seed, validation, training Cm %,
    held-out CN %, held-out Cm %)]."""
    import re

    num = r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"
    out = {}
    for label, rest in re.findall(r"^- ([^:]+): (seed .*)$", report, flags=re.M):
        out[label] = [
            (int(a), float(b), float(c), float(d), float(e))
            for a, b, c, d, e in re.findall(rf"seed (\d+) ({num}), ({num}) %, ({num}) % / ({num}) %", rest)
        ]
    return out


def small_config(
    tmp: Path,
    train: list,
    val: list,
    level: str = "indicial",
    secondary=None,
    strategy: str = "inputs",
    dt_s: float = 4e-3,
    epochs: int = 3,
    **model,
) -> dict:
    """A resolved config of a small ROM (3 lags, 8 centres unless ``model`` says otherwise, a short
    teacher phase) on ``level``'s simulations of the ``train`` and ``val`` maneuvers, cached in tmp."""
    from rbfnet import config

    return config.resolve(
        {
            "name": "x",
            "data": {
                "dt_s": dt_s,
                "cache_dir": str(tmp / "cache"),
                "train": [{"model": level, "maneuvers": train}],
                "validation": [{"model": level, "maneuvers": val}],
            },
            "model": {"n_lags": 3, "n_centers": 8, **model},
            "training": {"phases": [{"kind": "teacher", "epochs": epochs}]},
            "fusion": {"secondary": secondary, "strategy": strategy},
            "tracking": {"tensorboard": False},
        }
    )


def free_run(start, step, M):
    """A free run through an exported step: ``start(M[:, 0]) -> (loads, state)``, then
    ``step(M[:, k], state)`` for k = 1 ...; M (B, T, motion) -> loads (B, T, p)."""
    import numpy as np

    y, state = start(M[:, 0])
    out = [y]
    for k in range(1, M.shape[1]):
        y, state = step(M[:, k], state)
        out.append(y)
    return np.stack([np.asarray(o) for o in out], axis=1)


def openfoam_or_skip():
    """OpenFOAM's bashrc, or skip the test; where ``RBFNET_REQUIRE_OPENFOAM=1`` (CI installs Debian's
    ``openfoam`` package and sets it) a missing installation fails instead."""
    import os

    from rbfnet.aero import openfoam as of

    try:
        return of.bashrc()
    except of.OpenFOAMMissing as exc:
        if os.environ.get("RBFNET_REQUIRE_OPENFOAM") == "1":
            pytest.fail(f"RBFNET_REQUIRE_OPENFOAM=1 but {exc}")
        pytest.skip(str(exc))


def solvers_under(folder: Path) -> list[int]:
    """PIDs of OpenFOAM solver processes whose working folder lies under ``folder`` (from /proc)."""
    import os

    out = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            comm = Path(f"/proc/{pid}/comm").read_text().strip()
            cwd = os.path.realpath(f"/proc/{pid}/cwd")
        except OSError:
            continue
        if comm in ("pimpleFoam", "simpleFoam") and cwd.startswith(str(folder.resolve())):
            out.append(int(pid))
    return out


def signal_simulate_once_its_solver_runs(tmp_path: Path, sig, extra: tuple[str, ...] = ()) -> None:
    """Start `rbfnet simulate --model openfoam-euler` on a maneuver of minutes (plus ``extra``
    arguments), send it ``sig`` once its solver's process exists (synchronised on that, never on
    elapsed time), and check that the command fails, that no solver outlives it, and that it
    wrote nothing."""
    import os
    import signal
    import subprocess
    import sys
    import time

    cache = tmp_path / "cache"
    spec = "harmonic-pitch:amp_deg=2,k=0.1,cycles=3"  # minutes of solver time: it is stopped long before
    argv = [sys.executable, "-c", "import sys; from rbfnet.cli import main; sys.exit(main())"]
    argv += ["simulate", "--model", "openfoam-euler", "--mach", "0.3", "--maneuver", spec, *extra]
    argv += ["--cache", str(cache), "--out", str(tmp_path / "out"), "--quiet"]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        while not solvers_under(cache):
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the solver never started"
            time.sleep(0.2)
        proc.send_signal(sig)
        assert proc.wait(timeout=60) != 0
        deadline = time.monotonic() + 30
        while solvers_under(cache) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not solvers_under(cache), f"{signal.Signals(sig).name}: a solver outlived rbfnet simulate"
        assert not (tmp_path / "out").exists()
    finally:
        if proc.poll() is None:
            proc.kill()
        for pid in solvers_under(cache):
            os.kill(pid, signal.SIGKILL)
