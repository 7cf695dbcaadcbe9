"""The command line's parser, and ``main``: one line and exit code 2 for bad input, no traceback."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from typing import TYPE_CHECKING

from ..errors import TetherplanError
from .bench import run as run_bench
from .cache import run as run_cache
from .cell_check import run as run_cell_check
from .cell_check import run_scene
from .cell_init import run as run_cell_init
from .check import run as run_check
from .export import run as run_export
from .plan import run as run_plan
from .serve import run as run_serve
from .show import run as run_show
from .simulate import run as run_simulate
from .tasks import run as run_tasks

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    pass


class _Parser(argparse.ArgumentParser):
    """argparse with the project's error format: one line, exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"tetherplan: error: {message}", file=sys.stderr)
        sys.exit(2)


class DeprecatedAlias(argparse.Action):
    """``--scene``, the name ``--cell`` had before release 0.9: it still works, and says so."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, value: object, option: str | None = None) -> None:
        print(f"tetherplan: warning: {option} is deprecated: use --cell", file=sys.stderr)
        setattr(namespace, self.dest, value)


def _one_line_warning(message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
    print(f"tetherplan: warning: {message}", file=sys.stderr)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="tetherplan",
        description="Tethered-tool manipulation planning on dual-arm robots (a cell file: two UR3s by default, a Baxter, or your own).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    plan = sub.add_parser("plan", help="plan a tool re-posing task and write the plan file")
    source = plan.add_mutually_exclusive_group()
    source.add_argument("--goal", default=None, help="default goal pose number(s) in order, e.g. 3 or 5,2 (default 3)")
    source.add_argument("--task", help="a task YAML file instead of --goal")
    plan.add_argument(
        "--after",
        default=None,
        metavar="PLAN",
        help="start where this plan file ended: its last joints, its tool (held, if it ended holding it) and its cable's twist",
    )
    plan.add_argument("--cell", default=None, help="cell file (default: the task's, else config/cells/dual_ur3.yaml)")
    plan.add_argument("--scene", dest="cell", action=DeprecatedAlias, help=argparse.SUPPRESS)
    plan.add_argument("--unconstrained", action="store_true", help="the paper's original planner: no cable constraints")
    plan.add_argument("--planner", default=None, help="OMPL planner for every motion search (default: the task's, RRTConnect)")
    plan.add_argument(
        "--objective",
        choices=("shortest", "low_torque"),
        default=None,
        help="among the chains with the fewest key poses: random, or lowest wrist load (default: low_torque; unconstrained: shortest)",
    )
    plan.add_argument("--seed", type=int, default=None, help="random seed (default: the task's, 0)")
    plan.add_argument("--time-limit", type=float, default=None, help="planning time limit in seconds (default: the task's, 60)")
    plan.add_argument("--out", default="plan.json", help="plan file to write (default plan.json)")
    plan.add_argument(
        "--physics-check",
        action="store_true",
        help="replay each candidate in MuJoCo and plan again while the replay ends in an accident, or the cable touches the robot, "
        "wraps a link, rests on a stop or pulls past physics.max_tension_ratio, or anything touches the balancer's housing",
    )
    plan.add_argument("--html", default=None, help="also write a self-contained HTML animation")
    plan.add_argument("--plots", default=None, help="also write PNG plots (θ, Γ, torque) into this directory")
    plan.add_argument("--bent-fraction", type=float, default=0.75, help="cable drawn yellow above this fraction of θ_t (default 0.75)")
    plan.add_argument("--speed", type=float, default=1.0, help="playback speed of the animation, 1 = real time (default 1)")
    plan.set_defaults(func=run_plan)
    show = sub.add_parser("show", help="animate a plan as HTML and plot θ, Γ and torque (two plans: same axes)")
    show.add_argument("plans", nargs="+", help="one or more plan files")
    show.add_argument("--html", default=None, help="animation of the first plan")
    show.add_argument("--plots", default=None, help="directory for cable.png and torque.png")
    show.add_argument("--bent-fraction", type=float, default=0.75, help="cable drawn yellow above this fraction of θ_t")
    show.add_argument("--speed", type=float, default=1.0, help="playback speed of the animation, 1 = real time (default 1)")
    show.add_argument("--cell", default=None, help="cell file (default: the plan's own)")
    show.add_argument("--scene", dest="cell", action=DeprecatedAlias, help=argparse.SUPPRESS)
    show.set_defaults(func=run_show)
    check = sub.add_parser("check", help="re-verify a plan file independently of the planner")
    check.add_argument("plan")
    check.add_argument(
        "--after",
        default=None,
        metavar="PLAN",
        help="the plan this one continues (plan --after): it must start where that one ends, both recomputed from their joints",
    )
    check.add_argument("--cell", default=None, help="cell file (default: the plan's own)")
    check.add_argument("--scene", dest="cell", action=DeprecatedAlias, help=argparse.SUPPRESS)
    check.set_defaults(func=run_check)
    bench = sub.add_parser("bench", help="run a sweep of benchmarks or task files over seeds, modes, planners and thresholds (Dask)")
    bench.add_argument("--benchmarks", default=None, help="e.g. 1,3,5+2 (default: 1 2 3 4 5 5+2 1+3 4+3, unless --tasks is given)")
    bench.add_argument("--tasks", default=None, help="a glob of task files to sweep, e.g. 'mytasks/*.yaml' (quoted)")
    bench.add_argument(
        "--cell",
        default=None,
        help="plan in this cell file: its own numbered benchmarks (its poses), and --tasks files instead of their cell",
    )
    seeds = bench.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=int, default=None, help="seeds 0..N-1 (default 20; --quick 3)")
    seeds.add_argument("--seed-list", default=None, help="these seeds, e.g. 0,3,7 or 0-99 or 0-9,100")
    bench.add_argument("--quick", action="store_true", help="3 seeds (for CI)")
    bench.add_argument(
        "--modes",
        default="proposed,proposed-shortest,unconstrained",
        help="proposed (low_torque), proposed-shortest (the objective ablation), unconstrained (default: all three); "
        "proposed+physics: the proposed planner with every candidate replayed in MuJoCo (plan --physics-check)",
    )
    bench.add_argument("--planners", default=None, help="comma-separated OMPL planners, e.g. RRT,RRTConnect,KPIECE1 (default RRTConnect)")
    bench.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="a task-file key, or one of the cell's tool./balancer./cable. values, over a grid of values, "
        "e.g. constraints.bending.max_deg=100,120 or cable.mass_per_m_kg=0.05,0.2 (repeat for a product)",
    )
    bench.add_argument(
        "--scheduler", default=None, help="run on the Dask cluster of this scheduler, e.g. tcp://HOST:8786 (default: a local one)"
    )
    bench.add_argument("--jobs", type=int, default=0, help="worker processes of the local cluster (default: all cores)")
    bench.add_argument("--time-limit", type=float, default=60.0, help="per run, seconds")
    bench.add_argument("--out", default="results", help="directory for runs.jsonl, results.json, results.csv and ompl/*.log")
    bench.add_argument("--resume", action="store_true", help="run only the runs that --out's runs.jsonl does not hold yet")
    bench.add_argument("--no-progress", action="store_true")
    bench.add_argument("--plots", default=None, help="directory for table1.png and table2.png")
    bench.add_argument(
        "--from-results",
        default=None,
        help="no sweep: rebuild the tables, plots and report from an earlier results.json, runs.jsonl or sweep directory "
        "(finished or not), or several, comma-separated: a run a later one holds too is the later one's",
    )
    bench.add_argument("--physics", action="store_true", help="also replay every plan in MuJoCo (tetherplan simulate)")
    bench.add_argument("--report", default=None, help="markdown file whose bench section is rewritten (e.g. docs/results.md)")
    bench.set_defaults(func=run_bench)
    export = sub.add_parser("export", help="write a plan's trajectory as CSV, JointTrajectory JSON or URScript")
    export.add_argument("plan")
    export.add_argument(
        "--format",
        required=True,
        choices=("csv", "trajectory-json", "urscript", "mcap", "urdf"),
        help="csv: both arms; trajectory-json, urscript: per arm, the controller's joint names; mcap: a ROS 2 recording "
        "(joint states, tf, markers, trajectories, robot description); urdf: the composed cell",
    )
    export.add_argument("--out", required=True, help="file to write; per-arm formats for both arms add _left/_right to its name")
    export.add_argument(
        "--arm",
        choices=("left", "right", "both"),
        default=None,
        help="per-arm formats: one arm or both (default both); csv: one arm in its controller's names (default: both arms in one file)",
    )
    export.add_argument(
        "--names",
        choices=("controller", "cell"),
        default="controller",
        help="trajectory-json and a one-arm csv: each arm's joints as its controller names them (its own URDF's, default) or "
        "as the cell does (left_/right_ prefixed, for drivers run with a tf prefix)",
    )
    export.add_argument("--cell", default=None, help="urscript, mcap, urdf, trajectory-json: the cell file (default: the plan's own)")
    export.add_argument("--scene", dest="cell", action=DeprecatedAlias, help=argparse.SUPPRESS)
    export.set_defaults(func=run_export)
    simulate = sub.add_parser("simulate", help="replay a timed plan in MuJoCo with a real cable on the balancer")
    simulate.add_argument("plan")
    simulate.add_argument("--out", default="metrics.json", help="metrics JSON to write (default metrics.json)")
    simulate.add_argument("--plots", default=None, help="directory for physics.png (wrist load, contacts, wraps over time)")
    simulate.add_argument("--html", default=None, help="an HTML animation with the simulated cable")
    simulate.add_argument("--cell", default=None, help="cell file (default: the plan's own)")
    simulate.add_argument("--scene", dest="cell", action=DeprecatedAlias, help=argparse.SUPPRESS)
    simulate.set_defaults(func=run_simulate)
    cell = sub.add_parser("cell", help="a cell file: write a first one from an arm's URDF (init), or validate one (check)")
    cell_actions = cell.add_subparsers(dest="action", required=True, parser_class=_Parser)
    init = cell_actions.add_parser("init", help="write a first cell file, its poses file and SRDF from an arm's URDF")
    init.add_argument("--urdf", required=True, help="the arm's URDF (a file, or package://example-robot-data/...)")
    init.add_argument("--flange", required=True, help="the link the gripper hangs from (a Panda's panda_hand, a UR's tool0)")
    init.add_argument("--out", required=True, help="the cell file to write; NAME_poses.yaml and NAME.srdf are written beside it")
    init.add_argument("--second-urdf", default=None, help="the right arm's URDF, if it is another arm (with --second-flange)")
    init.add_argument("--second-flange", default=None, help="the right arm's flange link")
    init.add_argument("--spacing", type=float, default=0.7, help="metres between the two bases along y (default 0.7)")
    init.add_argument("--mount-height", type=float, default=0.8, help="the bases' height above the floor in metres (default 0.8)")
    init.add_argument("--ik", default="numeric", help="the arms' IK: numeric (default) or a UR model (ur5, ...) for UR arms")
    init.set_defaults(func=run_cell_init)
    check_cell = cell_actions.add_parser("check", help="validate a cell file and check its home configuration")
    check_cell.add_argument("--cell", default=None, help="cell file (default: config/cells/dual_ur3.yaml)")
    check_cell.set_defaults(func=run_cell_check)
    scene = sub.add_parser("scene", help="deprecated: use tetherplan cell check")
    scene.add_argument("--cell", default=None, help="cell file (default: config/cells/dual_ur3.yaml)")
    scene.add_argument("--scene", dest="cell", action=DeprecatedAlias, help=argparse.SUPPRESS)
    scene.set_defaults(func=run_scene)
    tasks = sub.add_parser("tasks", help="generate random tool re-posing tasks (task files)")
    tasks.add_argument("action", choices=("generate",))
    tasks.add_argument("--n", type=int, default=100, help="how many tasks (default 100)")
    tasks.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    tasks.add_argument("--out", default="tasks", help="directory for the task files (default tasks/)")
    tasks.add_argument("--cell", default=None, help="cell file (default: config/cells/dual_ur3.yaml)")
    tasks.add_argument("--scene", dest="cell", action=DeprecatedAlias, help=argparse.SUPPRESS)
    tasks.set_defaults(func=run_tasks)
    serve = sub.add_parser("serve", help="plan interactively in the browser: drag the start and goals, plan, play, compare, export")
    serve.add_argument("--cell", default=None, help="cell file (default: config/cells/dual_ur3.yaml)")
    serve.add_argument("--scene", dest="cell", action=DeprecatedAlias, help=argparse.SUPPRESS)
    serve.add_argument("--task", default=None, help="the task each new tab starts from (default: the cell's benchmark 3)")
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    serve.add_argument("--port", type=int, default=8080, help="port (default 8080; the next free one when taken; 0: any)")
    serve.set_defaults(func=run_serve)
    cache = sub.add_parser("cache", help="the on-disk database cache: what is in it, and clearing it")
    cache.add_argument("action", choices=("info", "clear"))
    cache.add_argument("--stale", action="store_true", help="clear: only the entries no current code reads")
    cache.set_defaults(func=run_cache)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's overflow notes would precede the one error line
        try:
            return args.func(args)
        except TetherplanError as exc:
            print(f"tetherplan: error: {exc}", file=sys.stderr)
            return exc.exit_code
        except KeyboardInterrupt:
            print("tetherplan: interrupted", file=sys.stderr)
            return 130
        except BrokenPipeError:  # e.g. `tetherplan plan | head`: the reader left, nothing is wrong
            sys.stdout = open(os.devnull, "w")
            return 0
