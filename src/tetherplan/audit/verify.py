"""Independent verification of a plan: tool poses, θ, Γ, twist and collisions from the joints alone.

Used by ``tetherplan check`` and the bench.  Nothing the planner stored is trusted: tool
poses come from forward kinematics and the grasps, θ and Γ are recomputed over every
waypoint by the auditor's own implementation (``tetherplan.audit.findings``), every waypoint
is collision-checked with and without the cable by Pinocchio's placement and Coal's broad phase
(``tetherplan.audit.collisions``, not the planner's compiled bounds and narrow-phase calls), and the plan's structure is audited
(density, continuity, one arm moving, grasps, limits, thresholds, regions).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..cable.angles import AccumulationRegion
from ..cell.workcell import WorkCell
from ..defaults import REGION_HALF_WIDTH_DEG, REGION_POLAR_MARGIN_DEG
from ..model.plan import Plan, Segment, label
from ..trajectory.reverify import segment_query
from . import collisions as audit_collisions
from .findings import balancer_findings, cable_states, continuation_findings, findings, timing_findings, twist_findings


@dataclass(eq=False)
class Verification:
    status: str
    max_theta_deg: float
    max_gamma_deg: float
    collisions: int  # waypoints and samples where arms, grippers, obstacles, table or tool collide
    cable_collisions: int  # waypoints and samples where only the cable touches something
    pose_error_m: float  # largest gap between stored and recomputed tool positions
    waypoints: int
    samples: int = 0  # trajectory samples re-verified (0: an untimed plan)
    region_mismatches: int = 0  # held segments whose recorded accumulation region is not the grasp's
    findings: list[str] = field(default_factory=list)  # every disagreement, with segment and waypoint
    max_twist_deg: float = 0.0  # the tool's largest net turn about its axis, recomputed

    @property
    def passed(self) -> bool:
        return not self.findings and self.collisions == 0 and self.region_mismatches == 0


def grasp_region(cell: WorkCell, seg: Segment, widths: tuple[float, float], hand: str) -> AccumulationRegion:
    """The accumulation region of the segment's holder and grasp, as the method defines it."""
    return AccumulationRegion.for_grasp(seg.tcp_T_tool, cell.robot.tool0_T_tcp[seg.holding], widths, hand)


def _same_region(a: AccumulationRegion, b: AccumulationRegion) -> bool:
    """The same region; one of every azimuth (a hand on the tool's axis) has no centre azimuth to compare."""
    every = a.w_theta_deg == b.w_theta_deg == 180.0
    values = lambda r: [0.0 if every else r.theta_h_deg, r.phi_h_deg, r.w_theta_deg, r.w_phi_deg]
    return bool(np.allclose(values(a), values(b), atol=1e-6)) and a.hand == b.hand


def region_mismatches(cell: WorkCell, plan: Plan, widths: tuple[float, float]) -> int:
    """Held segments whose recorded region is missing or differs from the grasp's own (format 2)."""
    if plan.format_version < 2:
        return 0
    bad = 0
    for seg in plan.segments:
        if seg.holding is None:
            continue
        expected = grasp_region(cell, seg, widths, "flange")
        got = seg.region
        bad += got is None or not _same_region(got, expected)
    return bad


def region_widths(plan: Plan) -> tuple[float, float]:
    th = plan.thresholds
    half = REGION_HALF_WIDTH_DEG if th.region_half_width_deg is None else th.region_half_width_deg
    polar = REGION_POLAR_MARGIN_DEG if th.region_polar_margin_deg is None else th.region_polar_margin_deg
    return half, polar


def verify(cell: WorkCell, plan: Plan, widths: tuple[float, float] | None = None) -> Verification:
    """Recompute everything from the joints and the grasps; compare with what the file says."""
    if not plan.segments:
        return Verification("no_solution", 0.0, 0.0, 0, 0, 0.0, 0)
    widths = widths or region_widths(plan)
    states = cable_states(cell, plan, widths)
    problems = findings(cell, plan, states) + balancer_findings(cell, plan, states)
    pose_error = max(float(np.abs(st.tool_pose[:, :3, 3] - s.tool_pose[:, :3, 3]).max()) for st, s in zip(states, plan.segments))
    collisions, cable_collisions = _collisions(cell, plan, states, lambda s: s.q)
    samples, all_states = 0, list(states)
    if plan.timed:
        timed_states = cable_states(cell, plan, widths, samples=True)
        problems += timing_findings(cell, plan, timed_states) + balancer_findings(cell, plan, timed_states, "sample")
        problems += twist_findings(plan, timed_states, "sample")
        body, cable = _collisions(cell, plan, timed_states, lambda s: s.trajectory.q)
        collisions, cable_collisions = collisions + body, cable_collisions + cable
        samples, all_states = sum(len(s.trajectory) for s in plan.segments), all_states + timed_states
    elif plan.format_version >= 3:
        problems.append(f"format {plan.format_version}: every segment must carry its trajectory")
    max_theta = max(float(st.theta_deg.max()) for st in all_states)
    max_gamma = max(float(st.gamma_deg.max()) for st in all_states)
    return Verification(
        label(max_theta, max_gamma, plan.thresholds),
        max_theta,
        max_gamma,
        collisions,
        cable_collisions,
        pose_error,
        plan.waypoints(),
        samples,
        region_mismatches(cell, plan, widths),
        problems,
        max(float(np.abs(st.twist_deg).max()) for st in all_states),
    )


def _collisions(cell: WorkCell, plan: Plan, states: list, configurations: Callable[[Segment], np.ndarray]) -> tuple[int, int]:
    """States in collision without the cable, and those where only the cable touches something."""
    body = cable = 0
    resting = states[0].tool_pose[0]
    for seg, st in zip(plan.segments, states):
        Q = configurations(seg)
        free_body = audit_collisions.free(cell, segment_query(seg, resting, cable=False), Q)
        free_all = audit_collisions.free(cell, segment_query(seg, resting, cable=True), Q)
        body += int(np.sum(~free_body))
        cable += int(np.sum(free_body & ~free_all))
        resting = st.tool_pose[-1]
    return body, cable


def check_report(cell: WorkCell, plan: Plan, name: str, previous: tuple[Plan, str] | None = None) -> tuple[bool, list[str]]:
    """``tetherplan check``'s verdict on a plan and its report, a line each: whether it passes (the
    label agrees, no finding, the tool where the file says, and a proposed plan's cable clear); ``previous`` (a plan
    and its name): this plan must start where that one ends (``check --after``)."""
    v = verify(cell, plan)
    if previous is not None:
        after = continuation_findings(cell, previous[0], plan, region_widths(plan))
        v.findings += after
    agrees = v.status == plan.status
    samples = f" and {v.samples} trajectory samples" if v.samples else " (no trajectory: an untimed plan)"
    lines = [
        f"{name}: {v.waypoints} waypoints{samples} re-verified from the joints",
        f"label       {plan.symbol if agrees else '!'} {v.status} (file says {plan.status}: {'agrees' if agrees else 'DISAGREES'})",
        f"worst       θ {v.max_theta_deg:.2f}°   Γ {v.max_gamma_deg:.2f}°   twist {v.max_twist_deg:.1f}°"
        f"   tool pose error {v.pose_error_m * 1e3:.3g} mm",
        f"collisions  {v.collisions} waypoints (arms, grippers, obstacles, table, tool), {v.cable_collisions} with the cable only",
        f"regions     {v.region_mismatches} held segments whose recorded accumulation region is not their grasp's",
        *([f"after       {previous[1]}: {'DOES NOT start' if after else 'starts'} where it ends"] if previous is not None else []),
        f"audit       {len(v.findings)} findings (stored θ/Γ/twist/poses, density, continuity, moving arm, grasps, limits, thresholds, timing, end)",
        *(f"  ! {line}" for line in v.findings[:20]),
    ]

    if len(v.findings) > 20:
        lines.append(f"  ! … and {len(v.findings) - 20} more")
    ok = agrees and v.passed and v.pose_error_m < 1e-6
    if plan.mode == "proposed":
        ok &= v.cable_collisions == 0
    return ok, lines
