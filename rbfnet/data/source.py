"""Data sources of a run: dataset folders, maneuvers simulated by the built-in hierarchy, or the
shipped McAlister (1982) wind-tunnel frames (:mod:`rbfnet.data.mcalister`).

A simulated source is generated at its own (fine) simulation step, then resampled to the ROM's
step, and cached on disk as a time-history CSV keyed by a hash of everything that determines it
(model and its constants, maneuver spec, condition, both steps, start mode, rbfnet version), so a
second run with the same data reads files instead of simulating. A long-running external solver
plugs in the same way: its results are files in a folder source.
"""

from __future__ import annotations

import hashlib
import json
import math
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

__all__ = ["load_source", "load_sources", "resample_to"]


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


def _simulate(
    src: dict,
    condition: Condition,
    dt_s: float,
    cache_dir: Path | None,
    where: str,
    time_base: str = "physical",
    cfd: dict | None = None,
) -> list[History]:
    if "mach" in src:
        # a multi-condition source: the same maneuvers (their times and amplitudes in SI, so their
        # reduced frequencies differ) at each Mach number, the rest of the condition the config's,
        # each at the ROM step of its condition
        one = {k: v for k, v in src.items() if k != "mach"}
        out = []
        for mach in src["mach"]:
            at = Condition(**{**condition.to_dict(), "mach": float(mach)})
            for h in _simulate(one, at, similarity.step(time_base, dt_s, condition, at), cache_dir, where, cfd=cfd):
                h.meta["name"] = f"{h.name}_M{float(mach):g}"
                out.append(h)
        return out
    model = _level(src, where, cfd)
    items, where = _maneuver_items(src, where)
    named = mv.parse_list(items, condition, where=where)
    sim_dt = float(src.get("sim_dt_s") or default_step(condition))
    start = src.get("start", "steady")
    out: list[History] = []
    todo: list[tuple[int, str, object, Path | None]] = []
    for i, (name, man) in enumerate(named):
        key = {
            "v": __version__,
            **model.cache_key(),
            "spec": man.spec,
            "condition": condition.to_dict(),
            "sim_dt_s": sim_dt,
            "dt_s": dt_s,
            "start": start,
        }
        digest = hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()[:16]
        path = cache_dir / f"{model.name}-{name}-{digest}.csv" if cache_dir else None
        if path is not None and path.is_file():
            h = read(path)
            h.meta["name"] = name
            out.append(h)
        else:
            out.append(None)  # type: ignore[arg-type]
            todo.append((i, name, man, path))
    motions = [man.sample(sim_dt, name=name) for _, name, man, _ in todo]

    def results():
        if model.external and motions:
            # a CFD level gets the whole campaign at once: its executor runs the cases side by side
            loads = model.simulate(motions, condition, start=start)
            yield from (loads.item(j) for j in range(len(motions)))
        else:  # one at a time, each cached as soon as it is done, as the built-in levels always have
            yield from (model.simulate([m], condition, start=start).item(0) for m in motions)

    for (i, _, _, path), m, result in zip(todo, motions, results()):
        if start == "impulsive":
            m = m.with_rest()
        meta = {
            "fidelity": model.fidelity,
            "model": model.name,
            "start": start,
            "source": f"rbfnet {__version__} {model.name} at dt {sim_dt:g} s",
        }
        h = resample_to(from_simulation(m, result, condition, meta), dt_s)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            write(path, h, float_format="%.17g")  # exact: a cached run equals a fresh one
        out[i] = h
    return out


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
    return _simulate(src, condition, dt_s, Path(cache_dir) if cache_dir else None, where, time_base, cfd)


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
