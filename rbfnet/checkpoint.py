"""Checkpoints: one file with tensors and plain types only, written atomically.

Loaded with ``torch.load(..., weights_only=True)`` only, so a checkpoint can never run code. A
checkpoint carries everything that rebuilds the ROM (network hyper-parameters and weights,
normalisers, input set, lag order, time step, condition, training envelope, the resolved config,
and for a fused ROM the whole secondary ROM), a format name and version, and optionally the
training state that ``--resume`` continues from.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
import torch

from .atomic import replace
from .conditions import Condition
from .data.normalizer import Normalizer
from .inputs import INPUT_SETS
from .narx import NARX
from .rom import ROM

__all__ = ["FORMAT", "VERSION", "CheckpointError", "to_dict", "from_dict", "save", "load", "read"]

FORMAT = "rbfnet.rom"
#: 2: input memory channels (``memory``); version-1 files load as ROMs without them
#: 3: a physics model's hidden states as inputs (``states``); older files load as ROMs without them
#: 4: that model's fitted constants (``state_constants``); older files read its published table
VERSION = 4


class CheckpointError(ValueError):
    """A file that is not a usable rbfnet checkpoint; the message names the file."""


def _net_dict(net: NARX) -> dict:
    return {
        "hyper": {
            "n_out": net.n_out,
            "n_in": net.n_in,
            "n_lags": net.n_lags,
            "n_centers": net.n_centers,
            "width": net.width,
            "linear": net.linear,
            "lead": net.lead,
            "rbf_lags": net.rbf_lags,
            # a Mach-scheduled head (checkpoints from before it had none: the defaults, 0 and -1)
            "head_order": net.head_order,
            "mach_index": net.mach_index,
            "mach_scale": net.mach_scale,
            "mach_offset": net.mach_offset,
            # input channels the Gaussians do not see (checkpoints from before: none)
            "blind_inputs": list(net.blind_inputs),
            "linear_order": net.linear_order,
        },
        "state": {k: v.detach().cpu().clone() for k, v in net.state_dict().items()},
    }


def to_dict(rom: ROM) -> dict:
    """The ROM as nested dicts of tensors and plain types."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "net": _net_dict(rom.net),
        "u_norm": rom.u_norm.to_dict(),
        "y_norm": rom.y_norm.to_dict(),
        "inputs": rom.inputs,
        "with_mach": rom.with_mach,
        "memory": list(rom.memory),
        "states": rom.states,
        "state_constants": dict(rom.state_constants),
        "outputs": list(rom.outputs),
        "dt_s": rom.dt_s,
        "condition": rom.condition.to_dict(),
        "envelope": {k: float(v) for k, v in rom.envelope.items()},
        "input_range": {k: [float(a), float(b)] for k, (a, b) in rom.input_range.items()},
        "config": rom.config,
        "secondary": to_dict(rom.secondary) if rom.secondary is not None else None,
        "strategy": rom.strategy,
        "time_base": rom.time_base,
        "load_scaling": rom.load_scaling,
        "mach_order": rom.mach_order,
    }


def from_dict(d: dict, where: str = "checkpoint") -> ROM:
    """Rebuild a ROM (on the CPU, in the stored dtype)."""
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise CheckpointError(
            f"{where}: not an rbfnet checkpoint (format {d.get('format') if isinstance(d, dict) else type(d).__name__!r})"
        )
    v = d.get("version")
    if not isinstance(v, int) or v > VERSION:
        raise CheckpointError(
            f"{where}: checkpoint format version {v} is newer than this rbfnet understands ({VERSION}); upgrade rbfnet"
        )
    try:
        hyper = d["net"]["hyper"]
        net = NARX(**hyper)
        state = d["net"]["state"]
        net.to(state["rbf.centers"].dtype)
        net.load_state_dict(state)
        secondary = from_dict(d["secondary"], where + " (secondary)") if d.get("secondary") is not None else None
        rom = ROM(
            net=net,
            u_norm=Normalizer.from_dict(d["u_norm"]),
            y_norm=Normalizer.from_dict(d["y_norm"]),
            inputs=d["inputs"],
            outputs=d["outputs"],
            dt_s=float(d["dt_s"]),
            condition=Condition(**d["condition"]),
            with_mach=bool(d["with_mach"]),
            secondary=secondary,
            envelope=d.get("envelope"),
            input_range={k: tuple(v) for k, v in (d.get("input_range") or {}).items()},
            config=d.get("config") or {},
            memory=tuple(float(t) for t in d.get("memory") or ()),
            # checkpoints from before fusion strategies fused by inputs (Eq. 7)
            strategy=d.get("strategy", "inputs"),
            # checkpoints from before ROMs across Mach numbers held one condition
            time_base=d.get("time_base", "physical"),
            load_scaling=d.get("load_scaling", "none"),
            mach_order=int(d.get("mach_order", 0)),
            states=d.get("states"),
            # checkpoints from before model.states_fit read the published table
            state_constants=d.get("state_constants") or {},
        )
        _check_consistent(rom, where)
        return rom
    except CheckpointError:
        raise
    except (KeyError, TypeError, RuntimeError, ValueError) as exc:
        raise CheckpointError(f"{where}: incomplete or inconsistent checkpoint ({type(exc).__name__}: {exc})") from None


def _check_consistent(rom: ROM, where: str) -> None:
    """Refuse, at load time, a checkpoint whose parts do not fit together (edited or assembled
    from different runs): it would load and then fail in a prediction or an export with a message
    that names no file."""
    net = rom.net
    n_in = len(rom.u_norm.mean)
    problems = []
    if len(rom.outputs) != net.n_out or len(rom.y_norm.mean) != net.n_out:
        problems.append(
            f"{len(rom.outputs)} outputs and a {len(rom.y_norm.mean)}-channel output scaling for a map of {net.n_out}"
        )
    if n_in != net.n_in or len(rom.u_norm.std) != n_in:
        problems.append(f"a {n_in}-channel input scaling for a map of {net.n_in} inputs")
    if not all(math.isfinite(t) and t > 0 for t in rom.memory):
        problems.append(f"memory time constants {list(rom.memory)}")
    elif rom.inputs in INPUT_SETS and len(rom.input_names()) != net.n_in:
        problems.append(
            f"{len(rom.input_names())} input channels ({', '.join(rom.input_names())}) for a map of {net.n_in}"
        )
    if not (math.isfinite(rom.dt_s) and rom.dt_s > 0):
        problems.append(f"time step {rom.dt_s!r}")
    if not all(np.isfinite(a).all() for a in (rom.u_norm.mean, rom.u_norm.std, rom.y_norm.mean, rom.y_norm.std)):
        problems.append("non-finite scalings")
    if not all(torch.isfinite(t).all() for t in net.state_dict().values()):
        problems.append("non-finite weights")
    sec = rom.secondary
    if sec is not None and sec.states is not None and sec.state_constants != rom.state_constants:
        # the secondary reads the primary's state columns (rbfnet.fusion): one chain for both
        problems.append(
            f"state constants {rom.state_constants} and the secondary's {sec.state_constants} (one chain feeds both)"
        )
    missing = [o for o in rom.outputs if rom.envelope and o not in rom.envelope]
    if missing:
        problems.append(f"no envelope for {missing}")
    if problems:
        raise CheckpointError(f"{where}: inconsistent checkpoint: {'; '.join(problems)}")


def atomic_save(obj, path: str | os.PathLike) -> Path:
    """torch.save through :func:`rbfnet.atomic.replace`: readers never see half a checkpoint."""
    return replace(path, lambda fh: torch.save(obj, fh), binary=True)


def save(rom: ROM, path: str | os.PathLike, training: dict | None = None) -> Path:
    """Write a ROM (and optionally the training state for --resume) atomically."""
    d = to_dict(rom)
    if training is not None:
        d["training"] = training
    return atomic_save(d, path)


def read(path: str | os.PathLike) -> dict:
    """The raw checkpoint dict, loaded with weights_only=True (no code can run)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        d = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated files, pickles with code, other formats, the OS refusing
        cause = exc
        while cause is not None and not isinstance(cause, OSError):  # torch may wrap the OS's error
            cause = cause.__cause__ or cause.__context__
        if isinstance(cause, OSError) and cause.strerror:
            raise CheckpointError(f"{path}: cannot read: {cause.strerror}") from None
        raise CheckpointError(f"{path}: {_unreadable(exc)}") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not an rbfnet checkpoint")
    return d


def _unreadable(exc: Exception) -> str:
    """Why torch.load(weights_only=True) refused a file, in one line."""
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))
    unsafe = re.search(r"Unsupported global: GLOBAL ([\w.]+)", text)
    if unsafe:
        return (
            f"refused: the file holds a Python object ({unsafe.group(1)}) besides tensors and plain types, "
            "and loading it could run code; rbfnet loads checkpoints with weights_only=True only"
        )
    if "zip archive" in text or "central directory" in text:
        return "not a complete checkpoint: its zip archive is unreadable (truncated or corrupted)"
    return "not an rbfnet checkpoint (not a PyTorch file that loads with weights_only=True)"


def load(path: str | os.PathLike, device: str | torch.device = "cpu") -> ROM:
    """The ROM stored at ``path``."""
    rom = from_dict(read(path), str(path))
    return rom.to(device)
