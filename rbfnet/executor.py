"""Where a campaign's cases run: on this machine, or as tasks on a Dask cluster.

An executor maps a function over a campaign's items (the CFD levels: case folders) and returns
one outcome per item, in order: the function's result, or the exception it raised. Every item runs
even when others fail, so a diverged case costs only itself; the caller decides how to report.
Users pick one by name from :data:`EXECUTORS`:

* ``local``: threads on this machine, ``jobs`` at a time (today's behaviour and the default);
* ``dask``: one task per item on a ``distributed`` cluster: the scheduler at ``address``
  (``tcp://host:8786``; a dask-jobqueue cluster on Slurm, PBS, SGE or LSF prints one), or, with no
  address, a ``LocalCluster`` of ``jobs`` single-threaded worker processes on the loopback
  interface. A worker that dies mid-task (killed, its node lost) has its task run again on
  another: the function must continue from what its first run left (the CFD cases continue from
  their last write, on a filesystem the workers share). Tasks that raise are not retried.

While the tasks run, ``poll()`` is called on the caller about twice a second (the CFD levels
update one progress bar from the case folders there). Interrupted (Ctrl-C, SIGTERM through the
CLI, an exception in ``poll``), the executor cancels what has not started and calls
``stop(items)`` where the tasks run (on every Dask worker) so that no solver outlives the caller,
then re-raises.

``distributed`` is optional (``pip install "rbfnet[dask]"``); it is imported only by ``dask``.
"""

from __future__ import annotations

import concurrent.futures as cf
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

__all__ = ["Executor", "Local", "Dask", "EXECUTORS", "get", "from_config", "ExecutorError"]

#: seconds between two calls of ``poll`` (and between two looks at the tasks)
POLL_S = 0.5


class ExecutorError(ValueError):
    """An executor that cannot be used (an unknown name, a bad setting, no ``distributed``)."""


class Executor:
    """Runs ``fn(item)`` for every item of a campaign; see the module docstring."""

    name: ClassVar[str] = ""

    def map(
        self,
        fn: Callable[[Any], Any],
        items: Sequence[Any],
        poll: Callable[[], None] | None = None,
        stop: Callable[[list], None] | None = None,
        label: Callable[[Any], str] = str,
    ) -> list:
        """``fn(item)`` for every item; a list in the items' order holding each result, or the
        exception that item raised.

        Args:
            fn: picklable for ``dask`` (a module-level function, or a ``functools.partial`` of one).
            items: the campaign; picklable for ``dask``.
            poll: called on the caller about every :data:`POLL_S` s while tasks run.
            stop: ``stop(items)`` stops whatever the running tasks started (solver processes);
                called where they run when the caller is interrupted. Picklable for ``dask``.
            label: a short name of an item, for the task's name on the cluster.
        """
        raise NotImplementedError  # pragma: no cover

    def describe(self) -> str:
        raise NotImplementedError  # pragma: no cover


class Local(Executor):
    """Threads on this machine, ``jobs`` items at a time.

    Args:
        jobs: items run side by side (for CFD cases, one per core pays).
    """

    name = "local"

    def __init__(self, jobs: int = 1):
        if int(jobs) < 1:
            raise ExecutorError(f"executor local: jobs must be >= 1, got {jobs}")
        self.jobs = int(jobs)

    def describe(self) -> str:
        return f"local, {self.jobs} at a time"

    def map(self, fn, items, poll=None, stop=None, label=str) -> list:
        items = list(items)
        if not items:
            return []
        pool = cf.ThreadPoolExecutor(min(self.jobs, len(items)))
        futures = [pool.submit(fn, it) for it in items]
        try:
            while True:
                # a wait with a timeout, not a join: Ctrl-C reaches the main thread here
                _, pending = cf.wait(futures, timeout=POLL_S)
                if poll is not None:
                    poll()
                if not pending:
                    break
        except BaseException:
            for f in futures:
                f.cancel()
            if stop is not None:
                stop(items)  # the running threads' solvers: their threads then return at once
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
        return [f.exception() or f.result() for f in futures]


class Dask(Executor):
    """One task per item on a Dask ``distributed`` cluster.

    Args:
        address: the scheduler (``tcp://host:8786``, or a scheduler file's path ending in ``.json``);
            None: a ``LocalCluster`` of ``jobs`` single-threaded worker processes on 127.0.0.1,
            started for the campaign and closed after it.
        jobs: workers of that local cluster (ignored with an address: the cluster has its own).
        timeout_s: how long to wait for the scheduler before giving up.
    """

    name = "dask"

    def __init__(self, address: str | None = None, jobs: int = 1, timeout_s: float = 30.0):
        if address is not None and not isinstance(address, str):
            raise ExecutorError(f"executor dask: address must be a string such as tcp://host:8786, got {address!r}")
        if int(jobs) < 1:
            raise ExecutorError(f"executor dask: jobs must be >= 1, got {jobs}")
        self.address, self.jobs, self.timeout_s = address or None, int(jobs), float(timeout_s)

    def describe(self) -> str:
        return f"dask at {self.address}" if self.address else f"dask, a local cluster of {self.jobs} worker(s)"

    def _connect(self):
        """(client, cluster or None): a client of the scheduler, or of a local cluster it owns."""
        try:
            import distributed
        except ImportError:
            raise ExecutorError(
                "executor dask needs the 'distributed' package: pip install distributed (or rbfnet[dask])"
            ) from None
        if self.address is None:
            cluster = distributed.LocalCluster(
                n_workers=self.jobs,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            )
            return distributed.Client(cluster), cluster
        try:
            if self.address.endswith(".json"):
                return distributed.Client(scheduler_file=self.address, timeout=self.timeout_s), None
            return distributed.Client(self.address, timeout=self.timeout_s), None
        except (OSError, TimeoutError) as exc:
            raise ExecutorError(f"executor dask: no scheduler at {self.address} ({exc})") from None

    def map(self, fn, items, poll=None, stop=None, label=str) -> list:
        items = list(items)
        if not items:
            return []
        client, cluster = self._connect()
        try:
            tag = uuid.uuid4().hex[:8]
            # retries=0: a task that raised (a diverged case) fails once and is reported; a task whose
            # worker died is rescheduled by the scheduler itself (allowed-failures), not counted here
            futures = [
                client.submit(fn, it, key=f"rbfnet-{label(it)}-{tag}-{i}", pure=False, retries=0)
                for i, it in enumerate(items)
            ]
            try:
                waiting = True
                while True:
                    if poll is not None:
                        poll()
                    if all(f.done() for f in futures):
                        break
                    if waiting and not client.scheduler_info().get("workers"):
                        # a batch cluster's workers may sit in its queue: say why nothing moves
                        print(
                            f"executor dask: no worker is connected to {client.scheduler.address} yet; "
                            f"{len(items)} task(s) wait for one",
                            file=sys.stderr,
                            flush=True,
                        )
                    waiting = False
                    time.sleep(POLL_S)
            except BaseException:
                client.cancel(futures, force=True)
                if stop is not None:
                    # a running task cannot be cancelled in its thread: stop its solvers on every
                    # worker, and the task returns at once
                    client.run(stop, items, on_error="return")
                raise
            out = []
            for f in futures:
                exc = f.exception()
                out.append(exc if exc is not None else f.result())
            return out
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


#: executors by name (``--executor``, ``data.executor.kind``)
EXECUTORS: dict[str, type[Executor]] = {"local": Local, "dask": Dask}


def get(kind: str = "local", **options) -> Executor:
    """An executor by name: ``get("dask", address="tcp://head:8786")``."""
    if kind not in EXECUTORS:
        import difflib

        close = difflib.get_close_matches(str(kind), EXECUTORS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ExecutorError(f"unknown executor {kind!r}; choose one of {sorted(EXECUTORS)}{hint}")
    return EXECUTORS[kind](**options)


def from_config(section: dict | None) -> Executor:
    """The executor of a config's ``data.executor`` section: ``{kind, address, jobs}``."""
    section = dict(section or {})
    kind = section.pop("kind", "local")
    address = section.pop("address", None)
    jobs = section.pop("jobs", 1)
    if section:
        raise ExecutorError(f"data.executor: unknown key(s) {sorted(section)}; it takes kind, address, jobs")
    if kind == "local":
        if address is not None:
            raise ExecutorError("data.executor: address needs kind dask")
        return Local(jobs)
    return get(kind, address=address, jobs=jobs)
