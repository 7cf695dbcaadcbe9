"""The tab's panel: its Task, Plan and Outputs tabs, and the settings read from and written to its task.

A part of :class:`~tetherplan.serve.session.Session`, which holds the state these methods use."""

from __future__ import annotations

import copy

import numpy as np

from .. import defaults as D
from ..cell.robot import ARMS
from ..errors import ConfigError, TetherplanError
from ..motion.planners import USABLE
from .draft import Draft

SPEEDS = ("0.25", "0.5", "1", "2", "4")
END_AT_JOINTS = "at the task's end.arms_deg"  # a task file's end: {arms_deg: …}, kept as the file gives it


def _end_choice(draft: Draft) -> str:
    return END_AT_JOINTS if isinstance(draft.end, dict) else draft.end


OBJECTIVE_DEFAULT = "default (low_torque proposed, shortest unconstrained)"


class PanelPart:
    """The tab's panel."""

    # -- the panel ----------------------------------------------------------------------
    def _build_panel(self) -> None:
        gui = self.client.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        gui.add_markdown(f"**tetherplan serve** · cell `{self.cell.config.source.name}`")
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
        self.add_goal.on_click(self._add_goal)
        with gui.add_folder("Start joints (deg)"):
            home = {arm: np.degrees(self.cell.robot.arm_q(self.cell.robot.q_home, arm)) for arm in ARMS}
            self.start_joints = {}
            for arm in ARMS:
                given = self.draft.start_arms().get(arm)
                text = ", ".join(f"{v:.6g}" for v in (home[arm] if given is None else given))
                self.start_joints[arm] = gui.add_text(f"{arm} arm", text, hint="comma-separated degrees; empty: home")
                self.start_joints[arm].on_update(lambda e, arm=arm: self._start_joints_typed(e, arm))
            self.continue_button = gui.add_button("Start from the last plan's end", icon="player-track-next", disabled=True)
            self.continue_button.on_click(self._continue)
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
            self.end = gui.add_dropdown("end", (*D.ENDS, END_AT_JOINTS), initial_value=_end_choice(d))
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
        # viser 1.1's buttons show no hint: why a button is off is said here.
        self.output_note = gui.add_markdown("")
        self.report = gui.add_markdown("")

    # -- settings and task files --------------------------------------------------------
    def _settings_changed(self, event: object) -> None:
        if event.client is None:
            return
        with self.lock:
            if not self._said(self._check_numbers):
                self._sync_settings()  # the field shows the value kept
                return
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
            if self.end.value != END_AT_JOINTS:
                d.data["end"] = self.end.value
            elif not isinstance(d.end, dict):
                self.message.content = "⚠ end: the joints to end at come from a task file's end.arms_deg; load one"
                self.end.value = _end_choice(d)
        self._refresh_readouts()

    def _check_numbers(self) -> None:
        """The number fields as the task file will judge them: a value out of range or not a number is refused by the
        server, whatever the browser sent (viser's fields pass on what a user types, mangled or not)."""
        for label, value, low, high, integer in (
            ("seed", self.seed.value, 0, D.MAX_SEED, True),
            ("time limit (s)", self.time_limit.value, 0.0, None, False),
            ("θ_t (deg)", self.theta_t.value, 0.0, 180.0, False),
            ("Γ_t (deg)", self.gamma_t.value, 0.0, None, False),
        ):
            number = float(value) if isinstance(value, (int, float)) else float("nan")
            if not np.isfinite(number) or (integer and number != int(number)):
                raise ConfigError(f"{label}: {value!r} is not {'a whole number' if integer else 'a number'}; kept the last value")
            if number < low or (not integer and number == low) or (high is not None and number > high):
                bounds = f"[{low}, {high}]" if integer else f"({low:g}, {'∞' if high is None else f'{high:g}'}]"
                raise ConfigError(f"{label}: {number:g} is out of range {bounds}; kept the last value")

    def _add_goal(self, _: object) -> None:
        """A goal the planner accepts, searched on a copy of the task (the readouts take ~50 ms a pose), then added."""
        with self.lock:
            trial = copy.deepcopy(self.draft)
        if not self._said(lambda: trial.add_goal(self._accepted)):
            return
        self._edit_goals(lambda: self.draft.append_goal(trial.data["goals"][-1]))

    def _accepted(self, draft: Draft, name: str) -> bool:
        """Whether the planner would take pose ``name`` of ``draft`` (its readout refuses nothing)."""
        return not self.app.reader.read(draft, name).refusal

    def _start_joints_typed(self, event: object, arm: str) -> None:
        if event.client is None:
            return
        with self.lock:
            dof = len(self.cell.config.arms[arm].joints)
            text = self.start_joints[arm].value
            if not self._said(lambda: self._set_start_arm(arm, text, dof)):
                self._sync_start_joints()
                return
            self._show(self.t)
        self._refresh_readouts()

    def _set_start_arm(self, arm: str, text: str, dof: int) -> None:
        """The typed joints, kept only if the cell takes them (count, limits)."""
        before = copy.deepcopy(self.draft.data)
        self.draft.set_start_arm(arm, text, dof)
        try:
            self.cell.robot.configuration(self.draft.task().start_arms, f"{self.draft.name}: arms_deg")
        except TetherplanError:
            self.draft.data = before
            raise

    def _sync_start_joints(self) -> None:
        robot = self.cell.robot
        for arm in ARMS:
            given = self.draft.start_arms().get(arm)
            values = np.degrees(robot.arm_q(robot.q_home, arm)) if given is None else given
            self.start_joints[arm].value = ", ".join(f"{v:.6g}" for v in values)

    def _continue(self, _: object) -> None:
        """The next task starts where the shown plan ended."""
        with self.lock:
            track = self.tracks["A"]
            if track is None or track.plan.status != "success":
                return
            self.draft.continue_from(track.plan)
            self._sync_start_joints()
            self._build_poses()
        self.message.content = "the start is the last plan's end" + (
            f" (the tool in the {track.plan.segments[-1].holding} hand)" if track.plan.segments[-1].holding else ""
        )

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
            self._sync_start_joints()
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
        self.end.value = _end_choice(d)
