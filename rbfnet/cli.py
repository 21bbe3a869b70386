"""The ``rbfnet`` command line. Only this module knows argv.

Every command answers bad input with one line naming the file, column and line where it can, exit
code 2, no traceback (``--debug`` shows it) and no partial output.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import traceback
import warnings
from pathlib import Path

import numpy as np
import yaml

from . import aero, checkpoint, executor, export, fmu
from . import config as cfgmod
from . import maneuvers as mv
from . import settings as typed
from ._version import __version__
from .aero.model import default_step
from .aero.openfoam import OpenFOAMFailed, OpenFOAMMissing, stop_all
from .checkpoint import CheckpointError
from .conditions import Condition
from .config import ConfigError
from .data import history
from .data.forcecoeffs import read_force_coeffs, write_tabulated6dof
from .data.history import DataError
from .data.motionfile import motion_history
from .data.source import simulate_histories
from .data.su2 import read_history
from .evaluation import format_table, report
from .maneuvers import ManeuverError
from .output import Output, file_stem, resolved
from .rom import PredictionDiverged
from .training import check_run_folder, train

EXIT_USAGE = 2


class UsageError(Exception):
    """Bad input from the user: reported in one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors in one line and exits with 2."""

    def error(self, message: str):  # noqa: D401
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _user_errors() -> tuple[type[BaseException], ...]:
    return (
        UsageError,
        DataError,
        ManeuverError,
        ConfigError,
        CheckpointError,
        PredictionDiverged,
        yaml.YAMLError,
        ValueError,
        KeyError,
        FileNotFoundError,
        FileExistsError,
        OpenFOAMMissing,
        OpenFOAMFailed,
        executor.ExecutorError,
    )


def _message(exc: BaseException) -> str:
    if isinstance(exc, KeyError) and exc.args:
        return str(exc.args[0])
    return str(exc) or type(exc).__name__


# ----------------------------------------------------------------------------------------------
# simulate
# ----------------------------------------------------------------------------------------------

SIMULATE_EXAMPLES = """\
examples:
  rbfnet simulate --model beddoes-leishman --mach 0.3 --out data/bl \\
      --maneuver chirp-pitch:alpha0_deg=0,amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3
  rbfnet simulate --model indicial --mach 0.3 --maneuvers configs/maneuvers/paper_training.yaml --out data/euler
  rbfnet simulate --model theodorsen --mach 0.3 --dt-s 1e-4 --out data/th \\
      --maneuver "harmonic-pitch:amp_deg=2,k=0.1,cycles=4+harmonic-plunge:amp_m=0.05,k=0.1,cycles=4"

maneuver kinds (KIND:key=value,...; '+' sums motions; k = omega c / 2V may replace a frequency):
"""


def _unique(names: list[str], message: str) -> None:
    """UsageError(message.format(name)) for the first name that appears twice."""
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise UsageError(message.format(dup))


def _read_yaml(path: str):
    return cfgmod.read_yaml(path, "maneuver file")


def _add_condition_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mach", type=float, required=True, help="free-stream Mach number")
    p.add_argument("--chord-m", type=float, default=1.0, help="chord (m), default 1")
    p.add_argument("--speed-of-sound-mps", type=float, default=340.3, help="speed of sound (m/s), default 340.3")
    p.add_argument("--pivot-xc", type=float, default=0.25, help="pitch axis, fraction of chord, default 0.25")
    p.add_argument(
        "--moment-ref-xc", type=float, default=0.25, help="moment reference, fraction of chord, default 0.25"
    )


def _condition(args):
    return Condition(
        mach=args.mach,
        speed_of_sound_mps=args.speed_of_sound_mps,
        chord_m=args.chord_m,
        pivot_xc=args.pivot_xc,
        moment_ref_xc=args.moment_ref_xc,
    )


def _named_maneuvers(args, cond) -> list:
    """(name, Maneuver) from --maneuver SPEC and --maneuvers FILE.yaml, names unique."""
    named: list = []
    if args.maneuver:
        named += mv.parse_list(list(args.maneuver), cond, where="--maneuver")
    for f in args.maneuvers or []:
        named += mv.parse_list(_read_yaml(f), cond, where=f)
    if not named:
        raise UsageError("give at least one --maneuver SPEC or --maneuvers FILE.yaml")
    _unique([n for n, _ in named], "maneuver name {!r} used twice; name them in the YAML file")
    return named


def _step(args, cond) -> float:
    dt = args.dt_s if args.dt_s is not None else default_step(cond)
    if not (dt > 0 and math.isfinite(dt)):
        raise UsageError(f"--dt-s must be positive, got {dt}")
    return dt


def _write_readable(out: Output, h: history.History, kind: str, where: str) -> None:
    """Stage ``h`` as NAME.csv in ``out`` and read it back: a file that rbfnet's own reader would
    refuse (an angle beyond 90 deg, a non-finite load) is not written, and the command fails."""
    path = out.path(f"{h.name}.csv", where)
    history.write(path, h)
    try:
        history.read(path, kind=kind)
    except DataError as exc:
        at = ", ".join([f"column {exc.column!r}"] * bool(exc.column) + [f"line {exc.line}"] * bool(exc.line))
        raise UsageError(
            f"{out.folder / path.name}: not written, the reader would refuse it ({at + ': ' if at else ''}{exc.problem})"
        ) from None


def _stop_solvers_on_sigterm() -> None:
    """SIGTERM to this process stops the CFD solvers it runs, in every worker thread, then ends it
    as Ctrl-C does (SIGINT already raises KeyboardInterrupt, whose clean-up stops them)."""

    def stop(signum, frame):
        stop_all()
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)


def cmd_simulate(args) -> int:
    if args.model not in aero.REGISTRY:
        aero.get(args.model)  # raises with a suggestion
    cond = _condition(args)
    named = _named_maneuvers(args, cond)
    dt = _step(args, cond)
    out = Output(args.out, overwrite=args.overwrite)
    for n, _ in named:  # refused before any simulation: a bad name or a file already there
        out.check(f"{n}.csv", f"maneuver {n!r}")
    motions = [m.sample(dt, name=n) for n, m in named]
    # external solvers (CFD) run cases in folders: where, how many side by side, on how many ranks
    external = aero.REGISTRY[args.model].external
    if args.scheduler and args.executor == "local":
        raise UsageError("--scheduler is the Dask scheduler's address: it needs --executor dask")
    if not external and (args.executor or args.scheduler or args.ranks != 1):
        raise UsageError(f"--executor, --scheduler and --ranks are for the CFD levels (openfoam-*), not {args.model}")
    if args.jobs < 1 or args.ranks < 1:
        raise UsageError(f"--jobs and --ranks must be >= 1, got {args.jobs} and {args.ranks}")
    options = {}
    if external:
        kind = args.executor or ("dask" if args.scheduler else "local")
        ex = executor.get(kind, jobs=args.jobs, **({"address": args.scheduler} if kind == "dask" else {}))
        options = {"executor": ex, "cache_dir": args.cache, "ranks": args.ranks}
        _stop_solvers_on_sigterm()
    model = aero.get(args.model, **options)
    # everything in memory first: nothing is written unless all of it succeeds
    source = f"rbfnet {__version__} simulate --model {model.name}"
    hists = simulate_histories(model, motions, cond, start=args.start, source=source)
    with out:
        for h in hists:
            _write_readable(out, h, "loads", f"maneuver {h.name!r}")
    paths = out.written
    if not args.quiet:
        steps = sum(len(h.frame) for h in hists)  # an impulsive start's rest sample included, as before
        print(
            f"wrote {len(paths)} file(s) to {out.folder} ({args.model}, M = {cond.mach:g}, dt = {dt:g} s, {steps} steps)"
        )
        for p in paths:
            print(f"  {p}")
    return 0


# ----------------------------------------------------------------------------------------------
# CFD files in and out: convert, motion
# ----------------------------------------------------------------------------------------------

CONVERT_EXAMPLES = """\
examples:
  rbfnet convert --su2 run/history.csv --maneuver chirp-pitch:amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3 \\
      --mach 0.3 --out data/rans/chirp_pitch.csv
  rbfnet convert --openfoam case/postProcessing/forceCoeffs --motion case/constant/motion.dat \\
      --mach 0.3 --pitch-axis 0,0,-1 --out data/rans/pitch.csv --fidelity high
"""

MOTION_EXAMPLES = """\
examples:
  rbfnet motion --maneuvers configs/maneuvers/paper_training.yaml --mach 0.3 --format openfoam --out motions
  rbfnet motion --maneuver harmonic-pitch:amp_deg=5,k=0.1,cycles=3 --mach 0.3 --dt-s 1e-4 --out motions
"""


def _vector3(text: str, flag: str):
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != 3:
        raise UsageError(f"{flag} {text!r}: expected three numbers like 0,0,-1")
    return v


def cmd_convert(args) -> int:
    cond = _condition(args)
    motion = args.maneuver or args.motion
    if bool(args.maneuver) == bool(args.motion):
        raise UsageError("give the run's motion: --maneuver SPEC or --motion FILE (one of them)")
    if args.su2:
        h = read_history(
            args.su2,
            motion,
            cond,
            moment_origin=args.moment_origin,
            origin_xc=args.origin_xc,
            dt_s=args.dt_s,
            name=args.name,
            fidelity=args.fidelity,
        )
    else:
        h = read_force_coeffs(
            args.openfoam,
            motion,
            cond,
            lift_dir=_vector3(args.lift_dir, "--lift-dir"),
            drag_dir=_vector3(args.drag_dir, "--drag-dir"),
            pitch_axis=_vector3(args.pitch_axis, "--pitch-axis"),
            cofr_xc=args.origin_xc,
            name=args.name,
            fidelity=args.fidelity,
        )
    dest = Path(args.out)
    if dest.is_dir() or not dest.suffix:
        folder, filename, where = dest, f"{h.name}.csv", "--name" if args.name else f"{motion}: the run's name"
    else:
        folder, filename, where = dest.parent, dest.name, "--out"
    out = Output(
        folder, overwrite=args.overwrite, inputs=[args.su2 or args.openfoam, motion], forbid_input_folder=False
    )
    with out:
        history.write(out.path(filename, where), h)
    path = out.written[0]
    if not args.quiet:
        t = h.frame["t_s"].to_numpy()
        print(
            f"wrote {path}: {len(t)} samples, t = {t[0]:g} ... {t[-1]:g} s, CN in "
            f"[{h.frame['CN'].min():.3g}, {h.frame['CN'].max():.3g}]"
        )
    return 0


def cmd_motion(args) -> int:
    cond = _condition(args)
    named = _named_maneuvers(args, cond)
    dt = _step(args, cond)
    suffix = ".csv" if args.format == "csv" else ".dat"
    out = Output(args.out, overwrite=args.overwrite)
    for n, _ in named:
        out.check(f"{n}{suffix}", f"maneuver {n!r}")
    motions = [(n, m.sample(dt, name=n)) for n, m in named]  # all sampled before anything is written
    with out:
        for n, m in motions:
            if args.format == "csv":
                history.write(out.path(f"{n}{suffix}", f"maneuver {n!r}"), motion_history(m, cond, n))
            else:
                write_tabulated6dof(out.path(f"{n}{suffix}", f"maneuver {n!r}"), m, cond)
    paths = out.written
    if not args.quiet:
        print(f"wrote {len(paths)} motion file(s) ({args.format}, dt = {dt:g} s) to {out.folder}")
        for p in paths:
            print(f"  {p}")
    return 0


# ----------------------------------------------------------------------------------------------
# train / predict / evaluate
# ----------------------------------------------------------------------------------------------

TRAIN_EXAMPLES = """\
examples:
  python train.py                                   # the quickstart: configs/quickstart.yaml
  rbfnet train --config configs/quickstart.yaml --out runs/qs model.n_centers=32 training.phases.1.epochs=10
  rbfnet train --config configs/quickstart.yaml --out runs/qs --resume
  rbfnet train --print-defaults                     # every key, its default and why
  rbfnet train --config C.yaml --print-config k=v   # the config a run would train, resolved
"""


def _default_config() -> Path | None:
    """configs/quickstart.yaml of the source tree (beside train.py), or of the current folder."""
    for base in (Path.cwd(), Path(__file__).resolve().parents[1]):
        p = base / "configs" / "quickstart.yaml"
        if p.is_file():
            return p
    return None


def _free_run_dir(name: str) -> Path:
    base = Path("runs") / name
    if not base.exists():
        return base
    i = 2
    while (Path("runs") / f"{name}-{i}").exists():
        i += 1
    return Path("runs") / f"{name}-{i}"


def cmd_train(args) -> int:
    if args.print_defaults:
        print(cfgmod.DEFAULTS_YAML, end="")
        return 0
    path = args.config or _default_config()
    if path is None:
        raise UsageError("no --config given and no configs/quickstart.yaml found")
    overrides = list(args.overrides or [])
    if args.device:
        overrides.append(f"device={args.device}")
    if args.scheduler and args.executor == "local":
        raise UsageError("--scheduler is the Dask scheduler's address: it needs --executor dask")
    if args.executor or args.scheduler:
        overrides.append(f"data.executor.kind={args.executor or 'dask'}")
    if args.scheduler:
        overrides.append(f"data.executor.address={json.dumps(args.scheduler)}")
    cfg = cfgmod.load(path, overrides)
    if args.print_config:
        # what a run would train: the file, its defaults and the overrides, resolved and checked
        print(f"# resolved config of {path}" + (f" with {' '.join(overrides)}" if overrides else ""))
        print(cfgmod.dump(cfg), end="")
        return 0
    name = typed.of(cfg).name
    if not args.out:
        file_stem(name, f"{path}: name (the run folder runs/NAME without --out)")
    out = Path(args.out) if args.out else (_free_run_dir(name) if not args.resume else Path("runs") / name)
    resume, restarted = check_run_folder(cfg, out, args.resume)
    if restarted:
        print(
            f"rbfnet train: {out} holds a run killed before its first checkpoint; starting it afresh", file=sys.stderr
        )
    try:
        res = train(cfg, out, resume=resume, quiet=args.quiet)
    except KeyboardInterrupt:
        last = out / "last.pt"
        if last.is_file():
            print(
                f"rbfnet train: interrupted; {last} holds the last completed epoch. Continue with:\n"
                f"  rbfnet train --config {out / 'config.yaml'} --out {out} --resume",
                file=sys.stderr,
            )
        else:
            print("rbfnet train: interrupted before the first checkpoint; nothing was kept", file=sys.stderr)
        return 130
    if not args.quiet:
        print(f"run folder: {out}  (best validation score {res.best_score:.4g}; tensorboard --logdir {out / 'tb'})")
        summary = out / "summary.txt"
        if summary.is_file():
            print(summary.read_text(), end="")
    return 0


def _load_rom(path: str, device: str | None = None):
    if device == "auto":
        import torch

        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise UsageError("--device cuda: torch sees no CUDA device here (use --device cpu)")
    try:
        return checkpoint.load(path, device or "cpu")
    except checkpoint.CheckpointError as exc:
        raise UsageError(str(exc)) from None


def cmd_predict(args) -> int:
    rom = _load_rom(args.checkpoint, args.device)
    if args.mach is not None and not (math.isfinite(args.mach) and 0.0 < args.mach < 1.0):
        raise UsageError(f"--mach {args.mach:g}: a subsonic Mach number in (0, 1)")
    # --mach: the ROM's training condition at that Mach number, for files without a header
    # condition and for maneuvers (a file's header condition still wins, as in training)
    cond = rom.at_mach(args.mach)
    items: list = []
    for f in args.motion or []:
        h = history.read(f, kind="motion")
        history.check_step(h, cond)  # a file without a condition is read at the ROM's
        items.append((h.name, h))
    if args.maneuver:
        for name, man in mv.parse_list(list(args.maneuver), cond, where="--maneuver"):
            items.append((name, man))
    if not items:
        raise UsageError("give at least one --motion FILE.csv or --maneuver SPEC")
    _unique([n for n, _ in items], "two motions are named {!r}")
    out = Output(args.out, overwrite=args.overwrite, inputs=args.motion or [])
    for name, it in items:
        src = f"{it.path}: # name" if isinstance(it, history.History) and it.path else f"maneuver {name!r}"
        out.check(f"{name}.csv", src)
    y0 = None
    if args.y0:
        try:
            y0 = np.array([float(v) for v in args.y0.split(",")])
        except ValueError:
            raise UsageError(f"--y0 {args.y0!r}: expected numbers like 0.55,-0.01") from None
        if not np.isfinite(y0).all():
            raise UsageError(f"--y0 {args.y0!r}: the initial loads must be finite numbers")
        if len(y0) != len(rom.outputs):
            raise UsageError(f"--y0 needs {len(rom.outputs)} values ({', '.join(rom.outputs)}), got {len(y0)}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        source = f"rbfnet {__version__} predict --checkpoint {args.checkpoint}"
        hists = rom.predict_histories(items, cond, y0=y0, start=args.start, source=source)
    for w in caught:
        print(f"rbfnet predict: warning: {w.message}", file=sys.stderr)
    with out:
        for h in hists:
            _write_readable(out, h, "loads", f"motion {h.name!r}")
    if not args.quiet:
        print(f"wrote {len(out.written)} prediction(s) to {out.folder}")
    return 0


def cmd_evaluate(args) -> int:
    rom = _load_rom(args.checkpoint, args.device)
    out = Path(args.out) if args.out else resolved(args.checkpoint).parent / "eval"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = report(rom, args.data, out, quiet=args.quiet, overwrite=args.overwrite)
    for w in caught:
        print(f"rbfnet evaluate: warning: {w.message}", file=sys.stderr)
    if not args.quiet:
        print(format_table(table))
        print(f"\nwrote {out / 'metrics.csv'} and plots to {out}")
    return 0


_EXPORT_SUFFIX = {".onnx": "onnx", ".fmu": "fmu"}  # anything else: torchscript


def cmd_export(args) -> int:
    rom = _load_rom(args.checkpoint)
    out = Path(args.out)
    by_suffix = _EXPORT_SUFFIX.get(out.suffix.lower(), "torchscript")
    if args.format is None:
        args.format = by_suffix
    elif out.suffix and args.format != by_suffix:
        raise UsageError(
            f"--out {out}: a {out.suffix} file for --format {args.format}; name it to match "
            "(.onnx for onnx, .fmu for fmu)"
        )
    written = [out, out.with_name(out.name.removesuffix(".onnx") + ".start.onnx")] if args.format == "onnx" else [out]
    for p in written:
        if p.exists() and not args.overwrite:
            raise UsageError(f"{p}: exists; nothing was written (--overwrite replaces it)")
    if args.dtype != "float64" and args.format != "onnx":
        raise UsageError(f"--dtype float32 is for --format onnx; the {args.format} export is float64")
    try:
        if args.format == "torchscript":
            paths = [export.to_torchscript(rom, out)]
        elif args.format == "fmu":
            paths = [fmu.to_fmu(rom, out)]
        else:
            paths = list(export.to_onnx(rom, out, dtype=args.dtype))
    except ImportError as exc:
        raise UsageError(str(exc)) from None
    except (OSError, ValueError) as exc:
        # a compiler that failed, weights that are not finite, a ROM the step cannot run (model.states)
        raise UsageError(f"--out {out}: {exc}; nothing was written") from None
    if not args.quiet:
        if args.format == "fmu":
            print(
                f"wrote {out} (FMI 2.0 co-simulation, {fmu.platform_folder()[0]} binary and sources; "
                f"one step = {rom.dt_s:g} s; inputs {', '.join(fmu.motion_names(rom))}; "
                f"outputs {', '.join(rom.outputs)}, out_of_range)"
            )
        else:
            print(
                f"wrote {', '.join(map(str, paths))} (state of {export.StepModule(rom).state_size} values; "
                f"one step = {rom.dt_s:g} s; {export.motion_doc(rom)})"
            )
    return 0


# ----------------------------------------------------------------------------------------------
# entry point
# ----------------------------------------------------------------------------------------------


def _add_output_flags(p: argparse.ArgumentParser) -> None:
    """--overwrite, --quiet and --debug: the same three on every command that writes files."""
    p.add_argument("--overwrite", action="store_true", help="replace output files that already exist")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.add_argument("--debug", action="store_true", help="show tracebacks")


def _add_checkpoint(p: argparse.ArgumentParser) -> None:
    p.add_argument("--checkpoint", required=True, metavar="CKPT", help="a trained ROM (best.pt of a run)")


def _add_device(p: argparse.ArgumentParser) -> None:
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default=None, help="default: cpu")


def _add_maneuver_flags(p: argparse.ArgumentParser) -> None:
    """--maneuver SPEC and --maneuvers FILE.yaml, read by :func:`_named_maneuvers`."""
    p.add_argument("--maneuver", action="append", metavar="SPEC", help="KIND:key=value,... (repeatable)")
    p.add_argument("--maneuvers", action="append", metavar="FILE.yaml", help="a YAML list of maneuvers (repeatable)")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="rbfnet",
        description="Reduced-order models of unsteady airfoil loads (RBF recurrent networks).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  rbfnet simulate --model beddoes-leishman --mach 0.3 --out data/bl "
        "--maneuver chirp-pitch:amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3\n"
        "  rbfnet train --config configs/quickstart.yaml --out runs/qs\n"
        "  rbfnet predict --checkpoint runs/qs/best.pt --maneuver harmonic-pitch:amp_deg=5,freq_hz=2.5,duration_s=3 --out pred\n"
        "  rbfnet evaluate --checkpoint runs/qs/best.pt\n"
        "  rbfnet motion --maneuvers configs/maneuvers/paper_training.yaml --mach 0.3 --format openfoam --out motions\n"
        "  rbfnet convert --su2 run/history.csv --maneuver chirp-pitch:amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3 --mach 0.3 --out data/rans\n"
        "  rbfnet export --checkpoint runs/qs/best.pt --format torchscript --out rom.ts\n"
        "run 'rbfnet COMMAND --help' for a command's options.",
    )
    p.add_argument("--version", action="version", version=f"rbfnet {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    s = sub.add_parser(
        "simulate",
        help="simulate maneuvers with a level of the aerodynamic model hierarchy, one CSV per maneuver",
        description="Simulate maneuvers with a built-in aerodynamic model; writes one time-history CSV per maneuver.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=SIMULATE_EXAMPLES
        + mv.describe()
        + "\n\nmodels (relative cost per simulated second):\n"
        + "\n".join(f"  {n:17s} {c.relative_cost:<5g} {c.description}" for n, c in aero.REGISTRY.items()),
    )
    s.add_argument("--model", required=True, metavar="NAME", help=f"one of: {', '.join(aero.REGISTRY)}")
    _add_maneuver_flags(s)
    _add_condition_args(s)
    s.add_argument("--dt-s", type=float, default=None, help="time step (s); default: 1/2/5e-j s below 0.01 c/V")
    s.add_argument(
        "--start",
        choices=("steady", "impulsive"),
        default="steady",
        help="steady (default): from steady flow at the initial state, no start-up transient; impulsive: "
        "at rest until t = 0 as a CFD run started from a steady solution (files get a rest sample at t = -dt)",
    )
    s.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    s.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="CFD levels: cases side by side on this machine (one per core pays), or workers of --executor dask's "
        "local cluster",
    )
    s.add_argument(
        "--executor",
        choices=sorted(executor.EXECUTORS),
        default=None,
        help="CFD levels: where the cases run, local threads (default) or one task per case on a Dask cluster",
    )
    s.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="CFD levels: the Dask scheduler, tcp://host:8786 or a scheduler file (implies --executor dask; "
        "without it, dask starts a local cluster of --jobs workers)",
    )
    s.add_argument("--ranks", type=int, default=1, help="CFD levels: MPI ranks per case (default 1, serial)")
    s.add_argument(
        "--cache",
        metavar="DIR",
        default=None,
        help="CFD levels: case folders and results (default: $RBFNET_CACHE or ~/.cache/rbfnet)",
    )
    _add_output_flags(s)
    s.set_defaults(func=cmd_simulate)

    t = sub.add_parser(
        "train",
        help="train a ROM from a YAML config (writes a run folder)",
        description="Train a ROM: teacher forcing, then free-running fine-tuning.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=TRAIN_EXAMPLES,
    )
    t.add_argument("--config", metavar="FILE.yaml", help="run config (default: configs/quickstart.yaml)")
    t.add_argument("--out", metavar="RUN_DIR", help="run folder (default: runs/NAME, numbered if taken)")
    t.add_argument("--resume", action="store_true", help="continue from RUN_DIR/last.pt")
    t.add_argument("--device", choices=("auto", "cpu", "cuda"), help="override the config's device")
    t.add_argument(
        "--executor",
        choices=sorted(executor.EXECUTORS),
        help="where CFD cases run: local threads or a Dask cluster (overrides data.executor.kind)",
    )
    t.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="the Dask scheduler, tcp://host:8786 or a scheduler file (implies --executor dask; data.executor.address)",
    )
    t.add_argument("--print-defaults", action="store_true", help="print the documented default config and exit")
    t.add_argument(
        "--print-config",
        action="store_true",
        help="print the resolved config (--config, its defaults and the overrides) and exit, training nothing",
    )
    t.add_argument("--quiet", action="store_true", help="no progress bars or log lines on the terminal")
    t.add_argument("--debug", action="store_true", help="show tracebacks")
    t.add_argument("overrides", nargs="*", metavar="key.sub=value", help="config overrides")
    t.set_defaults(func=cmd_train)

    pr = sub.add_parser(
        "predict",
        help="predict loads of motions with a trained ROM (one CSV each)",
        description="Free-run predictions of a trained ROM, one time-history CSV per motion.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  rbfnet predict --checkpoint runs/quickstart/best.pt --out pred "
        "--maneuver harmonic-pitch:amp_deg=5,freq_hz=2.5,duration_s=3\n"
        "  rbfnet predict --checkpoint runs/quickstart/best.pt --motion my_motion.csv --out pred --y0 0.0,-0.004\n"
        "  rbfnet predict --checkpoint runs/mach_sweep/best.pt --mach 0.45 --out pred "
        "--maneuver harmonic-pitch:amp_deg=5,freq_hz=2.5,duration_s=3\n",
    )
    _add_checkpoint(pr)
    pr.add_argument("--motion", action="append", metavar="FILE.csv", help="a motion file (repeatable)")
    pr.add_argument("--maneuver", action="append", metavar="SPEC", help="a maneuver spec (repeatable)")
    pr.add_argument("--out", required=True, metavar="DIR", help="output folder: one CSV per motion (created)")
    pr.add_argument("--y0", metavar="CN,Cm", help="initial steady loads (default: the ROM's own steady state)")
    pr.add_argument(
        "--mach",
        type=float,
        metavar="M",
        help="Mach number of maneuvers and of motion files without a header condition (default: the ROM's "
        "training Mach number); a ROM with a Mach input predicts across its trained range and warns outside it",
    )
    pr.add_argument(
        "--start",
        choices=("steady", "impulsive"),
        default="steady",
        help="steady (default): from steady flow at the initial state; impulsive: at rest until t = 0 "
        "(as simulate --start impulsive)",
    )
    _add_device(pr)
    _add_output_flags(pr)
    pr.set_defaults(func=cmd_predict)

    ev = sub.add_parser(
        "evaluate",
        help="free-run errors of a ROM on held-out histories (table, CSV, plots)",
        description="Free-run RMSE / NRMSE per maneuver and channel, with time-history plots.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  python evaluate.py --checkpoint runs/quickstart/best.pt\n"
        "  rbfnet evaluate --checkpoint runs/quickstart/best.pt --data data/rans_test --out eval\n",
    )
    _add_checkpoint(ev)
    ev.add_argument("--data", metavar="DIR", help="folder of time histories (default: the run config's test set)")
    ev.add_argument("--out", metavar="DIR", help="output folder (default: RUN_DIR/eval)")
    _add_device(ev)
    _add_output_flags(ev)
    ev.set_defaults(func=cmd_evaluate)

    cv = sub.add_parser(
        "convert",
        help="convert SU2 or OpenFOAM force output to a time-history CSV",
        description="Read SU2's history.csv or OpenFOAM's forceCoeffs output (coefficient.dat / "
        "forceCoeffs.dat) with the run's prescribed motion, and write the project's time-history "
        "CSV (CN, Cm about the moving moment reference; CL, CD, CC). Frame: free stream along +x, "
        "lift along +y; nose-up pitch is a rotation about -z.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=CONVERT_EXAMPLES,
    )
    src = cv.add_mutually_exclusive_group(required=True)
    src.add_argument("--su2", metavar="history.csv")
    src.add_argument("--openfoam", metavar="PATH", help="coefficient.dat, forceCoeffs.dat or a postProcessing folder")
    cv.add_argument("--maneuver", metavar="SPEC", help="the run's motion as a maneuver spec")
    cv.add_argument("--motion", metavar="FILE", help="the run's motion: a motion CSV or a tabulated6DoFMotion table")
    _add_condition_args(cv)
    cv.add_argument(
        "--moment-origin",
        choices=("moving", "fixed"),
        default="moving",
        help="SU2: REF_ORIGIN_MOMENT moves with the body (default) or stays at its rest position",
    )
    cv.add_argument(
        "--origin-xc",
        type=float,
        default=None,
        help="chord fraction of SU2's moment origin / OpenFOAM's CofR at rest (default: --moment-ref-xc)",
    )
    cv.add_argument("--dt-s", type=float, default=None, help="SU2 time step, only when the file has no Cur_Time")
    cv.add_argument("--lift-dir", default="0,1,0", help="OpenFOAM liftDir (default 0,1,0)")
    cv.add_argument("--drag-dir", default="1,0,0", help="OpenFOAM dragDir (default 1,0,0)")
    cv.add_argument(
        "--pitch-axis",
        default="0,0,1",
        help="OpenFOAM pitchAxis of the case (default 0,0,1; a case pitching nose-up about -z needs 0,0,-1)",
    )
    cv.add_argument("--name", help="the history's name (default: the motion's)")
    cv.add_argument("--fidelity", help="fidelity header key (low / high for fusion; default su2 / openfoam)")
    cv.add_argument("--out", required=True, metavar="FILE.csv|DIR")
    _add_output_flags(cv)
    cv.set_defaults(func=cmd_convert)

    mo = sub.add_parser(
        "motion",
        help="write maneuvers as motion files for a CFD solver (CSV or OpenFOAM table)",
        description="Sample maneuvers and write one motion file each: the project's motion CSV (t_s, "
        "theta_deg, h_m and rates) or an OpenFOAM tabulated6DoFMotion table (NAME.dat; its header "
        "states the CofG and frame for dynamicMeshDict).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=MOTION_EXAMPLES,
    )
    _add_maneuver_flags(mo)
    _add_condition_args(mo)
    mo.add_argument("--dt-s", type=float, default=None, help="time step (s); default: as rbfnet simulate")
    mo.add_argument("--format", choices=("csv", "openfoam"), default="csv")
    mo.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    _add_output_flags(mo)
    mo.set_defaults(func=cmd_motion)

    ex = sub.add_parser(
        "export",
        help="export a ROM for simulators (TorchScript, ONNX, an FMI 2.0 FMU)",
        description="Export a trained ROM as a module with start(motion) and forward(motion, state) "
        "(see rbfnet.export), or as an FMI 2.0 co-simulation FMU of native code (see rbfnet.fmu). ONNX "
        "writes FILE (the step) and FILE with .start.onnx for .onnx (the steady start; --out rom.onnx "
        "writes rom.onnx and rom.start.onnx). The FMU is compiled with the system C compiler ($CC, else cc).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  rbfnet export --checkpoint runs/quickstart/best.pt --format torchscript --out rom.ts\n"
        "  rbfnet export --checkpoint runs/quickstart/best.pt --format onnx --out rom.onnx   # pip install 'rbfnet[onnx]'\n"
        "  rbfnet export --checkpoint runs/quickstart/best.pt --out rom.fmu\n"
        "  python examples/flight_loop.py --checkpoint runs/quickstart/best.pt --module rom.ts\n",
    )
    _add_checkpoint(ex)
    ex.add_argument(
        "--dtype",
        choices=("float64", "float32"),
        default="float64",
        help="(onnx) precision of every input, output and weight; float32 for runtimes without float64 "
        "(a free run stays within 2e-5 of the load envelope of float64's, tested)",
    )
    ex.add_argument(
        "--format",
        choices=("torchscript", "onnx", "fmu"),
        default=None,
        help="default: from the suffix (.onnx: onnx, .fmu: fmu, else torchscript)",
    )
    ex.add_argument("--out", required=True, metavar="FILE", help="the module (.ts / .pt for TorchScript, .onnx, .fmu)")
    _add_output_flags(ex)
    ex.set_defaults(func=cmd_export)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("rbfnet: interrupted", file=sys.stderr)
        return 130
    except _user_errors() as exc:
        if getattr(args, "debug", False):
            traceback.print_exc()
        print(f"rbfnet {args.command}: error: {_message(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # a full disk, a read-only folder, a name too long: the OS's word, one line
        if getattr(args, "debug", False):
            traceback.print_exc()
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"rbfnet {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
