"""A self-contained HTML animation of a plan (viser's scene serializer), no display needed.

The file embeds the scene (both arms with their meshes, grippers, frame, table, balancer,
tool) and its frames, with the cable drawn from the connection point to the anchor and
coloured by its state as in the paper's Figure 1: blue free, yellow bent (θ above
``bent_fraction`` of θ_t), red when θ_t or Γ_t is exceeded.  The start pose is a red ghost,
the goals blue ghosts; a label shows the time, the segment and the live θ and Γ.

A timed plan plays on its trajectory's own clock: every k-th controller sample, k =
ceil(samples / max_frames), each frame shown for k periods divided by ``speed``.  An untimed
plan shows every k-th waypoint (each segment's last kept) at 30 frames a second.
"""

from __future__ import annotations

import contextlib
import io
import socket
from dataclasses import dataclass

import numpy as np

from ..cell.geometry import pose_from_dict
from ..cell.workcell import WorkCell
from ..model.plan import Plan
from .cellview import BLUE, RED, CellView, cable_colour, camera_pose

MAX_FRAMES = 600
FRAME_DT = 1.0 / 30.0


@dataclass
class Animation:
    html: str
    frames: int
    waypoints: int
    duration_s: float = 0.0  # how long the page plays


@dataclass
class Frame:
    segment: int
    q: np.ndarray
    tool_pose: np.ndarray
    theta_deg: float
    gamma_deg: float
    t: float | None  # on the plan's clock (None: an untimed plan)


def frame_indices(plan: Plan, max_frames: int = MAX_FRAMES) -> list[tuple[int, int]]:
    """(segment, waypoint) pairs shown as frames: every k-th waypoint plus each segment's last."""
    total = plan.waypoints()
    k = max(1, int(np.ceil(total / max_frames)))
    out, n = [], 0
    for s, seg in enumerate(plan.segments):
        for w in range(len(seg.q)):
            if n % k == 0 or w == len(seg.q) - 1:
                out.append((s, w))
            n += 1
    return out


def timed_frames(cell: WorkCell, plan: Plan, max_frames: int = MAX_FRAMES) -> tuple[list[Frame], float]:
    """Every k-th trajectory sample of a timed plan, and the plan time each frame stands for."""
    total = sum(len(s.trajectory) for s in plan.segments) - len(plan.segments) + 1  # boundaries shared
    k = max(1, int(np.ceil(total / max_frames)))
    frames, n = [], 0
    for s, seg in enumerate(plan.segments):
        traj = seg.trajectory
        first = int(s > 0)  # a segment's first sample is the one before it's last
        pick = [j for j in range(first, len(traj)) if (n + j - first) % k == 0]
        n += len(traj) - first
        if not pick:
            continue
        q = traj.q[pick]
        if seg.holding is None:
            poses = np.broadcast_to(seg.tool_pose[0], (len(pick), 4, 4))
        else:
            poses = cell.robot.tcp_poses_batch(seg.holding, cell.robot.arm_q(q, seg.holding)) @ seg.tcp_T_tool
        gamma = traj.gamma_deg[pick]
        frames += [Frame(s, q[i], poses[i], float(traj.theta_deg[j]), float(gamma[i]), float(traj.t[j])) for i, j in enumerate(pick)]
    return frames, k * float(plan.limits["controller_period_s"])


def waypoint_frames(plan: Plan, max_frames: int = MAX_FRAMES) -> list[Frame]:
    seg = plan.segments
    return [
        Frame(s, seg[s].q[w], seg[s].tool_pose[w], float(seg[s].theta_deg[w]), float(seg[s].gamma_deg[w]), None)
        for s, w in frame_indices(plan, max_frames)
    ]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Scene:
    """The static cell and the handles that move, in a local, quiet viser server."""

    def __init__(self, cell: WorkCell, plan: Plan):
        import viser

        with contextlib.redirect_stdout(io.StringIO()):
            self.server = viser.ViserServer(host="127.0.0.1", port=_free_port())
        self.cell, self.plan = cell, plan
        position, look_at = camera_pose(cell)
        self.server.initial_camera.position, self.server.initial_camera.look_at = position, look_at
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.serializer = self.server.get_scene_serializer()
        self.view = CellView(self.server.scene, cell)
        task = plan.task
        ghosts = [("start", task.get("start"), RED)] + [(f"goal{i}", g, BLUE) for i, g in enumerate(task.get("goals", []), 1)]
        for name, pose, colour in ghosts:
            if pose:
                self.view.add_tool(f"/ghosts/{name}", colour, 0.35, pose_from_dict(pose))

    def show(self, q: np.ndarray, tool_pose: np.ndarray, colour: tuple[int, int, int], text: str, cable: np.ndarray | None = None) -> None:
        self.view.pose(q, tool_pose)
        points = np.array([tool_pose[:3, 3], self.cell.anchor]) if cable is None else np.vstack([cable, self.cell.anchor])
        self.view.cable("/cable", points, colour)
        self.server.scene.add_label("/status", text, position=tuple(self.cell.anchor + [0.0, 0.0, 0.15]))

    def close(self) -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()


def animate(
    cell: WorkCell,
    plan: Plan,
    max_frames: int = MAX_FRAMES,
    bent_fraction: float = 0.75,
    speed: float = 1.0,
    cable: tuple[np.ndarray, np.ndarray] | None = None,
) -> Animation:
    """Render a plan into one self-contained HTML page (``speed``: playback speed of a timed plan;
    ``cable``: (times, nodes) of a simulated cable, drawn instead of the straight one)."""
    if plan.timed:
        frames, step = timed_frames(cell, plan, max_frames)
        sleep = step / speed
    else:
        frames, sleep = waypoint_frames(plan, max_frames), FRAME_DT
    scene = _Scene(cell, plan)
    try:
        for f in frames:
            seg = plan.segments[f.segment]
            colour = cable_colour(f.theta_deg, f.gamma_deg, plan.thresholds, bent_fraction)
            clock = "" if f.t is None else f"t {f.t:6.2f} s  "
            text = f"{clock}{f.segment + 1}/{len(plan.segments)} {seg.kind} ({seg.arm})  θ {f.theta_deg:5.1f}°  Γ {f.gamma_deg:5.1f}°"
            nodes = None
            if cable is not None and f.t is not None:
                nodes = cable[1][min(int(np.searchsorted(cable[0], f.t - 1e-9)), len(cable[0]) - 1)]
            scene.show(f.q, f.tool_pose, colour, text, nodes)
            scene.serializer.insert_sleep(sleep)
        html = scene.serializer.as_html()
    finally:
        scene.close()
    return Animation(html, len(frames), plan.waypoints(), len(frames) * sleep)
