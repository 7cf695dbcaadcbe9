"""The tab's jobs in its worker process: plan, check and simulate, their progress, results and Cancel.

A part of :class:`~tetherplan.serve.session.Session`, which holds the state these methods use."""

from __future__ import annotations

import copy
import time
from collections.abc import Callable

from ..cell.robot import ARMS
from ..errors import ConfigError
from ..io.export import check_ur_arm
from ..model.plan import Plan, twist_limit_text
from .playback import Track


class JobsPart:
    """The tab's jobs in its worker process."""

    # -- jobs ---------------------------------------------------------------------------
    def _job(self, kind: str, payload: dict, done: Callable[[dict], Callable[[], object]], what: str) -> None:
        """Run a worker job; ``done`` turns its result into the panel's update (outside the lock) and returns what
        applies it (under the lock), which may return what to do after it (outside the lock again: the slow parts
        the result need not wait for).  A job's callbacks carry its token: once it is cancelled or over, whatever it
        still says is dropped."""
        token = object()
        with self.lock:
            if self.job is not None:
                self.message.content = "⚠ a job is running: wait for it or Cancel it"
                return
            self.job, self.message.content = token, ""
            self.job_heard = [(time.perf_counter(), "start")]  # its start, then each progress report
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
                self.job_heard.append((time.perf_counter(), stage))
                self.job_bar.value = max(self.job_bar.value, 100.0 * fraction)  # a retried stage does not move it back
                self.job_text.content = f"{stage} …"

    def _finished(self, token: object, done: Callable[[dict], Callable[[], object]], result: dict) -> None:
        self._progress(token, "showing the result", 1.0)  # the panel says so while the result is laid out
        try:
            apply = done(result)
        except Exception as exc:  # shown in the panel: the reader thread must live on
            self._failed(token, f"{type(exc).__name__}: {exc}")
            return
        after = None
        with self.lock:
            if self.job is not token:
                return
            self.job = None
            try:
                after = apply()
            except Exception as exc:
                self.message.content = f"⚠ {type(exc).__name__}: {exc}"
            self._heard_last()  # the result is on the panel now (its plots follow, drawn outside the lock)
            self._busy(False)
        if callable(after):
            try:
                after()
            except Exception as exc:
                with self.lock:
                    self.message.content = f"⚠ {type(exc).__name__}: {exc}"

    def _heard_last(self) -> None:
        """The job's result is on the panel: its longest stretch without a word, kept for scripts/bench_serve.py."""
        heard = [*self.job_heard, (time.perf_counter(), "shown")]
        self.quiet_s.append(max((b[0] - a[0], a[1]) for a, b in zip(heard, heard[1:])))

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

    def _planned(self, result: dict) -> Callable[[], Callable[[], None]]:
        """The result table, the buttons and the scene at once; the plots (~0.3 s to draw) after them."""
        text, plan = result["plan"], result["model"]  # the worker's Plan itself: not parsed again from its text
        track = Track.of(self.cell, plan) if plan.segments else None

        def apply() -> Callable[[], None]:
            self.texts["A"], self.tracks["A"], self.wrist_a = text, track, result.get("wrist", {})
            self.pin.disabled = track is None
            self.continue_button.disabled = track is None or plan.status != "success"
            for button in self.outputs:
                button.disabled = track is None
            self._urscript_allowed()
            self._show_result(plan)
            self._set_plots(None)  # until the new ones are drawn: the old ones were of another plan
            self.report.content = ""
            self.t, self.playing = 0.0, track is not None
            self.play.label = "Pause" if self.playing else "Play"
            self.play.disabled = self.slider.disabled = track is None
            if track is None:
                self.view.remove("/cable")
                self.status.content = self.segments.content = ""
                self._show(0.0)  # the arms and the tool where the task starts
            else:
                self.slider.max = max(track.duration_s, 0.01)
                self.segments.content = "**segments**  \n" + "  \n".join(track.segments())
                self._show(0.0)
            pinned = self.tracks["B"]
            return lambda: self._draw_plots(track, pinned)

        return apply

    def _draw_plots(self, latest: Track | None, pinned: Track | None) -> None:
        """Draw the plots of these plans outside the lock, and show them unless another plan or pin came meanwhile."""
        drawn = self._plots_of(latest, pinned)
        with self.lock:
            if self.tracks["A"] is latest and self.tracks["B"] is pinned:
                self._set_plots(drawn)  # marked now, playing or not, with or without a latest plan to show

    def _urscript_allowed(self) -> None:
        try:
            for arm in ARMS:
                check_ur_arm(self.cell, arm)
        except ConfigError as exc:
            self.outputs[3].disabled, self.outputs[3].hint = True, str(exc)
            self.output_note.content = f"URScript is off: {exc}"

    def _show_result(self, plan: Plan) -> None:
        columns = [("latest", plan, self.wrist_a)]
        if self.tracks["B"] is not None:
            columns.append(("pinned", self.tracks["B"].plan, self.wrist_b))
        head = "| | " + " | ".join(name for name, _, _ in columns) + " |\n|---|" + "---|" * len(columns)
        rows = [
            ("result", lambda p, w: f"{p.symbol} {p.status}"),
            ("mode · seed", lambda p, w: f"{p.mode} · {p.seed}"),
            ("planner", lambda p, w: f"{p.planner}, {p.objective}"),
            ("max θ", lambda p, w: f"{p.max_theta():.1f}° (θ_t {p.thresholds.bending_max_deg:g}°)" if p.segments else "–"),
            ("max Γ", lambda p, w: f"{p.max_gamma():.1f}° (Γ_t {p.thresholds.accumulation_max_deg:g}°)" if p.segments else "–"),
            (
                "max twist",
                lambda p, w: f"{p.max_twist():.0f}° ({twist_limit_text(p.thresholds)})" if p.segments else "–",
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
