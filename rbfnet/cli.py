"""The ``rbfnet`` command line. Only this module knows argv.

Every command answers bad input with one line naming the file, column and line where it can, exit
code 2, no traceback (``--debug`` shows it) and no partial output.
"""

from __future__ import annotations

import argparse
import math
import sys
import traceback
from pathlib import Path

from . import __version__

EXIT_USAGE = 2


class UsageError(Exception):
    """Bad input from the user: reported in one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors in one line and exits with 2."""

    def error(self, message: str):  # noqa: D401
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _user_errors() -> tuple[type[BaseException], ...]:
    import yaml

    from .data.history import DataError
    from .maneuvers import ManeuverError

    return (UsageError, DataError, ManeuverError, yaml.YAMLError, ValueError, KeyError, FileNotFoundError)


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


def _read_yaml(path: str):
    import yaml

    p = Path(path)
    if not p.is_file():
        raise UsageError(f"{path}: no such file")
    try:
        return yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f", line {mark.line + 1}" if mark is not None else ""
        raise UsageError(f"{path}{where}: bad YAML: {getattr(exc, 'problem', None) or exc}") from None


def cmd_simulate(args) -> int:
    from . import aero
    from . import maneuvers as mv
    from .conditions import Condition
    from .aero.model import default_step
    from .data import history

    if args.model not in aero.REGISTRY:
        aero.get(args.model)  # raises with a suggestion
    cond = Condition(
        mach=args.mach,
        speed_of_sound_mps=args.speed_of_sound_mps,
        chord_m=args.chord_m,
        pivot_xc=args.pivot_xc,
        moment_ref_xc=args.moment_ref_xc,
    )
    items: list = list(args.maneuver or [])
    named: list[tuple[str, mv.Maneuver]] = []
    if items:
        named += mv.parse_list(items, cond, where="--maneuver")
    for f in args.maneuvers or []:
        content = _read_yaml(f)
        if isinstance(content, dict) and "maneuvers" in content:
            content = content["maneuvers"]
        named += mv.parse_list(content, cond, where=f)
    if not named:
        raise UsageError("give at least one --maneuver SPEC or --maneuvers FILE.yaml")
    names = [n for n, _ in named]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise UsageError(f"maneuver name {dup!r} used twice; name them in the YAML file")
    dt = args.dt_s if args.dt_s is not None else default_step(cond)
    if not (dt > 0 and math.isfinite(dt)):
        raise UsageError(f"--dt-s must be positive, got {dt}")
    motions = [m.sample(dt, name=n) for n, m in named]
    model = aero.get(args.model)
    # simulate everything in memory first: nothing is written unless all of it succeeds
    by_len: dict = {}
    for i, m in enumerate(motions):
        by_len.setdefault(len(m), []).append(i)
    results: dict[int, dict] = {}
    for idx in by_len.values():
        loads = model.simulate([motions[i] for i in idx], cond, start=args.start)
        for j, i in enumerate(idx):
            results[i] = loads.item(j)
    meta = {"fidelity": model.fidelity, "model": model.name, "relative_cost": model.relative_cost,
            "start": args.start, "source": f"rbfnet {__version__} simulate --model {model.name}"}
    hists = [history.from_simulation(m, results[i], cond, meta) for i, m in enumerate(motions)]
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a folder")
    paths = history.write_many(out, hists)
    if not args.quiet:
        steps = sum(len(m) for m in motions)
        print(f"wrote {len(paths)} file(s) to {out} ({args.model}, M = {cond.mach:g}, dt = {dt:g} s, {steps} steps)")
        for p in paths:
            print(f"  {p}")
    return 0


# ----------------------------------------------------------------------------------------------
# entry point
# ----------------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    from . import aero
    from . import maneuvers as mv

    p = _Parser(
        prog="rbfnet",
        description="Reduced-order models of unsteady airfoil loads (RBF recurrent networks).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  rbfnet simulate --model beddoes-leishman --mach 0.3 --out data/bl "
        "--maneuver chirp-pitch:amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3\n"
        "run 'rbfnet COMMAND --help' for a command's options.",
    )
    p.add_argument("--version", action="version", version=f"rbfnet {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    s = sub.add_parser(
        "simulate",
        help="simulate maneuvers with a level of the aerodynamic model hierarchy, one CSV per maneuver",
        description="Simulate maneuvers with a built-in aerodynamic model; writes one time-history CSV per maneuver.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=SIMULATE_EXAMPLES + mv.describe() + "\n\nmodels (relative cost per simulated second):\n"
        + "\n".join(f"  {n:17s} {c.relative_cost:<5g} {c.description}" for n, c in aero.REGISTRY.items()),
    )
    s.add_argument("--model", required=True, metavar="NAME", help=f"one of: {', '.join(aero.REGISTRY)}")
    s.add_argument("--maneuver", action="append", metavar="SPEC", help="KIND:key=value,... (repeatable)")
    s.add_argument("--maneuvers", action="append", metavar="FILE.yaml", help="a YAML list of maneuvers (repeatable)")
    s.add_argument("--mach", type=float, required=True, help="free-stream Mach number")
    s.add_argument("--chord-m", type=float, default=1.0, help="chord (m), default 1")
    s.add_argument("--speed-of-sound-mps", type=float, default=340.3, help="speed of sound (m/s), default 340.3")
    s.add_argument("--pivot-xc", type=float, default=0.25, help="pitch axis, fraction of chord, default 0.25")
    s.add_argument("--moment-ref-xc", type=float, default=0.25, help="moment reference, fraction of chord, default 0.25")
    s.add_argument("--dt-s", type=float, default=None, help="time step (s); default: 1/2/5e-j s below 0.01 c/V")
    s.add_argument("--start", choices=("steady", "impulsive"), default="steady",
                   help="flow at t=0: in equilibrium with the motion (default) or at rest (the CFD start)")
    s.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    s.add_argument("--quiet", action="store_true", help="print nothing on success")
    s.add_argument("--debug", action="store_true", help="show tracebacks")
    s.set_defaults(func=cmd_simulate)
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
