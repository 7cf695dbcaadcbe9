"""One browser tab of ``tetherplan serve``: its own task, scene, plans, player and worker process.

Everything here is the tab's (viser's per-client GUI and scene), so two tabs never share state;
what they share is read-only (the cell) or serialized (the pose readout's thread).  GUI callbacks
run on viser's thread pool, so the tab's state sits behind one lock; values the server sets
itself come back as events with no client and are ignored, which keeps the fields and the
gizmos from echoing each other.
"""

from __future__ import annotations

import copy
import json
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .. import defaults as D
from ..errors import ConfigError, TetherplanError
from ..io.export import check_ur_arm, export
from ..io.plan_file import Plan
from ..motion.planners import USABLE
from ..scene.robot import ARMS
from ..viz.cellview import BLUE, RED, CellView, cable_colour, wxyz
from .draft import Draft, rpy_pose
from .playback import Track, plots
from .readout import Reading
from .worker import Worker

if TYPE_CHECKING:
    from .app import App

SPEEDS = ("0.25", "0.5", "1", "2", "4")
PLOT_HZ = 5.0  # how often the plots' time mark moves while playing
GHOST = (120, 200, 120)  # the pinned plan's tool and cable
OBJECTIVE_DEFAULT = "default (low_torque proposed, shortest unconstrained)"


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


class Session:
    def __init__(self, app: App, client: object):
        self.app, self.client, self.cell = app, client, app.cell
        self.lock = threading.RLock()
        self.closed = False
        self.draft: Draft = copy.deepcopy(app.initial)
        self.tracks: dict[str, Track | None] = {"A": None, "B": None}
        self.texts: dict[str, str] = {}  # plan file text of A and B
        self.t, self.playing, self.speed, self._plot_at = 0.0, False, 1.0, 0.0
        self.poses: dict[str, dict] = {}  # pose name -> its GUI and scene handles
        self.moved_at: dict[str, float] = {}  # pose name -> when it last moved (perf_counter)
        # From a pose's move to its θ (and clearance) sent, and to its grasp counts sent: scripts/bench_serve.py reads them.
        self.theta_s: deque[float] = deque(maxlen=1000)
        self.readout_s: deque[float] = deque(maxlen=1000)
        self.plots: tuple | None = None
        self.job: object | None = None  # the running worker job's token
        self.wrist_a: dict = {}
        self.wrist_b: dict = {}
        client.camera.position, client.camera.look_at = app.camera
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.scene.configure_default_lights(cast_shadow=False)  # a live panel: software-rendered browsers redraw 2-3x faster
        self.view = CellView(client.scene, self.cell)
        self.view.pose(self.cell.robot.q_home, self.draft.world_T_tool("start"))
        self.ghost_tool = self.view.add_tool("/pinned/tool", GHOST, 0.6)
        self.ghost_tool.visible = False
        self._build_panel()
        self._build_poses()
        self.worker = Worker(app.cell_path)  # a tab's own, made last (nothing after it can fail): two tabs plan at once
        threading.Thread(target=self._play_loop, name="tetherplan-serve-player", daemon=True).start()

    # -- the panel ----------------------------------------------------------------------
    def _build_panel(self) -> None:
        gui = self.client.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        gui.add_markdown(f"**tetherplan serve** · cell `{self.cell.scene.source.name}`")
        self.job_bar = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.job_text = gui.add_markdown("")
        self.cancel = gui.add_button("Cancel", visible=False, color="red")
        self.cancel.on_click(self._cancel)
        self.message = gui.add_markdown("")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Task"):
            self._build_task_tab(gui)
        with tabs.add_tab("Plan"):
            self._build_plan_tab(gui)
        with tabs.add_tab("Outputs"):
            self._build_outputs_tab(gui)

    def _build_task_tab(self, gui: object) -> None:
        self.upload = gui.add_upload_button("Load task YAML", icon="upload")
        self.upload.on_upload(self._load)
        self.save = gui.add_button("Save task YAML", icon="download")
        self.save.on_click(lambda _: self._download("task.yaml", lambda: self.draft.yaml().encode()))
        self.poses_folder = gui.add_folder("Poses")
        self.add_goal = gui.add_button("Add goal", icon="plus")
        self.add_goal.on_click(lambda _: self._edit_goals(self.draft.add_goal))
        with gui.add_folder("Settings"):
            d = self.draft
            self.mode = gui.add_dropdown("mode", D.MODES, initial_value=d.mode)
            self.objective = gui.add_dropdown(
                "objective", (OBJECTIVE_DEFAULT, *D.OBJECTIVES), initial_value=d.planner_setting("objective", OBJECTIVE_DEFAULT)
            )
            self.planner = gui.add_dropdown("planner", USABLE, initial_value=d.planner_setting("name", D.PLANNER))
            self.seed = gui.add_number("seed", int(d.planner_setting("seed", D.SEED)), min=0, max=D.MAX_SEED, step=1)
            # No ranges on these widgets (viser refuses an initial value outside them): the task file's
            # checks judge the values, and a refused one is said in the panel.  The step sets the decimals kept.
            self.time_limit = gui.add_number("time limit (s)", float(d.planner_setting("time_limit_s", D.TASK_TIME_LIMIT_S)), step=0.01)
            self.theta_t = gui.add_number("θ_t (deg)", float(d.constraint("bending", "max_deg", D.BENDING_MAX_DEG)), step=0.1)
            self.gamma_t = gui.add_number("Γ_t (deg)", float(d.constraint("accumulation", "max_deg", D.ACCUMULATION_MAX_DEG)), step=0.1)
            self.end = gui.add_dropdown("end", D.ENDS, initial_value=d.end)
        for handle in (self.mode, self.objective, self.planner, self.seed, self.time_limit, self.theta_t, self.gamma_t, self.end):
            handle.on_update(self._settings_changed)

    def _build_plan_tab(self, gui: object) -> None:
        self.plan_button = gui.add_button("Plan", icon="route", color="green")
        self.plan_button.on_click(self._plan)
        self.result = gui.add_markdown("No plan yet: set the poses, then Plan.")
        self.pin = gui.add_button("Pin for comparison", disabled=True, hint="keep this plan beside the next one")
        self.pin.on_click(self._pin)
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Play", icon="player-play", disabled=True)
            self.play.on_click(self._toggle_play)
            self.slider = gui.add_slider("time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0, disabled=True)
            self.slider.on_update(self._scrubbed)
            self.speed_menu = gui.add_dropdown("speed", SPEEDS, initial_value="1")
            self.speed_menu.on_update(lambda e: setattr(self, "speed", float(self.speed_menu.value)))
            self.status = gui.add_markdown("")
        self.cable_plot = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="cable θ and Γ", visible=False)
        self.torque_plot = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="wrist load", visible=False)
        self.segments = gui.add_markdown("")

    def _build_outputs_tab(self, gui: object) -> None:
        self.outputs = []
        for label, name, fmt in (
            ("Plan file", "plan.json", None),
            ("CSV", "plan.csv", "csv"),
            ("JointTrajectory JSON", "trajectory.json", "trajectory-json"),
            ("URScript", "plan.script", "urscript"),
        ):
            button = gui.add_button(label, icon="download", disabled=True)
            button.on_click(lambda _, name=name, fmt=fmt: self._export(name, fmt))
            self.outputs.append(button)
        html = gui.add_button("HTML animation", icon="download", disabled=True)
        html.on_click(lambda _: self._download("plan.html", self._html))
        check = gui.add_button("Check (tetherplan check)", icon="checks", disabled=True)
        check.on_click(self._check)
        simulate = gui.add_button("Simulate (MuJoCo)", icon="atom", disabled=True, hint="replays the whole cable; tens of seconds")
        simulate.on_click(self._simulate)
        self.outputs += [html, check, simulate]
        self.report = gui.add_markdown("")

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
            if not grasps:
                self._draw_cable(name, reading)

    def _draw_cable(self, name: str, reading: Reading) -> None:
        """The pose's straight cable, coloured by θ against θ_t."""
        T = self.draft.world_T_tool(name)
        limit = np.inf if reading.bending_max_deg is None else reading.bending_max_deg
        colour = cable_colour(reading.theta_deg, 0.0, {"bending_deg": limit, "accumulation_deg": np.inf})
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

    # -- settings and task files --------------------------------------------------------
    def _settings_changed(self, event: object) -> None:
        if event.client is None:
            return
        with self.lock:
            d = self.draft
            d.mode = self.mode.value
            if self.objective.value == OBJECTIVE_DEFAULT:
                d.data.get("planner", {}).pop("objective", None)
            else:
                d.set_planner_setting("objective", self.objective.value)
            d.set_planner_setting("name", self.planner.value)
            d.set_planner_setting("seed", int(self.seed.value))
            d.set_planner_setting("time_limit_s", float(self.time_limit.value))
            d.set_constraint("bending", "max_deg", float(self.theta_t.value))
            d.set_constraint("accumulation", "max_deg", float(self.gamma_t.value))
            d.data["end"] = self.end.value
        self._refresh_readouts()

    def _load(self, _: object) -> None:
        upload = self.upload.value
        try:
            draft = Draft.from_upload(upload.name, upload.content, self.app.cell_path)
        except TetherplanError as exc:
            self.message.content = f"⚠ {exc}"
            return
        with self.lock:
            draft.mode = self.draft.mode
            self.draft = draft
            self._sync_settings()
            self._build_poses()
        self.message.content = f"loaded {upload.name}"

    def _sync_settings(self) -> None:
        d = self.draft
        self.objective.value = d.planner_setting("objective", OBJECTIVE_DEFAULT)
        self.planner.value = d.planner_setting("name", D.PLANNER)
        self.seed.value = int(d.planner_setting("seed", D.SEED))
        self.time_limit.value = float(d.planner_setting("time_limit_s", D.TASK_TIME_LIMIT_S))
        self.theta_t.value = float(d.constraint("bending", "max_deg", D.BENDING_MAX_DEG))
        self.gamma_t.value = float(d.constraint("accumulation", "max_deg", D.ACCUMULATION_MAX_DEG))
        self.end.value = d.end

    # -- jobs ---------------------------------------------------------------------------
    def _job(self, kind: str, payload: dict, done: Callable[[dict], Callable[[], None]], what: str) -> None:
        """Run a worker job; ``done`` turns its result into the panel's update (the slow part, outside
        the lock) and returns what applies it (under the lock).  A job's callbacks carry its token:
        once it is cancelled or over, whatever it still says is dropped."""
        token = object()
        with self.lock:
            if self.job is not None:
                self.message.content = "⚠ a job is running: wait for it or Cancel it"
                return
            self.job, self.message.content = token, ""
            self._busy(True, what)
        try:
            self.worker.run(
                kind,
                payload,
                lambda stage, f: self._progress(token, stage, f),
                lambda result: self._finished(token, done, result),
                lambda message: self._failed(token, message),
            )
        except Exception as exc:  # the worker could not be (re)started: said, and the tab is free again
            self._failed(token, f"{type(exc).__name__}: {exc}")
            return
        with self.lock:
            cancelled = self.job is not token  # Cancel came between the token and the worker's registration
        if cancelled:
            self.worker.cancel()

    def _busy(self, busy: bool, what: str = "") -> None:
        self.job_bar.visible = self.cancel.visible = busy
        self.job_bar.value = 0.0
        self.job_text.content = what
        self.plan_button.disabled = busy
        self.outputs[-2].disabled = self.outputs[-1].disabled = busy or self.tracks["A"] is None

    def _progress(self, token: object, stage: str, fraction: float) -> None:
        with self.lock:
            if self.job is token:
                self.job_bar.value = max(self.job_bar.value, 100.0 * fraction)  # a retried stage does not move it back
                self.job_text.content = f"{stage} …"

    def _finished(self, token: object, done: Callable[[dict], Callable[[], None]], result: dict) -> None:
        try:
            apply = done(result)
        except Exception as exc:  # shown in the panel: the reader thread must live on
            self._failed(token, f"{type(exc).__name__}: {exc}")
            return
        with self.lock:
            if self.job is not token:
                return
            self.job = None
            try:
                apply()
            except Exception as exc:
                self.message.content = f"⚠ {type(exc).__name__}: {exc}"
            self._busy(False)

    def _failed(self, token: object, message: str) -> None:
        with self.lock:
            if self.job is token:
                self.job = None
                self._busy(False)
                self.message.content = f"⚠ {message}"

    def _cancel(self, _: object) -> None:
        with self.lock:
            if self.job is None:
                return
            self.job = None
        self.worker.cancel()
        with self.lock:
            self._busy(False)
            self.message.content = "cancelled"

    # -- planning -----------------------------------------------------------------------
    def _plan(self, _: object) -> None:
        with self.lock:
            if not self._said(self.draft.task):
                return
            payload = {"task": copy.deepcopy(self.draft.data), "name": self.draft.name, "mode": self.draft.mode}
        self._job("plan", payload, self._planned, f"planning ({payload['mode']})")

    def _planned(self, result: dict) -> Callable[[], None]:
        text = result["plan"]
        plan = Plan.from_json(json.loads(text))
        track = Track.of(self.cell, plan) if plan.segments else None
        with self.lock:
            pinned = self.tracks["B"]
        drawn = self._plots_of(track, pinned)

        def apply() -> None:
            self.texts["A"], self.tracks["A"], self.wrist_a = text, track, result.get("wrist", {})
            plotted = drawn if self.tracks["B"] is pinned else self._plots_of(track, self.tracks["B"])  # pinned meanwhile
            self.pin.disabled = track is None
            for button in self.outputs:
                button.disabled = track is None
            self._urscript_allowed()
            self._show_result(plan)
            self._set_plots(plotted)
            self.report.content = ""
            self.t, self.playing = 0.0, track is not None
            self.play.label = "Pause" if self.playing else "Play"
            self.play.disabled = self.slider.disabled = track is None
            if track is None:
                self.view.remove("/cable")
                self.status.content = self.segments.content = ""
                self._show(0.0)  # the arms home, the tool at the start
                return
            self.slider.max = max(track.duration_s, 0.01)
            self.segments.content = "**segments**  \n" + "  \n".join(track.segments())
            self._show(0.0)

        return apply

    def _urscript_allowed(self) -> None:
        try:
            for arm in ARMS:
                check_ur_arm(self.cell, arm)
        except ConfigError as exc:
            self.outputs[3].disabled, self.outputs[3].hint = True, str(exc)

    def _show_result(self, plan: Plan) -> None:
        columns = [("latest", plan, self.wrist_a)]
        if self.tracks["B"] is not None:
            columns.append(("pinned", self.tracks["B"].plan, self.wrist_b))
        head = "| | " + " | ".join(name for name, _, _ in columns) + " |\n|---|" + "---|" * len(columns)
        rows = [
            ("result", lambda p, w: f"{p.symbol} {p.status}"),
            ("mode · seed", lambda p, w: f"{p.mode} · {p.seed}"),
            ("planner", lambda p, w: f"{p.planner}, {p.objective}"),
            ("max θ", lambda p, w: f"{p.max_theta():.1f}° (θ_t {p.thresholds['bending_deg']:g}°)" if p.segments else "–"),
            ("max Γ", lambda p, w: f"{p.max_gamma():.1f}° (Γ_t {p.thresholds['accumulation_deg']:g}°)" if p.segments else "–"),
            (
                "max twist",
                lambda p, w: f"{p.max_twist():.0f}° (limit {p.thresholds.get('twist_deg', float('nan')):g}°)" if p.segments else "–",
            ),
            ("planning time", lambda p, w: f"{p.planning_time_s:.2f} s"),
            ("executed duration", lambda p, w: f"{p.duration_s:.2f} s" if p.segments else "–"),
            *((f"mean wrist load {a}", lambda p, w, a=a: f"{w['mean_nm'][a]:.2f} N·m" if w else "–") for a in ARMS),
            ("key poses", lambda p, w: " → ".join(p.key_poses) or "(none)"),
        ]
        body = "\n".join(f"| {label} | " + " | ".join(cell(p, w) for _, p, w in columns) + " |" for label, cell in rows)
        why = ""
        if not plan.segments:
            given_up = ", ".join(f"{n}× {k}" for k, n in plan.failures.items())
            why = f"\n\nno plan: {plan.first_failure or given_up or 'nothing found in time'}"
        self.result.content = f"{head}\n{body}{why}"

    def _plots_of(self, latest: Track | None, pinned: Track | None) -> tuple | None:
        """The marked plots of the latest plan and the pinned one (drawn outside the lock: ~0.3 s)."""
        shown = [(name, t.plan) for name, t in (("latest", latest), ("pinned", pinned)) if t is not None]
        return plots(self.cell, shown) if shown else None

    def _set_plots(self, drawn: tuple | None) -> None:
        self.plots = drawn
        self.cable_plot.visible = self.torque_plot.visible = drawn is not None
        self._plot_at = -1.0

    def _pin(self, _: object) -> None:
        with self.lock:
            track = self.tracks["A"]
        if track is None:
            return
        drawn = self._plots_of(track, track)
        with self.lock:
            if self.tracks["A"] is not track:
                return  # a newer plan came meanwhile: pin again
            self.tracks["B"], self.texts["B"], self.wrist_b = track, self.texts["A"], self.wrist_a
            self.ghost_tool.visible = True
            self._show_result(track.plan)
            self._set_plots(drawn)
            self._show(self.t)
            self.message.content = "pinned: the next plan is shown beside this one (green ghost)"

    # -- playback -----------------------------------------------------------------------
    def _toggle_play(self, _: object) -> None:
        with self.lock:
            track = self.tracks["A"]
            if track is None:
                return
            if not self.playing and self.t >= track.duration_s:
                self.t = 0.0
            self.playing = not self.playing
            self.play.label = "Pause" if self.playing else "Play"

    def _scrubbed(self, event: object) -> None:
        if event.client is None:
            return
        with self.lock:
            self.playing = False
            self.play.label = "Play"
            self.t = float(self.slider.value)
            self._show(self.t)

    def _play_loop(self) -> None:
        period = 1.0 / 30.0
        last = time.perf_counter()
        while not self.closed:
            time.sleep(period)
            now = time.perf_counter()
            with self.lock:
                track = self.tracks["A"]
                if self.playing and track is not None:
                    self.t = min(self.t + (now - last) * self.speed, track.duration_s)
                    if self.t >= track.duration_s:
                        self.playing = False
                        self.play.label = "Play"
                    self._show(self.t)
            last = now

    def _show(self, t: float) -> None:
        track = self.tracks["A"]
        if track is None:
            self.view.pose(self.cell.robot.q_home, self.draft.world_T_tool("start"))
            return
        f = track.at(t)
        plan = track.plan
        self.view.pose(f.q, f.tool_pose)
        self.view.cable("/cable", np.array([f.tool_pose[:3, 3], self.cell.anchor]), cable_colour(f.theta_deg, f.gamma_deg, plan.thresholds))
        seg = plan.segments[f.segment]
        self.slider.value = round(t, 2)
        self.status.content = (
            f"t {t:.2f} / {track.duration_s:.2f} s · segment {f.segment + 1}/{len(plan.segments)} {seg.kind} ({seg.arm}) · "
            f"θ {f.theta_deg:.1f}° · Γ {f.gamma_deg:.1f}°"
        )
        pinned = self.tracks["B"]
        if pinned is not None:
            g = pinned.at(t)
            self.ghost_tool.position, self.ghost_tool.wxyz = tuple(g.tool_pose[:3, 3]), wxyz(g.tool_pose)
            self.view.cable("/pinned/cable", np.array([g.tool_pose[:3, 3], self.cell.anchor]), GHOST, 0.005)
        now = time.perf_counter()
        if self.plots is not None and (not self.playing or now - self._plot_at >= 1.0 / PLOT_HZ):
            self._plot_at = now
            self.cable_plot.image, self.torque_plot.image = (p.at(t) for p in self.plots)

    # -- outputs ------------------------------------------------------------------------
    def _download(self, name: str, content: object) -> None:
        """Send a file made here, in memory, to this tab (nothing the client names is read or written)."""
        try:
            data = content()
        except TetherplanError as exc:
            self.message.content = f"⚠ {exc}"
            return
        self.client.send_file_download(name, data, save_immediately=True)
        self.message.content = f"sent {name} ({len(data)} bytes)"

    def _export(self, name: str, fmt: str | None) -> None:
        with self.lock:
            text, track = self.texts.get("A"), self.tracks["A"]
        if track is None:
            return
        if fmt is None:
            self._download(name, lambda: text.encode())
        elif fmt == "csv":
            self._download(name, lambda: export(track.plan, fmt, None, "plan.json").encode())
        else:
            if fmt == "urscript" and not self._said(lambda: [check_ur_arm(self.cell, arm) for arm in ARMS]):
                return
            stem, suffix = name.rsplit(".", 1)
            for arm in ARMS:
                self._download(f"{stem}_{arm}.{suffix}", lambda arm=arm: export(track.plan, fmt, arm, "plan.json").encode())

    def _html(self) -> bytes:
        from ..viz.animation import animate

        track = self.tracks["A"]
        return animate(self.cell, track.plan).html.encode()

    def _check(self, _: object) -> None:
        text = self.texts.get("A")
        if text is not None:
            self._job("check", {"plan": text, "name": "plan.json"}, self._checked, "checking every waypoint and sample")

    def _checked(self, result: dict) -> Callable[[], None]:
        verdict = "✅ check passed" if result["ok"] else "❌ check disagrees"
        return lambda: setattr(self.report, "content", f"{verdict}\n\n```\n" + "\n".join(result["lines"]) + "\n```")

    def _simulate(self, _: object) -> None:
        text = self.texts.get("A")
        if text is not None:
            self._job("simulate", {"plan": text}, self._simulated, "replaying in MuJoCo")

    def _simulated(self, result: dict) -> Callable[[], None]:
        return lambda: setattr(self.report, "content", "**MuJoCo replay**\n\n```\n" + "\n".join(result["lines"]) + "\n```")

    def close(self) -> None:
        with self.lock:
            self.closed = True
        self.worker.close()
