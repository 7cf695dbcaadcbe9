"""One browser tab of ``tetherplan serve``: its own task, scene, plans, player and worker process.

Everything here is the tab's (viser's per-client GUI and scene), so two tabs never share state;
what they share is read-only (the cell) or serialized (the pose readout's thread).  GUI callbacks
run on viser's thread pool, so the tab's state sits behind one lock; values the server sets
itself come back as events with no client and are ignored, which keeps the fields and the
gizmos from echoing each other.
"""

from __future__ import annotations

import copy
import threading
from collections import deque
from pathlib import Path
from typing import Protocol

from ..cell.workcell import WorkCell
from ..viz.cellview import CellView
from .downloads import DownloadsPart
from .draft import Draft
from .jobs import JobsPart
from .panel import PanelPart
from .playback import Track
from .player import GHOST, PlayerPart
from .poses import PosesPart
from .readout import LatestWins, PoseReader
from .worker import Worker


class Shared(Protocol):
    """What every tab shares, as the server (``serve.app.App``, which makes the sessions) holds it."""

    cell: WorkCell
    cell_path: Path
    initial: Draft  # the first task, each tab's copy made from it
    camera: tuple  # the first view: position and look-at point
    reader: PoseReader
    readouts: LatestWins


class Session(PanelPart, PosesPart, JobsPart, PlayerPart, DownloadsPart):
    """One tab: the parts' state, made here, and its worker process."""

    def __init__(self, app: Shared, client: object):
        self.app, self.client, self.cell = app, client, app.cell
        self.lock = threading.RLock()
        self.closed = False
        self.draft: Draft = copy.deepcopy(app.initial)
        self.tracks: dict[str, Track | None] = {"A": None, "B": None}
        self.texts: dict[str, str] = {}  # plan file text of A and B
        self.t, self.playing, self.speed, self._plot_at = 0.0, False, 1.0, 0.0
        self.poses: dict[str, dict] = {}  # pose name -> its GUI and scene handles
        self.moved_at: dict[str, float] = {}  # pose name -> when it last moved (perf_counter)
        self.marked: dict[str, frozenset] = {}  # pose name -> the bodies its refusal names (drawn red)
        # From a pose's move to its θ (and clearance) sent, and to its grasp counts sent: scripts/bench_serve.py reads them.
        self.theta_s: deque[float] = deque(maxlen=1000)
        self.readout_s: deque[float] = deque(maxlen=1000)
        # Each job's longest stretch without progress, to its result shown: (seconds, the stage it followed).
        self.quiet_s: deque[tuple[float, str]] = deque(maxlen=1000)
        self.job_heard: list[tuple[float, str]] = []  # the running job's start and progress reports (perf_counter, stage)
        self.plots: tuple | None = None
        self.job: object | None = None  # the running worker job's token
        self.wrist_a: dict = {}
        self.wrist_b: dict = {}
        client.camera.position, client.camera.look_at = app.camera
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.scene.configure_default_lights(cast_shadow=False)  # a live panel: software-rendered browsers redraw 2-3x faster
        self.view = CellView(client.scene, self.cell)
        self.view.pose(self._start_q(), self.draft.world_T_tool("start"))  # where the task starts
        self.ghost_tool = self.view.add_tool("/pinned/tool", GHOST, 0.6)
        self.ghost_tool.visible = False
        self._build_panel()
        self._build_poses()
        self.worker = Worker(app.cell_path)  # a tab's own, made last (nothing after it can fail): two tabs plan at once
        threading.Thread(target=self._play_loop, name="tetherplan-serve-player", daemon=True).start()

    def close(self) -> None:
        with self.lock:
            self.closed = True
        self.worker.close()
