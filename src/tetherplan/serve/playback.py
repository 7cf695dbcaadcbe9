"""A planned trajectory ready to play in the browser: frames on the plan's own clock, the state at any
instant, and the θ/Γ and wrist-load plots (those of ``tetherplan show --plots``) with the current
instant marked.

The plots are drawn once per plan (or pair of plans); marking an instant paints one column of
pixels into a copy of the drawn image, so scrubbing does not re-render the figure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

from ..cell.workcell import WorkCell
from ..model.plan import Plan
from ..viz.animation import Frame, timed_frames
from ..viz.plots import cable_figure, torque_figure

FPS = 30.0  # frames a second of plan time at speed 1
MAX_FRAMES = 4000
MARK = np.array([220, 40, 40], dtype=np.uint8)


@dataclass(eq=False)
class Track:
    """One plan's frames, every 1/FPS s of its clock (or fewer, for a long plan)."""

    plan: Plan
    frames: list[Frame]
    times: np.ndarray

    @classmethod
    def of(cls, cell: WorkCell, plan: Plan) -> Track:
        wanted = int(np.ceil(plan.duration_s * FPS)) + 1
        frames, _ = timed_frames(cell, plan, min(MAX_FRAMES, wanted))
        return cls(plan, frames, np.array([f.t for f in frames]))

    @property
    def duration_s(self) -> float:
        return float(self.times[-1])

    def at(self, t: float) -> Frame:
        """The frame showing instant ``t`` (the last frame at or before it; clamped to the plan)."""
        k = int(np.searchsorted(self.times, t + 1e-9, side="right")) - 1
        return self.frames[min(max(k, 0), len(self.frames) - 1)]

    def segments(self) -> list[str]:
        """A line per segment: its number, kind, arm and time span."""
        out = []
        for k, seg in enumerate(self.plan.segments, 1):
            tr = seg.trajectory
            out.append(f"{k}. {seg.kind} ({seg.arm}) {tr.start:.2f}–{tr.start + tr.duration:.2f} s")
        return out


class MarkedPlot:
    """A figure drawn to pixels once, and copies of it with a vertical line at an instant."""

    def __init__(self, fig: object):
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        self.pixels = np.asarray(canvas.buffer_rgba())[..., :3].copy()
        height = self.pixels.shape[0]
        self._axes = []
        for ax in fig.axes:
            x0, y0, x1, y1 = ax.bbox.extents  # display pixels, origin at the bottom
            self._axes.append((ax, int(height - y1), int(height - y0)))

    def at(self, t: float) -> np.ndarray:
        image = self.pixels.copy()
        for ax, top, bottom in self._axes:
            x = int(round(ax.transData.transform((t, 0.0))[0]))
            if 0 <= x < image.shape[1] - 1:
                image[top:bottom, x : x + 2] = MARK
        return image


def plots(cell: WorkCell, plans: list[tuple[str, Plan]]) -> tuple[MarkedPlot, MarkedPlot]:
    """The cable-state and wrist-load plots of one or two plans, on their own clocks."""
    return MarkedPlot(cable_figure(cell, plans, (6.4, 4.6))[0]), MarkedPlot(torque_figure(cell, plans, (6.4, 4.6))[0])
