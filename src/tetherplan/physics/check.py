"""Physics in the loop: plan, replay the plan in MuJoCo, and plan again while the real cable disagrees.

A candidate plan is rejected when its replay ends in an accident (``physics.accidents``), or has the cable touching the robot or wrapping a link at
least ``WRAP_TURNS``, resting on a stop of the reel, pulling more than ``physics.max_tension_ratio`` times
the balancer's tension, anything touching the balancer's housing, or the cable twisted ``TWIST_TURNS`` or more
(the tool's net turns about its own axis, ``physics.twist``).  The first such event names the segment it happened in, and the regrasp-graph
element that segment realises (a held-tool transfer, a transit to a grasp, ...) is taken out of that
leg's graph: the planner then takes the next chain.  When no chain is left for a seed, the next seed
starts with the full graph again.  A fixed number of candidates bounds the work — a count, not a
clock, so the check adds no dependence on the machine's speed to what planning already has (each
candidate is planned within the task's time limit, as any plan is).  Every candidate's replay, the accepted one's
included, is recorded in the plan's ``physics`` field.
"""

from __future__ import annotations

import time

import numpy as np

from ..cell.workcell import WorkCell
from ..defaults import MAX_SEED
from ..model.plan import Plan
from ..model.progress import ProgressCallback, ignore
from ..model.task import Task
from ..regrasp.planner import Planner
from .metrics import summary
from .replay import Record, simulate

MAX_CANDIDATES = 6
MAX_SEEDS = 3
TWIST_TURNS = 0.5  # a cable twisted half a turn throws a loop


def _first_event(cell: WorkCell, rec: Record, metrics: dict) -> float:
    """When the replay first contradicts the planner: the start of the period in which the cable first
    touched the robot (a record holds the contacts since the one before), of the first wrap or over the
    allowed tension, with the housing touched or twisted past TWIST_TURNS; or the step a stop first rested on the eyelet."""
    s = cell.config
    touched = next((k for k, c in enumerate(rec.contacts) if c), None)
    times = [w["from_s"] for w in metrics["summary"]["wraps"]]
    if touched is not None:
        times.append(float(rec.t[max(touched - 1, 0)]))
    times += list(rec.stop_first_s.values()) + ([rec.accident.t_s] if rec.accident else [])
    twisted = np.abs(rec.twist_turns) >= TWIST_TURNS
    for over in (rec.tension_n > s.max_tension_ratio * s.tension, np.array([bool(h) for h in rec.housing]), twisted):
        if over.any():
            times.append(float(rec.t[max(int(np.argmax(over)) - 1, 0)]))
    return min(times, default=float(rec.t[-1]))  # contact only after the last record: the plan's end


def _culprit(plan: Plan, elements: list[tuple[int, tuple]], t: float) -> tuple[int, tuple] | None:
    """The (leg, element) of the segment running at ``t``, or of the last one before it that has one."""
    starts = np.array([s.trajectory.start for s in plan.segments])
    k = int(np.searchsorted(starts, t, side="right")) - 1
    for leg, element in reversed(elements[: max(k, 0) + 1]):
        if element:
            return leg, element
    return None


def verdict(metrics: dict) -> tuple[str, str]:
    """Why the replay rejects the plan, as (kind, details); ("", "") if it does not: the cable on the robot,
    wrapped about a link, on a stop of the reel, pulled past the allowed tension, the housing touched, or the cable twisted half a turn; first, an
    accident (``physics.accidents``), which ended the replay."""
    s, b = metrics["summary"], metrics["balancer"]
    if s["accident"]:
        a = s["accident"]
        return f"an accident: {a['kind']}", f"an accident: {a['kind']} at {a['t_s']:.2f} s ({a['link']})"
    if s["contact_s"] > 0:
        return "the cable touches the robot", "the cable touches " + ", ".join(s["contact_by_link"])
    if s["wraps"]:
        return "the cable wraps a link", "the cable wraps " + ", ".join(sorted({w["link"] for w in s["wraps"]}))
    on_stop = [k for k, v in b["stop_s"].items() if v > 0]
    if on_stop:
        names = " and ".join("shortest" if k == "min" else "longest" for k in on_stop)
        return "the cable rests on a stop", f"the cable rests on the reel's {names} stop"
    if b["max_tension_ratio"] > b["allowed_tension_ratio"]:
        ratio = f"the cable pulls {b['max_tension_ratio']:.2f}× the balancer's tension (at most {b['allowed_tension_ratio']:g}×)"
        return "the cable pulls past the allowed tension", ratio
    if b["housing_touched"]:
        return "the balancer's housing is touched", "the balancer's housing touched by " + ", ".join(b["housing_touched"])
    if s["max_twist_turns"] >= TWIST_TURNS:
        return "the cable is twisted", f"the tool turns {s['max_twist_turns']:.2f} turns about its axis (under {TWIST_TURNS:g})"
    return "", ""


def _candidate(plan: Plan, metrics: dict, rejected_for: str) -> dict:
    s = metrics["summary"]
    return {
        "seed": plan.seed,
        "key_poses": plan.key_poses,
        "accepted": not rejected_for,
        "rejected_for": rejected_for,
        "contact_s": s["contact_s"],
        "contact_by_link": s["contact_by_link"],
        "tool_contact_s": s["tool_contact_s"],
        "wraps": s["wraps"],
        "max_wrap_turns": max(s["max_wrap_turns"].values(), default=0.0),
        "tension_at_tool_n": s["tension_at_tool_n"],
        "balancer": metrics["balancer"],
    }


def plan_checked(
    cell: WorkCell, task: Task, mode: str = "proposed", seed: int | None = None, time_limit: float | None = None,
    planner: str | None = None, objective: str | None = None, max_candidates: int = MAX_CANDIDATES,
) -> Plan:  # fmt: skip
    """Plan the task and replay each candidate until one passes the physics check (or none is left).

    The returned plan is the accepted candidate, or — when every candidate was rejected — the last one,
    its ``physics["accepted"]`` false.  ``planning_time_s`` covers every candidate's planning;
    ``physics["check_wall_s"]`` the replays.
    """
    return check(cell, task, mode, seed, time_limit, planner, objective, max_candidates)[0]


def check(
    cell: WorkCell, task: Task, mode: str = "proposed", seed: int | None = None, time_limit: float | None = None,
    planner: str | None = None, objective: str | None = None, max_candidates: int = MAX_CANDIDATES,
    progress: ProgressCallback = ignore,
) -> tuple[Plan, dict | None]:  # fmt: skip
    """``plan_checked``, and the replay metrics of the plan it returns (None if none was replayed); ``progress``
    hears each candidate's planning."""
    p = Planner(cell, task, mode, planner, objective, progress=progress)
    seed = task.seed if seed is None else seed
    candidates, planning, replaying, plan, metrics, last = [], 0.0, 0.0, None, None, None
    for s in range(seed, min(seed + MAX_SEEDS, MAX_SEED + 1)):
        p.banned.clear()
        while len(candidates) < max_candidates:
            plan = p.plan(s, time_limit)
            planning += plan.planning_time_s
            if plan.status == "no_solution":
                break
            t0 = time.perf_counter()
            record = simulate(cell, plan)
            metrics = summary(cell, plan, record)
            replaying += time.perf_counter() - t0
            kind, rejected_for = verdict(metrics)
            candidates.append(_candidate(plan, metrics, rejected_for))
            last = (plan, metrics)
            if not rejected_for:
                return _finish(p, plan, candidates, planning, replaying), metrics
            p.failures[f"physics: {kind}"] += 1
            culprit = _culprit(plan, p.segment_elements, _first_event(cell, record, metrics))
            if culprit is None:
                break
            p.banned[culprit[0]].add(culprit[1])
        if len(candidates) >= max_candidates:
            break
    plan, metrics = last or (plan, None)  # the last candidate replayed, rather than a seed's empty end
    return _finish(p, plan, candidates, planning, replaying), metrics


def _finish(p: Planner, plan: Plan, candidates: list[dict], planning: float, replaying: float) -> Plan:
    plan.planning_time_s = planning
    plan.failures = dict(sorted(p.failures.items()))
    plan.physics = {
        "accepted": bool(candidates) and candidates[-1]["accepted"],
        "candidates": candidates,
        "check_wall_s": round(replaying, 6),
    }
    return plan
