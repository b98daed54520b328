"""Running probes on dask.distributed: the client, the worker-level FMU cache, tasks with retries.

* :func:`open_client` -- a LocalCluster of worker *processes* (one thread each: PythonFMU FMUs
  run in the worker's interpreter, threads give no speed-up, DESIGN.md section 8) sized to the
  machine, or a client of an existing scheduler.
* :class:`FmuCache` -- a WorkerPlugin that loads the SSP's FMUs once on every worker as it
  starts (also on a worker the nanny restarts); probes then reuse them, reset between runs
  (:func:`harness.robustness.core.session`).
* :class:`TaskRunner` -- submits probes as futures with ``retries``, collects them as they
  finish (a tqdm bar), turns a task that still fails into a recorded error, and lets a caller
  submit more work as results arrive (bisection chains).
"""
from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterator
from typing import Any

import dask
from distributed import Client, LocalCluster, as_completed
from distributed.diagnostics.plugin import WorkerPlugin

from . import core

log = logging.getLogger("harness.robustness")

#: Dask retries of a failed probe before it is recorded as failed.
DEFAULT_RETRIES = 2

#: Config of the LocalCluster (its scheduler, nannies and workers):
#:
#: * no statistical profiler: it samples every thread's stack every 10 ms for the dashboard, taking
#:   the interpreter lock from the probe each time; measured (1 worker, 200 probes): 16.2 s with
#:   it, 12.2 s without;
#: * the event loops' tick (a check for a blocked loop, default every 20 ms), the system monitor
#:   (default 500 ms) and the nannies' memory monitor (default 100 ms) less often: five processes
#:   woke 50 times a second on two cores shared with the probes. Measured
#:   (``benchmarks/bench_studies.py``): the client and scheduler's CPU per probe 1.2-2.0 ms with
#:   the defaults, 0.8-0.9 ms with these; a worker's memory limit is still checked every second.
CLUSTER_CONFIG = {"distributed.worker.profile.enabled": False,
                  "distributed.admin.tick.interval": "500ms",
                  "distributed.admin.system-monitor.interval": "2s",
                  "distributed.worker.memory.monitor-interval": "1s"}


def default_workers() -> int:
    """Worker processes of the default LocalCluster: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class FmuCache(WorkerPlugin):
    """Load the FMUs of ``ssp`` once per worker process (and free them when the worker closes).

    Parameters
    ----------
    ssp
        The SSP file the probes run.
    """

    name = "omnimav-fmu-cache"

    def __init__(self, ssp: str) -> None:
        self.ssp = str(ssp)

    def setup(self, worker) -> None:  # noqa: D102 - WorkerPlugin API
        core.session(self.ssp)

    def teardown(self, worker) -> None:  # noqa: D102 - WorkerPlugin API
        core.close_sessions()


@contextlib.contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None, ssp: str | None = None,
                quiet: bool = True) -> Iterator[Client]:
    """A Dask client: of the scheduler at ``scheduler``, else of a new LocalCluster.

    Parameters
    ----------
    workers
        Worker processes of the LocalCluster (default :func:`default_workers`), one thread each.
    scheduler
        Address of an existing scheduler (``tcp://host:8786``); ``workers`` is then ignored.
    ssp
        If given, :class:`FmuCache` is registered so every worker loads these FMUs once.
    quiet
        Keep the cluster's own log lines at warning level and above.
    """
    cluster = None
    if quiet:
        logging.getLogger("distributed").setLevel(logging.WARNING)
    if scheduler is not None:
        client = Client(scheduler)
    else:
        n = workers if workers is not None else default_workers()
        # set while the scheduler and the nannies start (they read it then); and handed to every
        # nanny as its workers' config (``config=``), so that a worker it restarts has it too: the
        # nannies' own copy of the global config is undone with the context (measured: a restarted
        # worker ran with Dask's defaults, its profiler on)
        with dask.config.set(CLUSTER_CONFIG):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   silence_logs=logging.WARNING if quiet else logging.INFO, config=CLUSTER_CONFIG)
        client = Client(cluster)
    try:
        if ssp is not None:
            client.register_plugin(FmuCache(ssp))
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def describe(exc: BaseException) -> str:
    """``"KilledWorker: ..."`` -- one line naming an exception."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class TaskRunner:
    """Futures of probes, collected as they finish.

    Parameters
    ----------
    client
        The Dask client.
    retries
        Dask ``retries`` of every task (a task whose worker dies is rescheduled by the scheduler
        too, up to its ``allowed-failures``).
    progress
        A tqdm bar (``total`` may grow with :meth:`add_total`).
    desc
        Label of the bar.
    """

    def __init__(self, client: Client, retries: int = DEFAULT_RETRIES, progress: bool = True, desc: str = "probes",
                 total: int = 0) -> None:
        self.client = client
        self.retries = retries
        self._queue = as_completed()
        self._tags: dict[Any, Any] = {}
        self._bar = None
        if progress:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=desc, unit="run", dynamic_ncols=True)

    def add_total(self, n: int) -> None:
        """Expect ``n`` more tasks (progress bar total)."""
        if self._bar is not None:
            self._bar.total = (self._bar.total or 0) + n
            self._bar.refresh()

    def submit(self, tag: Any, fn: Callable[..., Any], *args: Any, key: str | None = None, probes: int = 1,
               **kwargs: Any) -> None:
        """Submit ``fn(*args, **kwargs)`` as a task, remembered by ``tag``; it runs ``probes`` probes
        (the progress bar counts probes)."""
        future = self.client.submit(fn, *args, retries=self.retries, pure=False, key=key, **kwargs)
        self._tags[future.key] = (tag, probes)
        self._queue.add(future)

    def __iter__(self) -> Iterator[tuple[Any, Any, str | None]]:
        """Yield ``(tag, value, None)`` or ``(tag, None, error)`` as tasks finish, until none is
        left (tasks submitted meanwhile included)."""
        try:
            for future in self._queue:
                tag, probes = self._tags.pop(future.key)
                try:
                    value, error = future.result(), None
                except Exception as exc:  # noqa: BLE001 - a failed task is recorded, the study goes on
                    value, error = None, describe(exc)
                    log.warning("task %s failed after %d retries: %s", future.key, self.retries, error)
                future.release()
                if self._bar is not None:
                    self._bar.update(probes)
                yield tag, value, error
        finally:
            self.close()

    def close(self) -> None:
        """Close the progress bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
