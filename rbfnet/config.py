"""Run configuration: documented defaults, YAML files that override them, ``key.sub=value`` overrides.

A config file states only what differs from :data:`DEFAULTS_YAML` (printed by
``python train.py --print-defaults``). Unknown keys are refused with a "did you mean"; values are
checked where a wrong type would only fail later. The resolved config is a plain dict (YAML- and
checkpoint-safe).

Data sources (``data.train`` / ``data.validation`` / ``data.test`` are lists of these)::

    - model: beddoes-leishman            # a level of the built-in hierarchy ...
      maneuvers: configs/maneuvers/paper_training.yaml   # ... a YAML list file, or an inline list
      sim_dt_s: 5.0e-5                   # its simulation step (default: rbfnet simulate's)
      start: steady
      mach: [0.2, 0.3, 0.4]              # (optional) at these Mach numbers instead of condition.mach:
                                         # every maneuver at each, named NAME_M0.2 ... (a multi-condition
                                         # dataset: set model.with_mach)
      ranks: 2                           # (optional, CFD levels) MPI ranks per case (default 1)
    - folder: data/rans                  # or a folder of time-history CSV files
      files: [chirp_*.csv]               # (optional) only the files matching these patterns
    - mcalister: calibration             # or the shipped McAlister (1982) wind-tunnel frames of a split
      cycles: 3                          # (calibration | validation | low-mach), each repeated cycles times
      frames: [10022, 10113]             # (optional) only these frames of the split
"""

from __future__ import annotations

import copy
import difflib
import math
from pathlib import Path
from typing import Any

import yaml

from . import limits, similarity
from .executor import EXECUTORS
from .fusion import strategy as fusion_strategy
from .inputs import INPUT_SETS, MAX_MEMORY, check_states
from .metrics import LOADS
from .output import resolved

__all__ = [
    "ConfigError",
    "DEFAULTS_YAML",
    "defaults",
    "load",
    "resolve",
    "apply_overrides",
    "dump",
    "SOURCE_KEYS",
    "PHASE_KEYS",
    "ACROSS_MACH",
]


class ConfigError(ValueError):
    """A config that cannot be used; the message names the file and the key."""


DEFAULTS_YAML = """\
name: run                 # label of the run in logs and TensorBoard
seed: 0                   # seeds k-means++, batching and torch
device: auto              # auto (cuda when present) | cpu | cuda
dtype: float64            # float64: reproducible to the bit on CPU; float32: faster

condition:                # flight condition of built-in simulations (files carry their own)
  mach: 0.3
  chord_m: 1.0
  speed_of_sound_mps: 340.3
  pivot_xc: 0.25
  moment_ref_xc: 0.25

data:
  dt_s: 1.0e-3            # the ROM's own time step; histories are resampled to it
  outputs: [CN, Cm]
  train: []               # data sources (see the module docstring)
  validation: []          # held-out maneuvers: free-run validation, never split by time
  test: []                # evaluated at the end of training
  cache_dir: null         # simulated histories, keyed by (model, maneuver, condition, dt); null: RUN_DIR/cache,
                          # so a run writes nothing outside its folder; name a folder to share it between runs
  executor:               # where the cases of the CFD levels (openfoam-*) run (rbfnet.executor)
    kind: local           # local: threads on this machine | dask: one task per case on a Dask cluster
    address: null         # dask: the scheduler (tcp://host:8786, or a scheduler file *.json); null: a local
                          # cluster of `jobs` worker processes
    jobs: 1               # cases side by side on this machine (local), or the local cluster's workers (dask)
  case_dir: null          # CFD case folders (with dask: on a filesystem the workers share); null:
                          # $RBFNET_CACHE or ~/.cache/rbfnet, then openfoam/

model:
  inputs: effective       # input set: effective (alpha_e, its rate, q; translation-invariant, generalises
                          # from pitch to plunge) | paper (Eq. 9: theta, q, h/c, h_dot/V)
  with_mach: false        # append the Mach number as an input (a ROM across flight conditions)
  time_base: physical     # what one ROM step is at another Mach number: physical (data.dt_s everywhere) |
                          # convective (the same semichords) | compressible (the same beta^2 semichords)
  load_scaling: none      # none | prandtl-glauert: the network learns beta(M)/beta(M_ref) x the loads
  mach_order: 0           # Mach-scheduled inputs: the set's channels x (M - M_ref)^j, j = 1 .. mach_order;
                          # the scaling and these need with_mach (rbfnet.similarity)
  head_order: 0           # the head's RBF weights and bias polynomials of this order in M - M_ref (rbfnet.narx);
                          # needs with_mach and data at more Mach numbers than the order
  linear_order: 0         # the linear term (its feedback too: the map's poles) polynomial of this order in
                          # M - M_ref; needs with_mach, linear and data at more Mach numbers than the order
  mach_rbf: true          # the Gaussians see the Mach channel; false: blind to it and to the scheduled
                          # inputs, M enters through head_order and the linear term (needs with_mach)
  memory: []              # time constants (semichords c/2V) of first-order lags of the angle input, added
                          # as input channels: the motion's recent past, free of the ROM's own errors
  states: null            # null | beddoes-leishman: a physics model's hidden states (separation f'', vortex
                          # clock and lift; published constants) as input channels (rbfnet.aero.states);
                          # beddoes-leishman-sep adds f', -sep-cn f' and CN'
  states_fit: []          # constants of that model fitted on the training loads before training, e.g.
                          # [tf, tvl, tv, tp, s1, s2] (rbfnet.aero.calibration); []: the published table
  n_lags: 4               # n of Eq. (4); the paper chose 4 by trial; auto: the candidate below whose
  lag_candidates: [1, 2, 3, 4, 5, 6, 7, 8]  # initial (ridge) fit has the best free-run validation score
  n_centers: 96           # RBF centres (a peer fixed-centre RBF NARX needs thousands)
  width: center           # center: one width per centre | dim: one per centre and input
  linear: true            # linear term on the regressor (attached flow is mostly linear)
  lead: 1                 # 1: the map also sees u[k+1]; 0: the paper's Eq. (4)
  rbf_lags: 1             # lags the RBF layer sees (null: all n, as the paper); the linear term sees all:
                          # the Gaussians then cover the current loads and motion, a 5-D space

fusion:
  secondary: null         # low-fidelity ROM: a checkpoint (.pt), a config file (.yaml) or an inline
                          # config, trained first; its predictions y~ join the inputs (with lead 1
                          # the map sees y~[k+1] too)
  strategy: inputs        # inputs: y~ joins the inputs (Eq. 7) | residual: the primary learns y - y~ |
                          # warm-start: the primary starts from the secondary's network (rbfnet.fusion)
  stages: 1               # a cascade of this many ROMs of this config, each with the previous one's
                          # prediction y~ among its inputs (the first with fusion.secondary's, or none):
                          # trained first to last into secondary/secondary/... (rbfnet.training)

training:
  ridge: [1.0e-10, 1.0e-8, 1.0e-6, 1.0e-4, 1.0e-2]   # head initialisation; chosen on validation
  start_weight: 30.0      # weight of each history's first start_steps one-step predictions (its start
  start_steps: 100        # from steady flow) in the ridge and teacher-forcing losses (chosen on validation)
  history_weight: samples # samples: every one-step prediction weighs the same | equal: every history weighs
                          # the same in total (a long quasi-static history then does not drown short fast ones)
  width_scale: 3.0        # initial widths = scale x mean distance to the 3 nearest centres (wide
                          # Gaussians: the static nonlinearity is smooth)
  lloyd_steps: 10         # Lloyd steps after the k-means++ seeding of the centres: each pulls the centres
                          # towards where the samples are dense (0: the seeding alone, spread to the tails)
  phases:                 # run in order, each from the best validated model so far
    - kind: teacher       # one-step loss on the true lags
      solver: ridge       # ridge: centres and widths by Adam, head re-solved by ridge every step; adam: all by Adam
      epochs: 60
      lr: 1.0e-2          # of the centres and (log) widths, in standardised units
      batch_size: 2048    # (solver adam only)
    - kind: free          # closed-loop rollouts, backpropagation through time
      optimizer: lbfgs    # lbfgs: strong-Wolfe L-BFGS on each epoch's windows; adam: minibatch Adam (lr, clip)
      epochs: 8
      lr: 1.0e-4          # (adam) small: the map is already good and free runs amplify every change
      horizons: [64, 256]  # curriculum of window lengths (steps); 0 = whole maneuvers
      windows: 16         # random rollout windows per epoch; 0 = a fixed tiling of all training data
      steps_per_epoch: 8  # L-BFGS iterations (or Adam steps) per epoch
      clip: 1.0           # gradient-norm clip (adam)
    # a third kind, not in the default list: {kind: output-error, ridge: [1.0e-5, ..., 1.0e-3]}, the
    # head solved by ridge for the free-run error of whole training maneuvers (rbfnet.response;
    # needs rbf_lags 0), the ridge chosen on validation
  patience: 20            # early stopping: validations without improvement
  validate_every: 4       # epochs between free-run validations
  divergence_bound: 50.0  # |y| beyond this (standardised) counts as a diverged rollout

tracking:
  tensorboard: true
  figure_every: 20        # epochs between validation figures in TensorBoard
"""

SOURCE_KEYS = {
    "model": {"model", "maneuvers", "sim_dt_s", "start", "name", "mach", "ranks"},
    "folder": {"folder", "files", "name", "resample"},
    "mcalister": {"mcalister", "frames", "cycles", "name"},
}
PHASE_KEYS = {
    "teacher": {"kind", "epochs", "lr", "batch_size", "solver"},
    "free": {"kind", "epochs", "lr", "horizons", "windows", "steps_per_epoch", "clip", "optimizer"},
    "output-error": {"kind", "ridge"},
}
#: defaults of the phase kind that the default phase list does not hold (see DEFAULTS_YAML)
# the model keys of a ROM across Mach numbers (each needs model.with_mach) and the value that turns
# each off: a ROM of one condition has these
ACROSS_MACH = {"load_scaling": "none", "mach_order": 0, "head_order": 0, "linear_order": 0, "mach_rbf": True}
OUTPUT_ERROR_DEFAULTS = {"ridge": [1.0e-5, 3.0e-5, 1.0e-4, 3.0e-4, 1.0e-3]}
_LIST_SCHEMAS = {("data", "train"), ("data", "validation"), ("data", "test"), ("training", "phases")}


def defaults() -> dict:
    """A fresh copy of the documented defaults."""
    return yaml.safe_load(DEFAULTS_YAML)


def _hint(key: str, choices) -> str:
    close = difflib.get_close_matches(key, list(choices), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else f" (known: {', '.join(sorted(choices))})"


def _number(value):
    """YAML reads 1e-4 (no dot) as a string: take such strings as the numbers they spell."""
    if isinstance(value, str):
        try:
            return int(value) if value.strip().lstrip("+-").isdigit() else float(value)
        except ValueError:
            return value
    if isinstance(value, list):
        return [_number(v) for v in value]
    return value


def _merge(base: dict, over: dict, where: str, path: tuple = ()) -> dict:
    out = copy.deepcopy(base)
    for key, value in over.items():
        full = ".".join(path + (str(key),))
        if key not in base:
            raise ConfigError(f"{where}: unknown key {full!r}{_hint(str(key), base)}")
        if isinstance(base[key], dict) and key != "secondary":
            if not isinstance(value, dict):
                raise ConfigError(f"{where}: {full!r} must be a mapping, got {type(value).__name__}")
            out[key] = _merge(base[key], value, where, path + (key,))
        else:
            value = copy.deepcopy(value)
            default = base[key]
            if (
                isinstance(default, (int, float))
                and not isinstance(default, bool)
                or (isinstance(default, list) and default and all(isinstance(v, (int, float)) for v in default))
            ):
                value = _number(value)
            out[key] = value
    return out


def _check_sources(cfg: dict, where: str) -> None:
    for split in ("train", "validation", "test"):
        items = cfg["data"][split]
        if not isinstance(items, list):
            raise ConfigError(f"{where}: data.{split} must be a list of sources")
        for i, src in enumerate(items):
            label = f"{where}: data.{split}[{i}]"
            if not isinstance(src, dict):
                raise ConfigError(f"{label}: a source is a mapping with 'model', 'folder' or 'mcalister'")
            kinds = [k for k in SOURCE_KEYS if k in src]
            if len(kinds) != 1:
                raise ConfigError(f"{label}: give exactly one of 'model', 'folder' or 'mcalister'")
            allowed = SOURCE_KEYS[kinds[0]]
            for key in src:
                if key not in allowed:
                    raise ConfigError(f"{label}: unknown key {key!r}{_hint(key, allowed)}")
            if kinds[0] == "folder" and "files" in src:
                pats = src["files"]
                if not (isinstance(pats, list) and pats and all(isinstance(x, str) and x for x in pats)):
                    raise ConfigError(f"{label}: files must be a non-empty list of file-name patterns, got {pats!r}")
            if kinds[0] == "model" and "maneuvers" not in src:
                raise ConfigError(f"{label}: a 'model' source needs 'maneuvers' (a list or a YAML file)")
            if "mach" in src:
                src["mach"] = machs = _number(src["mach"] if isinstance(src["mach"], list) else [src["mach"]])
                if not machs or not all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) and 0.0 < x < 1.0 for x in machs
                ):
                    raise ConfigError(
                        f"{label}: mach must be a Mach number in (0, 1) or a non-empty list of them, got {src['mach']!r}"
                    )
                if len(set(machs)) != len(machs):
                    raise ConfigError(f"{label}: mach lists a Mach number twice: {machs!r}")
            if "ranks" in src:
                r = src["ranks"]
                if not isinstance(r, int) or isinstance(r, bool) or r < 1:
                    raise ConfigError(f"{label}: ranks must be a positive integer (MPI ranks per case), got {r!r}")
            if kinds[0] == "mcalister":
                if src["mcalister"] not in ("calibration", "validation", "low-mach"):
                    raise ConfigError(
                        f"{label}: mcalister must be 'calibration', 'validation' or 'low-mach' (the frames below "
                        f"M = 0.28, for a ROM across Mach numbers), got {src['mcalister']!r}"
                    )
                cyc = src.get("cycles", 3)
                if not isinstance(cyc, int) or isinstance(cyc, bool) or cyc < 1:
                    raise ConfigError(f"{label}: cycles must be a positive integer, got {cyc!r}")
                ids = src.get("frames")
                if ids is not None and not (isinstance(ids, list) and all(isinstance(i, (int, str)) for i in ids)):
                    raise ConfigError(f"{label}: frames must be a list of frame numbers, got {ids!r}")


def _check_phases(cfg: dict, where: str) -> None:
    phases = cfg["training"]["phases"]
    if not isinstance(phases, list) or not phases:
        raise ConfigError(f"{where}: training.phases must be a non-empty list")
    for i, ph in enumerate(phases):
        label = f"{where}: training.phases[{i}]"
        if not isinstance(ph, dict) or ph.get("kind") not in PHASE_KEYS:
            raise ConfigError(f"{label}: needs kind: teacher | free | output-error")
        allowed = PHASE_KEYS[ph["kind"]]
        for key in ph:
            if key not in allowed:
                raise ConfigError(f"{label}: unknown key {key!r}{_hint(key, allowed)}")
        if ph["kind"] == "output-error":
            for key, value in OUTPUT_ERROR_DEFAULTS.items():
                ph.setdefault(key, copy.deepcopy(value))
            lams = ph["ridge"] = [_number(v) for v in ph["ridge"]] if isinstance(ph["ridge"], list) else ph["ridge"]
            if (
                not isinstance(lams, list)
                or not lams
                or not all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
                    for v in lams
                )
            ):
                raise ConfigError(f"{label}: ridge must be a non-empty list of non-negative numbers, got {lams!r}")
            if cfg["model"]["rbf_lags"] != 0:
                raise ConfigError(
                    f"{label}: kind output-error needs model.rbf_lags: 0 (the free run is then linear in the "
                    f"head), got rbf_lags {cfg['model']['rbf_lags']!r}"
                )
            continue
        defaults_for = next((p for p in defaults()["training"]["phases"] if p["kind"] == ph["kind"]), {})
        for key, value in defaults_for.items():
            ph.setdefault(key, copy.deepcopy(value))
            if key != "kind":
                ph[key] = _number(ph[key])
        if ph["kind"] == "teacher" and ph["solver"] not in ("ridge", "adam"):
            raise ConfigError(f"{label}: solver must be 'ridge' or 'adam', got {ph['solver']!r}")
        for key in ("epochs",):
            if not isinstance(ph[key], int) or ph[key] < 0:
                raise ConfigError(f"{label}: {key} must be a non-negative integer, got {ph[key]!r}")
        if not (isinstance(ph["lr"], (int, float)) and ph["lr"] > 0):
            raise ConfigError(f"{label}: lr must be positive, got {ph['lr']!r}")
        if ph["kind"] == "free":
            hs = ph["horizons"]
            if not isinstance(hs, list) or not hs or not all(isinstance(h, int) and h >= 0 for h in hs):
                raise ConfigError(
                    f"{label}: horizons must be a list of non-negative integers (0 = whole maneuvers), got {hs!r}"
                )
            for key in ("windows", "steps_per_epoch"):
                if not isinstance(ph[key], int) or ph[key] < (0 if key == "windows" else 1):
                    raise ConfigError(
                        f"{label}: {key} must be a {'non-negative' if key == 'windows' else 'positive'} integer, got {ph[key]!r}"
                    )
            if ph["optimizer"] not in ("lbfgs", "adam"):
                raise ConfigError(f"{label}: optimizer must be 'lbfgs' or 'adam', got {ph['optimizer']!r}")
            if not (isinstance(ph["clip"], (int, float)) and ph["clip"] > 0):
                raise ConfigError(f"{label}: clip must be positive, got {ph['clip']!r}")
        elif not isinstance(ph["batch_size"], int) or ph["batch_size"] < 1:
            raise ConfigError(f"{label}: batch_size must be a positive integer, got {ph['batch_size']!r}")
    tc = cfg["training"]
    for key, low in (("patience", 1), ("validate_every", 1), ("start_steps", 0), ("lloyd_steps", 0)):
        if not isinstance(tc[key], int) or isinstance(tc[key], bool) or tc[key] < low:
            raise ConfigError(f"{where}: training.{key} must be an integer >= {low}, got {tc[key]!r}")
    for key in ("divergence_bound", "width_scale"):
        if not (isinstance(tc[key], (int, float)) and math.isfinite(tc[key]) and tc[key] > 0):
            raise ConfigError(f"{where}: training.{key} must be positive, got {tc[key]!r}")
    if not (isinstance(tc["start_weight"], (int, float)) and tc["start_weight"] >= 0):
        raise ConfigError(f"{where}: training.start_weight must be >= 0, got {tc['start_weight']!r}")


def _check_model(cfg: dict, where: str) -> None:
    m = cfg["model"]
    cands = m["lag_candidates"]
    if not isinstance(cands, list) or not cands or not all(isinstance(c, int) and c >= 1 for c in cands):
        raise ConfigError(f"{where}: model.lag_candidates must be a list of positive integers, got {cands!r}")
    if m["n_lags"] != "auto" and (not isinstance(m["n_lags"], int) or m["n_lags"] < 1):
        raise ConfigError(f"{where}: model.n_lags must be a positive integer or auto, got {m['n_lags']!r}")
    if not isinstance(m["n_centers"], int) or m["n_centers"] < 1:
        raise ConfigError(f"{where}: model.n_centers must be a positive integer, got {m['n_centers']!r}")
    # bounds that catch a typo before it allocates (1e8 centres are 10^8 x samples distances)
    if m["n_centers"] > (cap := limits.get("centers")):
        raise ConfigError(
            f"{where}: model.n_centers = {m['n_centers']} is above the {cap:,} rbfnet allows "
            f"({limits.variable('centers')} raises the bound)"
        )
    lags = [m["n_lags"]] if m["n_lags"] != "auto" else cands
    if max(lags) > (cap := limits.get("lags")):
        raise ConfigError(
            f"{where}: model.n_lags = {max(lags)} is above the {cap} rbfnet allows ({limits.variable('lags')} raises the bound)"
        )
    n_min = min(cands) if m["n_lags"] == "auto" else m["n_lags"]
    if m["width"] not in ("center", "dim"):
        raise ConfigError(f"{where}: model.width must be 'center' or 'dim', got {m['width']!r}")
    if m["lead"] not in (0, 1):
        raise ConfigError(f"{where}: model.lead must be 0 or 1, got {m['lead']!r}")
    low = 0 if m["lead"] == 1 else 1  # rbf_lags = 0 leaves the RBF u[k+1] only: none with lead 0
    r = m["rbf_lags"]
    if r is not None and (isinstance(r, bool) or not isinstance(r, int) or not low <= r <= n_min):
        raise ConfigError(
            f"{where}: model.rbf_lags must be null or an integer in [{low}, n_lags] (lead {m['lead']}), got {r!r}"
        )
    mem = m["memory"]
    if (
        not isinstance(mem, list)
        or len(mem) > MAX_MEMORY
        or not all(isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t) and t > 0 for t in mem)
    ):
        raise ConfigError(
            f"{where}: model.memory must be a list of at most {MAX_MEMORY} positive time constants "
            f"(semichords), got {mem!r}"
        )
    if len(set(map(float, mem))) != len(mem):
        raise ConfigError(f"{where}: model.memory repeats a time constant: {mem!r}")
    try:
        check_states(m["states"])
    except ValueError as exc:
        raise ConfigError(f"{where}: model.states: {exc}") from None
    fit = m["states_fit"]
    if not isinstance(fit, list) or not all(isinstance(n, str) for n in fit) or len(set(fit)) != len(fit):
        raise ConfigError(f"{where}: model.states_fit must be a list of distinct constant names, got {fit!r}")
    if fit and m["states"] is None:
        raise ConfigError(f"{where}: model.states_fit {fit} fits the constants of a state model: set model.states")
    for key in ("linear", "with_mach", "mach_rbf"):
        if not isinstance(m[key], bool):
            raise ConfigError(f"{where}: model.{key} must be true or false, got {m[key]!r}")
    for key in ("time_base", "load_scaling"):
        try:
            similarity.check(key, m[key])
        except ValueError as exc:
            raise ConfigError(f"{where}: model.{key}: {exc}") from None
    for key in ("mach_order", "head_order", "linear_order"):
        q = m[key]
        if isinstance(q, bool) or not isinstance(q, int) or not 0 <= q <= 3:
            raise ConfigError(f"{where}: model.{key} must be an integer in [0, 3], got {q!r}")
    # a time base alone is a ROM of one condition applied at others in its time (Mach effects
    # ignored); the load scaling and the scheduled inputs read M from the inputs
    multi = [k for k, off in ACROSS_MACH.items() if m[k] != off]
    if multi and not m["with_mach"]:
        raise ConfigError(
            f"{where}: model.{multi[0]} {m[multi[0]]!r} is for a ROM across Mach numbers: it needs model.with_mach: true"
        )
    if m["linear_order"] and not m["linear"]:
        raise ConfigError(
            f"{where}: model.linear_order {m['linear_order']} schedules the linear term: it needs model.linear: true"
        )
    if m["inputs"] not in INPUT_SETS:
        raise ConfigError(f"{where}: model.inputs {m['inputs']!r} unknown{_hint(str(m['inputs']), INPUT_SETS)}")
    outs = cfg["data"]["outputs"]
    if not (isinstance(outs, list) and outs and len(set(map(str, outs))) == len(outs) and set(outs) <= set(LOADS)):
        raise ConfigError(
            f"{where}: data.outputs must be a non-empty list of distinct load channels from "
            f"{', '.join(LOADS)}, got {outs!r}"
        )
    if cfg["dtype"] not in ("float64", "float32"):
        raise ConfigError(f"{where}: dtype must be float64 or float32, got {cfg['dtype']!r}")
    if cfg["device"] not in ("auto", "cpu", "cuda"):
        raise ConfigError(f"{where}: device must be auto, cpu or cuda, got {cfg['device']!r}")
    if not (isinstance(cfg["data"]["dt_s"], (int, float)) and cfg["data"]["dt_s"] > 0):
        raise ConfigError(f"{where}: data.dt_s must be positive, got {cfg['data']['dt_s']!r}")
    if cfg["training"]["history_weight"] not in ("samples", "equal"):
        raise ConfigError(
            f"{where}: training.history_weight must be 'samples' or 'equal', got {cfg['training']['history_weight']!r}"
        )


def resolve(user: dict | None, where: str = "config") -> dict:
    """Defaults overridden by ``user``, validated."""
    user = user or {}
    if not isinstance(user, dict):
        raise ConfigError(f"{where}: the top level must be a mapping, got {type(user).__name__}")
    cfg = _merge(defaults(), user, where)
    _check_sources(cfg, where)
    _check_phases(cfg, where)
    _check_model(cfg, where)
    sec = cfg["fusion"]["secondary"]
    if sec is not None and not isinstance(sec, (str, dict)):
        raise ConfigError(f"{where}: fusion.secondary must be a checkpoint path or a config mapping")
    try:
        fusion_strategy(cfg["fusion"]["strategy"])
    except ValueError as exc:
        raise ConfigError(f"{where}: fusion.strategy: {exc}") from None
    stages = cfg["fusion"]["stages"]
    if isinstance(stages, bool) or not isinstance(stages, int) or not 1 <= stages <= MAX_STAGES:
        raise ConfigError(f"{where}: fusion.stages must be an integer in [1, {MAX_STAGES}], got {stages!r}")
    if sec is None and stages == 1 and cfg["fusion"]["strategy"] != "inputs":
        raise ConfigError(
            f"{where}: fusion.strategy {cfg['fusion']['strategy']!r} needs a secondary ROM (fusion.secondary)"
        )
    _check_types(cfg, defaults(), where)
    ex = cfg["data"]["executor"]
    if ex["kind"] not in EXECUTORS:
        raise ConfigError(
            f"{where}: data.executor.kind must be one of {sorted(EXECUTORS)}{_hint(ex['kind'], EXECUTORS)}"
        )
    if ex["address"] is not None and (ex["kind"] != "dask" or not isinstance(ex["address"], str)):
        raise ConfigError(
            f"{where}: data.executor.address is the Dask scheduler (a string, with kind dask), got {ex['address']!r}"
        )
    if ex["jobs"] < 1:
        raise ConfigError(f"{where}: data.executor.jobs must be >= 1, got {ex['jobs']}")
    if cfg["data"]["case_dir"] is not None and not isinstance(cfg["data"]["case_dir"], str):
        raise ConfigError(f"{where}: data.case_dir must be a folder name, got {cfg['data']['case_dir']!r}")
    return cfg


#: the most ROMs a ``fusion.stages`` cascade chains (each is trained in turn, nested a folder deeper)
MAX_STAGES = 16


#: keys whose value may have another type than their default (checked on their own above)
_UNTYPED = {"model.n_lags", "data.cache_dir", "data.case_dir", "data.executor.address", "fusion.secondary"}


def _check_types(cfg: dict, base: dict, where: str, path: tuple = ()) -> None:
    """Every key has its documented default's type (bool, integer, number, string, list, mapping):
    the schema is DEFAULTS_YAML; the checks above give the keys with more to say their own message,
    this one catches the rest (a seed of 1.5, tensorboard: 2)."""
    for key, default in base.items():
        full, value = ".".join(path + (key,)), cfg[key]
        if full in _UNTYPED or default is None:
            continue
        if isinstance(default, dict):
            _check_types(value, default, where, path + (key,))
            continue
        if isinstance(default, bool):
            ok, want = isinstance(value, bool), "true or false"
        elif isinstance(default, int):
            ok, want = isinstance(value, int) and not isinstance(value, bool), "an integer"
        elif isinstance(default, float):
            ok, want = isinstance(value, (int, float)) and not isinstance(value, bool), "a number"
        elif isinstance(default, str):
            ok, want = isinstance(value, str), "a string"
        else:
            ok, want = isinstance(value, list), "a list"
        if not ok:
            raise ConfigError(f"{where}: {full} must be {want}, got {value!r}")


def apply_overrides(cfg_user: dict, overrides: list[str]) -> dict:
    """Apply ``a.b.c=value`` strings (value parsed as YAML; list items by index) to a user dict."""
    out = copy.deepcopy(cfg_user or {})
    base = defaults()
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"override {item!r}: expected key.sub=value")
        key, raw = item.split("=", 1)
        try:
            value = parse_yaml(raw)
        except yaml.YAMLError:
            raise ConfigError(f"override {item!r}: value is not valid YAML") from None
        if isinstance(value, bool) and raw.strip().lower() not in ("true", "false"):
            # YAML 1.1 reads yes/no/on/off as booleans; on a command line they are more likely a slip
            # (model.linear=no), so only true and false are booleans here, as in YAML 1.2
            value = raw.strip()
        parts = key.strip().split(".")
        node, ref = out, base
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ConfigError(f"override {item!r}: {'.'.join(parts[:i])} has no item {part}")
                idx = int(part)
                if last:
                    node[idx] = value
                else:
                    item_node = node[idx]
                    if tuple(parts[:i]) == ("training", "phases") and isinstance(item_node, dict):
                        # a phase's keys are its kind's, not those of the default phase at this index
                        ref = dict.fromkeys(PHASE_KEYS.get(item_node.get("kind"), ()))
                    else:
                        ref = ref[idx] if isinstance(ref, list) and idx < len(ref) else {}
                    node = item_node
                continue
            if isinstance(ref, dict) and ref and part not in ref and not isinstance(node.get(part), (dict, list)):
                raise ConfigError(f"override {item!r}: unknown key {'.'.join(parts[: i + 1])!r}{_hint(part, ref)}")
            if last:
                node[part] = value
            else:
                if part not in node:
                    # copy the default subtree so that list indices refer to real items
                    node[part] = copy.deepcopy(ref.get(part, {})) if isinstance(ref, dict) else {}
                elif isinstance(node[part], str) and node[part].endswith((".yaml", ".yml")):
                    # a config file where a mapping may stand (fusion.secondary): read it in, so that
                    # the override reaches its keys; its own relative paths stay relative to its folder
                    sub = Path(node[part])
                    inner = read_yaml(sub, "config file") or {}
                    if not isinstance(inner, dict):
                        raise ConfigError(f"override {item!r}: {sub}: the top level must be a mapping")
                    node[part] = _anchor(inner, sub.resolve().parent)
                elif not isinstance(node[part], (dict, list)):
                    where = ".".join(parts[: i + 1])
                    raise ConfigError(f"override {item!r}: {where} is {node[part]!r}, which has no keys")
                node = node[part]
                ref = ref.get(part, {}) if isinstance(ref, dict) else {}
    return out


def _anchor(user: dict, base: Path) -> dict:
    """Relative paths of a config (maneuver files, folders, a secondary checkpoint) made relative
    to the folder of the config file, as in other tools' config files."""
    out = copy.deepcopy(user)

    def fix(p):
        return str((base / p).resolve()) if isinstance(p, str) and not Path(p).is_absolute() else p

    data = out.get("data") if isinstance(out.get("data"), dict) else {}
    for key in ("cache_dir", "case_dir"):
        if isinstance(data.get(key), str):
            data[key] = fix(data[key])
    for split in ("train", "validation", "test"):
        for src in data.get(split) or []:
            if isinstance(src, dict):
                for key in ("maneuvers", "folder"):
                    if isinstance(src.get(key), str):
                        src[key] = fix(src[key])
    fus = out.get("fusion") if isinstance(out.get("fusion"), dict) else {}
    if isinstance(fus.get("secondary"), str):
        fus["secondary"] = fix(fus["secondary"])
    elif isinstance(fus.get("secondary"), dict):
        fus["secondary"] = _anchor(fus["secondary"], base)
    return out


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses a document expanding to more than ``limits.get("yaml_nodes")`` values."""

    def compose_node(self, parent, index):
        node = super().compose_node(parent, index)
        sizes = self.__dict__.setdefault("_sizes", {})  # id(node) -> values under it, aliases expanded
        cap = self.__dict__.setdefault("_cap", limits.get("yaml_nodes"))
        if id(node) not in sizes:
            if isinstance(node, yaml.SequenceNode):
                n = 1 + sum(sizes.get(id(c), 1) for c in node.value)
            elif isinstance(node, yaml.MappingNode):
                n = 1 + sum(sizes.get(id(k), 1) + sizes.get(id(v), 1) for k, v in node.value)
            else:
                n = 1
            sizes[id(node)] = n
            if n > cap:
                raise yaml.composer.ComposerError(
                    None,
                    None,
                    f"expands to more than {cap:,} values through its aliases (*name); refused as an alias bomb "
                    f"({limits.variable('yaml_nodes')} raises the bound)",
                    node.start_mark,
                )
        return node


def parse_yaml(text: str):
    """``yaml.safe_load`` of at most ``limits.get("yaml_nodes")`` values, aliases expanded."""
    return yaml.load(text, Loader=_BoundedLoader)  # noqa: S506 (a SafeLoader subclass)


def read_yaml(path: str | Path, what: str = "YAML file"):
    """The parsed YAML of a regular file of at most ``limits.get("yaml_bytes")``; ConfigError otherwise,
    naming the file (and the line of a syntax error)."""
    p = Path(path)
    if not p.exists():
        raise ConfigError(f"{p}: no such {what}")
    if not p.is_file():
        raise ConfigError(f"{p}: not a regular file (a folder, a pipe or a device); expected a {what}")
    size = p.stat().st_size
    if size > (cap := limits.get("yaml_bytes")):
        raise ConfigError(
            f"{p}: {size:,} bytes, larger than the {cap:,} a {what} may have "
            f"({limits.variable('yaml_bytes')} raises the bound)"
        )
    try:
        text = p.read_text()
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text file (could not decode as UTF-8)") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror}") from None
    try:
        return parse_yaml(text)
    except yaml.YAMLError as exc:
        raise ConfigError(yaml_message(p, exc)) from None


def yaml_problem(exc: Exception) -> tuple[int | None, str]:
    """(1-based line or None, one-line problem) of a ``yaml.YAMLError``."""
    mark = getattr(exc, "problem_mark", None)
    problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
    return (mark.line + 1 if mark is not None else None), f"bad YAML: {problem}"


def yaml_message(path, exc: Exception) -> str:
    """``"PATH, line N: bad YAML: problem"``."""
    line, problem = yaml_problem(exc)
    return f"{path}{f', line {line}' if line else ''}: {problem}"


def _check_secondary_chain(path: Path, user: dict) -> None:
    """Refuse a chain of ``fusion.secondary`` config files that leads back to one of its own files
    (training would nest secondary/secondary/... without end)."""
    seen = [resolved(path)]
    sec = (user.get("fusion") or {}).get("secondary")
    while isinstance(sec, str) and sec.endswith((".yaml", ".yml")):
        nxt = resolved(sec)
        if nxt in seen:
            raise ConfigError(f"{path}: fusion.secondary leads back to {nxt} (a cycle of secondary configs)")
        seen.append(nxt)
        if not nxt.is_file() or len(seen) > 16:
            return  # a missing file is reported when it is loaded
        sub = read_yaml(nxt, "config file") or {}
        if not isinstance(sub, dict):
            return
        sec = (_anchor(sub, nxt.parent).get("fusion") or {}).get("secondary")


def load(path: str | Path | None, overrides: list[str] | None = None) -> dict:
    """Read a YAML config (or none: the defaults), apply overrides, resolve.

    Relative paths inside a config file (maneuver files, folders, a secondary checkpoint) are
    relative to the file's folder; in command-line overrides, to the current folder.
    """
    user: dict = {}
    where = "config"
    if path is not None:
        p = Path(path)
        where = str(p)
        user = read_yaml(p, "config file") or {}
        if not isinstance(user, dict):
            raise ConfigError(f"{p}: the top level must be a mapping")
        user = _anchor(user, p.resolve().parent)
        _check_secondary_chain(p, user)
    if not overrides:
        return resolve(user, where)
    try:
        return resolve(apply_overrides(user, overrides), where)
    except ConfigError as exc:
        # blame the first override that breaks a config the file alone makes valid
        try:
            resolve(copy.deepcopy(user), where)
        except ConfigError:
            raise exc from None
        for i, item in enumerate(overrides):
            try:
                resolve(apply_overrides(user, overrides[: i + 1]), where)
            except ConfigError as bad:
                msg = str(bad)
                msg = msg[len(where) + 2 :] if msg.startswith(f"{where}: ") else msg
                raise ConfigError(msg if msg.startswith("override ") else f"override {item!r}: {msg}") from None
        raise


def dump(cfg: dict) -> str:
    """YAML text of a resolved config."""
    return yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None)


def get(cfg: dict, dotted: str) -> Any:
    """cfg['a']['b'] for 'a.b'."""
    node: Any = cfg
    for part in dotted.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node
