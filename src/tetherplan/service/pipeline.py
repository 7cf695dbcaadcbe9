"""What a user does with a task and a plan, once: plan it (with physics in the loop if asked), check it, replay it,
export it, and read its wrist load.  The CLI, ``serve``'s worker and the bench call these; none of them plans,
checks or replays otherwise."""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..audit.verify import Verification, check_report, verify
from ..audit.wrist_torque import TorqueReport, wrist_torques
from ..cell.workcell import WorkCell
from ..io.export import ARMS, PER_ARM, check_ur_arm, controller_names
from ..io.export import export as export_text
from ..io.ros2_bag import file_uris, write_recording
from ..model.plan import Plan
from ..model.progress import Progress, ProgressCallback, ignore
from ..model.task import Task
from ..regrasp.planner import Planner

if TYPE_CHECKING:
    from ..physics.replay import Record


@dataclass(eq=False)
class Planned:
    """A plan and, when physics checked it, the replay's metrics of the candidate it returns (None: not replayed)."""

    plan: Plan
    replay: dict | None = None


def plan(
    cell: WorkCell, task: Task, mode: str = "proposed", seed: int | None = None, time_limit: float | None = None,
    planner: str | None = None, objective: str | None = None, physics_check: bool = False,
    progress: ProgressCallback = ignore,
) -> Planned:  # fmt: skip
    """Plan the task in the cell (``physics_check``: each candidate replayed until one passes, ``physics.check``)."""
    if physics_check:  # MuJoCo is imported only for physics (~0.15 s of every plan's start otherwise)
        from ..physics.check import check as physics_checked

        return Planned(*physics_checked(cell, task, mode, seed, time_limit, planner, objective, progress=progress))
    return Planned(Planner(cell, task, mode, planner, objective, progress=progress).plan(seed, time_limit))


def wrist_load(cell: WorkCell, plan: Plan) -> TorqueReport:
    """Table 2's static wrist load of a plan, per arm (``audit.wrist_torque``)."""
    return wrist_torques(cell, plan)


def audit(cell: WorkCell, plan: Plan, widths: tuple[float, float] | None = None) -> Verification:
    """The independent audit's figures (``audit.verify``): what ``check`` reports as lines."""
    return verify(cell, plan, widths)


def check(cell: WorkCell, plan: Plan, name: str, previous: tuple[Plan, str] | None = None) -> tuple[bool, list[str]]:
    """``tetherplan check``: whether the plan passes the independent audit, and its report, a line each
    (``previous``: the plan, and its name, that this one must start where it ends)."""
    return check_report(cell, plan, name, previous)


def replay(cell: WorkCell, plan: Plan, progress: ProgressCallback = ignore) -> tuple[Record, dict]:
    """The plan replayed in MuJoCo: its record and the metrics of it (``physics.metrics.summary``)."""
    from ..physics.metrics import summary
    from ..physics.replay import simulate

    record = simulate(cell, plan, lambda f: progress(Progress("replay", f, "replaying in MuJoCo")))
    return record, summary(cell, plan, record)


NEEDS_CELL = ("urscript", "mcap", "urdf")  # the formats made from the cell too; trajectory-json: in the controllers' names


def export(
    cell: WorkCell | None, plan: Plan, fmt: str, arm: str | None, source: str, names: str = "controller"
) -> list[tuple[str | None, str | bytes]]:
    """The plan in a controller's format, (arm, content) per file: one for a format of both arms (``csv``, the ROS 2
    recording ``mcap``, the cell's ``urdf``), one per arm asked (``arm`` None or ``both``: each) for a per-arm format.
    ``names``: ``controller`` (each arm's joints as its controller names them; needs the cell) or ``cell`` (the plan's
    names) for trajectory-json and a one-arm CSV (``arm`` left or right).  URScript refuses an arm that is no UR."""
    if fmt == "urdf":
        return [(None, file_uris(cell.robot.urdf_xml))]
    if fmt == "mcap":
        stream = io.BytesIO()
        write_recording(cell, plan, stream, controller_names(cell), cell.config.tool_mesh.resolve().as_uri())
        return [(None, stream.getvalue())]
    per_arm = fmt in PER_ARM or (fmt == "csv" and arm not in (None, "both"))  # a CSV is both arms unless one is named
    arms = [None] if not per_arm else (list(ARMS) if arm in (None, "both") else [arm])
    if fmt == "urscript":
        for a in arms:
            check_ur_arm(cell, a)
    joint_names = controller_names(cell) if fmt in ("trajectory-json", "csv") and names == "controller" and per_arm else None
    return [(a, export_text(plan, fmt, a, source, joint_names)) for a in arms]  # all made before any is written
