"""A trained ROM inside a fixed-step simulation loop, the way a flight simulator would use it.

The airframe here is the classic typical section: a rigid wing section on a plunge spring and a
pitch spring about the quarter chord (per metre of span),

    m h_ddot + S th_ddot + k_h h  = L = q c CN      (h up, small angles: lift ~ normal force)
    S h_ddot + I th_ddot + k_t th = M = q c^2 Cm    (nose-up)

released from a pitch deflection. Every ROM step the loop integrates the structure one step
(semi-implicit Euler, accelerations from the last loads: the usual explicit coupling), then asks
the ROM for the loads at the new motion state, through

* ``rom.stepper()`` (``rbfnet.load``): the Python interface, or
* an exported module (``rbfnet export --format torchscript --out rom.ts``): ``start`` once, then
  ``forward(motion, state)`` every step, with the ROM's lag buffer carried as ``state``, or
* the FMU (``rbfnet export --out rom.fmu``), native code run here through FMPy's FMI 2.0 API (``pip
  install fmpy``) as a co-simulation master does: set the motion, read the loads, ``doStep``.

    python examples/flight_loop.py --checkpoint runs/quickstart/best.pt [--module rom.ts | --fmu rom.fmu]
                                   [--steps 3000]

Prints the response (peak pitch and plunge over each 0.5 s) and the time per ROM call.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import torch

import rbfnet
from rbfnet import fmu


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--module", help="a TorchScript export of the same ROM (default: rom.stepper())")
    ap.add_argument("--fmu", help="an FMU export of the same ROM, run through FMPy (default: rom.stepper())")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--theta0-deg", type=float, default=3.0, help="initial pitch deflection")
    args = ap.parse_args(argv)

    rom = rbfnet.load(args.checkpoint)
    dt, c, V = rom.dt_s, rom.condition.chord_m, rom.condition.velocity_mps
    q = 0.5 * 1.225 * V * V  # dynamic pressure (Pa), sea-level density
    m, S, inertia = 200.0, 5.0, 15.0  # kg/m, kg m/m (static unbalance), kg m^2/m
    k_h, k_t = m * (2 * math.pi * 2.0) ** 2, inertia * (2 * math.pi * 5.0) ** 2  # 2 Hz plunge, 5 Hz pitch
    mass = np.array([[m, S], [S, inertia]])

    th, th_dot, h, h_dot = math.radians(args.theta0_deg), 0.0, 0.0, 0.0
    acc = np.zeros(2)  # (h_ddot, th_ddot)
    if args.module and args.fmu:
        raise SystemExit("--module and --fmu: one path at a time")
    if args.module:
        module = torch.jit.load(args.module)
        motion = torch.tensor([[th, th_dot, h, h_dot, 0.0, 0.0]], dtype=torch.float64)
        y, state = module.start(motion)
        cn, cm = (float(v) for v in y[0])
    elif args.fmu:
        slave, ins, outs = _fmu_start(args.fmu, rom, [th, th_dot, h, h_dot, 0.0, 0.0])
        cn, cm = slave.getReal(outs)
    else:
        sim = rom.stepper()
        cn, cm = sim.step(th, th_dot, h, h_dot)
    history = np.zeros((args.steps, 4))  # t, theta, h, CN
    calls = 0.0
    for k in range(args.steps):
        force = np.array([q * c * cn - k_h * h, q * c * c * cm - k_t * th])
        acc = np.linalg.solve(mass, force)
        h_dot += dt * acc[0]
        th_dot += dt * acc[1]
        h += dt * h_dot
        th += dt * th_dot
        t0 = time.perf_counter()
        if args.module:
            motion = torch.tensor([[th, th_dot, h, h_dot, acc[1], acc[0]]], dtype=torch.float64)
            y, state = module(motion, state)
            cn, cm = (float(v) for v in y[0])
        elif args.fmu:
            # the step from the previous instant commits its loads; then the new motion, its loads
            slave.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
            slave.setReal(ins, [th, th_dot, h, h_dot, acc[1], acc[0]][: len(ins)])
            cn, cm = slave.getReal(outs)
        else:
            cn, cm = sim.step(th, th_dot, h, h_dot, theta_ddot=acc[1], h_ddot=acc[0])
        calls += time.perf_counter() - t0
        if not (math.isfinite(cn) and math.isfinite(cm)):
            raise SystemExit(f"step {k}: the ROM returned non-finite loads")
        history[k] = ((k + 1) * dt, th, h, cn)

    per = max(1, int(round(0.5 / dt)))
    print(
        f"typical section at V = {V:.1f} m/s, released from {args.theta0_deg:g} deg; "
        f"{args.steps} steps of {dt:g} s ({'TorchScript module' if args.module else 'FMU' if args.fmu else 'rom.stepper()'})"
    )
    print("  window (s)     peak |theta| (deg)   peak |h| (mm)   peak |CN|")
    for i in range(0, args.steps, per):
        w = history[i : i + per]
        print(
            f"  {w[0, 0]:5.2f}-{w[-1, 0]:5.2f}   {np.degrees(np.abs(w[:, 1]).max()):12.3f}"
            f"   {1e3 * np.abs(w[:, 2]).max():13.3f}   {np.abs(w[:, 3]).max():9.4f}"
        )
    if args.fmu:
        slave.terminate()
        slave.freeInstance()
    us = 1e6 * calls / args.steps
    print(f"ROM calls: {us:.1f} us per step ({args.steps / max(calls, 1e-12):.0f} steps/s)")
    return {"history": history, "us_per_step": us}


def _fmu_start(path: str, rom, motion0: list[float]):
    """An FMU instance initialised at ``motion0`` (theta, theta_dot, h, h_dot, theta_ddot, h_ddot):
    (instance, motion value references, load value references)."""
    from fmpy import read_model_description

    step = float(read_model_description(path).defaultExperiment.stepSize)
    if abs(step - rom.dt_s) > 1e-12 * rom.dt_s:
        raise SystemExit(f"{path}: its step {step:g} s is not the ROM's {rom.dt_s:g} s")
    slave, ins, _, refs = fmu.fmpy_instance(path, motion0)
    return slave, ins, [refs["CN"], refs["Cm"]]


if __name__ == "__main__":
    main()
