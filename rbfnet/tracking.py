"""Run folder and monitoring for training runs (design: "tracking (run folder, TensorBoard)").

A training run owns one folder, ``RUN_DIR``, laid out as::

    RUN_DIR/
        config.yaml   the resolved configuration of the run, written atomically by ``Run.write_config``
        train.log     human-readable, timestamped log lines, appended by ``Run.log`` (one flush per line)
        tb/           TensorBoard event files (``tensorboard --logdir RUN_DIR/tb``)
        best.pt       checkpoint with the best validation score  } written by the trainer, not by
        last.pt       checkpoint after the most recent epoch     } this module: ``Run.checkpoint_path``

``train.log`` and ``last.pt`` mark a folder as holding a run: opening such a folder again is refused
unless ``resume=True``, so that a second training run cannot silently interleave its curves and log
lines with (or overwrite the checkpoints of) an earlier one.

TensorBoard writing goes through ``torch.utils.tensorboard.SummaryWriter``; with ``tensorboard=False``
every TensorBoard call is a no-op and only ``train.log`` is written. ``read_scalars`` and ``read_tags``
read a run's events back with TensorBoard's own ``EventAccumulator`` (for tests, reports and
notebooks).

Example::

    with Run("runs/m03", resume=args.resume) as run:
        run.write_config(yaml_text)
        for epoch in run.progress(range(n_epochs), desc="epochs"):
            ...
            run.scalars({"loss": train_loss, "rmse_cn": rmse}, step=epoch, prefix="train/")
            run.log(f"epoch {epoch}: loss {train_loss:.3e}")
        run.hparams({"n_centers": 40, "lr": 1e-3}, {"rmse_cn": best_rmse})
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from .atomic import write_text

__all__ = ["Run", "Plan", "read_scalars", "read_tags", "read_hparams", "CHECKPOINT_NAMES"]

CHECKPOINT_NAMES = ("best", "last")

# Files whose presence means "this folder already holds a run" (see the module docstring).
_RUN_MARKERS = ("train.log", "last.pt")

# Prefix of the scalar tags under which ``Run.hparams`` records its final metrics. A metric tag equal
# to a training-curve tag would make the hparams plugin show the curve's last value instead of the
# metric passed in, so the metrics get their own namespace.
_HPARAM_METRIC_PREFIX = "hparams/"


def _stderr_is_tty() -> bool:
    stream = sys.stderr
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError):  # replaced or closed stream
        return False


LOCK_NAME = ".lock"


def _lock(folder: Path):
    """An exclusive lock on ``folder/.lock`` held by the returned open file; FileExistsError if
    another process holds it."""
    import fcntl

    fh = open(folder / LOCK_NAME, "a+")  # noqa: SIM115 (held for the run's lifetime)
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise FileExistsError(f"{folder}: another rbfnet process is writing this run folder") from None
    return fh


def in_use(folder: str | os.PathLike) -> bool:
    """Whether a live process holds ``folder``'s run lock."""
    path = Path(folder)
    if not (path / LOCK_NAME).is_file():
        return False
    try:
        _lock(path).close()
    except FileExistsError:
        return True
    return False


#: what a fresh run folder holds before its first checkpoint: Run's own files, the simulation cache
#: and a fused run's secondary folder
FRESH_ENTRIES = {"config.yaml", "train.log", "tb", LOCK_NAME, "cache", "secondary"}


def abandoned(folder: str | os.PathLike) -> bool:
    """``folder`` holds a run killed before its first checkpoint: only :data:`FRESH_ENTRIES`, no
    ``*.pt`` anywhere, and no live process holding its lock."""
    path = Path(folder)
    if not path.is_dir() or not (path / "train.log").is_file() or in_use(path):
        return False
    return {e.name for e in path.iterdir()} <= FRESH_ENTRIES and not any(path.rglob("*.pt"))


class Run:
    """A training run's folder: RUN_DIR/config.yaml, RUN_DIR/train.log, RUN_DIR/tb/ (TensorBoard events),
    RUN_DIR/best.pt, RUN_DIR/last.pt (checkpoints are written by others; Run only gives their paths).

    Args:
        out_dir: the run folder RUN_DIR; created with its parents if missing.
        tensorboard: write TensorBoard events to RUN_DIR/tb. If False, every TensorBoard method is a
            no-op (``figure`` still closes its figure) and no ``tb`` folder is created.
        quiet: do not print log lines to stderr and disable progress bars. None: quiet when stderr
            is not a TTY (batch jobs, CI), so that their logs are not flooded with bar redraws.
        resume: allow opening a folder that already holds a run; ``train.log`` is then appended to
            and a new TensorBoard event file is added next to the old ones.

    Raises:
        FileExistsError: the folder holds a run (train.log or last.pt exists) and ``resume`` is False.

    Also a context manager: ``with Run(...) as run:`` closes the run on exit.
    """

    def __init__(
        self,
        out_dir: str | os.PathLike,
        tensorboard: bool = True,
        quiet: bool | None = None,
        resume: bool = False,
    ):
        self.path: Path = Path(out_dir)
        if not resume:
            existing = [name for name in _RUN_MARKERS if (self.path / name).exists()]
            if existing:
                raise FileExistsError(
                    f"{self.path} already holds a run ({', '.join(existing)} exists); "
                    f"pass --resume to continue it or choose another --out"
                )
        self.path.mkdir(parents=True, exist_ok=True)
        # one writer per run folder: a second process (a second --resume, a rerun) is refused while
        # this one lives; the OS drops the lock when the process ends, SIGKILL included
        self._lock = _lock(self.path)
        if resume:
            # temp files of atomic writes that a killed run could not finish (rbfnet.atomic)
            for stale in self.path.rglob(".*.tmp"):
                stale.unlink(missing_ok=True)
        self.quiet: bool = (not _stderr_is_tty()) if quiet is None else bool(quiet)
        self.tensorboard: bool = bool(tensorboard)
        self._closed = False
        # Largest step seen by any TensorBoard call; ``hparams`` records its metrics there so they
        # line up with the end of the training curves.
        self._last_step = 0
        # Line-buffered append: every line is on disk as soon as it is logged, so a crashed or killed
        # run still has its log; creating the file here also claims the folder for this run.
        self._log_file = open(self.path / "train.log", "a", encoding="utf-8", buffering=1)
        self._writer = None
        if self.tensorboard:
            # Imported here: importing torch.utils.tensorboard pulls in tensorboard and protobuf,
            # which runs without TensorBoard output need not pay for.
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(log_dir=str(self.tb_path))

    # ------------------------------------------------------------------ paths

    @property
    def tb_path(self) -> Path:
        """RUN_DIR/tb, the TensorBoard log dir (exists only when ``tensorboard=True``)."""
        return self.path / "tb"

    @property
    def log_path(self) -> Path:
        """RUN_DIR/train.log."""
        return self.path / "train.log"

    @property
    def config_path(self) -> Path:
        """RUN_DIR/config.yaml."""
        return self.path / "config.yaml"

    def checkpoint_path(self, name: str) -> Path:
        """RUN_DIR/{name}.pt for ``name`` in {"best", "last"}; the file itself is not touched."""
        if name not in CHECKPOINT_NAMES:
            raise ValueError(f"checkpoint name must be one of {CHECKPOINT_NAMES}, got {name!r}")
        return self.path / f"{name}.pt"

    # ------------------------------------------------------------ config, log

    def write_config(self, text: str) -> Path:
        """Write ``text`` (YAML) to RUN_DIR/config.yaml atomically and return that path.

        The text goes to a temporary file in RUN_DIR, is flushed and fsync'ed, then renamed over
        config.yaml with ``os.replace``: a reader (or a crash) sees either the old file or the whole
        new one, never a truncated config.
        """
        self._check_open()
        return write_text(self.config_path, text)

    def log(self, message: str, console: bool = True) -> None:
        """Append ``message`` to train.log as ``YYYY-MM-DD HH:MM:SS  message`` (local time).

        A multi-line message gives one timestamped line per line. Unless quiet (or ``console`` is
        False: what the caller prints itself), the message is also printed to stderr through
        ``tqdm.write``, which redraws any active progress bar below it.
        """
        self._check_open()
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        lines = str(message).splitlines() or [""]
        for line in lines:
            self._log_file.write(f"{stamp}  {line}\n")
        self._log_file.flush()
        if console and not self.quiet:
            tqdm.write(str(message), file=sys.stderr)

    # ------------------------------------------------------------ TensorBoard

    def _tb(self, step: int):
        """The SummaryWriter, or None when TensorBoard is off; records ``step`` as seen."""
        self._check_open()
        if self._writer is None:
            return None
        self._last_step = max(self._last_step, int(step))
        return self._writer

    def scalar(self, tag: str, value: float, step: int) -> None:
        """One point (step, value) of the scalar series ``tag``.

        ``value`` may be a Python/NumPy number or a one-element tensor; it is stored as float32 by
        TensorBoard. NaN and +-inf are recorded as they are (a diverging loss should show up in the
        curves, not crash the run).
        """
        writer = self._tb(step)
        if writer is None:
            return
        writer.add_scalar(tag, _as_float(value), global_step=int(step))

    def scalars(self, values: dict[str, float], step: int, prefix: str = "") -> None:
        """One scalar per entry of ``values``, tag = ``prefix + key`` (e.g. prefix "val/")."""
        for key, value in values.items():
            self.scalar(f"{prefix}{key}", value, step)

    def histogram(self, tag: str, values: Any, step: int) -> None:
        """Histogram of ``values`` (torch.Tensor or np.ndarray, any shape; flattened).

        Non-finite entries are dropped first, because TensorBoard's binning rejects them; if nothing
        finite is left, no histogram is written for this step.
        """
        writer = self._tb(step)
        if writer is None:
            return
        if isinstance(values, torch.Tensor):
            array = values.detach().to(device="cpu", dtype=torch.float64).numpy()
        else:
            array = np.asarray(values, dtype=np.float64)
        array = array.ravel()
        array = array[np.isfinite(array)]
        if array.size == 0:
            return
        writer.add_histogram(tag, array, global_step=int(step))

    def figure(self, tag: str, fig: Any, step: int) -> None:
        """Render the matplotlib Figure ``fig`` as an image under ``tag``; the figure is closed
        afterwards in every case (also with TensorBoard off), so plotting loops do not leak figures."""
        try:
            writer = self._tb(step)
            if writer is not None:
                writer.add_figure(tag, fig, global_step=int(step), close=False)
        finally:
            import matplotlib.pyplot as plt

            plt.close(fig)

    def hparams(self, hparams: dict, metrics: dict[str, float]) -> None:
        """An entry for TensorBoard's HParams dashboard, to be called once at the end of a run.

        Args:
            hparams: name -> value. str, int, float and bool are kept (NumPy scalars and one-element
                tensors are converted to Python numbers); anything else (None, lists, paths, ...)
                is recorded as its ``str``. Bools stay bools (torch's writer would record them as
                the numbers 1.0 / 0.0).
            metrics: name -> final value. Each is also written as the scalar ``hparams/<name>``
                (unless the name already starts with "hparams/") at the last step seen, which is
                where the dashboard looks the metric values up.

        Unlike ``SummaryWriter.add_hparams``, the entry goes into RUN_DIR/tb itself rather than a
        timestamped sub-run, so the dashboard row and the training curves are the same run.
        """
        writer = self._tb(self._last_step)
        if writer is None:
            return
        from torch.utils.tensorboard.summary import hparams as hparams_summaries

        clean = {str(k): _tb_hparam_value(v) for k, v in hparams.items()}
        tags = {
            (k if str(k).startswith(_HPARAM_METRIC_PREFIX) else _HPARAM_METRIC_PREFIX + str(k)): _as_float(v)
            for k, v in metrics.items()
        }
        exp, ssi, sei = hparams_summaries(clean, tags)
        _bools_as_bools(exp, ssi, {k for k, v in clean.items() if isinstance(v, bool)})
        file_writer = writer._get_file_writer()
        for summary in (exp, ssi, sei):
            file_writer.add_summary(summary, self._last_step)
        for tag, value in tags.items():
            writer.add_scalar(tag, value, global_step=self._last_step)

    def layout(self, categories: dict[str, dict[str, list[str]]]) -> None:
        """TensorBoard's Custom Scalars layout, in the order given: category -> chart title -> the
        scalar tags drawn together in it (regular expressions allowed). Written once, at the start."""
        writer = self._tb(0)
        if writer is None:
            return
        writer.add_custom_scalars(
            {
                cat: {title: ["Multiline", list(tags)] for title, tags in charts.items()}
                for cat, charts in categories.items()
            }
        )

    # -------------------------------------------------------- progress, close

    def progress(
        self, iterable: Iterable | None = None, total: float | None = None, desc: str = "", unit: str = "it"
    ) -> tqdm:
        """A tqdm progress bar on stderr over ``iterable`` (or a manual one with ``total``); disabled
        (iterates silently) when the run is quiet or stderr is not a terminal. With ``unit="s"`` the
        bar counts seconds of work (:class:`Plan`) and shows the elapsed and the remaining time."""
        # text bars, and only on a terminal: redirected to a file or a notebook's stream they would
        # write one carriage-return-joined line per update (tqdm.auto's widgets need ipywidgets)
        quiet = self.quiet or not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty())
        fmt = "{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}" if unit == "s" else None
        return tqdm(
            iterable,
            total=total,
            desc=desc,
            disable=quiet,
            file=sys.stderr,
            dynamic_ncols=True,
            unit=unit,
            bar_format=fmt,
        )

    def flush(self) -> None:
        """Push pending TensorBoard events and log lines to disk (e.g. before reading them back)."""
        if self._closed:
            return
        self._log_file.flush()
        if self._writer is not None:
            self._writer.flush()

    def close(self) -> None:
        """Flush and close train.log and the event writer. Idempotent; further writes raise."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._writer is not None:
                self._writer.close()
        finally:
            self._log_file.close()
            self._lock.close()  # releases the folder's lock

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"run {self.path} is closed")

    def __enter__(self) -> Run:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Run({str(self.path)!r}, tensorboard={self.tensorboard}, quiet={self.quiet})"


class Plan:
    """The remaining time of a whole fit, for one progress bar with one ETA over every phase.

    ``epochs`` lists the epochs still to run in order, each as (phase label, work): the work is in
    a unit of the phase's own (1 per teacher epoch; rollout steps per free epoch, whose windows grow
    with the horizon), so that within a phase the seconds an epoch takes are proportional to it.
    Each phase's seconds per unit of work are measured on its epochs as they finish; a phase not yet
    started is estimated at the mean seconds of the epochs measured so far, scaled by its epochs'
    work relative to their mean. Once a phase has run one epoch, its estimate is exact for epochs
    whose cost is proportional to their work.
    """

    def __init__(self, epochs: list[tuple[str, float]]):
        self.todo = list(epochs)
        self.spent: dict[str, tuple[float, float]] = {}  # phase -> (seconds, work) measured so far
        self.elapsed, self.n_done = 0.0, 0

    def done(self, seconds: float) -> None:
        """The next epoch of the plan finished in ``seconds``."""
        label, work = self.todo.pop(0)
        s, w = self.spent.get(label, (0.0, 0.0))
        self.spent[label] = (s + seconds, w + work)
        self.elapsed += seconds
        self.n_done += 1

    def skip(self, label: str) -> None:
        """The epochs of phase ``label`` still planned will not run (an early stop)."""
        self.todo = [e for e in self.todo if e[0] != label]

    def remaining(self) -> float:
        """Seconds the epochs still to run are estimated to take (0 before any was measured)."""
        if not self.n_done:
            return 0.0
        per_epoch = self.elapsed / self.n_done
        total = 0.0
        for label in dict.fromkeys(lb for lb, _ in self.todo):
            works = [w for lb, w in self.todo if lb == label]
            s, w = self.spent.get(label, (0.0, 0.0))
            if w > 0:
                total += sum(works) * s / w
            else:
                mean = sum(works) / len(works)
                total += sum(per_epoch * (x / mean if mean > 0 else 1.0) for x in works)
        return total


def _as_float(value: Any) -> float:
    """A Python float from a number, NumPy scalar or one-element tensor (NaN/inf kept)."""
    if isinstance(value, torch.Tensor):
        return float(value.detach().cpu().item())
    return float(value)


def _bools_as_bools(exp, ssi, names: set[str]) -> None:
    """Rewrite the hparams summaries so that ``names`` are booleans (torch's ``hparams`` takes a
    bool for the int it also is, so the dashboard would show 0.0000 / 1.0000)."""
    if not names:
        return
    from tensorboard.plugins.hparams import api_pb2
    from tensorboard.plugins.hparams.plugin_data_pb2 import HParamsPluginData

    for summary in (exp, ssi):
        meta = summary.value[0].metadata.plugin_data
        data = HParamsPluginData.FromString(meta.content)
        for info in data.experiment.hparam_infos:  # exp: the declared types
            if info.name in names:
                info.type = api_pb2.DATA_TYPE_BOOL
        for name in names & set(data.session_start_info.hparams):  # ssi: the values
            value = data.session_start_info.hparams[name]
            value.bool_value = bool(value.number_value)
        meta.content = data.SerializeToString()


def _tb_hparam_value(value: Any) -> str | float | int | bool:
    """A value the hparams plugin accepts: str, float, int or bool; anything else as its str."""
    if isinstance(value, torch.Tensor) and value.numel() == 1:
        value = value.detach().cpu().item()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, (str, bool, int, float)):
        return value
    return str(value)


# ------------------------------------------------------------------- reading back


def _accumulator(run_dir: str | os.PathLike):
    """A loaded EventAccumulator over RUN_DIR/tb (or over ``run_dir`` itself if it has no ``tb``)."""
    from tensorboard.backend.event_processing import event_accumulator as ea

    root = Path(run_dir)
    log_dir = root / "tb" if (root / "tb").is_dir() else root
    if not log_dir.is_dir():
        raise FileNotFoundError(f"no TensorBoard log dir at {root / 'tb'}")
    # 0 = keep everything; the default guidance subsamples long series (e.g. 10000 scalars, 4 images).
    size_guidance = {
        ea.SCALARS: 0,
        ea.HISTOGRAMS: 0,
        ea.COMPRESSED_HISTOGRAMS: 0,
        ea.IMAGES: 0,
        ea.AUDIO: 0,
        ea.TENSORS: 0,
    }
    acc = ea.EventAccumulator(str(log_dir), size_guidance=size_guidance)
    acc.Reload()
    return acc


def read_scalars(run_dir: str | os.PathLike) -> dict[str, list[tuple[int, float]]]:
    """All scalar series of a run's TensorBoard events, tag -> [(step, value), ...] sorted by step,
    read back with tensorboard's own reader (tensorboard.backend.event_processing.event_accumulator.EventAccumulator).

    Args:
        run_dir: RUN_DIR (its ``tb`` subfolder is read) or a TensorBoard log dir itself.

    Values are float32-rounded (as stored by TensorBoard). If a step was written more than once
    (a resumed run repeating steps after its last checkpoint), the most recently written value wins.
    Events not yet flushed by an open ``Run`` are not seen; call ``Run.flush()`` first.
    """
    acc = _accumulator(run_dir)
    series: dict[str, list[tuple[int, float]]] = {}
    for tag in acc.Tags().get("scalars", []):
        latest: dict[int, tuple[float, float]] = {}
        for event in acc.Scalars(tag):
            step = int(event.step)
            if step not in latest or event.wall_time >= latest[step][0]:
                latest[step] = (event.wall_time, float(event.value))
        series[tag] = [(step, latest[step][1]) for step in sorted(latest)]
    return series


def read_tags(run_dir: str | os.PathLike) -> dict[str, list[str]]:
    """The accumulator's ``Tags()`` for a run: keys 'scalars', 'histograms', 'images', 'tensors',
    'distributions', 'audio', ... -> list of tags ('graph'/'meta_graph' map to bools)."""
    return dict(_accumulator(run_dir).Tags())


def read_hparams(run_dir: str | os.PathLike) -> dict[str, str | float | bool]:
    """The hyperparameters recorded by ``Run.hparams`` (name -> value), {} if none were recorded.

    Parsed from the hparams plugin's session-start summary, i.e. what the HParams dashboard shows.
    """
    from tensorboard.plugins.hparams import metadata as hp_metadata
    from tensorboard.plugins.hparams.plugin_data_pb2 import HParamsPluginData

    acc = _accumulator(run_dir)
    try:
        contents = acc.PluginTagToContent(hp_metadata.PLUGIN_NAME)
    except KeyError:
        return {}
    content = contents.get(hp_metadata.SESSION_START_INFO_TAG)
    if content is None:
        return {}
    data = HParamsPluginData.FromString(content)
    values: dict[str, str | float | bool] = {}
    for name, value in data.session_start_info.hparams.items():
        kind = value.WhichOneof("kind")  # google.protobuf.Value: number/string/bool (null/list unused)
        values[name] = getattr(value, kind) if kind is not None else None
    return values
