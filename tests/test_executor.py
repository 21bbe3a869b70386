"""The executors (rbfnet.executor): every item's outcome in order, failures that do not stop the
others, an interrupted campaign stopped where its tasks run, a killed Dask worker's task run again.

The Dask tests run a ``distributed.LocalCluster`` of worker processes on 127.0.0.1. Every wait is
on what the tasks did (marker files), with a deadline, never on elapsed time alone.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import pytest

from rbfnet import config, executor

distributed = pytest.importorskip("distributed")
import cloudpickle  # noqa: E402  (distributed's own dependency)

# the tasks below are this module's functions: the spawned workers cannot import a test module,
# so they travel by value
cloudpickle.register_pickle_by_value(sys.modules[__name__])

DEADLINE_S = 120.0


def _until(cond, what: str, deadline_s: float = DEADLINE_S) -> None:
    end = time.monotonic() + deadline_s
    while not cond():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.05)


def square_or_fail(item):
    folder, x = item
    (Path(folder) / f"ran-{x}").write_text(str(os.getpid()))
    if x == 2:
        raise ValueError(f"item {x} is bad")
    return x * x


def wait_for_stop(item):
    """Runs until ``stop`` leaves its file (at most DEADLINE_S), then says it was stopped."""
    folder, x = item
    folder = Path(folder)
    (folder / f"started-{x}").write_text(str(os.getpid()))
    end = time.monotonic() + DEADLINE_S
    while not list(folder.glob(f"stop-{x}-*")):
        if time.monotonic() > end:
            return "never stopped"
        time.sleep(0.05)
    (folder / f"ended-{x}").write_text("")
    return "stopped"


def stop_marker(items):
    for folder, x in items:
        (Path(folder) / f"stop-{x}-{os.getpid()}").write_text("")


def die_once(item):
    """Item 0's first attempt records its worker's pid and waits to be killed; a later one, and
    every other item, returns at once."""
    folder, x = item
    folder = Path(folder)
    earlier = sorted(folder.glob(f"attempt-{x}-*"))
    (folder / f"attempt-{x}-{os.getpid()}").write_text("")
    if x == 0 and not earlier:
        end = time.monotonic() + DEADLINE_S
        while time.monotonic() < end:  # killed long before this
            time.sleep(0.05)
        return "not killed"
    return x + 100


@pytest.fixture(params=["local", "dask"])
def ex(request):
    return executor.get(request.param, jobs=2)


def test_every_item_runs_and_each_outcome_comes_back_in_order(ex, tmp_path):
    items = [(str(tmp_path), x) for x in range(5)]
    out = ex.map(square_or_fail, items, label=lambda it: f"item{it[1]}")
    assert [o for i, o in enumerate(out) if i != 2] == [0, 1, 9, 16]
    assert isinstance(out[2], ValueError) and "item 2 is bad" in str(out[2])
    assert sorted(p.name for p in tmp_path.glob("ran-*")) == [f"ran-{x}" for x in range(5)]  # the others ran
    pids = {(tmp_path / f"ran-{x}").read_text() for x in range(5)}
    assert (pids == {str(os.getpid())}) == (ex.name == "local")  # threads here, or worker processes


def test_an_interrupted_campaign_is_stopped_where_its_tasks_run(ex, tmp_path):
    items = [(str(tmp_path), x) for x in range(2)]

    def poll():  # the caller's Ctrl-C, once both tasks run
        if all((tmp_path / f"started-{x}").exists() for x in range(2)):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ex.map(wait_for_stop, items, poll=poll, stop=stop_marker)
    # stop ran where the tasks ran (this process, or the workers), and the tasks ended on it
    stoppers = {p.name.rsplit("-", 1)[1] for p in tmp_path.glob("stop-*")}
    runners = {(tmp_path / f"started-{x}").read_text() for x in range(2)}
    assert runners <= stoppers
    _until(lambda: all((tmp_path / f"ended-{x}").exists() for x in range(2)), "the tasks to end")


def test_a_task_whose_worker_is_killed_runs_again_on_another(tmp_path):
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        ex = executor.Dask(cluster.scheduler_address)
        items = [(str(tmp_path), 0), (str(tmp_path), 1)]
        killed = []

        def poll():  # SIGKILL to the worker process running item 0's first attempt
            first = sorted(tmp_path.glob("attempt-0-*"))
            if first and not killed:
                pid = int(first[0].name.rsplit("-", 1)[1])
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        out = ex.map(die_once, items, poll=poll)
    assert killed and out == [100, 101]
    attempts = sorted(tmp_path.glob("attempt-0-*"))
    assert len(attempts) == 2 and str(killed[0]) in {p.name.rsplit("-", 1)[1] for p in attempts}


def test_bad_executor_settings_get_one_clear_error():
    with pytest.raises(executor.ExecutorError, match="did you mean 'dask'"):
        executor.get("dusk")
    with pytest.raises(executor.ExecutorError, match="jobs must be >= 1"):
        executor.Local(0)
    with pytest.raises(executor.ExecutorError, match="address needs kind dask"):
        executor.from_config({"kind": "local", "address": "tcp://head:8786"})
    with pytest.raises(executor.ExecutorError, match="unknown key"):
        executor.from_config({"kind": "dask", "workers": 4})
    with pytest.raises(executor.ExecutorError, match="no scheduler at tcp://127.0.0.1:9"):
        executor.Dask("tcp://127.0.0.1:9", timeout_s=2).map(square_or_fail, [("x", 0)])
    assert executor.Local(3).map(square_or_fail, []) == []


def test_the_config_names_the_executor_and_refuses_bad_ones():
    cfg = config.resolve({"data": {"executor": {"kind": "dask", "address": "tcp://head:8786"}}})
    ex = executor.from_config(cfg["data"]["executor"])
    assert isinstance(ex, executor.Dask) and ex.address == "tcp://head:8786"
    assert isinstance(executor.from_config(config.resolve({})["data"]["executor"]), executor.Local)
    with pytest.raises(config.ConfigError, match="data.executor.kind must be one of"):
        config.resolve({"data": {"executor": {"kind": "slurm"}}})
    with pytest.raises(config.ConfigError, match="with kind dask"):
        config.resolve({"data": {"executor": {"address": "tcp://head:8786"}}})
    with pytest.raises(config.ConfigError, match="jobs must be >= 1"):
        config.resolve({"data": {"executor": {"jobs": 0}}})
    src = {"model": "indicial", "maneuvers": ["harmonic-pitch:amp_deg=1,k=0.1,cycles=1"], "ranks": 0}
    with pytest.raises(config.ConfigError, match="ranks must be a positive integer"):
        config.resolve({"data": {"train": [src]}})


def test_ranks_on_a_built_in_level_is_refused_by_name(m03):
    from rbfnet.data.source import load_sources

    src = {"model": "indicial", "maneuvers": ["harmonic-pitch:amp_deg=1,k=0.1,cycles=1"], "ranks": 2}
    with pytest.raises(config.ConfigError, match=r"data.train\[0\]: ranks is for the CFD levels"):
        load_sources([src], m03, 1e-3, where="data.train")


def test_the_cli_refuses_executor_options_where_they_mean_nothing(tmp_path, capsys):
    from rbfnet.cli import main

    spec = "harmonic-pitch:amp_deg=1,k=0.1,cycles=1"
    base = ["simulate", "--model", "indicial", "--mach", "0.3", "--maneuver", spec, "--out", str(tmp_path / "o")]
    assert main(base + ["--executor", "dask"]) == 2
    assert "for the CFD levels" in capsys.readouterr().err
    assert main(base + ["--model", "openfoam-euler", "--executor", "local", "--scheduler", "tcp://h:1"]) == 2
    assert "needs --executor dask" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("kind, directive", [("slurm", "#SBATCH -t 02:30:00"), ("pbs", "walltime=02:30:00")])
def test_the_batch_cluster_recipe_writes_one_single_threaded_worker_per_job(kind, directive, capsys):
    """scripts/dask_cluster.py --dry-run: the job script dask-jobqueue would submit."""
    pytest.importorskip("dask_jobqueue")
    from conftest import load_script

    mod = load_script("dask_cluster")
    argv = ["--kind", kind, "--walltime", "02:30:00", "--queue", "cfd", "--host", "127.0.0.1", "--dry-run"]
    assert mod.main(argv + ["--prologue", "module load openfoam"]) == 0
    script = capsys.readouterr().out
    assert directive in script and "module load openfoam" in script
    assert "--nthreads 1" in script and "tcp://127.0.0.1:" in script
    assert script.index("module load openfoam") < script.index("dask_worker")  # the prologue first


def test_train_takes_the_executor_from_the_command_line(capsys):
    from rbfnet.cli import main

    assert main(["train", "--print-config", "--scheduler", "tcp://head:8786"]) == 0
    cfg = config.parse_yaml(capsys.readouterr().out)
    assert cfg["data"]["executor"] == {"kind": "dask", "address": "tcp://head:8786", "jobs": 1}
    assert main(["train", "--print-config", "--executor", "local", "--scheduler", "tcp://head:8786"]) == 2
    assert "needs --executor dask" in capsys.readouterr().err


def test_a_cluster_without_workers_says_so_and_the_tasks_run_once_one_connects(tmp_path, capsys):
    with distributed.LocalCluster(
        n_workers=0, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        ex = executor.Dask(cluster.scheduler_address)
        scaled = []

        def poll():  # a worker joins once the caller has said that none is there
            if "no worker is connected" in capsys.readouterr().err and not scaled:
                cluster.scale(1)
                scaled.append(True)

        out = ex.map(square_or_fail, [(str(tmp_path), 3)], poll=poll)
    assert scaled and out == [9]
