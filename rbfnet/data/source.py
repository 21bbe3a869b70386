"""Data sources of a run: dataset folders, maneuvers simulated by the built-in hierarchy, or the
shipped McAlister (1982) wind-tunnel frames (:mod:`rbfnet.data.mcalister`).

A simulated source is generated at its own (fine) simulation step, then resampled to the ROM's
step, and cached on disk as a time-history CSV keyed by a hash of everything that determines it
(model and its constants, maneuver spec, condition, both steps, start mode, rbfnet version), so a
second run with the same data reads files instead of simulating. A long-running external solver
plugs in the same way: its results are files in a folder source. The CFD levels (``openfoam-*``)
run their cases in case folders of their own, through the run's executor (``data.executor``):
:func:`prefetch` sends every case of a run's sources to it as one campaign, which the sources
then read.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .. import aero, similarity
from .. import maneuvers as mv
from .._version import __version__
from ..aero.model import default_step
from ..conditions import Condition
from ..config import ConfigError, read_yaml
from . import mcalister
from .history import DataError, History, check_step, from_simulation, read, read_dataset, write

__all__ = ["load_source", "load_sources", "prefetch", "resample_to", "simulate_histories"]


def simulate_histories(
    model: aero.AeroModel, motions: list, condition: Condition, start: str = "steady", source: str | None = None
) -> list[History]:
    """Time histories of sampled ``motions`` (:class:`rbfnet.maneuvers.Motion`, each named) simulated
    by the level ``model`` at ``condition``, in order, held in memory (nothing written).

    A built-in level simulates the motions of one length as one batch; a CFD level gets every case
    at once (its executor runs them side by side). With ``start`` "impulsive" each history begins
    with the rest sample at t = -dt that the loads carry. ``source``: the files' ``source`` header
    (default: the rbfnet version and the level's name).
    """
    by_len: dict[int, list[int]] = {}
    for i, m in enumerate(motions):
        by_len.setdefault(0 if model.external else len(m), []).append(i)
    results: dict[int, dict] = {}
    for idx in by_len.values():
        loads = model.simulate([motions[i] for i in idx], condition, start=start)
        for j, i in enumerate(idx):
            results[i] = loads.item(j)
    meta = {
        "fidelity": model.fidelity,
        "model": model.name,
        "relative_cost": model.relative_cost,
        "start": start,
        "source": source or f"rbfnet {__version__} {model.name}",
    }
    if start == "impulsive":
        motions = [m.with_rest() for m in motions]
    return [from_simulation(m, results[i], condition, meta) for i, m in enumerate(motions)]


def resample_to(hist: History, dt_s: float) -> History:
    """The history at step ``dt_s``: plain decimation when the steps divide exactly (no
    interpolation error), a cubic spline otherwise. A leading rest sample (t < 0, an impulsive
    start) holds for all t < 0: it is kept and moved to t = -dt_s."""
    dt0 = hist.dt
    ratio = dt_s / dt0
    if math.isclose(ratio, 1.0, rel_tol=1e-6):
        return hist
    r = round(ratio)
    t = hist.frame["t_s"].to_numpy()
    if r >= 1 and math.isclose(ratio, r, rel_tol=1e-6):
        rest = t[0] < 0 <= t[1]
        body = hist.frame.iloc[1:] if rest else hist.frame
        frame = body.iloc[::r].reset_index(drop=True)
        if rest:
            first = hist.frame.iloc[:1].copy()
            first["t_s"] = frame["t_s"].iloc[0] - dt_s
            frame = pd.concat([first, frame], ignore_index=True)
        return History(frame, {**hist.meta, "dt_s": dt_s}, hist.path)
    return hist.resample(dt_s)


def _maneuver_items(src: dict, where: str):
    items = src["maneuvers"]
    if isinstance(items, str):
        p = Path(items)
        if not p.is_file():
            raise DataError(p, f"{where}: no such maneuver file" if not p.exists() else f"{where}: not a regular file")
        items = read_yaml(p, "maneuver file")
        if isinstance(items, dict) and "maneuvers" in items:
            items = items["maneuvers"]
        where = str(p)
    return items, where


def _level(src: dict, where: str, cfd: dict | None):
    """The source's aero level; a CFD level gets the run's executor, case folder and the source's
    MPI ranks (``cfd``: ``{"executor": Executor, "case_dir": str | None}``)."""
    model = aero.get(src["model"])  # an unknown name: one error with a suggestion
    if not model.external:
        if "ranks" in src:
            raise ConfigError(f"{where}: ranks is for the CFD levels (openfoam-*), not {model.name!r}")
        return model
    cfd = cfd or {}
    return aero.get(
        src["model"],
        executor=cfd.get("executor"),
        cache_dir=cfd.get("case_dir"),
        ranks=int(src.get("ranks", 1)),
    )


@dataclass
class _Job:
    """One simulated history of a source: its maneuver at a condition, and where it is cached."""

    model: object
    name: str  # the maneuver's name (the cache file's)
    label: str  # the history's name (NAME_M0.2 at a source's Mach number)
    man: object
    condition: Condition
    sim_dt: float
    dt_s: float  # the ROM step at this condition
    start: str
    path: Path | None


def _jobs(
    src: dict,
    condition: Condition,
    dt_s: float,
    cache_dir: Path | None,
    where: str,
    time_base: str = "physical",
    cfd: dict | None = None,
) -> list[_Job]:
    """Every history a ``model`` source simulates, in order. A multi-condition source (``mach``)
    flies the same maneuvers (their times and amplitudes in SI, so their reduced frequencies differ)
    at each Mach number, the rest of the condition the config's, each at the ROM step of its
    condition."""
    model = _level(src, where, cfd)
    items, where = _maneuver_items(src, where)
    named = mv.parse_list(items, condition, where=where)
    start = src.get("start", "steady")
    at = [(condition, dt_s, "")]
    if "mach" in src:
        at = []
        for mach in src["mach"]:
            c = Condition(**{**condition.to_dict(), "mach": float(mach)})
            at.append((c, similarity.step(time_base, dt_s, condition, c), f"_M{float(mach):g}"))
    out = []
    for cond, dt, suffix in at:
        sim_dt = float(src.get("sim_dt_s") or default_step(cond))
        for name, man in named:
            key = {
                "v": __version__,
                **model.cache_key(),
                "spec": man.spec,
                "condition": cond.to_dict(),
                "sim_dt_s": sim_dt,
                "dt_s": dt,
                "start": start,
            }
            digest = hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()[:16]
            path = cache_dir / f"{model.name}-{name}-{digest}.csv" if cache_dir else None
            out.append(_Job(model, name, name + suffix, man, cond, sim_dt, dt, start, path))
    return out


def _cached(job: _Job) -> bool:
    return job.path is not None and job.path.is_file()


def _simulate(jobs: list[_Job]) -> list[History]:
    """The histories of a source's jobs: read from the cache, or simulated (and cached)."""
    out: list[History | None] = [None] * len(jobs)
    todo = []
    for i, job in enumerate(jobs):
        if _cached(job):
            out[i] = read(job.path)
        else:
            todo.append(i)
    model = jobs[0].model if jobs else None
    read_back: dict[int, dict] = {}
    if todo and model.external:
        # a CFD level gets every case of the source at once, every condition included: its executor
        # runs them side by side; then each condition's batch is read from the finished cases
        _run_campaign(model, [jobs[i] for i in todo])
        by_cond: dict[str, list[int]] = {}
        for i in todo:
            by_cond.setdefault(json.dumps([jobs[i].condition.to_dict(), jobs[i].start], sort_keys=True), []).append(i)
        for group in by_cond.values():
            first = jobs[group[0]]
            ms = [jobs[j].man.sample(jobs[j].sim_dt, name=jobs[j].name) for j in group]
            loads = model.simulate(ms, first.condition, start=first.start)
            read_back.update({j: loads.item(k) for k, j in enumerate(group)})

    def results():
        for i in todo:
            job = jobs[i]
            m = job.man.sample(job.sim_dt, name=job.name)
            if model.external:
                yield i, m, read_back.pop(i)
            else:  # one at a time, each cached as soon as it is done, as the built-in levels always have
                yield i, m, model.simulate([m], job.condition, start=job.start).item(0)

    for i, m, result in results():
        job = jobs[i]
        if job.start == "impulsive":
            m = m.with_rest()
        meta = {
            "fidelity": job.model.fidelity,
            "model": job.model.name,
            "start": job.start,
            "source": f"rbfnet {__version__} {job.model.name} at dt {job.sim_dt:g} s",
        }
        h = resample_to(from_simulation(m, result, job.condition, meta), job.dt_s)
        if job.path is not None:
            job.path.parent.mkdir(parents=True, exist_ok=True)
            write(job.path, h, float_format="%.17g")  # exact: a cached run equals a fresh one
        out[i] = h
    for h, job in zip(out, jobs):
        h.meta["name"] = job.label
    return out


def _run_campaign(model, jobs: list[_Job]) -> int:
    """Run the CFD cases of ``jobs`` (one level) at once, grouped into batches by condition."""
    batches: dict[str, tuple[list, Condition, str]] = {}
    for job in jobs:
        key = json.dumps([job.condition.to_dict(), job.start], sort_keys=True)
        batches.setdefault(key, ([], job.condition, job.start))[0].append(job.man.sample(job.sim_dt, name=job.name))
    return model.run_campaign(list(batches.values()))


def prefetch(
    splits: list[list[dict]],
    condition: Condition,
    dt_s: float,
    cache_dir: str | Path | None = None,
    time_base: str = "physical",
    cfd: dict | None = None,
    where: list[str] | None = None,
) -> int:
    """Run the CFD cases of every source of every split at once, one campaign per level (and rank
    count), so that the executor has all of a run's cases side by side rather than one source's at
    a time. :func:`load_sources` then reads the finished cases. Returns the cases run."""
    groups: dict[tuple[str, int], list[_Job]] = {}
    for k, sources in enumerate(splits):
        label = where[k] if where else f"data[{k}]"
        for i, src in enumerate(sources):
            if "model" not in src or not aero.get(src["model"]).external:
                continue
            jobs = [
                j
                for j in _jobs(
                    src, condition, dt_s, Path(cache_dir) if cache_dir else None, f"{label}[{i}]", time_base, cfd
                )
                if not _cached(j)
            ]
            if jobs:
                groups.setdefault((jobs[0].model.name, jobs[0].model.ranks), []).extend(jobs)
    return sum(_run_campaign(jobs[0].model, jobs) for jobs in groups.values())


def load_source(
    src: dict,
    condition: Condition,
    dt_s: float,
    cache_dir: str | Path | None = None,
    where: str = "source",
    time_base: str = "physical",
    cfd: dict | None = None,
) -> list[History]:
    """Histories of one source of a config (see :mod:`rbfnet.config`), at the ROM step ``dt_s``
    of the reference ``condition``; a history at another condition (a source's ``mach`` list, a
    file's header, a McAlister frame) at the ROM step of its own, ``similarity.step(time_base, ...)``.
    ``cfd``: where a CFD level's cases run, ``{"executor": Executor, "case_dir": folder or None}``
    (default: one at a time on this machine, under ``$RBFNET_CACHE`` or ``~/.cache/rbfnet``)."""
    at = lambda c: similarity.step(time_base, dt_s, condition, c)  # noqa: E731
    if "mcalister" in src:
        return mcalister.histories(
            src["mcalister"], dt_s, cycles=int(src.get("cycles", 3)), frame_ids=src.get("frames"), step=at
        )
    if "folder" in src:
        hists = read_dataset(
            src["folder"], "loads", resample_dt=None if not src.get("resample") else dt_s, files=src.get("files")
        )
        for h in hists:  # a file without a header condition is read at the config's
            check_step(h, condition)
        return [resample_to(h, at(h.condition(**condition.to_dict()))) for h in hists]
    return _simulate(_jobs(src, condition, dt_s, Path(cache_dir) if cache_dir else None, where, time_base, cfd))


def load_sources(
    sources: list[dict],
    condition: Condition,
    dt_s: float,
    cache_dir=None,
    where: str = "data",
    time_base: str = "physical",
    cfd: dict | None = None,
) -> list[History]:
    """All histories of a list of sources; names must be unique. ``cfd``: see :func:`load_source`."""
    out: list[History] = []
    for i, src in enumerate(sources):
        out += load_source(src, condition, dt_s, cache_dir, where=f"{where}[{i}]", time_base=time_base, cfd=cfd)
    names = [h.name for h in out]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise DataError(where, f"two histories are named {dup!r}; maneuver names must be unique")
    return out
