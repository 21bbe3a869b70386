"""Metrics of free-run ROM predictions against reference (truth) load histories.

A free-run prediction is the ROM marched on its own outputs over a whole maneuver, so errors
accumulate; the metrics here summarise how far it drifts from the truth:

* ``rmse`` and ``max_error`` in coefficient units;
* ``nrmse_envelope``: RMSE over the range the channel spans in the *training* set (the envelope),
  comparable across maneuvers, including small-amplitude ones;
* ``nrmse_own``: RMSE over the maneuver's own range of the truth, i.e. error relative to what
  happens in that maneuver (undefined, NaN, when the truth is constant);
* ``loop_area_error``: error of the hysteresis-loop area of the last cycle of a periodic motion,
  which measures the phase lag/aerodynamic damping that a pointwise error hides.

Histories are dicts ``channel -> (time,)`` arrays; angles are in radians. The primitives
(``CHANNELS``, ``rmse``, ``envelope``, ``loop_area``, ``loop_area_error``) live in
:mod:`rbfnet.metrics`, below :mod:`rbfnet.plots`, and are importable from here as before.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from . import maneuvers as mv
from . import plots
from . import settings as typed
from .atomic import write_text
from .data.history import check_step, read_dataset
from .data.source import load_sources, resample_to
from .metrics import CHANNELS, _as_1d, _pair, envelope, loop_area, loop_area_error, rmse
from .output import Output, file_stem

__all__ = [
    "CHANNELS",
    "COLUMNS",
    "rmse",
    "envelope",
    "loop_area",
    "loop_area_error",
    "metrics",
    "table",
    "summary",
    "format_table",
    "to_markdown",
    "evaluate",
    "report",
]


#: columns of :func:`table`, in order
COLUMNS = ("maneuver", "channel", "rmse", "nrmse_envelope", "nrmse_own", "max_error", "loop_area_error")

#: metrics aggregated by :func:`summary`, and the statistics taken over maneuvers
_SUMMARY_METRICS = ("rmse", "nrmse_envelope", "nrmse_own")
_SUMMARY_STATS = ("median", "max")


def metrics(
    name: str,
    pred: Mapping[str, np.ndarray],
    truth: Mapping[str, np.ndarray],
    env: Mapping[str, float],
    alpha: np.ndarray | None = None,
    period_steps: int | None = None,
    skip: int = 0,
    channels: Iterable[str] = CHANNELS,
) -> list[dict]:
    """Metrics of one maneuver's free-run prediction, one row per channel.

    Parameters
    ----------
    name : maneuver name, copied into the rows and into error messages.
    pred, truth : ``channel -> (time,)`` arrays (-), same length per channel.
    env : ``channel -> range`` of the training envelope (see :func:`envelope`).
    alpha : (time,) angle of attack (rad); with ``period_steps`` enables ``loop_area_error``.
    period_steps : samples per period of a periodic motion.
    skip : number of leading samples dropped from all metrics (the warm start, where the ROM is
        fed the truth and would otherwise look better than it is).
    channels : channels to evaluate.

    Returns
    -------
    list of dicts with keys :data:`COLUMNS`: ``rmse``, ``max_error`` (coefficient units),
    ``nrmse_envelope`` = rmse / env[channel], ``nrmse_own`` = rmse / (max - min of the truth,
    after ``skip``; NaN if 0), ``loop_area_error`` (rad x coefficient; NaN unless ``alpha`` and
    ``period_steps`` are given).
    """
    skip = int(skip)
    if skip < 0:
        raise ValueError(f"maneuver {name!r}: skip must be >= 0, got {skip}")
    if alpha is not None:
        alpha = _as_1d(alpha, f"maneuver {name!r}: alpha")
    rows = []
    for c in channels:
        if c not in truth:
            raise ValueError(f"maneuver {name!r}: truth has no channel {c!r} (has {sorted(truth)})")
        if c not in pred:
            raise ValueError(f"maneuver {name!r}: prediction has no channel {c!r} (has {sorted(pred)})")
        if c not in env:
            raise ValueError(f"maneuver {name!r}: envelope has no channel {c!r} (has {sorted(env)})")
        p, t = _pair(pred[c], truth[c], f"maneuver {name!r}, channel {c!r}")
        if skip >= p.size:
            raise ValueError(f"maneuver {name!r}, channel {c!r}: skip={skip} leaves no samples of {p.size}")
        p, t = p[skip:], t[skip:]
        r = rmse(p, t)
        own = float(np.max(t) - np.min(t))
        e = float(env[c])
        area_err = math.nan
        if alpha is not None and period_steps is not None:
            if alpha.size != p.size + skip:
                raise ValueError(
                    f"maneuver {name!r}, channel {c!r}: alpha length {alpha.size} != history length {p.size + skip}"
                )
            area_err = loop_area_error(alpha[skip:], p, t, period_steps)
        rows.append(
            {
                "maneuver": name,
                "channel": c,
                "rmse": r,
                "nrmse_envelope": r / e if e > 0 else math.nan,
                "nrmse_own": r / own if own > 0 else math.nan,
                "max_error": float(np.max(np.abs(p - t))),
                "loop_area_error": area_err,
            }
        )
    return rows


def table(rows: Iterable[dict]) -> pd.DataFrame:
    """Rows of :func:`metrics` (possibly of many maneuvers) as a DataFrame with columns :data:`COLUMNS`."""
    return pd.DataFrame(list(rows), columns=list(COLUMNS))


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per channel: median and max over maneuvers of ``rmse``, ``nrmse_envelope`` and ``nrmse_own``.

    Parameters: ``df`` — a :func:`table`.
    Returns: one row per channel (in :data:`CHANNELS` order, then others as they appear), columns
    ``channel, n_maneuvers, rmse_median, rmse_max, nrmse_envelope_median, ..., nrmse_own_max,
    worst_maneuver`` (the maneuver of largest ``nrmse_envelope``, the one to look at first). NaNs
    (e.g. ``nrmse_own`` of a constant truth) are left out of the statistics.
    """
    missing = [c for c in ("maneuver", "channel", *_SUMMARY_METRICS) if c not in df.columns]
    if missing:
        raise ValueError(f"summary: table lacks columns {missing}")
    seen = list(dict.fromkeys(df["channel"]))
    order = [c for c in CHANNELS if c in seen] + [c for c in seen if c not in CHANNELS]
    out = []
    for c in order:
        g = df[df["channel"] == c]
        row: dict = {"channel": c, "n_maneuvers": int(g["maneuver"].nunique())}
        for m in _SUMMARY_METRICS:
            v = pd.to_numeric(g[m], errors="coerce")
            row[f"{m}_median"] = float(v.median()) if v.notna().any() else math.nan
            row[f"{m}_max"] = float(v.max()) if v.notna().any() else math.nan
        key = pd.to_numeric(g["nrmse_envelope"], errors="coerce")
        if not key.notna().any():
            key = pd.to_numeric(g["rmse"], errors="coerce")
        row["worst_maneuver"] = g["maneuver"].loc[key.idxmax()] if key.notna().any() else ""
        out.append(row)
    cols = (
        ["channel", "n_maneuvers"] + [f"{m}_{s}" for m in _SUMMARY_METRICS for s in _SUMMARY_STATS] + ["worst_maneuver"]
    )
    return pd.DataFrame(out, columns=cols)


def _cells(df: pd.DataFrame, floatfmt: str) -> tuple[list[str], list[list[str]], list[bool]]:
    """Header, formatted body cells and per-column 'is numeric' flags of ``df``.

    A non-default index (e.g. after ``set_index``) is shown as leading column(s), as it carries data.
    """
    if not isinstance(df.index, pd.RangeIndex) or df.index.name is not None:
        df = df.reset_index()
    header = [str(c) for c in df.columns]
    numeric = [pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c]) for c in df.columns]

    def fmt(v) -> str:
        if isinstance(v, (bool, np.bool_)):
            return str(bool(v))
        if isinstance(v, (int, np.integer)):
            return str(int(v))
        if isinstance(v, (float, np.floating)):
            return "nan" if math.isnan(v) else format(float(v), floatfmt)
        return "" if v is None else str(v)

    body = [[fmt(v) for v in row] for row in df.itertuples(index=False, name=None)]
    return header, body, numeric


def format_table(df: pd.DataFrame, floatfmt: str = ".3g") -> str:
    """Fixed-width text table of ``df`` for printing (numbers right-aligned, text left-aligned).

    Parameters: ``df`` — any DataFrame (e.g. :func:`table` or :func:`summary`); ``floatfmt`` — format
    spec for floats. Returns: str, a header line, a dashed rule, one line per row.
    """
    header, body, numeric = _cells(df, floatfmt)
    widths = [max([len(h)] + [len(r[j]) for r in body]) for j, h in enumerate(header)]

    def line(cells: list[str]) -> str:
        return "  ".join(c.rjust(w) if num else c.ljust(w) for c, w, num in zip(cells, widths, numeric)).rstrip()

    return "\n".join([line(header), "  ".join("-" * w for w in widths)] + [line(r) for r in body])


def to_markdown(df: pd.DataFrame, floatfmt: str = ".3g") -> str:
    """GitHub-flavoured Markdown table of ``df`` (numeric columns right-aligned).

    Parameters: ``df`` — any DataFrame; ``floatfmt`` — format spec for floats.
    Returns: str, header row, separator row (``---`` / ``---:``), one row per DataFrame row.
    """
    header, body, numeric = _cells(df, floatfmt)

    def esc(s: str) -> str:
        # a bare '|' would split the cell; newlines would end the row
        return s.replace("|", "\\|").replace("\n", " ")

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(esc(c) for c in cells) + " |"

    sep = "|" + "|".join("---:" if num else "---" for num in numeric) + "|"
    return "\n".join([line(header), sep] + [line(r) for r in body])


# ----------------------------------------------------------------------------------------------
# A ROM against held-out histories: the evaluate command
# ----------------------------------------------------------------------------------------------


def _period_steps(meta: dict, dt: float, condition=None) -> int | None:
    """Steps per cycle of a harmonic maneuver spec in a history header, else None (a spec given
    by reduced frequency needs the ``condition``)."""
    spec = str(meta.get("maneuver", ""))
    if not spec.startswith("harmonic-") or "+" in spec:
        return None
    try:
        m = mv.parse(spec, condition) if condition is not None else mv.parse(spec)
    except Exception:  # a spec with k needs the condition; skip loop areas without one
        return None
    f = getattr(m, "freq_hz", 0.0)
    return int(round(1.0 / (f * dt))) if f > 0 else None


def loop_period(h, rom, length: int) -> int | None:
    """Steps per cycle of history ``h`` at the ROM step for its loop-area error (its header's
    condition, the ROM's where the header has none), or None (not harmonic, or longer than
    ``length`` samples)."""
    cond = h.condition(**rom.condition.to_dict()) if h.meta else rom.condition
    period = _period_steps(h.meta, rom.dt_at(cond), cond)
    return period if period is not None and period <= length else None


def evaluate(rom, histories) -> tuple[pd.DataFrame, list[tuple[str, np.ndarray, dict, dict]]]:
    """Free runs of ``rom`` on histories (from steady flow with the histories' initial loads).

    Returns the metrics table and, per history, (name, t, truth, prediction, theta, steps per
    cycle or None) for plots.
    """
    for h in histories:
        rom.check_length(len(h.frame), h.path or h.name)
    seqs = rom.sequences(histories)
    preds = rom.predict_inputs(seqs.u, y0=[y[0] for y in seqs.y], check=False)
    rows, curves = [], []
    env = rom.envelope or envelope([{o: y[:, j] for j, o in enumerate(rom.outputs)} for y in seqs.y], rom.outputs)
    for h, name, p, y, th in zip(histories, seqs.names, preds, seqs.y, seqs.theta):
        truth = {o: y[:, j] for j, o in enumerate(rom.outputs)}
        pred = {o: p[:, j] for j, o in enumerate(rom.outputs)}
        period = loop_period(h, rom, len(th))
        rows += metrics(name, pred, truth, env, alpha=th if period else None, period_steps=period, channels=rom.outputs)
        curves.append((name, h.frame["t_s"].to_numpy(), truth, pred, th, period))
    return table(rows), curves


def report(rom, data: str | None, out, quiet: bool = False, overwrite: bool = False) -> pd.DataFrame:
    """Evaluate a ROM on a folder of histories (or its config's test set) and write
    ``metrics.csv``, ``metrics.md`` and one time-history and one loop PNG per maneuver into ``out``.

    All files are written at the end, at once (:class:`rbfnet.output.Output`): bad input writes
    nothing, an existing file is kept unless ``overwrite``, and ``out`` may not be the data folder
    (a later evaluation would read the outputs as data)."""
    inputs = sorted(Path(data).glob("*")) if data and Path(data).is_dir() else ([Path(data)] if data else [])
    dest = Output(out, overwrite=overwrite, inputs=inputs)
    if data:
        hists = read_dataset(data)
        for h in hists:  # a file without a header condition is read at the ROM's
            check_step(h, rom.condition)
        hists = [resample_to(h, rom.dt_at(h.condition(**rom.condition.to_dict()))) for h in hists]
    else:
        st = typed.of(rom.config) if rom.config else None
        if st is None or not st.data.test:
            raise ValueError("the checkpoint's config has no test set; give --data DIR")
        hists = load_sources(list(st.data.test), st.condition, rom.dt_s, st.data.cache_dir, "data.test", rom.time_base)
    import warnings

    for h in hists:
        mismatch = rom.mach_mismatch(h.condition(), h.path or f"history {h.name!r}") if "mach" in h.meta else None
        if mismatch:
            warnings.warn(mismatch, stacklevel=2)
    dest.check("metrics.csv")
    dest.check("metrics.md")
    for h in hists:
        where = f"{h.path}: # name" if h.path else f"history {h.name!r}"
        file_stem(h.name, where)  # the name itself, before the plot names made from it
        dest.check(f"{h.name}_time.png", where)
        dest.check(f"{h.name}_loops.png", where)
    df, curves = evaluate(rom, hists)
    with dest:
        write_text(dest.path("metrics.csv"), df.to_csv(index=False))
        write_text(dest.path("metrics.md"), to_markdown(df) + "\n\n" + to_markdown(summary(df)) + "\n")
        ref = rom.condition.moment_ref_xc
        for name, t, truth, pred, th, period in curves:
            plots.save(
                plots.time_history(t, truth, {"ROM": pred}, channels=rom.outputs, title=name, moment_ref_xc=ref),
                dest.path(f"{name}_time.png"),
            )
            if period is None:  # a ramp or a sweep draws no loop
                continue
            # the last cycle: earlier ones carry the start from steady flow
            last = slice(len(th) - period, len(th))
            plots.save(
                plots.loops(
                    th[last],
                    {o: v[last] for o, v in truth.items()},
                    {"ROM": {o: v[last] for o, v in pred.items()}},
                    channels=rom.outputs,
                    title=f"{name}: last cycle",
                    angle_label="alpha_e (deg): effective angle at c/4",
                    moment_ref_xc=ref,
                ),
                dest.path(f"{name}_loops.png"),
            )
    return df
