"""The tab's poses: the gizmos and typed fields of the start, goals and handovers, and their live readout.

A part of :class:`~tetherplan.serve.session.Session`, which holds the state these methods use."""

from __future__ import annotations

import copy
import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..cell.robot import ARMS
from ..errors import TetherplanError
from ..model.plan import Thresholds
from ..viz.cellview import BLUE, MARKED_COLOUR, RED, cable_colour, wxyz
from .draft import rpy_pose
from .readout import Reading


def _matrix(position: tuple, quat_wxyz: tuple) -> np.ndarray:
    T = np.eye(4)
    w, x, y, z = quat_wxyz
    T[:3, :3] = pin.Quaternion(w, x, y, z).normalized().matrix()
    T[:3, 3] = position
    return T


def _reading_text(r: Reading) -> str:
    limit = "not constrained" if r.bending_max_deg is None else f"θ_t {r.bending_max_deg:g}°"
    over = r.bending_max_deg is not None and r.theta_deg > r.bending_max_deg
    grasps = "counting …" if r.grasps is None else " · ".join(f"{a} {r.grasps[a]}" for a in ARMS) + f" ({r.arm} takes it here)"
    lines = [f"θ **{r.theta_deg:.1f}°** ({limit}{', over' if over else ''})", f"grasps: {grasps}"]
    if r.refusal:
        lines.append(f"⚠ refused: {r.refusal}")
    return "  \n".join(lines)


class PosesPart:
    """The tab's poses."""

    # -- poses --------------------------------------------------------------------------
    def _build_poses(self) -> None:
        for name, handles in self.poses.items():
            handles["folder"].remove()  # with its fields; the gizmo with its tool and label
            handles["gizmo"].remove()
            self.view.remove(f"/poses/{name}_cable")
        self.poses = {}
        gui, scene = self.client.gui, self.client.scene
        for name in self.draft.pose_names():
            T = self.draft.world_T_tool(name)
            pose = rpy_pose(T)
            colour = RED if name == "start" else BLUE
            with self.poses_folder:
                folder = gui.add_folder(name)
            with folder:
                xyz = gui.add_vector3("xyz (m)", tuple(pose["xyz"]), step=0.001)
                rpy = gui.add_vector3("rpy (deg)", tuple(pose["rpy_deg"]), step=0.1)
                readout = gui.add_markdown("…")
                handles = {"folder": folder, "xyz": xyz, "rpy": rpy, "readout": readout}
                if name != "start":
                    remove = gui.add_button(f"Remove {name}", icon="trash")
                    remove.on_click(lambda _, name=name: self._edit_goals(lambda: self.draft.remove_goal(name)))
                    handles["remove"] = remove
            gizmo = scene.add_transform_controls(f"/poses/{name}", scale=0.15, position=tuple(T[:3, 3]), wxyz=wxyz(T))
            mesh = self.view.tool_mesh
            handles["gizmo"] = gizmo
            scene.add_mesh_simple(f"/poses/{name}/tool", mesh.vertices, mesh.faces, color=colour, opacity=0.45)
            scene.add_label(f"/poses/{name}/label", name)
            self.poses[name] = handles
            xyz.on_update(lambda e, name=name: self._typed(e, name))
            rpy.on_update(lambda e, name=name: self._typed(e, name))
            gizmo.on_update(lambda e, name=name: self._dragged(name))
        self._refresh_readouts()

    def _typed(self, event: object, name: str) -> None:
        if event.client is None or name not in self.poses:
            return
        with self.lock:
            h = self.poses[name]
            if not self._said(lambda: self.draft.set_pose(name, h["xyz"].value, h["rpy"].value)):
                kept = self.draft.pose(name)  # the fields show the pose kept, not what the browser sent
                h["xyz"].value, h["rpy"].value = tuple(kept["xyz"]), tuple(kept.get("rpy_deg", (0.0, 0.0, 0.0)))
                return
            T = self.draft.world_T_tool(name)
            h["gizmo"].position, h["gizmo"].wxyz = tuple(T[:3, 3]), wxyz(T)
        self._pose_changed(name)

    def _dragged(self, name: str) -> None:
        with self.lock:
            h = self.poses.get(name)
            if h is None:
                return
            pose = rpy_pose(_matrix(h["gizmo"].position, h["gizmo"].wxyz))
            self.draft.set_pose(name, pose["xyz"], pose["rpy_deg"])
            h["xyz"].value, h["rpy"].value = tuple(pose["xyz"]), tuple(pose["rpy_deg"])
        self._pose_changed(name)

    def _pose_changed(self, name: str) -> None:
        self._queue_readouts([name])

    def _queue_readouts(self, names: list[str]) -> None:
        """Queue the poses' readouts off the UI thread (the newest of each only): every θ and
        clearance first, with the pose's cable, then the grasp counts, which take ~20× longer."""
        with self.lock:
            now = time.perf_counter()
            self.moved_at.update(dict.fromkeys(names, now))
        for grasps in (False, True):
            for name in names:
                job = lambda name=name, grasps=grasps: self._read(name, grasps)
                self.app.readouts.submit(f"{id(self)}:{name}:{'grasps' if grasps else 'theta'}", job)

    def _read(self, name: str, grasps: bool) -> None:
        with self.lock:
            if self.closed or name not in self.poses:
                return
            draft, moved = copy.deepcopy(self.draft), self.moved_at[name]
            key = draft.reading_key(name)
        reading = self.app.reader.read(draft, name, grasps)
        with self.lock:
            # What the reading depends on changed meanwhile: the change queued this pose's readout again.
            if self.closed or name not in self.poses or self.draft.reading_key(name) != key:
                return
            self.poses[name]["readout"].content = _reading_text(reading)
            (self.readout_s if grasps else self.theta_s).append(time.perf_counter() - moved)
            self.marked[name] = frozenset(reading.bodies)
            self.view.mark(frozenset().union(*(self.marked.get(n, frozenset()) for n in self.poses)))
            if not grasps:
                self._draw_cable(name, reading)

    def _draw_cable(self, name: str, reading: Reading) -> None:
        """The pose's straight cable, coloured by θ against θ_t; red where the balancer refuses the pose."""
        T = self.draft.world_T_tool(name)
        limit = np.inf if reading.bending_max_deg is None else reading.bending_max_deg
        colour = cable_colour(reading.theta_deg, 0.0, Thresholds(limit, np.inf))
        if reading.balancer:
            colour = MARKED_COLOUR
        self.view.cable(f"/poses/{name}_cable", np.array([T[:3, 3], self.cell.anchor]), colour)

    def _refresh_readouts(self) -> None:
        self._queue_readouts(list(self.poses))

    def _edit_goals(self, change: Callable[[], object]) -> None:
        """Add or remove a goal (``change``), and draw the poses again; a refusal is said in the panel."""
        with self.lock:
            if self._said(change):
                self._build_poses()

    def _said(self, action: Callable[[], object]) -> bool:
        """Run ``action``; a refusal (one line) goes to the panel's message. Whether it ran."""
        try:
            action()
        except TetherplanError as exc:
            self.message.content = f"⚠ {exc}"
            return False
        return True
