"""CFD campaigns on a Dask cluster (issue 18): the ``dask`` executor gives the ``local`` loads, a
worker killed mid-case leaves the campaign to finish with the same loads, a case that fails is
reported by name with its log while the others finish, and Ctrl-C on the caller leaves no solver.

The cluster is a ``distributed.LocalCluster`` of worker processes on 127.0.0.1; the cases are short
inviscid runs on a coarse mesh. Every wait is on what a solver did (its processes, its writes),
with a deadline, never on elapsed time alone.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import openfoam_or_skip, signal_simulate_once_its_solver_runs, solvers_under

from rbfnet import aero, config, executor
from rbfnet import maneuvers as mv
from rbfnet.aero import openfoam as of
from rbfnet.aero.ogrid import OGrid
from rbfnet.conditions import Condition
from rbfnet.maneuvers import Kinematics

distributed = pytest.importorskip("distributed")

COARSE = OGrid(n_around=80, n_radial=30, first_cell=1e-3, radius=15.0)
SETTINGS = of.Settings(spinup_cv=0.0, write_cv=0.4)  # a write every 10 steps
COND = Condition(mach=0.3)
TC = COND.chord_m / COND.velocity_mps


def _motions(cvs: list[float]):
    """Pitching at k = 0.1, 0.2, ... for cvs[i] convective times each (25 steps a c/V)."""
    return [
        mv.parse(f"harmonic-pitch:alpha0_deg=2,amp_deg=2,k={0.1 * (i + 1):.1f},duration_s={cv * TC:.8f}", COND).sample(
            0.04 * TC, name=f"k{i + 1}"
        )
        for i, cv in enumerate(cvs)
    ]


def _level(cache: Path, ex: executor.Executor | None = None):
    return aero.get("openfoam-euler", grid=COARSE, settings=SETTINGS, cache_dir=str(cache), progress=False, executor=ex)


def _cluster(n: int = 2):
    return distributed.LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )


def _ancestor_in(pid: int, pids: set[int]) -> int | None:
    """The first process above ``pid`` (its parent, grandparent, ...) that is one of ``pids``."""
    while pid > 1:
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            return None
        pid = int(stat.rsplit(")", 1)[1].split()[1])  # field 4, after the command in parentheses
        if pid in pids:
            return pid
    return None


def test_a_campaign_on_dask_gives_the_loads_and_cpu_accounting_of_local(tmp_path):
    openfoam_or_skip()
    ms = _motions([1.6, 1.6])
    here = _level(tmp_path / "local", executor.Local(2))
    ref = here.simulate(ms, COND)
    there = _level(tmp_path / "dask", executor.Dask(jobs=2))
    got = there.simulate(ms, COND)
    # the same solver on the same case: the same numbers, to the last digit the solver writes
    np.testing.assert_allclose(got.CN, ref.CN, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.Cm, ref.Cm, rtol=0, atol=1e-12)
    # the same cache keys (folder names) and DONE files, read back on the caller
    assert sorted(there.cpu_s) == sorted(here.cpu_s) and all(v > 0 for v in there.cpu_s.values())
    for name in there.cpu_s:
        done = json.loads((tmp_path / "dask" / "openfoam" / name / "DONE").read_text())
        assert done["cpu_s"] == there.cpu_s[name] and done["runs"] == 1


def test_a_worker_killed_mid_case_leaves_the_campaign_to_finish_with_the_same_loads(tmp_path):
    """SIGKILL to the worker process running a case, after the case's first write: the scheduler
    runs the task again on a worker, the case continues from its last write (its killed solver
    gone first: Allrun's lock), and the loads are those of an uninterrupted run."""
    openfoam_or_skip()
    ms = _motions([6.0, 1.6])  # 150 steps: seconds of solver time, still running when killed at step 10
    cache = tmp_path / "dask"
    with _cluster(2) as cluster, distributed.Client(cluster) as client:
        workers = set(client.run(os.getpid).values())
        level = _level(cache, executor.Dask(cluster.scheduler_address))
        result: dict = {}

        def campaign():
            try:
                result["loads"] = level.simulate(ms, COND)
            except BaseException as exc:  # noqa: BLE001 (reported below)
                result["error"] = exc

        thread = threading.Thread(target=campaign)
        thread.start()
        killed = None
        deadline = time.monotonic() + 240
        while killed is None:
            assert thread.is_alive(), f"the campaign ended before a worker was killed: {result}"
            assert time.monotonic() < deadline, "no solver with a write to kill"
            for pid in solvers_under(cache):
                case = Path(os.path.realpath(f"/proc/{pid}/cwd"))
                written = [d for d in case.iterdir() if d.is_dir() and d.name[0].isdigit() and d.name != "0"]
                if case.name.startswith("openfoam-euler-k1-") and written:
                    killed = _ancestor_in(pid, workers)
                    assert killed is not None, "the solver's worker process was not found"
                    os.kill(killed, signal.SIGKILL)
                    break
            time.sleep(0.05)
        thread.join(timeout=300)
        assert not thread.is_alive(), "the campaign did not finish"
    assert "error" not in result, result.get("error")
    ref = _level(tmp_path / "local").simulate(ms, COND)
    np.testing.assert_allclose(result["loads"].CN, ref.CN, atol=1e-6)
    np.testing.assert_allclose(result["loads"].Cm, ref.Cm, atol=1e-6)
    (case,) = (cache / "openfoam").glob("openfoam-euler-k1-*")
    t = of.read_case(case).frame["t_s"].to_numpy()
    assert np.all(np.diff(t) > 0) and len(t) == 150  # the restart blocks merge: each step once
    assert (case / "log.pimpleFoam").read_text().count("Starting time loop") == 2  # killed, then continued
    assert not solvers_under(cache)


def test_a_failed_case_is_reported_by_name_with_its_log_and_the_others_finish(tmp_path):
    openfoam_or_skip()
    good, bad = _motions([1.6, 1.6])
    level = _level(tmp_path, executor.Dask(jobs=2))
    # the bad case's folder written ahead, its solver settings broken: pimpleFoam stops at once
    folder = level.case_dir(Kinematics.stack([bad]), 0, COND)
    of._fresh(folder, of.plan(bad, COND, "euler", COARSE, SETTINGS))
    sol = folder / "system" / "fvSolution"
    sol.write_text(sol.read_text().replace("PIMPLE\n", "PIMPEL\n"))
    with pytest.raises(of.OpenFOAMFailed) as info:
        level.simulate([good, bad], COND)
    msg = str(info.value)
    assert "1 of 2 case(s) failed" in msg and folder.name in msg and "PIMPLE" in msg  # the log's tail
    (done,) = [f for f in (tmp_path / "openfoam").iterdir() if of.finished(f)]
    assert done.name.startswith("openfoam-euler-k1-")


def test_ctrl_c_on_the_caller_cancels_the_campaign_and_leaves_no_solver(tmp_path):
    openfoam_or_skip()
    with _cluster(2) as cluster:
        extra = ("--executor", "dask", "--scheduler", cluster.scheduler_address)
        signal_simulate_once_its_solver_runs(tmp_path, signal.SIGINT, extra)


def test_a_config_hands_its_executor_case_folder_and_ranks_to_the_cfd_level(tmp_path, monkeypatch):
    """config -> data.source -> the level: what `python train.py` runs its CFD cases with."""
    from rbfnet.data import source

    seen = {}

    class Spy(of.OpenFOAMEuler):
        def run_campaign(self, batches):
            n = sum(len(ms) for ms, _, _ in batches)
            seen.update(executor=self.executor, cache=self.cache_dir, ranks=self.ranks, n=n)
            raise RuntimeError("stop here")

    monkeypatch.setitem(aero.REGISTRY, "openfoam-euler", Spy)
    cfg = config.resolve(
        {
            "data": {
                "executor": {"kind": "dask", "address": "tcp://head:8786"},
                "case_dir": str(tmp_path / "cases"),
                "train": [
                    {
                        "model": "openfoam-euler",
                        "ranks": 4,
                        "maneuvers": [
                            "harmonic-pitch:amp_deg=1,k=0.1,cycles=1",
                            "harmonic-pitch:amp_deg=1,k=0.2,cycles=1",
                        ],
                    }
                ],
            }
        }
    )
    cfd = {"executor": executor.from_config(cfg["data"]["executor"]), "case_dir": cfg["data"]["case_dir"]}
    with pytest.raises(RuntimeError, match="stop here"):
        source.load_sources(cfg["data"]["train"], COND, 1e-3, tmp_path / "h", "data.train", cfd=cfd)
    assert isinstance(seen["executor"], executor.Dask) and seen["executor"].address == "tcp://head:8786"
    assert seen["cache"] == (tmp_path / "cases" / "openfoam").resolve() and seen["ranks"] == 4
    assert seen["n"] == 2  # the whole campaign in one call, for the executor to run side by side


def test_a_fused_runs_secondary_sends_its_cfd_cases_where_the_primary_does(tmp_path, monkeypatch):
    """`python train.py --scheduler ...` on a fused config: the secondary config, silent on
    data.executor, runs its low-fidelity cases on the same cluster."""
    from rbfnet import training

    seen = {}

    class Spy(of.OpenFOAMEuler):
        def run_campaign(self, batches):
            seen.update(executor=self.executor, cache=self.cache_dir)
            raise RuntimeError("stop here")

    monkeypatch.setitem(aero.REGISTRY, "openfoam-euler", Spy)
    sec = {"data": {"train": [{"model": "openfoam-euler", "maneuvers": ["harmonic-pitch:amp_deg=1,k=0.1,cycles=1"]}]}}
    data = {"executor": {"kind": "dask", "address": "tcp://head:8786", "jobs": 1}, "case_dir": str(tmp_path / "c")}
    with pytest.raises(RuntimeError, match="stop here"):
        training.secondary_from_config(sec, None, False, True, False, None, data)
    assert isinstance(seen["executor"], executor.Dask) and seen["executor"].address == "tcp://head:8786"
    assert seen["cache"] == (tmp_path / "c" / "openfoam").resolve()


def test_a_runs_cfd_cases_go_to_the_executor_as_one_campaign_across_splits_and_mach_numbers(tmp_path, monkeypatch):
    """data.source.prefetch: the cases of every split and every Mach number of a source in one
    run_campaign call per level (batches by condition), so that a cluster runs them side by side;
    then each source reads its finished cases, named as before."""
    from rbfnet.data import source

    calls, done = [], set()

    class Fake(of.OpenFOAMEuler):
        """Runs no solver: records the campaign, then answers simulate with the quasi-steady loads."""

        def run_campaign(self, batches):  # runs what has not run yet, as finished cases are skipped
            new = [(m.name, cond.mach) for ms, cond, _ in batches for m in ms if (m.name, cond.mach) not in done]
            if new:
                calls.append([(len(ms), cond.mach, start) for ms, cond, start in batches])
            done.update(new)
            return len(new)

        def run(self, kin, cond):
            return aero.get("quasi-steady").run(kin, cond)

    monkeypatch.setitem(aero.REGISTRY, "openfoam-euler", Fake)
    two = ["harmonic-pitch:amp_deg=1,k=0.1,cycles=1", "harmonic-pitch:amp_deg=1,k=0.2,cycles=1"]
    splits = [
        [{"model": "openfoam-euler", "maneuvers": two, "mach": [0.2, 0.3]}],
        [{"model": "openfoam-euler", "maneuvers": ["harmonic-plunge:amp_m=0.01,k=0.1,cycles=1"]}],
        [{"model": "indicial", "maneuvers": two}],  # a built-in level: not part of the campaign
    ]
    cfd = {"executor": executor.Local(2), "case_dir": str(tmp_path / "cases")}
    assert source.prefetch(splits, COND, 1e-3, tmp_path / "h", "physical", cfd) == 5
    assert calls == [[(2, 0.2, "steady"), (3, 0.3, "steady")]]  # one call: both splits, by condition
    train = source.load_sources(splits[0], COND, 1e-3, tmp_path / "h", "data.train", cfd=cfd)
    assert [h.name for h in train] == [
        "01_harmonic-pitch_M0.2",
        "02_harmonic-pitch_M0.2",
        "01_harmonic-pitch_M0.3",
        "02_harmonic-pitch_M0.3",
    ]
    assert [h.condition().mach for h in train] == [0.2, 0.2, 0.3, 0.3]
    # the histories are cached: a second prefetch has nothing left to run
    source.load_sources(splits[1], COND, 1e-3, tmp_path / "h", "data.validation", cfd=cfd)
    assert source.prefetch(splits, COND, 1e-3, tmp_path / "h", "physical", cfd) == 0 and len(calls) == 1
