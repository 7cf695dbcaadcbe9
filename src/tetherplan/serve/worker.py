"""Planning, checking and simulating for ``tetherplan serve`` in a separate process.

The server stays live while a plan runs (the planner holds the GIL in its Python stages), a
cancelled job is really stopped (the process is killed and a fresh one started), and a crash in a
job cannot take the server down.  The process keeps its cells loaded, so a plan costs what
``Planner.plan`` costs, not an interpreter start.

Messages from the process: ``("progress", job, stage, fraction)``, ``("done", job, result)``,
``("error", job, one-line message)``.
"""

from __future__ import annotations

import itertools
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

from ..errors import TetherplanError


class _Jobs:
    """What the process can do, its cells loaded once (``service.cells.CELLS``)."""

    def warm(self, payload: dict, progress: Callable) -> dict:
        """Load the cell and its grasp database before the first plan asks."""
        from ..regrasp.grasps import load_grasps
        from ..service.cells import CELLS

        load_grasps(CELLS.get(payload["cell"]))
        return {}

    def plan(self, payload: dict, progress: Callable) -> dict:
        from ..io.plan_file import plan_text
        from ..io.task_file import task_from_dict
        from ..model.progress import Progress
        from ..service import pipeline
        from ..service.cells import CELLS

        cell = CELLS.get(payload["cell"])
        task = task_from_dict(payload["task"], payload["name"], cell=payload["cell"])
        fraction = 0.0

        def planning(event: Progress) -> None:
            nonlocal fraction
            fraction = event.fraction
            progress(event.message, event.fraction)

        plan = pipeline.plan(cell, task, payload["mode"], progress=planning).plan
        progress("writing the plan", fraction)
        out = {"plan": plan_text(plan), "model": plan}  # the Plan too: pickled, the server reads it in ~1 ms, not ~50
        if plan.segments:
            progress("the wrist loads", fraction)
            out["wrist"] = {"mean_nm": pipeline.wrist_load(cell, plan).mean_nm}
        return out

    def check(self, payload: dict, progress: Callable) -> dict:
        from ..service import pipeline
        from ..service.cells import CELLS

        ok, lines = pipeline.check(CELLS.get(payload["cell"]), _plan_of(payload["plan"]), payload["name"])
        return {"ok": ok, "lines": lines}

    def simulate(self, payload: dict, progress: Callable) -> dict:
        from ..physics.metrics import report_lines
        from ..service import pipeline
        from ..service.cells import CELLS

        cell = CELLS.get(payload["cell"])
        _, metrics = pipeline.replay(cell, _plan_of(payload["plan"]), lambda e: progress(e.message, e.fraction))
        return {"summary": metrics["summary"], "lines": report_lines(metrics)}


def _plan_of(text: str) -> object:
    import orjson

    from ..io.plan_file import plan_from_json

    return plan_from_json(orjson.loads(text))


def _serve_jobs(conn: Connection) -> None:
    """The worker process's loop: one job at a time until the socket closes."""
    jobs = _Jobs()
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        job, kind, payload = message
        send = lambda stage, fraction, job=job: conn.send(("progress", job, stage, float(fraction)))
        try:
            conn.send(("done", job, getattr(jobs, kind)(payload, send)))
        except TetherplanError as exc:
            conn.send(("error", job, str(exc)))
        except Exception as exc:  # the panel shows it; the process lives on for the next job
            conn.send(("error", job, f"{type(exc).__name__}: {exc}"))


@dataclass
class _Callbacks:
    progress: Callable[[str, float], None]
    done: Callable[[dict], None]
    error: Callable[[str], None]


class Worker:
    """One job at a time in a child process; :meth:`cancel` kills it and starts a fresh one.

    The child is ``python -m tetherplan.serve.worker FD``, a fresh interpreter on one end of a socket
    pair: unlike a multiprocessing child it never re-imports the parent's main script, so a
    server started from any script (or a notebook) works the same as from the command line."""

    def __init__(self, cell: Path):
        self.cell = str(cell)
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self._current: tuple[int, _Callbacks] | None = None
        self._closed = False
        self._start()

    def _start(self) -> None:
        ours, theirs = socket.socketpair()
        # Its own session: a Ctrl-C in the terminal reaches the server, which ends its workers, not each worker.
        self._process = subprocess.Popen(
            [sys.executable, "-m", __name__, str(theirs.fileno())],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        theirs.close()
        self._conn = Connection(ours.detach())
        self._alive = True
        threading.Thread(target=self._read, args=(self._conn, self._process), name="tetherplan-serve-reader", daemon=True).start()
        self._conn.send((0, "warm", {"cell": self.cell}))

    @property
    def busy(self) -> bool:
        return self._current is not None

    def run(self, kind: str, payload: dict, progress: Callable, done: Callable, error: Callable) -> None:
        """Start a job (``kind``: plan, check or simulate); its callbacks run on the reader thread."""
        with self._lock:
            if self._current is not None or self._closed:
                raise RuntimeError("the worker is busy" if not self._closed else "the worker is closed")
            if not self._alive:  # it died: a fresh one for this job (never a restart loop of a process that cannot start)
                self._restart()
            job = next(self._ids)
            self._current = (job, _Callbacks(progress, done, error))
            conn = self._conn
        try:
            conn.send((job, kind, {"cell": self.cell, **payload}))  # outside the lock: a big plan waits for a warming child
        except Exception:  # the process died under us (a closed or broken socket): the reader tells the job's owner
            pass

    def cancel(self) -> bool:
        """Stop the running job (its callbacks are never called); False if none was running."""
        with self._lock:
            if self._current is None:
                return False
            self._current = None
            self._restart()
        return True

    def close(self) -> None:
        with self._lock:
            self._closed, self._current = True, None
            self._stop()

    def _restart(self) -> None:
        self._stop()
        self._start()

    def _stop(self) -> None:
        """Kill the process; its reader thread sees the socket close, closes its end and exits."""
        self._process.kill()
        self._process.wait(timeout=10)

    def _read(self, conn: Connection, process: subprocess.Popen) -> None:
        """The one owner of ``conn``: passes the process's messages to the current job's callbacks."""
        try:
            while True:
                try:
                    kind, job, value, *rest = conn.recv()
                except (EOFError, OSError):
                    break
                with self._lock:
                    current = self._current if self._current and self._current[0] == job else None
                    if current is not None and kind != "progress":
                        self._current = None
                if current is None:
                    continue  # the warm-up, or a cancelled job's last words
                self._call(current[1], kind, value, rest)
        finally:
            conn.close()
            self._died(process)

    @staticmethod
    def _call(callbacks: _Callbacks, kind: str, value: object, rest: list) -> None:
        try:
            if kind == "progress":
                callbacks.progress(value, rest[0])
            elif kind == "done":
                callbacks.done(value)
            else:
                callbacks.error(value)
        except Exception as exc:  # the owner's bug: said, and the reader goes on for the next job
            print(f"tetherplan serve: a {kind} callback failed: {type(exc).__name__}: {exc}", file=sys.stderr)

    def _died(self, process: subprocess.Popen) -> None:
        """The process ended: expected after cancel or close, else a crash the running job's owner hears of."""
        with self._lock:
            if self._closed or process is not self._process:
                return
            self._alive = False
            current, self._current = self._current, None
        if current is not None:
            code = process.wait()
            self._call(
                current[1], "error", f"the planning process ended unexpectedly (exit code {code}); the next job starts a new one", []
            )


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server ends its workers; a terminal's Ctrl-C is for the server
    _serve_jobs(Connection(int(sys.argv[1])))
