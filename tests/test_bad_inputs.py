"""Every bad input ends in one line naming the problem and exit code 2 (or 1 for a disagreeing check),
never a traceback, never an output file."""

import json
import os

import pytest
import yaml

from cells import cell_data
from tetherplan.cli import main

TASK = {
    "name": "t",
    "start": {"xyz": [0.30, 0.15, 1.25], "rpy_deg": [0, 0, -90]},
    "goals": [{"xyz": [0.30, -0.15, 1.25], "rpy_deg": [0, 0, 0]}],
    "constraints": {"bending": {"max_deg": 120}, "accumulation": {"max_deg": 90}},
    "planner": {"name": "RRTConnect", "seed": 0},
}
SCENE = cell_data()


def input_file(path, base, dump, mutate=None, text=None, raw=None):
    """Write raw bytes, a text, or a mutated copy of ``base`` serialised with ``dump``."""
    if raw is not None:
        path.write_bytes(raw)
    elif text is not None:
        path.write_text(text)
    else:
        data = json.loads(json.dumps(base))
        mutate(data)
        path.write_text(dump(data))
    return path


def task_file(tmp, mutate=None, text=None, raw=None):
    return input_file(tmp / "task.yaml", TASK, yaml.safe_dump, mutate, text, raw)


def scene_file(tmp, mutate):
    data = json.loads(json.dumps(SCENE))
    mutate(data)
    path = tmp / "scene.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def bench_args(*args):
    """A bench command line whose output directory is in the test's folder (so none must appear)."""
    return lambda tmp: ["bench", *args, "--out", str(tmp / "results")]


def setv(*keys_and_value):
    *keys, value = keys_and_value

    def mutate(d):
        for k in keys[:-1]:
            d = d.setdefault(k, {}) if isinstance(k, str) else d[k]
        d[keys[-1]] = value

    return mutate


def plan_task(mutate=None, text=None, raw=None):
    return lambda tmp: ["plan", "--task", str(task_file(tmp, mutate, text, raw))]


def plan_scene(mutate):
    return lambda tmp: ["plan", "--goal", "1", "--cell", str(scene_file(tmp, mutate))]


def plan_args(*args):
    return lambda tmp: ["plan", *args]


def check_plan(mutate=None, text=None, raw=None):
    def build(tmp):
        return ["check", str(input_file(tmp / "in.json", PLAN, json.dumps, mutate, text, raw))]

    return build


def waypoint0(d):
    return d["segments"][0]["waypoints"][0]


def timed(mutate=None):
    """A format 3 plan (its one segment timed by one sample), then ``mutate``."""

    def build(d):
        d.update(format_version=3, joint_names=[f"j{k}" for k in range(12)], duration_s=0.0, limits=LIMITS)
        samples = {"t": [0.0], "q": [[0.0] * 12], "qd": [[0.0] * 12], "qdd": [[0.0] * 12]}
        cable = {"theta_deg": [0.0], "a_theta_deg": [0.0], "a_phi_deg": [0.0]}
        d["segments"][0]["trajectory"] = {"start_s": 0.0, "duration_s": 0.0, **samples, **cable}
        if mutate:
            mutate(d)

    return build


def export(fmt="csv", *extra, mutate=None):
    def build(tmp):
        plan = input_file(tmp / "in.json", PLAN, json.dumps, mutate or (lambda d: None))
        return ["export", str(plan), "--format", fmt, "--out", str(tmp / "out.txt"), *extra]

    return build


def trajectory0(d):
    return d["segments"][0]["trajectory"]


LIMITS = {
    "velocity_rad_s": [1.0] * 6,
    "acceleration_rad_s2": [1.0] * 6,
    "jerk_rad_s3": None,
    "speed_scale": 0.5,
    "controller_period_s": 0.008,
    "gripper_close_s": 0.5,
    "gripper_open_s": 0.5,
}


PLAN = {
    "format_version": 2,
    "task": {},
    "mode": "proposed",
    "seed": 0,
    "status": "success",
    "planning_time_s": 0.1,
    "anchor": [0.45, 0.0, 1.93],
    "thresholds": {"bending_deg": 120.0, "accumulation_deg": 90.0},
    "segments": [
        {
            "kind": "grasp",
            "arm": "left",
            "holding": "left",
            "tcp_T_tool": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
            "waypoints": [
                {
                    "q_left": [0.0] * 6,
                    "q_right": [0.0] * 6,
                    "tool_pose": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
                    "theta_deg": 0.0,
                    "gamma_deg": 0.0,
                }
            ],
        }
    ],
}

CASES = {
    # task files
    "task: missing file": (lambda tmp: ["plan", "--task", str(tmp / "none.yaml")], "file not found"),
    "task: a directory": (lambda tmp: ["plan", "--task", str(tmp)], "is a directory"),
    "task: empty file": (plan_task(text=""), "expected a mapping"),
    "task: not UTF-8": (plan_task(raw=b"name: \xff\xfe\n"), "not UTF-8 text"),
    "task: malformed YAML": (plan_task(text="name: [unclosed\n"), "malformed YAML"),
    "task: alias bomb": (plan_task(text="a: &a [1, 1]\nb: &b [*a, *a]\nc: [*b, *b]\n"), "YAML aliases"),
    "task: larger than a task can be": (plan_task(text="name: t\n# " + "x" * 1_100_000 + "\n"), "larger than a YAML file can be"),
    "task: nested 100000 deep": (plan_task(text="name: " + "[" * 100_000 + "]" * 100_000 + "\n"), "nested too deeply"),
    "task: unknown key": (plan_task(setv("colour", "red")), "unknown key"),
    "task: unknown constraint key": (plan_task(setv("constraints", "bending", "colour", 1)), "unknown key"),
    "task: no name": (plan_task(lambda d: d.pop("name")), "'name' is a required property"),
    "task: empty goal list": (plan_task(setv("goals", [])), "goals: [] should be non-empty"),
    "task: goals not a list": (plan_task(setv("goals", "east")), "goals: 'east' is not of type 'array'"),
    "task: xyz of two numbers": (plan_task(setv("goals", 0, "xyz", [0.1, 0.2])), "goals.0.xyz"),
    "task: xyz a string": (plan_task(setv("goals", 0, "xyz", "here")), "goals.0.xyz"),
    "task: xyz 1000 km away": (plan_task(setv("goals", 0, "xyz", [1e6, 0, 1])), "greater than the maximum of 100"),
    "task: xyz of 100000 numbers": (plan_task(setv("goals", 0, "xyz", [0.1] * 100_000)), "goals.0.xyz"),
    "task: 1e308 in YAML": (plan_task(text=yaml.safe_dump(TASK).replace("0.3", "1e308", 1)), "greater than the maximum of 100"),
    "task: rpy of 1e308 degrees": (plan_task(setv("goals", 0, "rpy_deg", [1e308, 0, 0])), "greater than the maximum of 360"),
    "task: rpy and a quaternion": (plan_task(setv("goals", 0, "quat_wxyz", [1, 0, 0, 0])), "goals.0"),
    "task: all-zero quaternion": (
        plan_task(lambda d: d["goals"][0].update(quat_wxyz=[0, 0, 0, 0]) or d["goals"][0].pop("rpy_deg")),
        "all-zero quaternion",
    ),
    "task: NaN": (plan_task(text=yaml.safe_dump(TASK).replace("max_deg: 120", "max_deg: .nan")), "not a finite number"),
    "task: infinity": (plan_task(text=yaml.safe_dump(TASK).replace("max_deg: 90", "max_deg: .inf")), "not a finite number"),
    "task: bending threshold 200": (
        plan_task(setv("constraints", "bending", "max_deg", 200)),
        "constraints.bending.max_deg: 200.0 is out of range",
    ),
    "task: bending threshold 0": (
        plan_task(setv("constraints", "bending", "max_deg", 0)),
        "constraints.bending.max_deg: 0.0 is out of range",
    ),
    "task: negative accumulation threshold": (
        plan_task(setv("constraints", "accumulation", "max_deg", -5)),
        "constraints.accumulation.max_deg",
    ),
    "task: region width 270": (
        plan_task(setv("constraints", "accumulation", "region_half_width_deg", 270)),
        "constraints.accumulation.region_half_width_deg",
    ),
    "task: pick arm middle": (plan_task(setv("pick_arm", "middle")), "pick_arm: 'middle' is not one of"),
    "task: unknown planner": (plan_task(setv("planner", "name", "Warp")), "planner.name: unknown planner 'Warp'"),
    "task: refused planner": (plan_task(setv("planner", "name", "PRM")), "planner.name: planner PRM: grows its roadmap"),
    "task: unknown objective": (plan_task(setv("planner", "objective", "fast")), "planner.objective"),
    "task: negative seed": (plan_task(setv("planner", "seed", -1)), "planner.seed"),
    "task: seed of 2^64": (plan_task(setv("planner", "seed", 2**64)), "planner.seed"),
    "task: zero time limit": (plan_task(setv("planner", "time_limit_s", 0)), "planner.time_limit_s"),
    "task: zero edge budget": (plan_task(setv("planner", "motion_edge_budget", 0)), "planner.motion_edge_budget"),
    "task: cell missing": (plan_task(setv("cell", "nowhere.yaml")), "cell: file not found"),
    "task: scene missing": (plan_task(setv("scene", "nowhere.yaml")), "scene: file not found"),  # the older name of cell
    "task: cell under both names": (plan_task(lambda d: d.update(cell="a.yaml", scene="b.yaml")), "scene: the older name of cell"),
    "task: 65 handovers": (plan_task(setv("handovers", [json.loads(json.dumps(TASK["start"])) for _ in range(65)])), "handovers"),
    "task: goal inside the table": (plan_task(setv("goals", 0, "xyz", [0.3, -0.15, 1.05])), "goal1: the tool there collides with table"),
    "task: goal out of reach": (plan_task(setv("goals", 0, "xyz", [1.2, 0.0, 1.3])), "goal1: the right arm has no collision-free grasp"),
    "task: goal over-bent": (plan_task(setv("goals", 0, "rpy_deg", [180, 0, 0])), "goal1: the cable bends"),
    "task: start over-bent": (plan_task(setv("start", "rpy_deg", [180, 0, 0])), "start: the cable bends"),
    "task: goal out of the cable's reach": (
        plan_task(setv("goals", 0, "xyz", [0.45, 0.0, -2.97])),
        "goal1: the hanging cable would pay out 4.900 m there (4.900 m straight); the balancer allows 0.32–1.28 m",
    ),
    "task: goal above the balancer's eyelet": (
        plan_task(setv("goals", 0, "xyz", [0.45, 0.3, 2.0])),
        "goal1: the connection point would be 7.0 cm above the balancer's eyelet",
    ),
    "task: goal outside the eyelet's exit cone": (
        plan_task(setv("goals", 0, "xyz", [0.45, 0.9, 1.6])),
        "goal1: the cable would leave the balancer's eyelet 71.6 deg from straight down (balancer.max_exit_angle_deg: 60)",
    ),
    "scene: stop margin leaving no pay-out": (plan_scene(setv("balancer", "stop_margin_m", 0.5)), "balancer.stop_margin_m: 0.5 m inside"),
    "scene: exit cone past horizontal": (plan_scene(setv("balancer", "max_exit_angle_deg", 95)), "balancer.max_exit_angle_deg"),
    "scene: box housing without its size": (plan_scene(setv("balancer", "housing", {"type": "box"})), "balancer.housing.size_m"),
    "scene: obstacle named as the housing": (
        plan_scene(setv("obstacles", 0, "name", "balancer_housing")),
        "obstacles.0.name: 'balancer_housing' is the balancer's housing",
    ),
    "task: goal with its cable through the frame": (
        plan_task(setv("goals", 0, "xyz", [-0.35, 0.0, 1.3])),
        "goal1: the cable there collides with frame_torso (124 mm deep), the arms at home",
    ),
    "task: goal in the frame": (plan_task(setv("goals", 0, "xyz", [0.0, 0.0, 1.5])), "goal1: the tool there collides with frame_torso"),
    "task: start inside the table": (plan_task(setv("start", "xyz", [0.3, 0.15, 1.05])), "start: the tool there collides with table"),
    # scene files
    "scene: missing": (lambda tmp: ["cell", "check", "--cell", str(tmp / "none.yaml")], "file not found"),
    "scene: unknown key": (plan_scene(setv("table", "colour", "oak")), "table: unknown key"),
    "scene: table x reversed": (plan_scene(setv("table", "x_m", [0.85, 0.05])), "table.x_m: the first value must be below"),
    "scene: min extension over max": (plan_scene(setv("balancer", "min_extension_m", 2.0)), "balancer.min_extension_m: must be below"),
    "scene: exempt over min extension": (plan_scene(setv("cable", "exempt_m", 0.5)), "cable.exempt_m: must be below"),
    "scene: min extension just over exempt": (plan_scene(setv("balancer", "min_extension_m", 0.0300001)), "too close to cable.exempt_m"),
    "scene: anchor 1000 km away": (plan_scene(setv("balancer", "anchor_m", [1e6, 0.0, 1.9])), "balancer.anchor_m: more than 10 m"),
    "scene: home outside the limits": (
        plan_scene(setv("robot", "arms", "left", "home_deg", [90, -146, -140, -7, -130, -123])),
        "robot.arms.left.home_deg",
    ),
    "scene: negative tension": (plan_scene(setv("balancer", "tension_n", -1)), "balancer.tension_n"),
    "scene: urdf missing": (
        plan_scene(setv("robot", "arms", "left", "urdf", "/nowhere/robot.urdf")),
        "robot.arms.left.urdf: file not found",
    ),
    "scene: speed scale over 1": (plan_scene(setv("motion", "speed_scale", 1.5)), "motion.speed_scale"),
    "scene: zero joint speed": (plan_scene(setv("motion", "velocity_deg_s", [0, 180, 180, 360, 360, 360])), "motion.velocity_deg_s.0"),
    "scene: five accelerations": (plan_scene(setv("motion", "acceleration_deg_s2", [80.0] * 5)), "motion.acceleration_deg_s2"),
    "scene: jerk of five joints": (plan_scene(setv("motion", "jerk_deg_s3", [600.0] * 5)), "motion.jerk_deg_s3"),
    "scene: controller period 0": (plan_scene(setv("motion", "controller_period_s", 0)), "motion.controller_period_s"),
    "scene: unknown motion key": (plan_scene(setv("motion", "jerk_limit", 5)), "motion: unknown key"),
    "scene: gripper closes for 20 s": (plan_scene(setv("gripper", "close_s", 20)), "gripper.close_s"),
    # command-line arguments
    "cli: unknown goal": (plan_args("--goal", "9"), "unknown goal 9"),
    "cli: goal not a number": (plan_args("--goal", "x"), "is not a goal number"),
    "cli: --goal with --task": (
        lambda tmp: ["plan", "--goal", "3", "--task", str(task_file(tmp, lambda d: None))],
        "not allowed with argument",
    ),
    "cli: zero time limit": (plan_args("--time-limit", "0"), "--time-limit: 0.0 is out of range"),
    "cli: negative seed": (plan_args("--seed", "-1"), "--seed: -1 is out of range"),
    "cli: seed of 2^32": (plan_args("--seed", str(2**32)), "--seed: 4294967296 is out of range"),
    "cli: seed not a number": (plan_args("--seed", "one"), "invalid int value: 'one'"),
    "cli: empty --out": (plan_args("--out", ""), "--out: an empty path"),
    "cli: --out a directory": (lambda tmp: ["plan", "--out", str(tmp)], "is a directory, not a file"),
    "cli: --out where nothing can be written": (plan_args("--out", "/proc/tetherplan/plan.json"), "--out: cannot write in /proc"),
    "cli: --html a directory": (lambda tmp: ["plan", "--html", str(tmp)], "--html:"),
    "cli: --plots a file": (lambda tmp: ["plan", "--plots", str(task_file(tmp, lambda d: None))], "--plots:"),
    "cli: --bent-fraction 5": (plan_args("--bent-fraction", "5"), "--bent-fraction: 5.0 is out of range"),
    "cli: unknown planner": (plan_args("--planner", "Warp"), "unknown planner 'Warp'"),
    "cli: unknown objective": (plan_args("--objective", "fast"), "invalid choice: 'fast'"),
    "cli: unknown command": (lambda tmp: ["fly"], "invalid choice: 'fly'"),
    "cli: bench with unknown mode": (lambda tmp: ["bench", "--modes", "fast"], "--modes: unknown mode 'fast'"),
    "cli: bench with refused planner": (lambda tmp: ["bench", "--planners", "PRM"], "--planners: planner PRM"),
    "cli: bench --set of an unknown key": (
        bench_args("--set", "constraints.bend.max_deg=100"),
        "--set: unknown key 'constraints.bend.max_deg'",
    ),
    "cli: bench --set of a bad value": (bench_args("--set", "constraints.bending.max_deg=100,abc"), "'abc' is not of type 'number'"),
    "cli: bench --set of a cell value out of range": (
        bench_args("--set", "cable.mass_per_m_kg=0.09,20"),
        "--set cable.mass_per_m_kg=20: ",
    ),
    "cli: bench --physics --set of a cable the replay cannot simulate": (
        bench_args("--physics", "--set", "balancer.tension_n=2", "--set", "cable.radius_m=0.002", "--set", "cable.mass_per_m_kg=0.2"),
        "--set balancer.tension_n=2 cable.radius_m=0.002 cable.mass_per_m_kg=0.2: ",
    ),
    "cli: bench --set of a cell string": (bench_args("--set", "tool.mesh=x.stl"), "--set: unknown key 'tool.mesh'"),
    "cli: bench --set of a mapping": (bench_args("--set", "constraints.bending.max_deg={}"), "'{}' is not a value"),
    "cli: bench --set without a value": (bench_args("--set", "constraints.bending.max_deg"), "is not KEY=VALUE"),
    "cli: bench --set of the seed": (bench_args("--set", "planner.seed=1,2"), "--set planner.seed: not set per sweep (use --seeds"),
    "cli: bench --set of a key twice": (
        bench_args("--set", "constraints.bending.max_deg=100", "--set", "constraints.bending.max_deg=120"),
        "--set: a key is set twice",
    ),
    "cli: bench --tasks matching nothing": (lambda tmp: ["bench", "--tasks", str(tmp / "none" / "*.yaml")], "matches no file"),
    "cli: bench --tasks with a bad task": (lambda tmp: ["bench", "--tasks", str(task_file(tmp, setv("pick_arm", "middle")))], "pick_arm"),
    "cli: bench --resume without results": (bench_args("--resume"), "--resume: no results file"),
    "cli: bench --seed-list garbage": (bench_args("--seed-list", "1,two"), "--seed-list: 'two' is not a seed"),
    "cli: bench --seed-list descending": (bench_args("--seed-list", "9-2"), "--seed-list: '9-2' is out of range"),
    "cli: bench --seed-list with --seeds": (bench_args("--seed-list", "1", "--seeds", "2"), "not allowed with argument"),
    "cli: tasks generate --n 0": (lambda tmp: ["tasks", "generate", "--n", "0", "--out", str(tmp / "t")], "--n: 0 is out of range"),
    "cli: tasks generate --out a file": (
        lambda tmp: ["tasks", "generate", "--out", str(input_file(tmp / "f.yaml", None, None, text="x"))],
        "is a file, not a directory",
    ),
    "cli: tasks generate --out under a file": (
        lambda tmp: ["tasks", "generate", "--out", str(input_file(tmp / "f", None, None, text="x") / "sub")],
        "cannot be made",
    ),
    "cli: cache info --stale": (lambda tmp: ["cache", "info", "--stale"], "--stale: only with clear"),
    # list-valued options: one way of splitting, no empty value or item, nothing given twice
    "cli: empty --goal": (plan_args("--goal", ""), "--goal: empty value"),
    "cli: blank --goal": (plan_args("--goal", "  "), "--goal: empty value"),
    "cli: --goal with an empty item": (plan_args("--goal", "5,,2"), "--goal: '5,,2' has an empty item"),
    "cli: --goal given twice": (plan_args("--goal", "5,2,5"), "--goal: '5' is given twice"),
    "cli: bench --seed-list empty": (bench_args("--seed-list", ""), "--seed-list: empty value"),
    "cli: bench --seed-list blank": (bench_args("--seed-list", " "), "--seed-list: empty value"),
    "cli: bench --seed-list overlapping": (bench_args("--seed-list", "0-3,2"), "--seed-list: 2 is given twice"),
    "cli: bench --planners empty": (bench_args("--planners", ""), "--planners: empty value"),
    "cli: bench --planners twice": (bench_args("--planners", "RRT,KPIECE1,RRT"), "--planners: 'RRT' is given twice"),
    "cli: bench --modes with an empty item": (bench_args("--modes", "proposed,"), "--modes: 'proposed,' has an empty item"),
    "cli: bench --modes twice": (bench_args("--modes", "proposed,proposed"), "--modes: 'proposed' is given twice"),
    "cli: bench --benchmarks twice": (bench_args("--benchmarks", "1 3 1"), "--benchmarks: '1' is given twice"),
    "cli: bench --set a value twice": (bench_args("--set", "constraints.bending.max_deg=100,100"), "is given twice"),
    "cli: bench --jobs -1": (bench_args("--jobs", "-1"), "--jobs: -1 is out of range"),
    "cli: bench from a broken runs.jsonl": (
        lambda tmp: ["bench", "--from-results", str(input_file(tmp / "runs.jsonl", None, None, text='{"meta": {}}\n[1]\n'))],
        "line 2 is not a tetherplan run",
    ),
    # plan files
    "plan: missing": (lambda tmp: ["check", str(tmp / "none.json")], "file not found"),
    "plan: a directory": (lambda tmp: ["check", str(tmp)], "is a directory"),
    "plan: not JSON": (check_plan(text="{not json"), "not a JSON plan file"),
    "plan: not UTF-8": (check_plan(raw=b'{"a": "\xff"}'), "not UTF-8 text"),
    "plan: a JSON list": (check_plan(text="[1, 2]"), "expected an object"),
    "plan: a limit under both names": (
        check_plan(setv("thresholds", "bending_max_deg", 120.0)),
        "thresholds: a format 2 plan names its limits accumulation_deg, bending_deg, bending_max_deg",
    ),
    "plan: format 9": (check_plan(setv("format_version", 9)), "format_version: 9 is not one of [1, 2, 3, 4]"),
    "plan: no segments": (check_plan(lambda d: d.pop("segments")), "'segments' is a required property"),
    "plan: five joints": (check_plan(lambda d: waypoint0(d).update(q_left=[0.0] * 5)), "q_left"),
    "plan: held without a grasp": (check_plan(lambda d: d["segments"][0].update(tcp_T_tool=None)), "tcp_T_tool"),
    "plan: Γ disagrees with its accumulators": (
        check_plan(lambda d: waypoint0(d).update(a_theta_deg=5.0)),
        "gamma_deg disagrees with a_theta_deg",
    ),
    "plan: unknown status": (check_plan(setv("status", "great")), "status: 'great' is not one of"),
    "plan: format 3 without a trajectory": (check_plan(setv("format_version", 3)), "segments.0: a format 3 plan holds a trajectory"),
    "plan: format 3 without limits": (check_plan(timed(lambda d: d.pop("limits"))), "limits: a format 3 plan must have it"),
    "plan: 11 joints in a sample": (check_plan(timed(lambda d: trajectory0(d).update(q=[[0.0] * 11]))), "trajectory.q: expected N x 12"),
    "plan: a sample that is not a number": (
        check_plan(timed(lambda d: trajectory0(d).update(t=["soon"]))),
        "trajectory.t: not an array of numbers",
    ),
    "plan: an infinite velocity": (
        check_plan(timed(lambda d: trajectory0(d).update(qd=[[float("inf")] * 12]))),
        "trajectory.qd: holds a number that is not finite",
    ),
    "plan: sample arrays of two lengths": (
        check_plan(timed(lambda d: trajectory0(d).update(t=[0.0, 0.008]))),
        "the sample arrays differ in length",
    ),
    "plan: negative speed scale": (check_plan(timed(lambda d: d["limits"].update(speed_scale=-1))), "limits"),
    "show: nothing to do": (lambda tmp: ["show", str(tmp / "p.json")], "show: nothing to do"),
    # exports
    "export: an untimed plan": (export(), "the plan has no trajectory (format 2)"),
    "export: a plan file that is missing": (
        lambda tmp: ["export", str(tmp / "none.json"), "--format", "csv", "--out", "x.csv"],
        "file not found",
    ),
    "export: unknown format": (export("excel"), "invalid choice: 'excel'"),
    "export: --arm with the mcap": (export("mcap", "--arm", "left"), "--arm: the mcap holds both arms"),
    "export: --out a directory": (lambda tmp: ["export", str(tmp), "--format", "csv", "--out", str(tmp)], "--out:"),
    "export: a plan without segments": (export(mutate=lambda d: d.update(segments=[], status="no_solution")), "no_solution"),
    # physics replays
    "simulate: a plan file that is missing": (lambda tmp: ["simulate", str(tmp / "none.json")], "file not found"),
    "simulate: an untimed plan": (
        lambda tmp: ["simulate", str(input_file(tmp / "in.json", PLAN, json.dumps, lambda d: None)), "--out", str(tmp / "m.json")],
        "the plan has no trajectory (format 2)",
    ),
    "simulate: --out a directory": (lambda tmp: ["simulate", str(tmp / "none.json"), "--out", str(tmp)], "--out:"),
    "scene: a tool mesh that is no mesh": (
        lambda tmp: plan_scene(setv("tool", "mesh", str(input_file(tmp / "tool.stl", None, None, text="solid nothing"))))(tmp),
        "tool.stl: not a readable STL mesh",
    ),
    "scene: a tool part that is no mesh": (
        lambda tmp: plan_scene(setv("tool", "collision_parts", [str(input_file(tmp / "part.obj", None, None, text="nonsense"))]))(tmp),
        "part.obj: ",
    ),
    "scene: a cable without mass": (plan_scene(setv("cable", "mass_per_m_kg", 0)), "cable.mass_per_m_kg"),
    "scene: negative bending stiffness": (plan_scene(setv("cable", "bending_stiffness_nm2", -1)), "cable.bending_stiffness_nm2"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, case):
    build, message = CASES[case]
    argv = build(tmp_path)
    out = tmp_path / "out.json"
    if argv[0] == "plan" and "--out" not in argv:
        argv += ["--out", str(out)]
    before = set(os.listdir(tmp_path))
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("tetherplan: error: "), err
    assert message in err[0], err[0]
    assert len(err[0]) < 600
    assert set(os.listdir(tmp_path)) == before, "an output file was written"


def test_the_suite_covers_every_category():
    kinds = {case.split(":")[0] for case in CASES}
    assert kinds == {"task", "scene", "cli", "plan", "show", "export", "simulate"} and len(CASES) >= 60


def test_cache_problems_are_recovered_from_with_a_warning(tmp_path, monkeypatch):
    import numpy as np

    from tetherplan.files.cache import cached_arrays

    blocker = tmp_path / "cache-is-a-file"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    with pytest.warns(UserWarning, match="cache not written"):
        data = cached_arrays("grasps", "k", lambda: {"x": np.arange(3)})
    np.testing.assert_array_equal(data["x"], np.arange(3))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "c"))
    cached_arrays("nodes", "k", lambda: {"x": np.arange(3)})
    (entry,) = (tmp_path / "c" / "tetherplan").glob("*/nodes/*.npz")
    entry.write_bytes(b"")
    with pytest.warns(UserWarning, match="corrupt cache entry"):
        again = cached_arrays("nodes", "k", lambda: {"x": np.arange(4)})
    assert len(again["x"]) == 4


def test_a_killed_writer_leaves_nothing_behind_the_next_write(tmp_path):
    import signal
    import subprocess
    import sys

    from tetherplan.files.disk import write_atomic

    target = tmp_path / "plan.json"
    # A writer that creates its temporary file, then is killed before the rename.
    code = (
        "import os, tempfile, time, sys; "
        f"fd, _ = tempfile.mkstemp(prefix='.plan.json.' + str(os.getpid()) + '.', suffix='.tmp', dir={str(tmp_path)!r}); "
        "print('ready', flush=True); time.sleep(60)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert len(list(tmp_path.glob(".plan.json.*.tmp"))) == 1
    write_atomic(target, "{}")
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]


def test_time_limit_is_honoured_with_many_handover_poses(tmp_path, capsys):
    rng = __import__("numpy").random.default_rng(0)
    data = json.loads(json.dumps(TASK))
    data["handovers"] = [
        {"xyz": [float(0.30 + 0.1 * rng.random()), float(-0.1 + 0.2 * rng.random()), 1.35], "rpy_deg": [0, 0, float(360 * rng.random())]}
        for _ in range(30)
    ]
    path = tmp_path / "many.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "p.json"
    main(["plan", "--task", str(path), "--time-limit", "2", "--out", str(out)])
    plan = json.loads(out.read_text())
    # What runs on past the limit is one stage that does not look at the clock: a search's shortcutting and dense
    # re-validation, or a finished leg's trajectories (2.02-2.03 s here with a cold cache; 2.25 s once in CI on a
    # host running ~1.7x slower than usual).
    assert plan["planning_time_s"] <= 2.4


def test_a_grasp_cache_holding_a_singular_grasp_is_rebuilt(cell, tmp_path, monkeypatch):
    import numpy as np

    from tetherplan.regrasp import grasps as G

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    first = G.load_grasps(cell)
    (entry,) = (tmp_path / "tetherplan").glob("*/grasps/*.npz")
    T = np.array([g.tcp_T_tool for g in first])
    T[3] = 0.0  # a valid npz whose grasp 3 is singular
    np.savez(entry, tcp_T_tool=T, width=np.array([g.width for g in first]))
    with pytest.warns(UserWarning, match="corrupt cache entry"):
        again = G.load_grasps(cell)
    np.testing.assert_allclose(again[3].tcp_T_tool, first[3].tcp_T_tool)
