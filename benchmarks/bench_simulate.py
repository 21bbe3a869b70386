"""Speed of the model hierarchy on the paper's training set at CFD resolution.

Six 3-s chirps (three pitch, three plunge; Ghoreyshi et al. 2013, Fig. 4) at dt = 5e-5 s, i.e.
60,001 steps each, M = 0.3, c = 1 m. Prints wall time per level (best of --repeat runs) and
microseconds per maneuver-step. Target (issue 2): beddoes-leishman under 5 s on 2 cores.

    python benchmarks/bench_simulate.py [--repeat 3] [--batch 6]
"""

from __future__ import annotations

import argparse
import os
import time

from rbfnet import aero
from rbfnet import maneuvers as mv
from rbfnet.conditions import Condition

SPECS = [f"chirp-pitch:alpha0_deg={a},amp_deg=5,f0_hz=1,f1_hz=6,duration_s=3" for a in (-5, 0, 5)] + [
    f"chirp-plunge:alpha0_deg={a},amp_m=0.5,f0_hz=1,f1_hz=6,duration_s=3" for a in (-5, 0, 5)
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch", type=int, default=6, help="number of maneuvers (the six chirps, cycled)")
    ap.add_argument("--dt", type=float, default=5e-5)
    args = ap.parse_args()
    cond = Condition(mach=0.3)
    t0 = time.perf_counter()
    motions = [mv.parse(SPECS[i % 6]).sample(args.dt, name=f"m{i}") for i in range(args.batch)]
    t_sample = time.perf_counter() - t0
    steps = sum(len(m) for m in motions)
    print(f"{args.batch} maneuvers x {len(motions[0])} steps (dt = {args.dt:g} s), cpus = {os.cpu_count()}")
    print(f"  sampling the maneuvers: {t_sample:.3f} s")
    print(f"  {'level':18s} {'best [s]':>9s} {'us/step':>9s}")
    for name in aero.BUILTIN:  # the CFD levels take hours on this set
        model = aero.get(name)
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            model.simulate(motions, cond)
            best = min(best, time.perf_counter() - t0)
        print(f"  {name:18s} {best:9.3f} {best / steps * 1e6:9.3f}")
    print("target: beddoes-leishman < 5 s for the six maneuvers at dt = 5e-5 s")


if __name__ == "__main__":
    main()
