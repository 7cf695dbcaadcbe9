"""The live readout of a start or goal pose while the user moves it: the cable's bending θ there, the
planner's own refusal if it would refuse the pose (the cable over θ_t, out of the balancer's reach,
the tool or cable in the cell: which body), and how many collision-free grasps each arm has there.

A drag sends many poses a second; :class:`LatestWins` computes them on one thread off the UI,
keeping only the newest pose of each name while it works, so the readout never lags behind a
backlog.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from ..cell.robot import ARMS
from ..cell.workcell import WorkCell
from ..errors import BalancerLimit, TetherplanError
from ..model.task import Task
from ..regrasp.grasps import load_grasps
from ..regrasp.keyposes import KeyPose, arm_nodes, pose_bending_deg
from ..regrasp.planner import Planner
from .draft import Draft


@dataclass
class Reading:
    pose: str
    theta_deg: float
    bending_max_deg: float | None  # None: bending not constrained (unconstrained mode, or disabled)
    refusal: str  # the planner's one-line refusal of this pose, "" when it would take it
    grasps: dict[str, int] | None  # arm -> collision-free grasps at the pose (the other arm at home); None: not counted
    arm: str  # the arm that must grasp the tool there (pick arm at the start, place arm at a goal)
    elapsed_s: float
    bodies: tuple[str, ...] = ()  # the bodies the refusal names (the view marks them)
    balancer: bool = False  # refused for the balancer's limits (the view marks the cable)


class PoseReader:
    """Readings of one cell's poses (the grasp database loaded once)."""

    def __init__(self, cell: WorkCell):
        self.cell = cell
        self.grasps = load_grasps(cell)
        self._planners: dict[str, tuple[Task, Planner]] = {}  # by the task's settings (all but its poses) and mode
        self._lock = threading.Lock()

    def read(self, draft: Draft, name: str, grasps: bool = True) -> Reading:
        """The pose's reading; ``grasps=False``: θ and the clearance only (a few ms), no grasp counts.  One reading at a
        time: they share the cell's kinematics and collision data (the readout thread, and Add goal's search)."""
        with self._lock:
            return self._read(draft, name, grasps)

    def _read(self, draft: Draft, name: str, grasps: bool) -> Reading:
        t0 = time.perf_counter()
        T = draft.world_T_tool(name)
        theta = pose_bending_deg(self.cell, T)
        try:
            task, planner = self._planner(draft)
        except TetherplanError as exc:
            return Reading(name, theta, None, str(exc), None, "", time.perf_counter() - t0)
        c = planner.constraints
        start = name == "start"
        pose = KeyPose(name, "start" if start else "goal", T)
        arm = task.pick_arm if start else task.place_arm
        last = name == draft.pose_names()[-1]
        holder = task.place_arm if last and task.end == "hold" and not start else None
        refusal, bodies, balancer = "", (), False
        try:
            if start and (task.held_by or task.start_arms):
                # The robot is where the task says (and may hold the tool): the start is checked as planning will
                # (but for the task's end, which check_goals checks: a start's reading does not depend on the goals).
                Planner(self.cell, draft.task(), draft.mode).check_start()
            else:
                planner.check_clearance(pose, holder)
        except TetherplanError as exc:
            refusal = str(exc).removeprefix(f"{draft.name}: ")
            bodies, balancer = getattr(exc, "bodies", ()), isinstance(exc, BalancerLimit)
        counts = None
        if grasps:
            bent = c.bending and theta > c.bending_max_deg
            counts = {a: 0 if bent else len(arm_nodes(self.cell, self.grasps, 0, pose, a, c.cable_collision)) for a in ARMS}
            if not refusal and not counts[arm] and not (start and task.held_by):  # a hand holds it: no grasp to find
                refusal = f"{name}: the {arm} arm has no collision-free grasp there"
        limit = c.bending_max_deg if c.bending else None
        return Reading(name, theta, limit, refusal, counts, arm, time.perf_counter() - t0, bodies, balancer)

    def _planner(self, draft: Draft) -> tuple[Task, Planner]:
        """The draft's task and a planner for it, validated once per change of its settings."""
        key = json.dumps([draft.mode, {k: v for k, v in draft.data.items() if k not in ("start", "goals")}], sort_keys=True)
        if key not in self._planners:
            task = draft.task()
            if len(self._planners) >= 16:
                self._planners.clear()
            self._planners[key] = (task, Planner(self.cell, task, draft.mode))
        return self._planners[key]


class LatestWins:
    """One worker thread running the newest job of each key; older queued jobs of a key are dropped."""

    def __init__(self, name: str):
        self._jobs: dict[str, Callable[[], None]] = {}
        self._lock = threading.Condition()
        self._closed = False
        self._busy = False
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, key: str, job: Callable[[], None]) -> None:
        with self._lock:
            self._jobs.pop(key, None)  # re-inserted last: keys run in the order they were last asked for
            self._jobs[key] = job
            self._lock.notify()

    def idle(self) -> bool:
        with self._lock:
            return not self._jobs and not self._busy

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self._lock.notify()
        self._thread.join(timeout=5)

    def _loop(self) -> None:
        while True:
            with self._lock:
                while not self._jobs and not self._closed:
                    self._lock.wait()
                if self._closed:
                    return
                key = next(iter(self._jobs))
                job = self._jobs.pop(key)
                self._busy = True
            try:
                job()
            except Exception as exc:  # a job reports its own errors; one that escapes must not end the thread
                print(f"tetherplan serve: {type(exc).__name__}: {exc}", file=sys.stderr)
            finally:
                with self._lock:
                    self._busy = False
