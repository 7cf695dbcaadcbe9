"""The error hierarchy: every error a user can cause, with the exit code the CLI returns.

``tetherplan`` prints one line (``tetherplan: error: <message>``) and exits with the error's
``exit_code``; nothing derived from :class:`TetherplanError` ever reaches the user as a
traceback.

=====================  =========  ====================================================
class                  exit code  raised for
=====================  =========  ====================================================
``ConfigError``        2          a file, key, value or argument that cannot be used
``UnreachableError``   2          a requested pose no plan can use (a kind of bad input):
``BalancerLimit``      2            the balancer cannot hold the tool there (pay-out, exit cone, eyelet)
``PoseCollision``      2            the tool or its cable there meets the cell, or lies inside its clearance
``NoGrasp``            2            the arm that must take the tool there has no collision-free grasp
``PlanningFailure``    1          a well-posed query without a solution
``MotionFailure``      1          one arm's motion that could not be planned
``NoSequence``         1          no chain of key poses is left in the regrasp graph
``PlanningTimeout``    1          the task's time limit ran out
=====================  =========  ====================================================
"""

from __future__ import annotations


class TetherplanError(Exception):
    """Base class of every error tetherplan reports without a traceback."""

    exit_code = 2


class ConfigError(TetherplanError):
    """A scene, task or plan file, a key, a value or a CLI argument that cannot be used."""


class UnreachableError(ConfigError):
    """A requested start or goal that no plan can use; the subclasses say why."""


class BalancerLimit(UnreachableError):
    """The balancer cannot hold the tool at the pose: the hanging cable past a stop's margin, outside the exit
    cone, or the connection point above the eyelet."""


class PoseCollision(UnreachableError):
    """The tool or its cable at the pose meets the cell (the depth named), or the cable lies within its clearance
    of a body that stays; ``bodies``: the cell's bodies it names (links, ``table``, obstacles), for a viewer to mark."""

    def __init__(self, message: str, bodies: tuple[str, ...] = ()):
        super().__init__(message)
        self.bodies = tuple(bodies)


class NoGrasp(UnreachableError):
    """The arm that must take the tool at the pose has no collision-free grasp there."""


class PlanningFailure(TetherplanError):
    """The query is well posed but no solution was found."""

    exit_code = 1


class MotionFailure(PlanningFailure):
    """One arm's motion could not be planned.

    ``reason`` is one of ``invalid_start``, ``invalid_goal``, ``no_path`` (the searches used
    their shares of the edge budget, or without one of the time limit), ``ik_branch`` (a
    straight move leaves its IK branch), ``blocked`` (a straight move collides or breaks a
    cable limit) or ``trajectory`` (no timed trajectory along the path passes re-verification).  ``element`` names the regrasp-graph
    node or edge the motion belongs to, and ``kind`` the segment kind (``transfer``, …), when
    the regrasp planner knows them.
    """

    def __init__(self, reason: str, detail: str = "", planning_time_s: float = 0.0, element: tuple = (), kind: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason, self.detail, self.kind = reason, detail, kind
        self.planning_time_s = planning_time_s
        self.element = element


class NoSequence(PlanningFailure):
    """No chain of key poses links the start to the goal any more."""


class PlanningTimeout(PlanningFailure):
    """The task's time limit ran out before a plan was complete."""
