"""tetherplan: manipulation planning of balancer-suspended tethered tools on any two serial arms a cell file describes.

The public API.  Names load on first use, so ``import tetherplan`` stays cheap::

    import tetherplan as tp

    plan = tp.plan_task(tp.task_for_goals([3]), mode="proposed", seed=0)
    tp.write_plan(plan, "plan.json")
    print(tp.verify(tp.WorkCell.from_file(), plan).status)
"""

from __future__ import annotations

import importlib
import sys
from typing import TYPE_CHECKING, Any

from .deprecation import RenamedPackages

__version__ = "0.15.0"

_EXPORTS = {
    # planning a task
    "Task": "model.task",
    "load_task": "io.task_file",
    "task_for_goals": "io.task_file",
    "Planner": "regrasp.planner",
    "plan_task": "regrasp.planner",
    "generate_tasks": "bench.generate",
    # the plan file and its audit
    "Plan": "model.plan",
    "Segment": "model.plan",
    "Thresholds": "model.plan",
    "read_plan": "io.plan_file",
    "write_plan": "io.plan_file",
    "verify": "audit.verify",
    "Verification": "audit.verify",
    "wrist_torques": "audit.wrist_torque",
    # trajectories, exports and the physics replay
    "Trajectory": "model.trajectory",
    "SegmentTimer": "trajectory.parameterize",
    "export": "io.export",
    "simulate": "physics.replay",
    "summary": "physics.metrics",
    "plan_checked": "physics.check",
    # the cell
    "WorkCell": "cell.workcell",
    "CellConfig": "cell.config",
    "load_cell": "cell.config",
    "CollisionQuery": "cell.query",
    # the cable
    "CableConstraints": "cable.constraints",
    "AccumulationRegion": "cable.angles",
    "accumulation": "cable.angles",
    "bending_angle": "cable.angles",
    # one arm's motion and the OMPL plugins
    "DensePath": "model.path",
    "MotionEvaluator": "motion.evaluators",
    "HeldToolEvaluator": "motion.evaluators",
    "TransitEvaluator": "motion.evaluators",
    "plan_transfer": "motion.search",
    "plan_motion": "motion.search",
    "setup_problem": "motion.search",
    "ArmSpace": "motion.ompl_plugins",
    "CableValidityChecker": "motion.ompl_plugins",
    "CableMotionValidator": "motion.ompl_plugins",
    "PLANNERS": "motion.planners",
    "PlannerSpec": "motion.planners",
    "planner_spec": "motion.planners",
    # errors
    "TetherplanError": "errors",
    "ConfigError": "errors",
    "UnreachableError": "errors",
    "BalancerLimit": "errors",
    "PoseCollision": "errors",
    "NoGrasp": "errors",
    "PlanningFailure": "errors",
    "MotionFailure": "errors",
}
__all__ = sorted([*_EXPORTS, "__version__"])
# Names of release 0.9 and before: they still work, with a DeprecationWarning naming the new one.
_RENAMED = {"load_scene": "load_cell", "SceneConfig": "CellConfig"}
# import tetherplan.scene.x.  First on the path: a leftover scene/__pycache__ of an older checkout would otherwise be
# found as a namespace package.  Once per process, whatever reloads this module.
if not any(isinstance(finder, RenamedPackages) for finder in sys.meta_path):
    sys.meta_path.insert(0, RenamedPackages({"tetherplan.scene": "tetherplan.cell"}, "0.10"))


def __getattr__(name: str) -> Any:
    if name in _RENAMED:
        import warnings

        warnings.warn(f"tetherplan.{name} is now tetherplan.{_RENAMED[name]}", DeprecationWarning, stacklevel=2)
        return __getattr__(_RENAMED[name])
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'tetherplan' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__


if TYPE_CHECKING:
    from .audit.verify import Verification, verify
    from .audit.wrist_torque import wrist_torques
    from .bench.generate import generate_tasks
    from .cable.angles import AccumulationRegion, accumulation, bending_angle
    from .cable.constraints import CableConstraints
    from .cell.config import CellConfig, load_cell
    from .cell.query import CollisionQuery
    from .cell.workcell import WorkCell
    from .errors import (
        BalancerLimit,
        ConfigError,
        MotionFailure,
        NoGrasp,
        PlanningFailure,
        PoseCollision,
        TetherplanError,
        UnreachableError,
    )
    from .io.export import export
    from .io.plan_file import read_plan, write_plan
    from .io.task_file import load_task, task_for_goals
    from .model.path import DensePath
    from .model.plan import Plan, Segment, Thresholds
    from .model.task import Task
    from .model.trajectory import Trajectory
    from .motion.evaluators import HeldToolEvaluator, MotionEvaluator, TransitEvaluator
    from .motion.ompl_plugins import ArmSpace, CableMotionValidator, CableValidityChecker
    from .motion.planners import PLANNERS, PlannerSpec, planner_spec
    from .motion.search import plan_motion, plan_transfer, setup_problem
    from .physics.check import plan_checked
    from .physics.metrics import summary
    from .physics.replay import simulate
    from .regrasp.planner import Planner, plan_task
    from .trajectory.parameterize import SegmentTimer
