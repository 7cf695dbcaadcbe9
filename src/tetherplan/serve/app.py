"""``tetherplan serve``: the cell in a local viser server, a planning panel per browser tab.

The server reads the cell file and the optional task file it was started with, and nothing else
from the file system; each tab gets its own copy of that task (:class:`.session.Session`), and
every file a tab downloads is made in memory from that tab's plan.
"""

from __future__ import annotations

import contextlib
import io
import signal
import socket
import sys
import threading
import warnings

from ..cell.workcell import WorkCell
from ..errors import ConfigError
from ..io.task_file import benchmark_poses, load_task, task_for_goals
from ..model.task import Task
from ..viz.cellview import camera_pose
from .draft import Draft
from .readout import LatestWins, PoseReader

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
DEFAULT_GOAL = 3  # the paper's benchmark 3, when the cell has that many goals


def _cell_and_task(cell_file: str | None, task_file: str | None) -> tuple[WorkCell, Task]:
    """The served cell (``--cell``, else the task file's own, else the default) and the first task
    (``--task``, else the cell's benchmark 3)."""
    if task_file and cell_file is None:
        cell_file = load_task(task_file).cell
    cell = WorkCell.from_file(cell_file)
    cell_path = cell.config.source.resolve()
    if task_file:
        return cell, load_task(task_file, cell_path)
    goals = len(benchmark_poses(cell.config.poses)["goals"])
    return cell, task_for_goals([DEFAULT_GOAL if goals >= DEFAULT_GOAL else 1], cell_path)


def _check_host(host: str) -> None:
    """viser tries port after port and then waits forever on an address this machine lacks: refuse
    one none of whose addresses binds here ("" is every interface)."""
    if not host:
        return
    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM)
    except OSError as exc:
        raise ConfigError(f"--host: cannot listen on {host} ({getattr(exc, 'strerror', None) or exc})") from None
    problem = ""
    for family, kind, _, _, address in infos:
        try:
            with socket.socket(family, kind) as probe:
                probe.bind(address)
            return
        except OSError as exc:
            problem = getattr(exc, "strerror", None) or str(exc)
    raise ConfigError(f"--host: cannot listen on {host} ({problem})")


class App:
    """The server and what its tabs share: the cell (read-only), the first task, the pose readout."""

    def __init__(self, cell_file: str | None = None, task_file: str | None = None, host: str = "127.0.0.1", port: int = 8080):
        import viser

        from .session import Session

        if not 0 <= port <= 65535:
            raise ConfigError(f"--port: {port} is out of range [0, 65535]")
        _check_host(host)
        self.cell, task = _cell_and_task(cell_file, task_file)
        self.cell_path = self.cell.config.source.resolve()
        self.initial = Draft.from_task(task, self.cell_path)
        self.initial.task()  # the first task validates in the served cell
        self.camera = camera_pose(self.cell)
        self.reader = PoseReader(self.cell)
        self.readouts = LatestWins("tetherplan-serve-readout")  # one thread: readouts share the cell's kinematics
        self.sessions: dict[int, Session] = {}
        self._lock = threading.Lock()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server = viser.ViserServer(host=host, port=port, label="tetherplan serve", verbose=False)
        self.host, self.port = host, self.server.get_port()

        @self.server.on_client_connect
        def _connect(client: object) -> None:
            try:
                session = Session(self, client)
            except Exception as exc:  # the tab shows nothing; the server and the other tabs go on
                print(f"tetherplan serve: a tab could not open: {type(exc).__name__}: {exc}", file=sys.stderr)
                return
            with self._lock:
                self.sessions[client.client_id] = session
            # viser runs connect and disconnect callbacks unordered: a tab gone while its panel was built is closed here.
            if client.client_id not in self.server.get_clients():
                _disconnect(client)

        @self.server.on_client_disconnect
        def _disconnect(client: object) -> None:
            with self._lock:
                session = self.sessions.pop(client.client_id, None)
            if session is not None:
                session.close()

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    def close(self) -> None:
        with self._lock:
            sessions, self.sessions = list(self.sessions.values()), {}
        for session in sessions:
            session.close()
        self.readouts.close()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()


def serve(cell_file: str | None, task_file: str | None, host: str, port: int) -> int:
    """Run until Ctrl-C; prints the URL (and a warning when it listens beyond this machine)."""
    # A tab that closes while its player or readout is sending: viser warns once per message; nothing is lost.
    warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")
    app = App(cell_file, task_file, host, port)
    if host not in LOCAL_HOSTS:
        print(f"warning: --host {host}: the planner is reachable from other machines; anyone who can reach it can plan", file=sys.stderr)
    if port and app.port != port:
        print(f"note: port {port} is in use; serving on {app.port}", file=sys.stderr)
    print(f"tetherplan serve: {app.url}  (cell {app.cell_path.name}; Ctrl-C stops)", flush=True)
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():  # only the main thread may set handlers
        for stopping in (signal.SIGTERM, signal.SIGHUP):  # a service manager's stop, a closed terminal: as Ctrl-C
            signal.signal(stopping, lambda *_: stop.set())
    try:
        stop.wait()
    except KeyboardInterrupt:
        pass
    finally:
        print("tetherplan serve: stopping", flush=True)
        app.close()
    return 0
