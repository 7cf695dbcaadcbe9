"""One run of a sweep as the bench tables read it: the typed record of ``runs.jsonl``, ``results.json``'s
``runs`` and ``results.csv``'s columns.

A ``TypedDict``, not a dataclass, because it is a record of files that outlive the code that wrote them: a
sweep resumes from its ``runs.jsonl``, and ``tetherplan bench --from-results`` rebuilds the tables from an
earlier release's ``results.json``, whose rows lack the fields added since (``phys_rejected_for``, the twist,
...).  So every field is optional (``total=False``) but the four ``Required`` ones that name the run and its
outcome, as such a file's rows are: what a row holds says what ran (a row without ``phys_wrapped`` had no physics
replay, an ``error`` row has no plan fields).  Angles are degrees, lengths metres, times seconds, torques N·m.
"""

# No ``from __future__ import annotations``: TypedDict reads ``Required`` from evaluated annotations only.
from typing import Required, TypedDict


class BenchRow(TypedDict, total=False):
    # which run
    benchmark: Required[str]  # the task's label, with the --set values of a grid
    task: str  # the task's label alone
    key: Required[str]  # the run's content digest (sweep.Run.key)
    overrides: dict[str, object]  # the --set values of this run
    planner: str
    mode: Required[str]  # proposed, proposed-shortest, unconstrained, proposed+physics (sweep.VARIANTS)
    seed: int
    worker: str  # the Dask worker's address
    run_s: float  # the run's wall time on its worker
    retries: int  # how often a dead worker handed it on
    error: str  # status "error": what the run raised
    # the plan
    status: Required[str]  # a plan's label (model.plan.STATUSES), or "error"
    objective: str
    planning_time_s: float
    plan_digest: str  # equal digests, equal plans (runner.plan_digest)
    max_theta_deg: float
    max_gamma_deg: float
    max_twist_deg: float
    key_poses: int  # key poses of the chain, less one: the paper's count
    segments: int
    waypoints: int
    failures: dict[str, int]  # why chains were given up, "kind: reason" -> count
    held_straight: int  # how its held-tool transfers were found (runner.HELD_KINDS)
    held_corner: int
    held_carried: int
    held_revalidated: int
    held_searched: int
    # its trajectory
    duration_s: float
    parameterize_s: float
    reverify_s: float
    timing_share: float  # (parameterize_s + reverify_s) / planning_time_s
    samples: int
    repaired_segments: int
    stopping_segments: int
    replanned_segments: int
    # the independent check and the wrist load (static)
    check_agrees: bool
    collisions: int
    cable_collisions: int
    check_findings: int
    mean_torque_left_nm: float
    mean_torque_right_nm: float
    max_torque_left_nm: float
    max_torque_right_nm: float
    mean_cable_torque_left_nm: float
    mean_cable_torque_right_nm: float
    figure9: dict[str, list]  # per arm, Figure 9's per-segment series
    peak_rss_mb: float  # the worker's peak resident memory so far
    # the physics replay (bench --physics, or the plan's own physics check)
    phys_torque_left_nm: float
    phys_torque_right_nm: float
    phys_static_torque_left_nm: float
    phys_static_torque_right_nm: float
    phys_contact_s: float
    phys_upper_contact_s: float
    phys_tool_contact_s: float
    phys_contact_links: dict[str, float]
    phys_upper_contact_links: dict[str, float]
    phys_wrapped: bool
    phys_max_wrap_turns: float
    phys_max_twist_turns: float
    phys_wall_s: float
    phys_real_time_factor: float
    phys_max_tension_n: float
    phys_max_tension_ratio: float
    phys_min_distance_m: float | None  # None: no link within the probe's reach
    phys_closest_link: str | None
    phys_upper_min_distance_m: float | None
    phys_accident: str | None  # the first accident's kind, None: none
    phys_rejected_for: str  # what the physics check would refuse the plan for ("": nothing)
    phys_stop_s: float  # time on the reel's stops
    phys_housing_contact_s: float
    phys_candidates: int  # plan --physics-check: the candidates it replayed
    phys_check_s: float
