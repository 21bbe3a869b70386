"""Running the CFD levels' OpenFOAM cases and reading their loads back.

A case runs as its ``Allrun`` in its own process group (stopped with its caller, its CPU time
measured with ``wait4`` and added up over interrupted runs in ``cpu.jsonl``, ``DONE`` written
last); a campaign of cases runs through an executor (:mod:`rbfnet.executor`: threads here or
tasks on a Dask cluster). The loads come back from the ``forceCoeffs`` output.
"""

from __future__ import annotations

import functools
import glob
import json
import math
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np

from ..conditions import Condition
from ..data.forcecoeffs import read_force_coeffs, read_tabulated6dof
from ..data.history import History
from ..executor import Executor
from .foamcase import FORCE_FILE, bashrc

__all__ = [
    "OpenFOAMFailed",
    "foam",
    "run_case",
    "run_cases",
    "stop_all",
    "stop_cases",
    "simulated_time",
    "finished",
    "drop_partial_writes",
    "written_times",
    "read_case",
    "read_steady",
]


class OpenFOAMFailed(RuntimeError):
    """A case stopped before its end time; the message names the case and its log."""


def foam(command: str, case: Path, log: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run an OpenFOAM tool in ``case`` with the environment sourced, output to ``case/log``."""
    script = f'source "{bashrc()}" > /dev/null 2>&1; cd "{case}" && {command} > "{log}" 2>&1'
    proc = subprocess.run(["bash", "-c", script], capture_output=True, text=True)
    if check and proc.returncode != 0:
        tail = (case / log).read_text(errors="replace")[-1500:] if (case / log).is_file() else proc.stderr
        raise OpenFOAMFailed(f"{case}: {command.split()[0]} failed (exit {proc.returncode}); {case / log}:\n{tail}")
    return proc


def _forces_reached(case: Path) -> float | None:
    """The time of the last whole row (ended by its newline) in the case's forceCoeffs output (s),
    or None where it has no row yet."""
    files = sorted(
        glob.glob(str(case / FORCE_FILE / "*" / "coefficient.dat"))
        + glob.glob(str(case / FORCE_FILE / "*" / "forceCoeffs.dat"))
    )
    last = None
    for f in files:
        try:
            with open(f, "rb") as fh:
                fh.seek(0, os.SEEK_END)
                fh.seek(max(0, fh.tell() - 4096))
                text = fh.read().decode(errors="replace")
            # a row without its newline is one still being written (or cut short by a kill)
            whole = text[: text.rfind("\n") + 1].splitlines()
            lines = [ln for ln in whole if ln.strip() and not ln.startswith("#")]
            if lines:
                t = float(lines[-1].split()[0])
                last = t if last is None else max(last, t)
        except (OSError, ValueError, IndexError):
            continue
    return last


def simulated_time(case: Path) -> float:
    """The last time in the case's forceCoeffs output (s), or 0 before the first step."""
    reached = _forces_reached(case)
    return 0.0 if reached is None else reached


def finished(case: Path) -> bool:
    """A case written completely and run to its end (``run_case`` writes DONE last)."""
    return (case / "case.json").is_file() and (case / "DONE").is_file()


#: the closing divider every OpenFOAM file ends with (ASCII, also after binary data)
_FOOTER = b"// ****"


def _complete_write(folder: Path, fields: list[str]) -> bool:
    """Whether a time folder holds every field of the case's 0/ and every file in it (fields,
    uniform/, polyMesh/) ends in the closing divider (a solver stopped while writing leaves a field
    missing or cut short)."""
    files = {folder / name for name in fields} | {f for f in folder.rglob("*") if f.is_file()}
    for f in files:
        try:
            with open(f, "rb") as fh:
                fh.seek(0, os.SEEK_END)
                fh.seek(max(0, fh.tell() - 256))
                if _FOOTER not in fh.read():
                    return False
        except OSError:
            return False
    return True


def written_times(root: str | os.PathLike) -> list[tuple[float, Path]]:
    """The time folders a solver has written in ``root`` (a case or one of its processor folders),
    after the initial 0: (time in s, folder), earliest first."""
    out = []
    for d in Path(root).iterdir():
        try:
            t = float(d.name)
        except ValueError:
            continue
        if d.is_dir() and t > 0:
            out.append((t, d))
    return sorted(out)


def drop_partial_writes(case: str | os.PathLike) -> list[Path]:
    """Remove the latest time folders that a stopped solver left half-written, in the case and in
    each of its processor folders, so that ``startFrom latestTime`` continues from the last
    complete write (a run stopped mid-write would otherwise fail on its next start: "cannot find
    file .../p"). Returns the folders removed, newest first.

    A write is complete only once its step's forceCoeffs row is there too: the solver writes a
    step's fields first and runs the function objects after (at the top of its next loop, in
    ``Time::run``), and a run continued from a time starts at the step after it, so a solver
    killed in between (measured: 2 of 8 SIGKILLs sent as soon as the first write was whole) would
    leave that step without loads for good (read back, they were interpolated: |dCN| 1.8e-4), and
    a case killed so at its end time could never finish. Such a write is dropped and the case
    continues from the write before (or from 0), computing that step and its row again. In a
    parallel run the master writes the row after a reduction over every rank, so every processor
    folder's write of that time is whole by then as well."""
    case = Path(case)
    fields = sorted(p.name for p in (case / "0").iterdir() if p.is_file()) if (case / "0").is_dir() else []
    reached = _forces_reached(case)  # None: no forceCoeffs output to check against

    def with_forces(t: float) -> bool:
        # the row's time and the folder's name are both written with timePrecision 12
        return reached is None or t <= reached + 1e-9 * max(1.0, abs(reached))

    removed = []
    for root in [case, *sorted(case.glob("processor[0-9]*"))]:
        for t, d in reversed(written_times(root)):
            if with_forces(t) and _complete_write(d, fields):
                break
            shutil.rmtree(d)
            removed.append(d)
    return removed


#: process groups of the cases running in this process now (their Allrun shells' pids) and their
#: case folders, for :func:`stop_all` and :func:`stop_cases`
_LIVE: dict[int, Path] = {}


def _die_with_parent() -> None:
    """In the case's shell, before exec: ask Linux to send it SIGTERM when its parent dies (SIGKILL
    included), which its trap passes on to the solver. Elsewhere a no-op."""
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def run_cases(folders: list[Path], executor: Executor, ranks: int = 1, poll=None) -> None:
    """Run (or continue) every case folder through ``executor``, each on ``ranks`` MPI ranks.

    Every case runs even when others fail; then one :class:`OpenFOAMFailed` names each failed case
    with its log's tail. Interrupted (Ctrl-C, or SIGTERM through the CLI's handler), the solvers of
    these cases are stopped where they run (threads here, or every Dask worker) before this returns:
    they would otherwise run their cases to the end. ``poll()`` runs on the caller about twice a
    second (a progress bar read from the case folders)."""
    folders = [Path(f).resolve() for f in folders]  # absolute: the workers may start elsewhere
    outcomes = executor.map(
        functools.partial(run_case, np_ranks=int(ranks)), folders, poll=poll, stop=stop_cases, label=lambda f: f.name
    )
    failed = [(f, o) for f, o in zip(folders, outcomes) if isinstance(o, BaseException)]
    if failed:
        parts = []
        for f, exc in failed:
            text = str(exc) if isinstance(exc, OpenFOAMFailed) else f"{f}: {type(exc).__name__}: {exc}"
            parts.append(text)
        raise OpenFOAMFailed(
            f"{len(failed)} of {len(folders)} case(s) failed ({executor.describe()}); the others finished:\n\n"
            + "\n\n".join(parts)
        )


def stop_all() -> None:
    """SIGTERM to every running case's process group (the caller is being stopped: a signal
    handler calls this so that cases run by worker threads stop too)."""
    for pid in list(_LIVE):
        try:
            os.killpg(pid, signal.SIGTERM)
        except (ProcessLookupError, PermissionError):
            pass


def stop_cases(folders) -> None:
    """SIGTERM to the process groups of those of ``folders`` whose cases this process runs now (on
    a Dask worker: only this campaign's, not another caller's)."""
    mine = {Path(f).resolve() for f in folders}
    for pid, case in list(_LIVE.items()):
        if case in mine:
            try:
                os.killpg(pid, signal.SIGTERM)
            except (ProcessLookupError, PermissionError):
                pass


def run_case(case: str | os.PathLike, progress=None, np_ranks: int = 1) -> float:
    """Run (or continue) a case to its end time; returns the CPU seconds it took (user + system of
    the case's own processes, from wait4, so side-by-side runs each count their own), summed over
    every run of the case: an interrupted run records its part in ``cpu.jsonl`` and the run that
    finishes adds them up. ``progress(t_done_s)`` is called about once a second while it runs.
    :class:`OpenFOAMFailed` if the solver stops short of the end.

    The solver runs in its own process group: when this process is interrupted (Ctrl-C, an
    exception in ``progress``), the solver is stopped with it rather than left running."""
    case = Path(case).resolve()
    info = json.loads((case / "case.json").read_text())
    end = float(info["end_s"])
    drop_partial_writes(case)  # an earlier run stopped mid-write continues from its last whole write
    env = {**os.environ, "NP": str(np_ranks), "FOAM_BASHRC": str(bashrc())}
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        ["bash", str(case / "Allrun")],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        preexec_fn=_die_with_parent,
    )
    _LIVE[proc.pid] = case
    cpu = None
    try:
        while True:
            if hasattr(os, "wait4"):  # the child's own CPU time, with the solver it waited for
                pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
                if pid:
                    proc.returncode = os.waitstatus_to_exitcode(status)
                    cpu = usage.ru_utime + usage.ru_stime
                    break
            elif proc.poll() is not None:
                break
            if progress is not None:
                progress(simulated_time(case))
            time.sleep(1.0)
    finally:
        if cpu is None and proc.returncode is None:  # interrupted: stop the solver, keep its CPU time
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            if hasattr(os, "wait4"):
                _, _, usage = os.wait4(proc.pid, 0)
                cpu = usage.ru_utime + usage.ru_stime
            else:
                proc.wait()
        _LIVE.pop(proc.pid, None)
        wall = time.perf_counter() - t0
        if cpu is None:  # no wait4 on this platform: wall time x ranks
            cpu = wall * max(1, np_ranks)
        with open(case / "cpu.jsonl", "a") as f:
            f.write(
                json.dumps({"wall_s": wall, "cpu_s": cpu, "ranks": np_ranks, "reached_s": simulated_time(case)}) + "\n"
            )
    reached = simulated_time(case)
    if progress is not None:
        progress(reached)
    solver = info.get("solver", "pimpleFoam")
    log = case / f"log.{solver}"
    text = log.read_text(errors="replace") if log.is_file() else ""
    # a steady case may stop early, converged (residualControl); a transient one must reach its end
    complete = reached >= end - 0.5 * float(info["dt_s"]) or (solver == "simpleFoam" and "solution converged" in text)
    if proc.returncode != 0 or not complete:
        raise OpenFOAMFailed(
            f"{case}: {solver} stopped at t = {reached:.6g} s of {end:.6g} s (exit {proc.returncode}); "
            f"see {log}:\n{text[-1500:]}"
        )
    runs = [json.loads(line) for line in (case / "cpu.jsonl").read_text().splitlines() if line.strip()]
    total_cpu, total_wall = sum(r["cpu_s"] for r in runs), sum(r["wall_s"] for r in runs)
    (case / "DONE").write_text(
        json.dumps({"wall_s": total_wall, "cpu_s": total_cpu, "ranks": np_ranks, "runs": len(runs)}) + "\n"
    )
    return total_cpu


def read_case(case: str | os.PathLike, times_s: np.ndarray | None = None):
    """The case's loads from its forceCoeffs output: a History on the maneuver's clock (t = 0 when
    the motion starts), Prandtl-Glauert scaled if the case says so, optionally interpolated to
    ``times_s``."""
    case = Path(case)
    info = json.loads((case / "case.json").read_text())
    cond = Condition(**info["condition"])

    motion = read_tabulated6dof(case / "constant" / "motion.dat", cond)
    hist = read_force_coeffs(
        case / FORCE_FILE, motion, cond, pitch_axis=(0, 0, -1), name=info["name"], fidelity=info["level"]
    )
    df = hist.frame.copy()
    # forceCoeffs writes a row every step (dt fixed): a step missing is a lost row, which the
    # interpolation to ``times_s`` below would fill silently with the mean of its neighbours
    t_rows = df["t_s"].to_numpy(float)
    gaps = np.flatnonzero(np.diff(t_rows) > 1.5 * float(info["dt_s"]))
    if len(gaps):
        missing = ", ".join(f"{t_rows[i] + float(info['dt_s']):.6g}" for i in gaps[:5])
        raise OpenFOAMFailed(
            f"{case}: steps missing in its forceCoeffs output ({case / FORCE_FILE}) at t = {missing} s "
            f"({len(gaps)} gap(s)): a run stopped between a write and that step's row was continued "
            "past it (by an rbfnet before 'drop_partial_writes' checked the rows); delete the case "
            "folder to run it again"
        )
    df = df[df["t_s"] >= float(info["t_start_s"]) - 1e-9].reset_index(drop=True)
    df["t_s"] = df["t_s"] - float(info["t_start_s"])
    if info["settings"].get("prandtl_glauert", True):
        k = 1.0 / math.sqrt(1.0 - cond.mach**2)
        for col in ("CN", "Cm", "CL", "CD", "CC"):
            if col in df:
                df[col] = df[col] * k
    if times_s is not None:
        out = {"t_s": np.asarray(times_s, dtype=float)}
        for col in df.columns:
            if col != "t_s":
                out[col] = np.interp(out["t_s"], df["t_s"].to_numpy(), df[col].to_numpy(float))
        import pandas as pd

        df = pd.DataFrame(out)
    meta = dict(hist.meta)
    meta.update({"model": info["level"], "source": f"OpenFOAM case {case}", "start": "impulsive"})
    return History(df, meta, str(case))


def read_steady(case: str | os.PathLike) -> dict:
    """The converged loads of a steady case: CL, CD (wind axes), CN, Cm (about the moment reference),
    Prandtl-Glauert scaled as the case says; ``iterations`` run and whether SIMPLE converged."""
    case = Path(case)
    info = json.loads((case / "case.json").read_text())
    rows, cols = [], None
    for f in sorted(glob.glob(str(case / FORCE_FILE / "*" / "coefficient.dat"))):
        for ln in Path(f).read_text().splitlines():
            if ln.startswith("#"):
                words = ln.lstrip("#").split()
                if words and words[0] == "Time":
                    cols = words
            elif ln.strip():
                rows.append([float(v) for v in ln.split()])
    if cols is None or not rows:
        raise OpenFOAMFailed(f"{case}: no forceCoeffs output")
    # the loads are the mean over the last fifth of the iterations: SIMPLE often ends in a small
    # two-iteration oscillation (1e-4 of CL on this mesh) rather than a fixed point
    arr = np.asarray(rows)
    tail = arr[arr[:, 0] >= 0.8 * arr[-1, 0]]
    mean = dict(zip(cols, tail.mean(axis=0)))
    a = math.radians(float(info["steady_alpha_deg"]))
    cond = Condition(**info["condition"])
    k = 1.0 / math.sqrt(1.0 - cond.mach**2) if info["settings"].get("prandtl_glauert", True) else 1.0
    cl, cd, cm = k * mean["Cl"], k * mean["Cd"], k * mean["CmPitch"]
    log = case / "log.simpleFoam"
    # converged: SIMPLE's residual control, or the lift within 0.1 % over the last fifth of the run
    spread = float(np.ptp(tail[:, cols.index("Cl")]))
    steady_cl = spread <= 1e-3 * max(abs(mean["Cl"]), 0.05)
    return {
        "alpha_deg": math.degrees(a),
        "CL": cl,
        "CD": cd,
        "Cm": cm,
        "CN": cl * math.cos(a) + cd * math.sin(a),
        "iterations": int(arr[-1, 0]),
        "cl_spread": k * spread,
        "converged": bool(steady_cl or (log.is_file() and "solution converged" in log.read_text())),
    }
