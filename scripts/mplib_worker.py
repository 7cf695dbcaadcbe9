"""The mplib side of ``scripts/compare_mplib.py``; runs in mplib's own environment (numpy < 2).

Reads a job (JSON): the URDF with mesh paths resolved, the SRDF, the table box, the moving
arm's end link, the other arm's joints, the queries and the settings; writes per query whether
mplib finds both ends valid, and its planning times (median of ``repeats``); and the time of a
single-state collision check.  Does not import tetherplan.

    python mplib_worker.py job.json result.json
"""

import json
import sys
import time

import mplib
import numpy as np
from mplib.collision_detection import fcl


def make_planner(job: dict) -> mplib.Planner:
    planner = mplib.Planner(job["urdf"], job["move_group"], srdf=job["srdf"], use_convex=True)
    table = job["table"]
    box = fcl.CollisionObject(fcl.Box(np.array(table["size"])))
    planner.planning_world.add_object(fcl.FCLObject("table", mplib.Pose(p=np.array(table["centre"])), [box], [mplib.Pose()]))
    return planner


def full_qpos(planner: mplib.Planner, job: dict, q_arm: np.ndarray) -> np.ndarray:
    """Every joint of the model: the moving arm's from ``q_arm``, the other arm's from the job."""
    names = planner.user_joint_names
    q = np.zeros(len(names))
    for name, value in job["fixed_joints"].items():
        q[names.index(name)] = value
    q[planner.move_group_joint_indices] = q_arm
    return q


def colliding(planner: mplib.Planner, q: np.ndarray) -> bool:
    planner.robot.set_qpos(q, True)
    return bool(planner.planning_world.is_state_colliding())


def plan_once(planner: mplib.Planner, start: np.ndarray, goal: np.ndarray, rrt_range: float, time_limit: float) -> tuple[bool, float]:
    """OMPL's RRTConnect through mplib, with its path simplification (not its TOPP-RA)."""
    planner.robot.set_qpos(start, True)
    idx = planner.move_group_joint_indices
    t0 = time.perf_counter()
    status, _ = planner.planner.plan(start[idx], [goal[idx]], time=time_limit, range=rrt_range, simplify=True)
    return status == "Exact solution", time.perf_counter() - t0


def state_check_us(planner: mplib.Planner, states: list[np.ndarray]) -> float:
    t0 = time.perf_counter()
    for q in states:
        colliding(planner, q)
    return (time.perf_counter() - t0) / len(states) * 1e6


def main() -> None:
    job = json.loads(open(sys.argv[1]).read())
    planner = make_planner(job)
    queries = []
    for query in job["queries"]:
        start, goal = full_qpos(planner, job, np.array(query["start"])), full_qpos(planner, job, np.array(query["goal"]))
        row = {"valid": not colliding(planner, start) and not colliding(planner, goal)}
        for rrt_range in job["ranges"]:
            runs = [plan_once(planner, start, goal, rrt_range, job["time_limit_s"]) for _ in range(job["repeats"])] if row["valid"] else []
            row[str(rrt_range)] = {"solved": all(ok for ok, _ in runs), "time_s": float(np.median([t for _, t in runs])) if runs else None}
        queries.append(row)
    states = [full_qpos(planner, job, np.array(q)) for q in job["states"]]
    result = {"mplib": mplib.__version__, "queries": queries, "state_check_us": state_check_us(planner, states)}
    with open(sys.argv[2], "w") as out:
        json.dump(result, out)


if __name__ == "__main__":
    main()
