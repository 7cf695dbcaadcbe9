"""VAMP's side of ``scripts/compare_vamp.py``, run by the Python of VAMP's own environment (``scripts/build_vamp.sh``).

    python vamp_worker.py JOB.json OUT.json

JOB holds the robot's name (``panda``), the boxes in the robot's base frame (centre, Euler XYZ, half
extents), the states, the edges and the queries; OUT gets VAMP's verdict on every state and edge, the
time per call (a Python loop, as tetherplan's motion layer pays for its own checks) and, per query, its
RRT-Connect plan and simplification as VAMP times them itself (C++, no Python in the loop). A call from Python
converts the environment to VAMP's SIMD layout each time, which its planners do once: the per-call times are
of VAMP's binding, not of its check alone.
"""

from __future__ import annotations

import json
import statistics
import sys

import numpy as np
import vamp

from call_timing import per_call_s  # beside this file: the script's folder is on the path


def environment(boxes: list[dict]) -> object:
    env = vamp.Environment()
    for box in boxes:
        env.add_cuboid(vamp.Cuboid(box["centre"], box["euler_xyz"], box["half_extents"]))
    return env


def motion_valid(robot: object, a: np.ndarray, b: np.ndarray, env: object) -> bool:
    """The straight motion checked as VAMP's planners check theirs, at the robot's resolution (``validate_motion``
    itself checks at resolution 1: 8 states for any edge up to 8 rad long, on AVX2)."""
    path = robot.Path()
    path.append(a)
    path.append(b)
    return path.validate(env)


def plan(robot_name: str, start: list, goal: list, env: object, repeats: int, seed: int) -> dict:
    """Whether VAMP sees the query as blocked (both ends free, the straight motion not) and, if so, its RRT-Connect
    plan and simplification in its own nanoseconds, the median over ``repeats`` runs."""
    robot = getattr(vamp, robot_name)
    start, goal = np.asarray(start, dtype=np.float32), np.asarray(goal, dtype=np.float32)
    if not (robot.validate(start, env) and robot.validate(goal, env)) or motion_valid(robot, start, goal, env):
        return {"blocked": False}
    settings = vamp.RRTCSettings()
    settings.range = vamp.ROBOT_RRT_RANGES[robot_name]  # VAMP's own step for the robot (the Panda's: 1 rad, tetherplan's too)
    simplify = vamp.SimplifySettings()
    totals = []
    for _ in range(repeats):  # the same random stream each time, as tetherplan plans the same seed again
        rng = robot.xorshift()
        rng.skip(seed * 1000)
        result = robot.rrtc(start, goal, env, settings, rng)
        if not result.solved:
            return {"blocked": True, "solved": False}
        shorter = robot.simplify(result.path, env, simplify, rng)
        totals.append((result.nanoseconds + shorter.nanoseconds) * 1e-9)
    return {"blocked": True, "solved": True, "plan_s": statistics.median(totals)}


def main() -> None:
    job = json.loads(open(sys.argv[1]).read())
    robot = getattr(vamp, job["robot"])
    env = environment(job["boxes"])
    repeats = job["repeats"]
    states = [np.asarray(q, dtype=np.float32) for q in job["states"]]
    edges = [(np.asarray(a, dtype=np.float32), np.asarray(b, dtype=np.float32)) for a, b in job["edges"]]
    state_ok, state_s = per_call_s(lambda q: robot.validate(q, env), states, repeats)
    edge_ok, edge_s = per_call_s(lambda e: motion_valid(robot, e[0], e[1], env), edges, repeats)
    queries = [plan(job["robot"], q["start"], q["goal"], env, repeats, k) for k, q in enumerate(job["queries"])]
    out = {
        "vamp": getattr(vamp, "__version__", "0.6.4"),
        "resolution": robot.resolution(),
        "state_ok": state_ok,
        "state_s": state_s,
        "edge_ok": edge_ok,
        "edge_s": edge_s,
        "queries": queries,
    }
    open(sys.argv[2], "w").write(json.dumps(out))


if __name__ == "__main__":
    main()
