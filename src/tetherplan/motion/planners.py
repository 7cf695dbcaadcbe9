"""The registry of OMPL geometric planners tetherplan can run, and what each needs.

Every planner the OMPL Python bindings offer has an entry.  Its ``kind`` decides how the
accumulation constraint is enforced (``tetherplan.motion.search``):

- ``forward``: one tree grown from the start (RRT, RRT*, FMT*, KPIECE1).  The state space
  carries (A_Θ, A_φ) as zero-weight metadata and every edge is checked from its parent's
  accumulators, as in the paper.
- ``bidirectional``: trees grown from the goal too (RRTConnect, BKPIECE1, LBKPIECE1, BFMT*,
  AORRTC), and ``informed`` (BIT*, Informed RRT*, SORRT*), whose samplers need a plain real
  vector space.  They search in the joints alone with Γ relaxed (collision and bending still
  on every edge); the path is then re-evaluated densely from the start's accumulators and
  rejected if it breaks Γ_t or the twist limit, after which a forward RRT carrying both gets a share of the
  budget (``search.FALLBACK_SHARE``; a relaxed search that found no path at all ends the motion).
- ``refused``: PRM and PRM* grow their roadmap in a second thread that calls the Python
  validity checker; with the nanobind bindings that thread never gets the GIL and the call
  hangs past any termination condition.

Optimizing planners are given a path-length objective whose threshold is infinite, so they
stop at their first solution like the others: the path is shortcut afterwards, and the
edge budget (not the clock) bounds every search.
"""

from __future__ import annotations

from dataclasses import dataclass

from ompl import base as ob
from ompl import geometric as og

from ..errors import ConfigError

RRT_RANGE = 1.0  # rad: joint-space step of one tree extension
GOAL_BIAS = 0.2

FORWARD, BIDIRECTIONAL, INFORMED, REFUSED = "forward", "bidirectional", "informed", "refused"


@dataclass(frozen=True)
class PlannerSpec:
    name: str
    kind: str
    optimizing: bool = False
    reason: str = ""  # why a refused planner is refused

    @property
    def carries_metadata(self) -> bool:
        return self.kind == FORWARD

    def build(self, si: ob.SpaceInformation) -> ob.Planner:
        if self.kind == REFUSED:
            raise ConfigError(f"planner {self.name}: {self.reason}")
        planner = getattr(og, self.name)(si)
        if hasattr(planner, "setRange"):
            planner.setRange(RRT_RANGE)
        if hasattr(planner, "setGoalBias") and self.kind == FORWARD:
            planner.setGoalBias(GOAL_BIAS)
        return planner

    def objective(self, si: ob.SpaceInformation) -> ob.OptimizationObjective | None:
        if not self.optimizing:
            return None
        objective = ob.PathLengthOptimizationObjective(si)
        objective.setCostThreshold(objective.infiniteCost())  # stop at the first solution
        return objective


_THREADS = "grows its roadmap in a second thread that calls the Python validity checker and hangs there (GIL); use LBKPIECE1, RRTConnect or BITstar"
PLANNERS: dict[str, PlannerSpec] = {
    spec.name: spec
    for spec in (
        PlannerSpec("RRT", FORWARD),
        PlannerSpec("RRTstar", FORWARD, optimizing=True),
        PlannerSpec("FMT", FORWARD, optimizing=True),
        PlannerSpec("KPIECE1", FORWARD),
        PlannerSpec("RRTConnect", BIDIRECTIONAL),
        PlannerSpec("BKPIECE1", BIDIRECTIONAL),
        PlannerSpec("LBKPIECE1", BIDIRECTIONAL),
        PlannerSpec("BFMT", BIDIRECTIONAL, optimizing=True),
        PlannerSpec("AORRTC", BIDIRECTIONAL, optimizing=True),
        PlannerSpec("BITstar", INFORMED, optimizing=True),
        PlannerSpec("InformedRRTstar", INFORMED, optimizing=True),
        PlannerSpec("SORRTstar", INFORMED, optimizing=True),
        PlannerSpec("PRM", REFUSED, reason=_THREADS),
        PlannerSpec("PRMstar", REFUSED, reason=_THREADS),
    )
}
USABLE = tuple(name for name, spec in PLANNERS.items() if spec.kind != REFUSED)
FALLBACK = PLANNERS["RRT"]  # the forward search that carries Γ after a rejected relaxed path


def planner_spec(name: str) -> PlannerSpec:
    """The registry entry for ``name``, or a one-line error naming the usable planners."""
    spec = PLANNERS.get(name)
    if spec is None:
        raise ConfigError(f"unknown planner {name!r}; available: {', '.join(USABLE)}")
    if spec.kind == REFUSED:
        raise ConfigError(f"planner {name}: {spec.reason}")
    return spec


def available_in_bindings() -> list[str]:
    """Geometric planners the installed OMPL bindings expose (the registry must know each)."""
    names = [n for n in dir(og) if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner)]
    return sorted(n for n in names if n not in ("Planner",))
