"""The ``tetherplan`` command line.

Exit codes: 0 a plan was written (whatever its label) or a check passed, 1 no plan was found
or a check disagrees, 2 bad input (one line on stderr, no traceback, no output file); the
error classes and their codes are listed in :mod:`tetherplan.errors`.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from .defaults import MAX_SEED
from .errors import ConfigError, TetherplanError

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    from .io.plan_file import Plan
    from .io.task_file import Task
    from .scene.workcell import WorkCell


def _goal_ids(text: str) -> list[int]:
    from .io.options import items, unique

    try:
        ids = [int(part) for part in items("--goal", text)]
    except ValueError:
        raise ConfigError(f"--goal: {text!r} is not a goal number or a comma-separated list of them") from None
    return unique("--goal", ids)


def _load_task(args: argparse.Namespace) -> Task:
    from .io.task_file import load_task, task_for_goals

    if args.task:
        return load_task(args.task, args.scene)
    return task_for_goals(_goal_ids(args.goal if args.goal is not None else "3"), args.scene)


def _positive(name: str, value: float | None, integer: bool = False) -> float | None:
    if value is not None and (value < 0 if integer else not value > 0):
        raise ConfigError(f"{name}: {value} is out of range (must be {'>= 0' if integer else '> 0'})")
    return value


def _print_summary(plan: Plan, out: Path | None) -> None:
    chain = " → ".join(plan.key_poses) if plan.key_poses else "(none)"
    th = plan.thresholds
    print(f"task {plan.task.get('name', '?')}  mode {plan.mode}  planner {plan.planner}  seed {plan.seed}")
    print(f"key poses   {chain}")
    print(
        f"result      {plan.symbol} {plan.status}   max θ {plan.max_theta():.1f}° (θ_t {th['bending_deg']:g}°)"
        f"   max Γ {plan.max_gamma():.1f}° (Γ_t {th['accumulation_deg']:g}°)"
        f"   max twist {plan.max_twist():.0f}° (limit {th.get('twist_deg', float('nan')):g}°)   planning {plan.planning_time_s:.2f} s"
    )
    if plan.timed:
        timing = plan.timing
        print(
            f"trajectory  {plan.duration_s:.2f} s to run at speed scale {plan.limits['speed_scale']:g}, every sample re-verified"
            f"   (parameterization {timing['parameterize_s']:.2f} s, re-verification {timing['reverify_s']:.2f} s)"
        )
    if out is not None:
        print(f"plan        {len(plan.segments)} segments, {plan.waypoints()} waypoints → {out}")
    if plan.failures:
        counts = ", ".join(f"{n}× {kind}" for kind, n in plan.failures.items())
        print(f"given up    {counts}")
    if plan.first_failure and plan.status == "no_solution":
        print(f"first       {plan.first_failure}")


def _print_wrist_load(cell: WorkCell, plan: Plan) -> None:
    from .analysis.wrist_torque import wrist_torques

    load = wrist_torques(cell, plan)
    arms = "   ".join(f"{a} {load.mean_nm[a]:.2f} N·m (cable {load.mean_cable_nm[a]:.2f})" for a in ("left", "right"))
    print(f"wrist load  mean while holding: {arms}   objective {plan.objective}")


def _cmd_plan(args: argparse.Namespace) -> int:
    from .io.plan_file import write_plan
    from .regrasp.planner import plan_task
    from .scene.workcell import WorkCell

    _positive("--time-limit", args.time_limit)
    _positive("--seed", args.seed, integer=True)
    if args.seed is not None and args.seed > MAX_SEED:
        raise ConfigError(f"--seed: {args.seed} is out of range (at most {MAX_SEED})")
    _check_bent_fraction(args.bent_fraction)
    _positive("--speed", args.speed)
    out = _output_file("--out", args.out)
    _output_file("--html", args.html)
    _output_dir("--plots", args.plots)
    task = _load_task(args)
    scene = args.scene or task.scene
    cell = WorkCell.from_file(scene)
    mode = "unconstrained" if args.unconstrained else "proposed"
    if args.physics_check:
        from .physics.check import plan_checked

        plan = plan_checked(cell, task, mode, args.seed, args.time_limit, args.planner, args.objective)
    else:
        plan = plan_task(task, mode, args.seed, args.time_limit, cell, args.planner, args.objective)
    write_plan(plan, out)
    _print_summary(plan, out)
    if plan.segments:
        _print_wrist_load(cell, plan)
    if plan.physics:
        _print_physics_check(plan.physics)
    if plan.status == "no_solution" or (plan.physics and not plan.physics["accepted"]):
        return 1
    _render(cell, [(plan.mode, plan)], args.html, args.plots, args.bent_fraction, args.speed)
    return 0


def _print_physics_check(physics: dict) -> None:
    for k, c in enumerate(physics["candidates"], 1):
        verdict = "accepted" if c["accepted"] else f"rejected: {c['rejected_for']}"
        print(f"physics {k:<3} seed {c['seed']}  {' → '.join(c['key_poses'])}: {verdict} (largest wrap {c['max_wrap_turns']:.2f} turns)")
    if not physics["accepted"]:
        print(f"physics     no candidate passed the replay ({len(physics['candidates'])} tried); the plan file holds the last")
    print(f"physics     replays took {physics['check_wall_s']:.1f} s")


def _check_bent_fraction(value: float) -> None:
    if not 0.0 < value <= 1.0:
        raise ConfigError(f"--bent-fraction: {value} is out of range (0, 1]")


def _render(cell: WorkCell, plans: list, html: str | None, plots: str | None, bent_fraction: float = 0.75, speed: float = 1.0) -> None:
    """The animation of the first plan and the plots of all of them, each written atomically."""
    if html:
        from .io.files import write_atomic
        from .viz.animation import animate

        animation = animate(cell, plans[0][1], bent_fraction=bent_fraction, speed=speed)
        write_atomic(Path(html), animation.html)
        print(f"animation   {animation.frames} frames, {animation.duration_s:.1f} s of playback → {html}")
    if plots:
        from .viz.plots import plot_plans

        for name in plot_plans(cell, plans, Path(plots)):
            print(f"plot        {Path(plots) / name}")


def _cmd_show(args: argparse.Namespace) -> int:
    from .io.plan_file import read_plan

    if not args.html and not args.plots:
        raise ConfigError("show: nothing to do; give --html FILE and/or --plots DIR")
    _check_bent_fraction(args.bent_fraction)
    _positive("--speed", args.speed)
    _output_file("--html", args.html)
    _output_dir("--plots", args.plots)
    plans = [read_plan(p) for p in args.plans]
    if any(not p.segments for p in plans):
        raise ConfigError("show: a plan without segments (no_solution) has nothing to show")
    labels = [f"{p.mode} ({Path(name).name})" for p, name in zip(plans, args.plans)]
    cell = _plan_cell(plans[0], args.scene, args.plans[0])
    first = plans[0].scene.get("digest") or cell.digest
    for plan, name in zip(plans[1:], args.plans[1:]):
        if (plan.scene.get("digest") or first) != first or not _cell_joints(plan, cell):
            raise ConfigError(
                f"{name}: made in another cell than {args.plans[0]} ({plan.scene.get('path')}); show plans of one cell together"
            )
    _render(cell, list(zip(labels, plans)), args.html, args.plots, args.bent_fraction, args.speed)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from .analysis.verify import check_report
    from .io.plan_file import read_plan

    plan = read_plan(args.plan)
    ok, lines = check_report(_plan_cell(plan, args.scene, args.plan), plan, args.plan)
    print("\n".join(lines))
    return 0 if ok else 1


def _cell_joints(plan: Plan, cell: WorkCell) -> bool:
    """The plan's joints are the cell's: by name, or (files without names) by count."""
    if plan.joint_names:
        return plan.joint_names == cell.robot.joint_names
    return not plan.segments or plan.segments[0].q.shape[1] == cell.robot.nq


def _plan_cell(plan: Plan, scene: str | None, plan_path: str) -> WorkCell:
    """The cell the plan was made in: ``--cell``, else the plan's recorded cell file, else the default.
    A cell of other joints is refused, and so is one whose files differ from the recorded digest —
    unless the recorded file is gone (a plan of release 0.8, whose config/scene.yaml is now
    config/cells/dual_ur3.yaml) and ``--cell`` names the one to use: then a warning."""
    from .scene.workcell import WorkCell

    recorded = plan.scene.get("path")
    gone = bool(recorded) and not Path(recorded).is_file()
    explicit = scene is not None
    if scene is None and recorded and not gone:
        scene = recorded
    cell = WorkCell.from_file(scene)
    if not _cell_joints(plan, cell):
        count = len(plan.joint_names) or plan.segments[0].q.shape[1]
        first = f" ({plan.joint_names[0]} …)" if plan.joint_names else ""
        raise ConfigError(
            f"{plan_path}: made for {count} joints{first}; the cell {cell.scene.source} has "
            f"{cell.robot.nq} ({cell.robot.joint_names[0]} …): give the plan's cell with --cell"
        )
    digest = plan.scene.get("digest")
    if digest and digest != cell.digest:
        if gone and explicit:
            print(
                f"warning: {plan_path}: made in {recorded}, which no longer exists; using {cell.scene.source} (its joints match)",
                file=sys.stderr,
            )
            return cell
        advice = "it no longer exists: give the cell file to use with --cell" if gone else "give the plan's cell with --cell"
        raise ConfigError(
            f"{plan_path}: made in the cell with digest {digest} ({recorded}), but {cell.scene.source} has digest {cell.digest}; {advice}"
        )
    return cell


def _cmd_export(args: argparse.Namespace) -> int:
    from .io.export import ARMS, PER_ARM, check_ur_arm, export
    from .io.files import write_atomic
    from .io.plan_file import read_plan

    out = _output_file("--out", args.out)
    if args.format == "csv" and args.arm not in (None, "both"):
        raise ConfigError("--arm: a CSV holds both arms; leave --arm out")
    plan = read_plan(args.plan)
    arms = [None] if args.format not in PER_ARM else (list(ARMS) if args.arm in (None, "both") else [args.arm])
    if args.format == "urscript":
        cell = _plan_cell(plan, args.scene, args.plan)
        for arm in arms:
            check_ur_arm(cell, arm)
    texts = [(arm, export(plan, args.format, arm, Path(args.plan).name)) for arm in arms]  # all made before any is written
    for arm, text in texts:
        path = out if arm is None or len(arms) == 1 else out.with_name(f"{out.stem}_{arm}{out.suffix}")
        write_atomic(path, text)
        print(f"wrote {path} ({args.format}{'' if arm is None else ', ' + arm + ' arm'}, {plan.duration_s:.2f} s)")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    import json

    from .io.files import write_atomic
    from .io.plan_file import read_plan
    from .physics.metrics import report_lines, summary
    from .physics.replay import simulate

    out = _output_file("--out", args.out)
    _output_dir("--plots", args.plots)
    _output_file("--html", args.html)
    plan = read_plan(args.plan)
    cell = _plan_cell(plan, args.scene, args.plan)
    record = simulate(cell, plan)
    metrics = summary(cell, plan, record)
    write_atomic(out, json.dumps(metrics, indent=1))
    print("\n".join([*report_lines(metrics), f"metrics     → {out}"]))
    if args.plots:
        from .physics.metrics import static_on
        from .viz.plots import plot_physics

        path = Path(args.plots) / "physics.png"
        plot_physics(record, static_on(cell, plan, record.t), path)
        print(f"plot        {path}")
    if args.html:
        from .viz.animation import animate

        animation = animate(cell, plan, cable=(record.t, record.nodes))
        write_atomic(Path(args.html), animation.html)
        print(f"animation   {animation.frames} frames, the simulated cable → {args.html}")
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from .serve.app import serve

    return serve(args.scene, args.task, args.host, args.port)


def _cmd_cache(args: argparse.Namespace) -> int:
    from .io.cache import CAP_VARIABLE, cache_dir, cap_bytes, clear, code_digest, entries

    if args.stale and args.action != "clear":
        raise ConfigError("--stale: only with clear")
    if args.action == "clear":
        count, size = clear(stale=args.stale)
        print(f"removed {count} {'stale ' if args.stale else ''}entries ({size / 1e6:.1f} MB) from {cache_dir()}")
        return 0
    found = entries()
    print(f"cache       {cache_dir()}: {len(found)} entries, {sum(e.size for e in found) / 1e6:.1f} MB "
          f"(cap {cap_bytes() / 1e6:.0f} MB, {CAP_VARIABLE})")  # fmt: skip
    for code in sorted({e.code for e in found}):
        mine = [e for e in found if e.code == code]
        state = "current" if code == code_digest() else "stale"
        print(f"  {code or '(release 0.8 and before)':<24} {len(mine):>6} entries {sum(e.size for e in mine) / 1e6:8.1f} MB  {state}")
    return 0


def _cmd_tasks(args: argparse.Namespace) -> int:
    import yaml

    from .io.files import write_atomic
    from .regrasp.generate import generate_tasks
    from .scene.workcell import WorkCell

    _positive("--seed", args.seed, integer=True)
    if not 1 <= args.n <= 100_000:
        raise ConfigError(f"--n: {args.n} is out of range (1 to 100000 tasks)")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} is a file, not a directory")
    if out.is_dir() and any(out.glob("*.yaml")):
        raise ConfigError(f"--out: {out} already holds task files; give an empty or new directory")
    scene = Path(args.scene).resolve() if args.scene else None
    tasks = generate_tasks(WorkCell.from_file(scene), args.n, args.seed)
    texts = [yaml.safe_dump({**t, **({"scene": str(scene)} if scene else {})}, sort_keys=False, default_flow_style=None) for t in tasks]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out: {out} cannot be made ({exc.strerror})") from None
    for task, text in zip(tasks, texts):
        write_atomic(out / f"{task['name']}.yaml", text)
    print(f"wrote {len(tasks)} tasks (seed {args.seed}) → {out}/")
    return 0


def _cmd_scene(args: argparse.Namespace) -> int:
    from .scene.collision import CollisionQuery
    from .scene.workcell import WorkCell

    cell = WorkCell.from_file(args.scene)
    robot, scene = cell.robot, cell.scene
    for arm, config in scene.arms.items():
        tcp = robot.tcp_pose(robot.q_home, arm)[:3, 3]
        print(
            f"{arm:<6} {len(config.joints)} joints ({config.joints[0]} … {config.joints[-1]}), IK {config.ik}, home TCP at {[round(float(v), 3) for v in tcp]} m"
        )
    srdf = scene.srdf or "sampled (no robot.srdf)"
    print(
        f"bodies {len(set(cell.collision.body.values()))} ({len(scene.obstacles)} obstacles), {len(cell.collision.disabled)} pairs disabled ({srdf})"
    )
    hits = cell.prepare(CollisionQuery(cable=False)).touching(robot.q_home)
    if hits:
        print(f"{scene.source}: valid; home configuration IN COLLISION: {', '.join(f'{a} with {b}' for a, b in hits)}")
        return 1
    print(f"{scene.source}: valid; home configuration collision-free")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .analysis import runner

    rows, meta, out = _bench_from(args.from_results) if args.from_results else (*_bench_run(args), Path(args.out))
    _print_bench_tables(rows, meta)
    if out is not None:
        for path in runner.write_results(rows, out, meta):
            print(f"wrote {path}")
    planned = [r for r in rows if r["status"] != "error"]
    if args.plots:
        from .viz.plots import plot_table1, plot_table2

        for name, plot in (("table1.png", plot_table1), ("table2.png", plot_table2)):
            plot(planned, Path(args.plots) / name)
            print(f"wrote {Path(args.plots) / name}")
    if args.report:
        _bench_report(args, planned, meta)
    return 0


def _print_bench_tables(rows: list[dict], meta: dict) -> None:
    """Tables 1 and 2 (and the planner and physics tables when the sweep has them) of the planned
    runs; the runs that raised and those a dead worker handed on, counted."""
    from .analysis import report

    planners, physics = meta["planners"], meta.get("physics", False)
    planned = [r for r in rows if r["status"] != "error"]
    print(
        f"Table 1 analogue ({planners[0]}): {meta['seeds']} seeds per benchmark and mode (○ success, × bending, * entanglement, ⊗ none in time)"
    )
    print(report.table1(planned))
    print()
    print("Table 2 analogue: cable torque at the wrist flange while holding the tool")
    print(report.table2(planned))
    print()
    print(report.ratio_summary(planned))
    if len(planners) > 1:
        print()
        print("Planner comparison (proposed mode): share of held-tool transfers by how they were found")
        print(report.planner_table(planned))
    disagree = [r for r in planned if not r["check_agrees"]]
    print(f"check agrees with the planner's label on {len(planned) - len(disagree)} of {len(planned)} plans")
    if physics:
        print()
        print("Physics replay (MuJoCo): wrist load, cable-robot contact, wraps")
        print(report.physics_table(planned))
    errors = [r for r in rows if r["status"] == "error"]
    if errors:
        first = errors[0]
        print(
            f"{len(errors)} of {len(rows)} runs raised (status error), first {first['benchmark']} {first['mode']} seed {first['seed']}: {first['error']}"
        )
    retried = [r for r in rows if r.get("retries")]
    if retried:
        print(f"{len(retried)} runs were run again after their worker died ({sum(r['retries'] for r in retried)} retries)")


def _bench_report(args: argparse.Namespace, rows: list[dict], meta: dict) -> None:
    from .analysis import report
    from .analysis.sweep import is_cell_key

    command = "`, resumed by `".join(meta.get("commands") or [meta.get("command", "tetherplan bench")])
    if args.from_results:
        command += f"`, tables regenerated by `tetherplan bench --from-results {args.from_results}"
    cell = meta.get("cell")
    suffix = f"-{Path(cell).stem}" if cell else ""  # another cell's sections go beside the dual UR3's
    grid = "-grid" if any(is_cell_key(k) for r in rows for k in r.get("overrides") or {}) else ""  # other cables: beside
    if len(meta["planners"]) > 1:  # a planner comparison has a section of its own
        report.update_marked(Path(args.report), report.planner_markdown(rows, meta, command), "planners" + suffix)
    elif meta.get("physics", False):  # so does a physics sweep
        report.update_marked(Path(args.report), report.physics_markdown(rows, meta, command), "physics" + grid + suffix)
    else:
        report.update_marked(Path(args.report), report.markdown_report(rows, meta, command, with_paper=not cell), "bench" + grid + suffix)
    print(f"updated {args.report}")


def _bench_sweep(args: argparse.Namespace) -> tuple[list, dict]:
    """The sweep the arguments ask for, every part checked, and what it runs with."""
    from .analysis import runner, sweep
    from .io.options import items

    planners = runner.parse_planners(args.planners)
    modes = items("--modes", args.modes)
    unknown = [m for m in modes if m not in runner.VARIANTS]
    if unknown:
        raise ConfigError(f"--modes: unknown mode {unknown[0]!r}; known: {', '.join(runner.VARIANTS)}")
    _positive("--time-limit", args.time_limit)
    if args.seed_list is not None:
        seeds = sweep.parse_seed_list(args.seed_list)
    else:
        seeds = list(range(args.seeds if args.seeds is not None else runner.QUICK_SEEDS if args.quick else 20))
        if not seeds:
            raise ConfigError(f"--seeds: {args.seeds} is out of range (must be >= 1)")
    if args.jobs < 0:
        raise ConfigError(f"--jobs: {args.jobs} is out of range (must be >= 0, 0: all cores)")
    tasks = sweep.builtin_tasks(runner.parse_benchmarks(args.benchmarks), args.cell) if args.benchmarks or not args.tasks else []
    tasks += sweep.file_tasks(args.tasks, args.cell) if args.tasks else []
    sweep.check_labels(tasks)
    runs = sweep.expand(tasks, planners, modes, seeds, sweep.parse_grid(args.set), args.time_limit, args.physics)
    meta = runner.bench_meta(len(seeds), args.time_limit, args.jobs)
    meta.update(
        planners=planners,
        modes=modes,
        physics=args.physics or runner.PHYSICS_CHECKED in modes,
        tasks=[t.label for t in tasks],
        grid=args.set,
        runs=len(runs),
        **({"cell": str(args.cell)} if args.cell else {}),
    )
    meta["command"] = "tetherplan bench " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["bench"] else "tetherplan bench"
    return runs, meta


def _bench_run(args: argparse.Namespace) -> tuple[list[dict], dict]:
    """Run the sweep the arguments ask for (the runs not in the results file yet, with --resume):
    its rows, read back from the results file, and what it ran on."""
    from .analysis import sweep

    runs, meta = _bench_sweep(args)
    results = sweep.ResultsFile(_output_dir("--out", args.out) / sweep.RESULTS)
    if args.resume and not results.path.is_file():
        raise ConfigError(f"--resume: no results file {results.path} to resume")
    done = results.read(repair=True)[0] if args.resume else {}
    # a run that raised is run again: its error may have been the machine's, not the run's
    todo = [r for r in runs if r.key not in done or done[r.key]["status"] == "error"]
    if args.resume:
        print(f"resuming: {len(runs) - len(todo)} of {len(runs)} runs are in {results.path}")
    if todo:
        _run_on_cluster(args, todo, len(runs) - len(todo), results, meta)
    finished = results.read()[0]
    return [finished[r.key] for r in runs], meta


def _run_on_cluster(args: argparse.Namespace, todo: list, done: int, results: object, meta: dict) -> None:
    import time

    from .analysis import cluster

    if args.scheduler and args.jobs:
        warnings.warn("--jobs: ignored with --scheduler (the cluster's workers run the sweep)", stacklevel=1)
    with cluster.connect(args.scheduler, args.jobs or os.cpu_count() or 1) as client:
        workers = len(client.scheduler_info(n_workers=-1)["workers"])
        meta.update(jobs=workers, cluster=args.scheduler or "local")
        link = cluster.dashboard(client)
        print(
            f"dask cluster {args.scheduler or '(local)'}: {workers} workers; dashboard {link or 'not served (bokeh is not installed there)'}"
        )
        t0 = time.perf_counter()
        with cluster.prepared(client, todo):
            meta["database_build_s"] = time.perf_counter() - t0
            print(f"grasp and key-pose databases ready on every worker in {meta['database_build_s']:.1f} s (not counted in planning times)")
            results.start(meta, args.resume)
            t0 = time.perf_counter()
            try:
                cluster.run_all(client, todo, results.append, not args.no_progress, done)
            except (KeyboardInterrupt, ConfigError):
                count = len(results.read()[0])
                print(f"tetherplan: {count} finished runs are in {results.path}; the same command with --resume goes on", file=sys.stderr)
                raise
            meta["sweep_wall_s"] = time.perf_counter() - t0
            print(f"{len(todo)} runs in {meta['sweep_wall_s']:.1f} s on {workers} workers")


def _bench_from(path: str) -> tuple[list[dict], dict, Path | None]:
    """The rows and meta of an earlier sweep: its results.json (nothing is rewritten), or its
    runs.jsonl or directory, finished or not (results.json, .csv and the OMPL logs are rebuilt there)."""
    import json

    from .analysis import sweep
    from .io.schema import read_text

    source = Path(path)
    if source.is_dir():
        source = source / (sweep.RESULTS if (source / sweep.RESULTS).is_file() else "results.json")
    if source.suffix == ".jsonl":
        rows, meta = sweep.ResultsFile(source).read()
        if not meta:
            raise ConfigError(f"{source}: not a tetherplan runs.jsonl (no sweep record)")
        return sweep.sort_rows(list(rows.values()), meta.get("planners")), meta, source.parent
    try:
        data = json.loads(read_text(source, "results file", 2_000_000_000))
        rows, meta = data["runs"], data["meta"]
        meta.setdefault("planners", list(dict.fromkeys(r["planner"] for r in rows)))
        meta.setdefault("physics", any("phys_contact_s" in r for r in rows))
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ConfigError(f"{source}: not a tetherplan results.json ({type(exc).__name__}: {exc})") from None
    return rows, meta, None


class _Parser(argparse.ArgumentParser):
    """argparse with the project's error format: one line, exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"tetherplan: error: {message}", file=sys.stderr)
        sys.exit(2)


def _output_path(name: str, value: str | None) -> Path | None:
    if value is None:
        return None
    if not value.strip():
        raise ConfigError(f"{name}: an empty path")
    return Path(value)


def _output_file(name: str, value: str | None) -> Path | None:
    """An output file argument, refused before any work when it cannot be written."""
    path = _output_path(name, value)
    if path is None:
        return None
    if path.is_dir():
        raise ConfigError(f"{name}: {path} is a directory, not a file")
    parent = next((p for p in (path.parent, *path.parent.parents) if p.exists()), Path("."))
    try:
        if not parent.is_dir():
            raise OSError(f"{parent} is not a directory")
        with tempfile.TemporaryFile(dir=parent):  # the probe: can a file be made there at all?
            pass
    except OSError as exc:
        raise ConfigError(f"{name}: cannot write in {parent} ({getattr(exc, 'strerror', None) or exc})") from None
    return path


def _output_dir(name: str, value: str | None) -> Path | None:
    path = _output_path(name, value)
    if path is not None and path.exists() and not path.is_dir():
        raise ConfigError(f"{name}: {path} is a file, not a directory")
    return path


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
        "--cell", "--scene", dest="scene", default=None, help="cell file (default: the task's, else config/cells/dual_ur3.yaml)"
    )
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
    plan.set_defaults(func=_cmd_plan)
    show = sub.add_parser("show", help="animate a plan as HTML and plot θ, Γ and torque (two plans: same axes)")
    show.add_argument("plans", nargs="+", help="one or more plan files")
    show.add_argument("--html", default=None, help="animation of the first plan")
    show.add_argument("--plots", default=None, help="directory for cable.png and torque.png")
    show.add_argument("--bent-fraction", type=float, default=0.75, help="cable drawn yellow above this fraction of θ_t")
    show.add_argument("--speed", type=float, default=1.0, help="playback speed of the animation, 1 = real time (default 1)")
    show.add_argument("--cell", "--scene", dest="scene", default=None, help="cell file (default: the plan's own)")
    show.set_defaults(func=_cmd_show)
    check = sub.add_parser("check", help="re-verify a plan file independently of the planner")
    check.add_argument("plan")
    check.add_argument("--cell", "--scene", dest="scene", default=None, help="cell file (default: the plan's own)")
    check.set_defaults(func=_cmd_check)
    bench = sub.add_parser("bench", help="run a sweep of benchmarks or task files over seeds, modes, planners and thresholds (Dask)")
    bench.add_argument("--benchmarks", default=None, help="e.g. 1,3,5+2 (default: 1 2 3 4 5 5+2 1+3 4+3, unless --tasks is given)")
    bench.add_argument("--tasks", default=None, help="a glob of task files to sweep, e.g. 'mytasks/*.yaml' (quoted)")
    bench.add_argument(
        "--cell",
        default=None,
        help="plan in this cell file: its own numbered benchmarks (its poses), and --tasks files instead of their scene",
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
        help="no sweep: rebuild the tables, plots and report from an earlier results.json, runs.jsonl or sweep directory (finished or not)",
    )
    bench.add_argument("--physics", action="store_true", help="also replay every plan in MuJoCo (tetherplan simulate)")
    bench.add_argument("--report", default=None, help="markdown file whose bench section is rewritten (e.g. docs/results.md)")
    bench.set_defaults(func=_cmd_bench)
    export = sub.add_parser("export", help="write a plan's trajectory as CSV, JointTrajectory JSON or URScript")
    export.add_argument("plan")
    export.add_argument("--format", required=True, choices=("csv", "trajectory-json", "urscript"))
    export.add_argument("--out", required=True, help="file to write; per-arm formats for both arms add _left/_right to its name")
    export.add_argument("--arm", choices=("left", "right", "both"), default=None, help="per-arm formats: one arm or both (default both)")
    export.add_argument("--cell", "--scene", dest="scene", default=None, help="urscript: the cell file (default: the plan's own)")
    export.set_defaults(func=_cmd_export)
    simulate = sub.add_parser("simulate", help="replay a timed plan in MuJoCo with a real cable on the balancer")
    simulate.add_argument("plan")
    simulate.add_argument("--out", default="metrics.json", help="metrics JSON to write (default metrics.json)")
    simulate.add_argument("--plots", default=None, help="directory for physics.png (wrist load, contacts, wraps over time)")
    simulate.add_argument("--html", default=None, help="an HTML animation with the simulated cable")
    simulate.add_argument("--cell", "--scene", dest="scene", default=None, help="cell file (default: the plan's own)")
    simulate.set_defaults(func=_cmd_simulate)
    scene = sub.add_parser("scene", help="validate a scene file and check the home configuration")
    scene.add_argument("--cell", "--scene", dest="scene", default=None, help="cell file (default: config/cells/dual_ur3.yaml)")
    scene.set_defaults(func=_cmd_scene)
    tasks = sub.add_parser("tasks", help="generate random tool re-posing tasks (task files)")
    tasks.add_argument("action", choices=("generate",))
    tasks.add_argument("--n", type=int, default=100, help="how many tasks (default 100)")
    tasks.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    tasks.add_argument("--out", default="tasks", help="directory for the task files (default tasks/)")
    tasks.add_argument("--cell", "--scene", dest="scene", default=None, help="cell file (default: config/cells/dual_ur3.yaml)")
    tasks.set_defaults(func=_cmd_tasks)
    serve = sub.add_parser("serve", help="plan interactively in the browser: drag the start and goals, plan, play, compare, export")
    serve.add_argument("--cell", "--scene", dest="scene", default=None, help="cell file (default: config/cells/dual_ur3.yaml)")
    serve.add_argument("--task", default=None, help="the task each new tab starts from (default: the cell's benchmark 3)")
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    serve.add_argument("--port", type=int, default=8080, help="port (default 8080; the next free one when taken; 0: any)")
    serve.set_defaults(func=_cmd_serve)
    cache = sub.add_parser("cache", help="the on-disk database cache: what is in it, and clearing it")
    cache.add_argument("action", choices=("info", "clear"))
    cache.add_argument("--stale", action="store_true", help="clear: only the entries no current code reads")
    cache.set_defaults(func=_cmd_cache)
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


if __name__ == "__main__":
    sys.exit(main())
