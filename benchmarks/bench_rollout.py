"""Rollout speed: free runs of a trained ROM over batches of maneuvers, against a plain loop.

Batches of 1, 64 and 1024 maneuvers x 3000 steps (harmonic pitch and plunge of random amplitude and
frequency inside the quickstart's training range). For each batch it times, best of --repeat:

* ``rbfnet``: ``ROM.predict_inputs`` (the NumPy inference path, with the divergence guard on);
* ``torch rollout``: ``NARX.rollout`` under ``torch.no_grad`` (the differentiable training path);
* ``plain loop``: the one-step torch module called once per step, written the obvious way
  (concatenate the lags, call the module, append), the baseline a user would write;

and prints microseconds per step (wall time / steps) and maneuvers per second, with the plain
loop's time over rbfnet's in the same run. On a GPU (``--device cuda``) the torch paths run there.
Then one maneuver from its motion to its loads (``rom.predict``: the input channels, a physics model's
states included where the ROM has them, and the free run), and the cost of one call inside a simulator's loop (``examples/flight_loop.py``), one maneuver,
one step a call, median over --calls calls of a harmonic pitch: ``rom.stepper().step`` (the ROM's
compiled step, ``rbfnet.native``, where it builds), the same stepper on its NumPy path
(``RBFNET_KERNEL=0``: no compiler) and the TorchScript export's ``forward(motion, state)`` (a ROM
with ``model.states`` runs its physics model's chain in each).

    python benchmarks/bench_rollout.py [--checkpoint runs/quickstart/best.pt | --config configs/stall.yaml]
                                       [--repeat 3] [--steps 3000]

Without --checkpoint it trains a short quickstart ROM first (about 20 s); with --config, that
config's ROM in full (``configs/stall.yaml``: 600 centres and input memory, about a minute). The
time per step depends on the ROM's shape (centres, lags, inputs), not on the motions' range. The
torch rollout holds the inputs' share of every distance, (batch, steps, centres) doubles: for 600
centres, 1024 x 3000 steps are 15 GB, so the stall ROM is timed on batches of 1 and 64 only. Targets on 2 CPU cores
(issue 4): <= 10 us per step for one maneuver; 1024 x 3000 steps in <= 1.5 s.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch

import rbfnet
from rbfnet import config, training
from rbfnet import maneuvers as mv


def _rom(path: str | None, config_path: str | None = None):
    if path:
        return rbfnet.load(path)
    root = Path(__file__).resolve().parents[1]
    if config_path:
        cfg = config.load(config_path, ["tracking.tensorboard=false"])
    else:
        cfg = config.load(
            root / "configs" / "quickstart.yaml",
            ["training.phases.0.epochs=8", "training.phases.1.epochs=0", "tracking.tensorboard=false"],
        )
    with tempfile.TemporaryDirectory() as tmp:
        cfg["data"]["cache_dir"] = str(Path(tmp) / "cache")
        return training.train(cfg, quiet=True).rom


def _inputs(rom, batch: int, steps: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    duration = (steps - 1) * rom.dt_s
    for b in range(batch):
        if b % 2:
            spec = (
                f"harmonic-plunge:alpha0_deg={rng.uniform(-3, 3):.2f},amp_m={rng.uniform(0.05, 0.4):.3f},"
                f"freq_hz={rng.uniform(1, 5):.2f},duration_s={duration:.6f}"
            )
        else:
            spec = (
                f"harmonic-pitch:alpha0_deg={rng.uniform(-3, 3):.2f},amp_deg={rng.uniform(1, 5):.2f},"
                f"freq_hz={rng.uniform(0.5, 5):.2f},duration_s={duration:.6f}"
            )
        m = mv.parse(spec, rom.condition).sample(rom.dt_s)
        out.append(rom.base_inputs(m, rom.condition)[:steps])
    return out


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


@torch.no_grad()
def _plain_loop(net, u: torch.Tensor, y0: torch.Tensor) -> torch.Tensor:
    """The obvious per-step loop: y[k+1] = net([y[k], ..., y[k-n+1], u[k+lead], ..., u[k-n+1]])."""
    B, T, m = u.shape
    n, lead = net.n_lags, net.lead
    ys = [y0] * n  # steady past: n copies of y0, newest last
    us = [u[:, 0]] * (n - 1)  # and of u[0]
    out = [y0]
    for k in range(T - 1):
        us = us + [u[:, k]]
        u_lags = us[::-1][:n]  # u[k], ..., u[k-n+1]
        if lead:
            u_lags = [u[:, k + 1]] + u_lags  # u[k+1] first
        x = torch.cat(ys[::-1][:n] + u_lags, dim=-1)
        y = net(x)
        ys.append(y)
        out.append(y)
    return torch.stack(out, dim=1)


def _per_call(rom, calls: int, passes: int = 5, also: dict | None = None) -> dict[str, float]:
    """Microseconds of one step call: rom.stepper() (compiled where it builds), the same on NumPy
    and the TorchScript module (a ROM with a physics model's states runs that model's chain in
    each), each the lowest of ``passes`` passes'
    medians over ``calls`` calls (a fresh stepper and state each pass): this machine's speed drifts
    by up to 1.6x between stretches of seconds, which one pass's median reports as the ROM's.
    ``also``: name -> a function returning seconds, run once a pass too, its lowest returned under
    its name (so that it is sampled across the same stretches)."""
    from rbfnet import export

    w, amp, dt = 2 * np.pi * 2.0, np.radians(3.0), rom.dt_s
    # (theta, theta_dot, theta_ddot) of a harmonic pitch: the accelerations too, which the effective
    # input set and a physics model's states (model.states) read
    motion = [
        (amp * np.sin(w * k * dt), amp * w * np.cos(w * k * dt), -amp * w * w * np.sin(w * k * dt))
        for k in range(calls + 1)
    ]

    def stepper(numpy: bool = False) -> float:
        # the NumPy path as a machine without a C compiler runs it (RBFNET_KERNEL=0 at construction)
        saved = os.environ.get("RBFNET_KERNEL")
        os.environ["RBFNET_KERNEL"] = "0" if numpy else (saved or "1")
        try:
            sim = rom.stepper()
        finally:
            if saved is None:
                del os.environ["RBFNET_KERNEL"]
            else:
                os.environ["RBFNET_KERNEL"] = saved
        th, th_dot, th_ddot = motion[0]
        sim.step(th, th_dot, theta_ddot=th_ddot)
        t = []
        for th, th_dot, th_ddot in motion[1:]:
            t0 = time.perf_counter()
            sim.step(th, th_dot, theta_ddot=th_ddot)
            t.append(time.perf_counter() - t0)
        return 1e6 * float(np.median(t))

    with tempfile.TemporaryDirectory() as tmp:
        module = torch.jit.load(str(export.to_torchscript(rom, Path(tmp) / "rom.ts")))
    row = lambda th, th_dot, th_ddot: torch.tensor([[th, th_dot, 0.0, 0.0, th_ddot, 0.0]], dtype=torch.float64)  # noqa: E731

    def scripted() -> float:
        with torch.no_grad():
            _, state = module.start(row(*motion[0]))
            t = []
            for th, th_dot, th_ddot in motion[1:]:
                m = row(th, th_dot, th_ddot)
                t0 = time.perf_counter()
                _, state = module(m, state)
                t.append(time.perf_counter() - t0)
        return 1e6 * float(np.median(t))

    # the passes alternate, so that both paths see the same stretch of the machine's drift
    also = also or {}
    runs = [
        (stepper(), stepper(numpy=True), scripted(), {k: f() for k, f in also.items()}) for _ in range(max(1, passes))
    ]
    out = {
        "rom.stepper()": min(r[0] for r in runs),
        "rom.stepper() on NumPy": min(r[1] for r in runs),
        "TorchScript module": min(r[2] for r in runs),
    }
    out.update({k: min(r[3][k] for r in runs) for k in also})
    return out


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint")
    ap.add_argument("--config", help="train this config's ROM in full instead (without --checkpoint)")
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    ap.add_argument("--plain-max-batch", type=int, default=1024, help="skip the plain loop above this batch")
    ap.add_argument("--calls", type=int, default=2000, help="step calls timed for the per-call latency")
    ap.add_argument("--passes", type=int, default=5, help="passes of the per-call timings, the fastest kept")
    args = ap.parse_args(argv)
    rom = _rom(args.checkpoint, args.config)
    dev = torch.device(args.device)
    net = rom.net.to(dev)
    # a fused ROM (a cascade) predicts through its secondary first: only the ROM's own paths time
    # it whole (the torch rollout and the plain loop below run one network)
    stages = rom.stages()
    fused = len(stages) > 1
    print(
        f"ROM: n = {net.n_lags}, {net.n_centers} centres, {net.n_in} inputs"
        f"{f' ({len(rom.memory)} of them memory)' if rom.memory else ''}, lead {net.lead}, "
        f"the RBF on {net.rbf_dim} of {net.dim} regressor entries; "
        f"{args.steps} steps of {rom.dt_s:g} s; torch on {dev}, {torch.get_num_threads()} threads"
        + (
            f"; {len(stages)} stages of {', '.join(str(s.net.n_centers) for s in stages[::-1])} centres "
            "(first stage first; only rbfnet's own paths run them all)"
            if fused
            else ""
        )
    )
    print(f"{'batch':>6} {'path':>14} {'seconds':>9} {'us/step':>9} {'maneuvers/s':>12} {'plain/this':>10}")
    rows = []
    for B in args.batches:
        u = _inputs(rom, B, args.steps)
        times = {"rbfnet": _best(lambda: rom.predict_inputs(u), args.repeat)}  # noqa: B023 (timed here, now)
        if not fused:
            ub = torch.as_tensor(rom.u_norm(np.stack(u)), dtype=rom.dtype, device=dev)  # (B, T, m)
            y0 = net.steady_state(ub[:, 0])
            with torch.no_grad():
                times["torch rollout"] = _best(lambda: net.rollout(ub, y0=y0), args.repeat)  # noqa: B023
            if B <= args.plain_max_batch:
                times["plain loop"] = _best(lambda: _plain_loop(net, ub, y0), max(1, args.repeat - 1))  # noqa: B023
        for path, s in times.items():
            ratio = f"{'':>10}" if fused else f"{times.get('plain loop', float('nan')) / s:10.1f}"
            print(f"{B:6d} {path:>14} {s:9.3f} {1e6 * s / args.steps:9.1f} {B / s:12.0f} {ratio}")
            rows.append({"batch": B, "path": path, "seconds": s, "us_per_step": 1e6 * s / args.steps})
    if not fused:
        # the same free run, whichever path: a check that the timings compare like with like
        u = _inputs(rom, 2, 300)
        ub = torch.as_tensor(rom.u_norm(np.stack(u)), dtype=rom.dtype, device=dev)
        y0 = net.steady_state(ub[:, 0])
        a = rom.y_norm(np.stack(rom.predict_inputs(u)))
        b = net.rollout(ub, y0=y0).detach().cpu().numpy()
        c = _plain_loop(net, ub, y0).cpu().numpy()
        print(
            f"max |difference| between paths (standardised): rollout {np.abs(a - b).max():.1e}, "
            f"plain {np.abs(a - c).max():.1e}"
        )
    net.to("cpu")
    # one maneuver from its motion to its loads: the input channels (a physics model's states
    # included, model.states), then the free run, as `rbfnet predict` does it
    m = mv.parse(f"harmonic-pitch:amp_deg=3,freq_hz=2,duration_s={(args.steps - 1) * rom.dt_s:.6f}", rom.condition)
    motion = m.sample(rom.dt_s)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a range warning of the stall ROM's: the timing is what counts here
        # sampled once a pass of the step-call timings, the lowest kept (best of --repeat each time)
        also = {"predict": lambda: _best(lambda: rom.predict(motion), args.repeat)}
        if rom.states is not None:
            also["states"] = lambda: _best(lambda: rom.state_columns(motion, rom.condition), args.repeat)
        calls = _per_call(rom, args.calls, args.passes, also)
    t_pred = calls.pop("predict")
    share = ""
    if rom.states is not None:
        share = f", of which the {rom.states} model's states {1e6 * calls.pop('states') / len(motion):.1f}"
    print(
        f"motion to loads, rom.predict of one maneuver: {1e6 * t_pred / len(motion):.1f} us a step{share} "
        f"(the lowest of {args.passes} passes, each the best of {args.repeat})"
    )
    rows.append({"batch": 1, "path": "predict", "seconds": t_pred, "us_per_step": 1e6 * t_pred / len(motion)})
    for path, us in calls.items():
        print(f"one step call, {path}: {us:.1f} us (the lowest of {args.passes} passes' medians of {args.calls})")
    return rows


if __name__ == "__main__":
    main()
