"""The tab's player: the latest and the pinned plan played in the scene, with their plots' time mark.

A part of :class:`~tetherplan.serve.session.Session`, which holds the state these methods use."""

from __future__ import annotations

import time

import numpy as np

from ..errors import TetherplanError
from ..viz.cellview import cable_colour, wxyz
from .playback import Track, plots

PLOT_HZ = 5.0  # how often the plots' time mark moves while playing
GHOST = (120, 200, 120)  # the pinned plan's tool and cable


class PlayerPart:
    """The tab's player."""

    def _plots_of(self, latest: Track | None, pinned: Track | None) -> tuple | None:
        """The marked plots of the latest plan and the pinned one (drawn outside the lock: ~0.3 s)."""
        shown = [(name, t.plan) for name, t in (("latest", latest), ("pinned", pinned)) if t is not None]
        return plots(self.cell, shown) if shown else None

    def _set_plots(self, drawn: tuple | None) -> None:
        self.plots = drawn
        if drawn is not None:  # the drawn images, marked, before the plots show (not the placeholder's)
            self._mark_plots(self.t)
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

    def _start_q(self) -> np.ndarray:
        """The arms where the task starts (its ``arms_deg``; home where it names none or a value the cell refuses)."""
        robot = self.cell.robot
        try:
            return robot.configuration({a: np.radians(v) for a, v in self.draft.start_arms().items()}, "arms_deg")
        except TetherplanError:
            return robot.q_home

    def _show(self, t: float) -> None:
        track = self.tracks["A"]
        if track is None:
            self.view.pose(self._start_q(), self.draft.world_T_tool("start"))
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
            self._mark_plots(t)

    def _mark_plots(self, t: float) -> None:
        """The plots with the instant ``t`` marked."""
        self.cable_plot.image, self.torque_plot.image = (p.at(t) for p in self.plots)
