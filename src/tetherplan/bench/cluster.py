"""Where a sweep runs: a Dask cluster, a ``LocalCluster`` of processes by default.

Each worker process prepares once (:class:`SweepWorker`: its work cell, the grasp and key-pose
databases of the sweep's tasks, built or loaded from its own cache) and then plans one run at a
time.  Runs come back as rows as they finish; a run whose worker dies is run again by Dask (its
``allowed-failures``) and the row says how often; a run that raises is a row with its error.
"""

from __future__ import annotations

import asyncio
import logging
import signal
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress

import dask
from distributed import Client, LocalCluster, WorkerPlugin, as_completed, get_worker
from distributed.utils import silence_logging_cmgr
from tqdm import tqdm

from ..errors import ConfigError
from ..files.disk import digest
from .rows import BenchRow
from .runner import error_row, prepare, run_one
from .sweep import VARIANTS, Run

CONNECT_TIMEOUT_S = 10
RETRIES = 2  # of a run whose task raised outside run_one (e.g. the run could not be unpickled)


class SweepWorker(WorkerPlugin):
    """Prepares a worker for a sweep before its first run, so no run's planning time pays for it."""

    def __init__(self, runs: list[Run]):
        # The databases depend on the task, its thresholds and the planner mode, not on seed or planner.
        one_per_database = {(r.task.label, r.overrides, VARIANTS[r.mode][0]): r for r in runs}
        self.runs = list(one_per_database.values())
        self.name = "tetherplan-sweep-" + digest(*sorted(r.key for r in self.runs))[:12]

    async def setup(self, worker: object) -> None:
        # In the thread the runs execute in, so the work cell built here is the one they use; and off
        # the event loop, so a cold database build of minutes does not stop the worker's heartbeats.
        await asyncio.get_running_loop().run_in_executor(worker.executor, prepare, self.runs)


class LocalWorker(WorkerPlugin):
    """A local cluster's worker leaves Ctrl-C (sent to the whole process group) to the sweep, which
    then closes the cluster, instead of dying with a traceback of its own."""

    name = "tetherplan-local-worker"

    def setup(self, worker: object) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def execute(run: Run) -> BenchRow:
    """What a worker runs: one row, the error's row if the run raised; with the run's wall time on
    the worker, which against the sweep's wall time says what the engine costs."""
    t0 = time.perf_counter()
    try:
        row = run_one(run)
    except Exception as exc:  # a bug or a bad task shows up in its row, the sweep goes on
        row = error_row(run, f"{type(exc).__name__}: {exc}")
    row.update(worker=get_worker().address, run_s=time.perf_counter() - t0)
    return row


@contextmanager
def connect(scheduler: str | None, workers: int) -> Iterator[Client]:
    """A client of the cluster at ``scheduler``, else of a local cluster of ``workers`` processes."""
    if scheduler:
        # The client logs tracebacks when it loses the scheduler; the sweep says so in a line of its own.
        with silence_logging_cmgr(logging.CRITICAL):
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
            except (OSError, ValueError, TypeError) as exc:
                raise ConfigError(f"--scheduler: cannot reach {scheduler!r} ({exc})") from None
            with client:
                yield client
        return
    # One run per worker at a time (no queue on the worker): a dead worker then takes one run with
    # it, which is what its row's retry count says, and the last runs go to whichever worker is free.
    # Its logs are kept to errors: the rows and the summary say what a warning would (a worker died,
    # its run went to another), and closing it on Ctrl-C would warn of every run cut short.
    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, silence_logs=logging.ERROR)
        with cluster, Client(cluster) as client:
            client.register_plugin(LocalWorker())
            yield client


def dashboard(client: Client) -> str | None:
    """The dashboard's address, or None when the scheduler serves none (bokeh not installed there)."""
    try:
        return client.dashboard_link
    except (KeyError, AttributeError):
        return None


@contextmanager
def prepared(client: Client, runs: list[Run]) -> Iterator[None]:
    """The sweep's worker plugin, registered: every worker now, and every one that joins while the
    sweep runs, prepares for it.  Unregistered after, so later workers of a long-lived cluster do not."""
    plugin = SweepWorker(runs)
    try:
        client.register_plugin(plugin)
    except Exception as exc:  # raised on a worker: a scene missing there, another tetherplan, ...
        raise ConfigError(f"the workers could not prepare for the sweep ({type(exc).__name__}: {exc})") from None
    try:
        yield
    finally:
        with suppress(Exception):  # a cluster already gone has nothing to unregister
            client.unregister_worker_plugin(plugin.name)


def run_all(client: Client, runs: list[Run], record: Callable[[BenchRow], None], progress: bool, done: int = 0) -> None:
    """Submit every run and ``record`` each row as it finishes, with how often a dead worker took it."""
    lost: Counter = Counter()
    client.subscribe_topic("all", lambda event: _count_lost(event, lost))
    try:
        futures = {client.submit(execute, run, key=f"tetherplan-{run.key}", pure=False, retries=RETRIES): run for run in runs}
        with tqdm(total=done + len(runs), initial=done, desc="bench", unit="run", disable=not progress) as bar:
            for future in as_completed(futures):
                run = futures.pop(future)
                row = _row(future, run)
                row["retries"] = lost[future.key]
                record(row)
                future.release()
                bar.update()
    finally:  # before the client closes, or the scheduler would send it the news of its own leaving
        with suppress(Exception):  # a client whose scheduler is gone has nothing to unsubscribe
            client.unsubscribe_topic("all")


def _row(future: object, run: Run) -> BenchRow:
    if future.status == "finished":
        return future.result()
    if future.status == "cancelled":  # the scheduler went away: nothing more will finish
        raise ConfigError(f"the cluster cancelled run {run.label} {run.mode} seed {run.seed}: is the scheduler gone?")
    exc = future.exception()  # KilledWorker after too many dead workers, or an error outside run_one
    return error_row(run, f"{type(exc).__name__}: {exc}")


def _count_lost(event: tuple, lost: Counter) -> None:
    """The scheduler's remove-worker event names the runs the worker had; an unexpected removal
    (the worker died) sends them to another worker."""
    _, msg = event
    if isinstance(msg, dict) and msg.get("action") == "remove-worker" and not msg.get("expected"):
        lost.update(msg.get("processing-tasks", ()))
