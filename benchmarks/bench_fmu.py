"""The cost of one ROM step inside a simulator's loop, per path, in one run on one machine.

A harmonic pitch (3 deg, 2 Hz) is stepped one ROM step a call, the loads read each step:

* ``rom.stepper()``: the Python stepper (its compiled step, the FMU's C called through ctypes,
  where it builds), ``rom.stepper() on NumPy`` (the same without a C compiler) and ``TorchScript
  module``: the export's ``forward(motion, state)``, timed as ``benchmarks/bench_rollout.py`` times them;
* ``FMU via FMPy``: the FMU (``rbfnet export --out rom.fmu``) through FMPy's FMI 2.0 API from
  Python: setReal, getReal and doStep a step, each a ctypes call;
* ``FMU, native host``: the same FMU driven by ``benchmarks/fmu_host.c``, a master in C compiled
  here (dlopen, set / get / doStep), the way a simulator written in C or C++ calls it.

Python paths: the median over --calls calls; the native host: the mean over --host-steps steps
(one clock around the loop); each path the fastest of --passes passes (this machine's speed drifts
by up to 1.6x between stretches of seconds). The native host's final loads are checked against ``ROM.predict`` on
the same motion, so the timing is of a run that computes the right thing.

    python benchmarks/bench_fmu.py [--checkpoint runs/quickstart/best.pt | --config configs/stall.yaml]

Without --checkpoint it trains a short quickstart ROM first (about 20 s). Needs a C compiler and
FMPy (the dev extra).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_rollout import _per_call, _rom  # noqa: E402 (the same ROM and the same Python-path timings)

from rbfnet import fmu  # noqa: E402

HOST = Path(__file__).with_name("fmu_host.c")
AMP, FREQ = np.radians(3.0), 2.0


def _motion(dt: float, n: int) -> np.ndarray:
    """(n, 6) states of the harmonic pitch at k dt."""
    w, t = 2 * np.pi * FREQ, np.arange(n) * dt
    out = np.zeros((n, 6))
    out[:, 0], out[:, 1], out[:, 4] = AMP * np.sin(w * t), AMP * w * np.cos(w * t), -AMP * w * w * np.sin(w * t)
    return out


def _fmpy(rom, M, path: Path) -> float:
    nm = len(fmu.motion_names(rom))
    s, ins, outs, _ = fmu.fmpy_instance(path, M[0])
    s.getReal(outs)
    t = []
    for k in range(1, len(M)):
        row = list(M[k, :nm])
        t0 = time.perf_counter()
        s.doStep(currentCommunicationPoint=(k - 1) * rom.dt_s, communicationStepSize=rom.dt_s)
        s.setReal(ins, row)
        s.getReal(outs)
        t.append(time.perf_counter() - t0)
    s.terminate()
    s.freeInstance()
    return 1e6 * float(np.median(t))


def _native(rom, path: Path, steps: int, tmp: Path) -> tuple[float, float]:
    """(us per step, max |loads - ROM.predict| at the last step) of the C host."""
    import zipfile

    cc = fmu.compiler()
    if cc is None:
        raise SystemExit("no C compiler for the native host (set $CC or install gcc)")
    exe = tmp / "fmu_host"
    subprocess.run([cc, "-O2", "-o", str(exe), str(HOST), "-ldl", "-lm"], check=True)
    folder, suffix = fmu.platform_folder()
    d = tmp / "unzipped"
    with zipfile.ZipFile(path) as z:
        z.extractall(d)
    from fmpy import read_model_description

    md = read_model_description(str(path))
    binary = d / "binaries" / folder / f"{md.coSimulation.modelIdentifier}{suffix}"
    nm, p = len(fmu.motion_names(rom)), len(rom.outputs)
    args = [
        str(exe),
        str(binary),
        md.guid,
        str(nm),
        str(p),
        repr(rom.dt_s),
        str(steps),
        repr(float(AMP)),
        repr(float(FREQ)),
    ]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout.split()
    us, last = float(out[0]), np.array([float(v) for v in out[1:]])
    spec = f"harmonic-pitch:alpha0_deg=0,amp_deg=3,freq_hz={FREQ:g},duration_s={steps * rom.dt_s!r}"
    ref = rom.predict(spec, warn=False)[list(rom.outputs)].to_numpy()
    if len(ref) != steps + 1:
        raise SystemExit(f"the reference run has {len(ref)} samples, the host ran {steps + 1}")
    return us, float(np.abs(last - ref[-1]).max())


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint")
    ap.add_argument("--config", help="train this config's ROM in full instead (without --checkpoint)")
    ap.add_argument("--calls", type=int, default=2000, help="step calls timed on the Python paths")
    ap.add_argument("--host-steps", type=int, default=100_000, help="steps of the native host's run")
    ap.add_argument("--passes", type=int, default=5, help="passes of every path, the fastest kept")
    args = ap.parse_args(argv)
    rom = _rom(args.checkpoint, args.config)
    net = rom.net
    print(
        f"ROM: n = {net.n_lags}, {net.n_centers} centres, {net.n_in} inputs, lead {net.lead}"
        f"{', fused' if rom.secondary is not None else ''}; one step = {rom.dt_s:g} s; "
        f"torch {torch.get_num_threads()} threads"
    )
    M = _motion(rom.dt_s, args.calls + 1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = fmu.to_fmu(rom, tmp / "rom.fmu")
        # rom.stepper() (compiled, NumPy) and the TorchScript module, as bench_rollout times them
        times = _per_call(rom, args.calls, args.passes)
        times["FMU via FMPy"] = min(_fmpy(rom, M, path) for _ in range(max(1, args.passes)))
        native = [_native(rom, path, args.host_steps, tmp) for _ in range(max(1, args.passes))]
        times["FMU, native host"], err = min(r[0] for r in native), max(r[1] for r in native)
    if not err <= 1e-9:
        raise SystemExit(f"the native host's loads are {err:.3g} from ROM.predict: the timing is not of the ROM's run")
    for name, us in times.items():
        print(f"one step call, {name}: {us:.2f} us")
    print(
        f"the fastest of {args.passes} passes a path; native host: mean of {args.host_steps} steps; its loads at the last step are {err:.1e} from ROM.predict"
    )
    print(
        f"the native host is {times['rom.stepper()'] / times['FMU, native host']:.1f}x faster a step than rom.stepper(), "
        f"{times['rom.stepper() on NumPy'] / times['FMU, native host']:.0f}x than on NumPy"
    )
    return times


if __name__ == "__main__":
    main()
