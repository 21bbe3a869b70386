"""Training speed: the teacher-forcing and free-running phases of the quickstart, samples per second.

Trains ``configs/quickstart.yaml`` (96 centres, six 3-s chirps at 1 ms: about 18k training rows)
with the phases' epochs fixed and validation every epoch turned off except at the end, and prints
for each phase its wall time and its throughput:

* teacher forcing: training rows x epochs / s (each epoch is one pass over every one-step
  regressor, with the ridge re-solve of the head);
* free running: predicted rollout steps x optimiser iterations / s (each L-BFGS iteration
  backpropagates through ``windows`` rollouts of the epoch's horizon; line-search evaluations
  come on top and are not counted, so this is a lower bound on the work done);
* backpropagation through time over whole maneuvers: one rollout of every training maneuver in
  one batch from its first n true outputs, forward and backward, steps x maneuvers / s (what a
  free phase with ``horizons: [0]`` costs per iteration; long horizons are where the cost of the
  backward pass shows).

    python benchmarks/bench_training.py [--teacher-epochs 20] [--free-epochs 4] [--device cpu]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch

from rbfnet import config, training
from rbfnet.conditions import Condition
from rbfnet.data.source import load_sources

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(ROOT / "configs" / "quickstart.yaml"))
    ap.add_argument("--teacher-epochs", type=int, default=20)
    ap.add_argument("--free-epochs", type=int, default=4)
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    args = ap.parse_args(argv)
    big = 10**6  # validate only when a phase ends
    cfg = config.load(
        args.config,
        [
            f"training.phases.0.epochs={args.teacher_epochs}",
            f"training.phases.1.epochs={args.free_epochs}",
            f"training.validate_every={big}",
            f"training.patience={big}",
            "tracking.tensorboard=false",
            f"device={args.device}",
        ],
    )
    with tempfile.TemporaryDirectory() as tmp:
        cfg["data"]["cache_dir"] = str(Path(tmp) / "cache")
        cond = Condition(**cfg["condition"])
        # the levels' data into the cache first, not part of the timing; the trainer counts the rows
        hist, val = (
            load_sources(cfg["data"][s], cond, cfg["data"]["dt_s"], cfg["data"]["cache_dir"])
            for s in ("train", "validation")
        )
        trainer = training.Trainer(cfg, hist, val)
        t0 = time.perf_counter()
        res = training.train(cfg, quiet=True)
        total = time.perf_counter() - t0
    n = cfg["model"]["n_lags"]
    rows = int(sum(int(L) - n for L in trainer.len_tr))  # one-step regressors per teacher epoch
    free = cfg["training"]["phases"][1]
    horizons = list(free.get("horizons", [0])) or [0]
    mean_h = sum(h or max(trainer.len_tr) for h in horizons) / len(horizons)
    steps_per_iter = int(free["windows"]) * mean_h  # predicted steps per optimiser iteration
    t_teacher, t_free = res.times.get("teacher_0", float("nan")), res.times.get("free_1", float("nan"))
    teacher_rate = rows * args.teacher_epochs / t_teacher
    free_rate = steps_per_iter * int(free["steps_per_epoch"]) * args.free_epochs / t_free
    print(
        f"quickstart on {args.device}, {torch.get_num_threads()} threads: {rows} training rows, "
        f"{cfg['model']['n_centers']} centres; whole run {total:.1f} s (initial fit {res.times.get('init', 0):.1f} s)"
    )
    print(f"teacher forcing: {args.teacher_epochs} epochs in {t_teacher:.1f} s = {teacher_rate:,.0f} samples/s")
    print(
        f"free running:    {args.free_epochs} epochs x {free['steps_per_epoch']} {free['optimizer']} iterations x "
        f"{free['windows']} windows of {mean_h:.0f} steps (mean of {horizons}) in {t_free:.1f} s = "
        f"{free_rate:,.0f} rollout steps/s (line-search evaluations not counted)"
    )
    # one gradient of the whole-maneuver free-run loss (the free phase's own loss, horizon 0)
    from rbfnet import epochs

    u, y, mask = epochs.windows(trainer, 0, 0)  # (B, T, m), (B, T, p), (B, T)
    trainer.net.zero_grad(set_to_none=True)
    t0 = time.perf_counter()
    loss, _ = epochs.free_loss(trainer, u, y, mask)
    loss.backward()
    t_bptt = time.perf_counter() - t0
    steps = int(mask[:, n:].sum())  # predicted steps of the batch
    bptt_rate = steps / t_bptt
    print(
        f"whole maneuvers: {u.shape[0]} rollouts of up to {u.shape[1] - n} steps, forward + backward in "
        f"{t_bptt:.2f} s = {bptt_rate:,.0f} rollout steps/s"
    )
    return {"teacher_samples_per_s": teacher_rate, "free_steps_per_s": free_rate, "bptt_steps_per_s": bptt_rate}


if __name__ == "__main__":
    main()
