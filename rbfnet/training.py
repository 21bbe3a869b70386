"""A training run: config -> data sources -> the secondary ROM of a fused model -> :class:`Trainer`
-> run folder, checkpoints and the test-set summary.

:func:`train` is the entry point of ``train.py``, ``rbfnet train`` and the scripts; what one ROM's
training does (initialisation, teacher forcing, free-running fine-tuning, validation, resume) is
:mod:`rbfnet.trainer`, whose :class:`Trainer` and :class:`TrainingResult` are importable from here.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd

from . import checkpoint as ckpt
from . import config as cfgmod
from . import evaluation as ev
from . import executor, plots
from . import settings as typed
from .data.history import History
from .data.source import load_sources, prefetch
from .rom import ROM
from .sequences import Sequences, check_lengths, pad, prepare
from .tracking import Run, abandoned, in_use
from .trainer import Trainer, TrainingResult

__all__ = [
    "Trainer",
    "check_run_folder",
    "Sequences",
    "train",
    "prepare",
    "pad",
    "check_lengths",
    "TrainingResult",
    "secondary_from_config",
    "previous_stage",
]


def train(
    cfg: dict,
    out_dir: str | Path | None = None,
    resume: bool = False,
    quiet: bool | None = None,
    tensorboard: bool | None = None,
) -> TrainingResult:
    """Train a ROM from a resolved config; with ``out_dir``, write a run folder.

    The run folder holds ``config.yaml`` (resolved), ``train.log``, ``tb/`` (TensorBoard),
    ``best.pt``, ``last.pt`` and ``summary.csv`` / ``summary.txt`` (test-set evaluation). A fused
    config with a nested secondary config trains the secondary first into ``secondary/``.
    """
    run = None
    # a fresh run that fails or is interrupted before its first checkpoint leaves no folder behind
    # (bad input writes nothing, and the same command can simply be run again)
    fresh = out_dir is not None and not resume and not (Path(out_dir).exists() and any(Path(out_dir).iterdir()))
    last = Path(out_dir) / "last.pt" if out_dir is not None else None
    if resume and last is not None and last.is_file() and ckpt.read(last).get("training") is None:
        # refused before the run folder is touched (its config.yaml would be rewritten first)
        raise cfgmod.ConfigError(
            f"--resume: {last} holds a model but no training state (not written by a training run); nothing to resume"
        )
    st = typed.of(cfg)
    if out_dir is not None:
        tb = st.tracking.tensorboard if tensorboard is None else tensorboard
        run = Run(out_dir, tensorboard=tb, quiet=quiet, resume=resume)
        run.write_config(cfgmod.dump(cfg))
        if not resume:
            run.layout(_layout(cfg))
    try:
        cond, dt = st.condition, float(st.data.dt_s)
        cache = st.data.cache_dir or (Path(out_dir) / "cache" if out_dir is not None else None)
        # the primary data first: a bad file is refused before the secondary ROM is trained
        t0 = time.perf_counter()
        tb = st.model.time_base
        # CFD levels: their cases run through the config's executor (threads here, or a Dask cluster)
        cfd = {"executor": executor.from_config(dataclasses.asdict(st.data.executor)), "case_dir": st.data.case_dir}
        splits = [list(st.data.train), list(st.data.validation), list(st.data.test)]
        ran = prefetch(splits, cond, dt, cache, tb, cfd, ["data.train", "data.validation", "data.test"])
        if run and ran:
            run.log(f"data: {ran} CFD case(s) run as one campaign ({time.perf_counter() - t0:.1f} s)")
        train_h, val_h, test_h = (
            load_sources(srcs, cond, dt, cache, where, tb, cfd)
            for srcs, where in zip(splits, ("data.train", "data.validation", "data.test"))
        )
        if run:
            run.log(
                f"data: {len(train_h)} training, {len(val_h)} validation, {len(test_h)} test histories "
                f"at dt = {dt:g} s ({time.perf_counter() - t0:.1f} s)"
            )
        for hs, where in ((train_h, "data.train"), (val_h, "data.validation"), (test_h, "data.test")):
            check_lengths(hs, st.model, where)
        spec = previous_stage(cfg) if st.fusion.stages > 1 else st.fusion.secondary
        secondary = secondary_from_config(spec, out_dir, resume, quiet, tensorboard, run, cfg["data"])
        if st.model.n_lags == "auto" and secondary is not None and st.fusion.strategy == "warm-start":
            # a warm start takes the secondary's network, lag order included (the stored dict changes)
            cfg = {**cfg, "model": {**cfg["model"], "n_lags": secondary.n_lags}}
        if cfg["model"]["n_lags"] == "auto":
            cfg = pick_lags(cfg, train_h, val_h, run, secondary)
            if run is not None:
                run.write_config(cfgmod.dump(cfg))  # the run's config holds the lag order it picked
        trainer = Trainer(cfg, train_h, val_h, run, secondary)
        resume_state = None
        if resume and run is not None and run.checkpoint_path("last").is_file():
            d = ckpt.read(run.checkpoint_path("last"))
            resume_state = d.get("training")
            if resume_state is not None and int(resume_state["phase"]) >= len(st.training.phases):
                run.log("resume: training had already finished")

        def save(kind: str, state: dict) -> None:
            if run is None:
                return
            if kind == "best":
                tmp = copy.deepcopy(trainer.net.state_dict())
                if trainer.best_state is not None:
                    trainer.net.load_state_dict(trainer.best_state)
                ckpt.save(trainer.rom, run.checkpoint_path("best"))
                trainer.net.load_state_dict(tmp)
            else:
                ckpt.save(trainer.rom, run.checkpoint_path("last"), training=state)

        result = trainer.fit(resume_state, save)
        if run is not None:
            label = "test" if test_h else "validation"
            table = _summarise(result.rom, test_h or val_h, label, run, trainer)
            _kept_figures(result.rom, run, trainer.step, val_h, test_h)
            metrics = {"best_val_score": result.best_score}
            for o in result.rom.outputs:  # the kept model's mean envelope NRMSE on the test set, %
                col = pd.to_numeric(table.loc[table["channel"] == o, "nrmse_envelope"], errors="coerce")
                if col.notna().any():
                    metrics[f"{label}_nrmse_{o}_pct"] = 100.0 * float(col.mean())
            run.hparams({**_flat(cfg), "fused": secondary is not None}, metrics)
        return result
    except BaseException:
        if run is not None:
            run.close()
            run = None
            if fresh and not any(Path(out_dir).rglob("*.pt")):
                shutil.rmtree(out_dir, ignore_errors=True)
        raise
    finally:
        if run is not None:
            run.close()


def check_run_folder(cfg: dict, out: str | Path, resume: bool) -> tuple[bool, bool]:
    """The checks of a run folder before :func:`train` writes to it: (resume, restarted).

    A fresh run needs an empty or missing ``out``; ``resume`` needs its ``last.pt``, no other
    process writing the folder, and a config that builds the same model as the folder's own
    ``config.yaml`` (the checkpoint could not be loaded into another, and the run's config would
    be rewritten first). A folder abandoned before its first checkpoint (SIGKILL, power) holds
    nothing to resume and must not block the same command run again: it is emptied and the run
    starts afresh (``restarted`` True, ``resume`` False).

    Raises:
        ConfigError: naming the folder and what is wrong with it.
    """
    out = Path(out)
    restarted = abandoned(out)
    if restarted:
        for entry in out.iterdir():
            shutil.rmtree(entry) if entry.is_dir() else entry.unlink()
        resume = False
    if resume and not (out / "last.pt").is_file():
        raise cfgmod.ConfigError(f"--resume: {out / 'last.pt'} does not exist")
    if resume and in_use(out):
        raise cfgmod.ConfigError(f"--resume: {out}: another rbfnet process is writing this run folder")
    if resume and (out / "config.yaml").is_file():
        _same_model(cfg, out / "config.yaml")
    if not resume and out.exists() and any(out.iterdir()):
        raise cfgmod.ConfigError(
            f"--out {out} already holds files; use --resume to continue that run or choose another --out"
        )
    return resume, restarted


def _same_model(cfg: dict, stored_path: Path) -> None:
    """ConfigError when ``cfg`` builds another model than the resolved config at ``stored_path``."""
    old = typed.of(cfgmod.resolve(cfgmod.read_yaml(stored_path, "config file"), str(stored_path)))
    new = typed.of(cfg)
    diff = [
        f"model.{f.name}: {getattr(old.model, f.name)!r} -> {getattr(new.model, f.name)!r}"
        for f in dataclasses.fields(new.model)
        if getattr(new.model, f.name) != getattr(old.model, f.name)
        and not (f.name == "n_lags" and new.model.n_lags == "auto")
    ]
    if new.data.outputs != old.data.outputs:
        diff.append(f"data.outputs: {list(old.data.outputs)!r} -> {list(new.data.outputs)!r}")
    if diff:
        raise cfgmod.ConfigError(
            f"--resume: the config builds another model than the run in {stored_path.parent} ({'; '.join(diff[:3])}); "
            "resume with the run's own config.yaml, or start a new run"
        )


def previous_stage(cfg: dict) -> dict:
    """The config of the ROM before this one in a ``fusion.stages`` cascade of N > 1 stages: the
    same config (data, model, training, seed) with N - 1 stages, named ``NAME_stageN-1``.

    By recursion stage k takes stage k - 1's prediction among its inputs, and stage 1 takes
    ``fusion.secondary``'s (or, with none, is a ROM of the data alone, fused by ``inputs``).
    """
    n = int(cfg["fusion"]["stages"])
    if n < 2:
        raise ValueError(f"previous_stage needs fusion.stages >= 2, got {n}")
    prev = copy.deepcopy(cfg)
    prev["name"] = f"{re.sub(r'_stage[0-9]+$', '', str(cfg['name']))}_stage{n - 1}"
    prev["fusion"]["stages"] = n - 1
    if n - 1 == 1 and prev["fusion"]["secondary"] is None:
        prev["fusion"]["strategy"] = "inputs"  # the first stage has no y~ to use otherwise
    return prev


def secondary_from_config(
    spec, out_dir: Path | None, resume: bool, quiet, tensorboard, run=None, data: dict | None = None
) -> ROM | None:
    """The secondary ROM of ``fusion.secondary``: a checkpoint (``.pt``), a config file (``.yaml``)
    or an inline config mapping; configs are trained first into ``RUN_DIR/secondary`` (reused on
    ``--resume`` once finished). A secondary config that leaves ``data.executor`` or
    ``data.case_dir`` at their defaults takes those of the primary's ``data`` section: the
    low-fidelity cases of a run sent to a cluster (``--scheduler``) go there too.

    Part of a training run, not of :mod:`rbfnet.fusion` (which never touches files)."""
    if spec is None:
        return None
    log = run.log if run is not None else (lambda m: None)
    if isinstance(spec, str) and not spec.endswith((".yaml", ".yml")):
        log(f"fusion: secondary ROM from {spec}")
        return ckpt.load(spec)
    sub = cfgmod.load(spec) if isinstance(spec, str) else cfgmod.resolve(spec, "fusion.secondary")
    if data is not None:
        base = cfgmod.defaults()["data"]
        for key in ("executor", "case_dir"):
            if sub["data"][key] == base[key]:
                sub["data"][key] = copy.deepcopy(data[key])
    sub_dir = Path(out_dir) / "secondary" if out_dir is not None else None
    if resume and sub_dir is not None and (sub_dir / "summary.csv").is_file() and (sub_dir / "best.pt").is_file():
        log("fusion: secondary ROM already trained, loaded from secondary/best.pt")
        return ckpt.load(sub_dir / "best.pt")
    log("fusion: training the secondary (low-fidelity) ROM first")
    return train(sub, sub_dir, resume=False, quiet=quiet, tensorboard=tensorboard).rom


def pick_lags(cfg: dict, train_h: list[History], val_h: list[History], run=None, secondary: ROM | None = None) -> dict:
    """The config with ``model.n_lags`` set to the candidate whose initialised model (k-means++
    centres, ridge head with its strength chosen on validation) has the best free-run validation
    score. The initial fit is the cheap proxy (about a second per candidate on the quickstart);
    ``scripts/ablation.py --only lags`` trains every candidate fully for comparison."""
    scores = {}
    for n in typed.of(cfg).model.lag_candidates:
        trial = copy.deepcopy(cfg)
        trial["model"]["n_lags"] = int(n)
        t = Trainer(trial, train_h, val_h, None, secondary)
        t.initialise()
        scores[int(n)] = t.best_score
    best = min(scores, key=lambda k: (not math.isfinite(scores[k]), scores[k]))
    out = copy.deepcopy(cfg)
    out["model"]["n_lags"] = best
    if run is not None:
        run.log(
            "lag order: auto picked n = {} (validation score of the initial fit by n: {})".format(
                best, ", ".join(f"{n}: {v:.4g}" for n, v in scores.items())
            )
        )
    return out


def _layout(cfg: dict) -> dict:
    """TensorBoard's Custom Scalars page: validation first (what the kept model is chosen on),
    in % of the training envelope, then each phase's loss."""
    st = typed.of(cfg)
    outs = st.data.outputs
    kinds = sorted({ph.kind for ph in st.training.phases if not isinstance(ph, typed.OutputErrorPhase)})
    return {
        "validation (free run on held-out maneuvers)": {
            "score: mean RMSE / envelope over maneuvers and channels": ["val/score"],
            "NRMSE per channel (% of the training envelope)": [f"val/nrmse_{o}_pct" for o in outs],
        },
        "training": {f"{k} loss": [f"{k}/loss"] for k in kinds}
        | (
            # a free loss over windows that grow rises with them: the horizon beside it says so
            {"free rollout horizon (steps; the free loss grows with it)": ["free/horizon"]}
            if any(isinstance(ph, typed.FreePhase) and len(ph.horizons) > 1 for ph in st.training.phases)
            else {}
        ),
    }


def _flat(d: dict, prefix: str = "") -> dict:
    """A nested config as dotted keys (lists as their str) for the HParams dashboard."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
        else:
            out[key] = v if isinstance(v, (str, bool, int, float)) else str(v)
    return out


def _summarise(rom: ROM, hists: list[History], label: str, run, trainer: Trainer):
    """Free-run errors of the kept model on the test set: summary.csv and summary.txt in the run."""
    seqs = rom.sequences(hists)
    preds = rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y], check=False)
    rows = []
    for h, name, p, y, th in zip(hists, seqs.names, preds, seqs.y, seqs.theta):
        period = ev.loop_period(h, rom, len(th))
        rows += ev.metrics(
            name,
            {o: p[:, j] for j, o in enumerate(rom.outputs)},
            {o: y[:, j] for j, o in enumerate(rom.outputs)},
            rom.envelope,
            alpha=th if period else None,
            period_steps=period,
            channels=rom.outputs,
        )
    table = ev.table(rows)
    table.to_csv(run.path / "summary.csv", index=False)
    text = (
        f"free-run errors on the {label} set (from steady flow at the first sample), kept model (best validation score {trainer.best_score:.4g})\n"
        + ev.format_table(table)
        + "\n\ntimes (s): "
        + ", ".join(f"{k} {v:.1f}" for k, v in trainer.times.items())
        + "\n"
    )
    (run.path / "summary.txt").write_text(text)
    # into train.log only: the command prints summary.txt once at the end (not the table twice)
    run.log("summary:\n" + text, console=False)
    return table


def _kept_figures(rom: ROM, run, step: int, val_h: list[History], test_h: list[History]) -> None:
    """TensorBoard figures of the kept model: its free runs (from steady flow with the initial
    loads) on the first validation motion and the first four test motions, with the error panels."""
    ref = rom.condition.moment_ref_xc
    for split, hists in (("validation", val_h[:1]), ("test", test_h[:4])):
        if not hists:
            continue
        seqs = rom.sequences(hists)
        preds = rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y], check=False)
        for name, y, p, mach in zip(seqs.names, seqs.y, preds, seqs.mach):
            fig = plots.time_history(
                np.arange(len(y)) * rom.dt_at(rom.at_mach(mach)),
                {o: y[:, j] for j, o in enumerate(rom.outputs)},
                {"ROM (kept)": {o: p[:, j] for j, o in enumerate(rom.outputs)}},
                channels=rom.outputs,
                title=f"kept model, {split}: {name}",
                moment_ref_xc=ref,
            )
            run.figure(f"kept/{split}/{name}", fig, step)
