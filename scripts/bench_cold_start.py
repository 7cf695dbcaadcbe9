"""Cold start: the first `tetherplan plan --goal 3` of a fresh install, databases included.

Each cold run gets an empty cache directory (``XDG_CACHE_HOME``), so the grasp and key-pose
databases are built inside the timed command; the warm run repeats the command on the cache the
cold run left (the same work minus the databases).  With ``--baseline EXE`` another install's
``tetherplan`` (say, the previous release's) runs alternately with this one, so both see the same
machine load.

    python scripts/bench_cold_start.py --runs 10 --report docs/performance.md
    python scripts/bench_cold_start.py --baseline /tmp/old/.venv/bin/tetherplan
    python scripts/bench_cold_start.py --ik numeric --runs 3
    python scripts/bench_cold_start.py --cell config/cells/baxter.yaml --target 5 --baseline /tmp/old/.venv/bin/tetherplan \
        --baseline-cell /tmp/old/config/cells/baxter.yaml

``--ik numeric`` times the same cell with both arms on the numeric IK solver (the cell file's
``robot.arms.<arm>.ik``) instead of the closed form: what a cell of arms without one pays for its
databases.  ``--cell FILE`` times another cell's ``--goal`` (``--cell config/cells/baxter.yaml``:
Baxter's 7-joint arms on the numeric solver), its target ``--target`` seconds.

prints each install's cold and warm wall times (median, range) and ``import tetherplan``, the
cold median against the 3 s target, and the ratio against the warm run (and the baseline).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from tetherplan.bench.report import update_marked
from tetherplan.cell.config import DEFAULT_CELL
from tetherplan.defaults import IK_SOLVERS

TARGET_S = 3.0


def _timed(command: list[str], cache: Path) -> float:
    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
    start = time.perf_counter()
    done = subprocess.run(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode:
        last = (done.stderr.strip().splitlines() or ["(no output)"])[-1]
        sys.exit(f"bench_cold_start: error: {' '.join(command)} exited {done.returncode}: {last}")
    return elapsed


def cell_with_ik(solver: str, folder: Path) -> Path:
    """The default cell with both arms on ``solver``, its relative paths made absolute."""
    data = yaml.safe_load(DEFAULT_CELL.read_text())
    data["robot"]["srdf"] = str((DEFAULT_CELL.parent / data["robot"]["srdf"]).resolve())
    for arm in data["robot"]["arms"].values():
        arm["ik"] = solver
    path = folder / "cell.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def measure(exe: Path, goal: str, ik: str | None, cell: Path | None) -> dict[str, float]:
    """One cold run, one warm run after it, one import, each in a new process."""
    work = Path(tempfile.mkdtemp(prefix="tetherplan-cold-"))
    try:
        plan = [str(exe), "plan", "--goal", goal, "--out", str(work / "plan.json")]
        cell = cell_with_ik(ik, work) if ik else cell
        plan += ["--scene", str(cell)] if cell else []
        cold = _timed(plan, work / "cache")
        warm = _timed(plan, work / "cache")
        imported = _timed([str(exe.parent / "python"), "-c", "import tetherplan"], work / "cache")
        return {"cold": cold, "warm": warm, "import": imported}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _summary(values: list[float]) -> str:
    return f"{statistics.median(values):.2f} ({min(values):.2f}–{max(values):.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--goal", default="3")
    parser.add_argument("--exe", default=None, help="the tetherplan executable to time (default: the one beside this Python)")
    parser.add_argument("--baseline", default=None, help="another install's tetherplan, run alternately")
    parser.add_argument("--baseline-label", default="baseline", help="its name in the table, e.g. 'release 0.7.0'")
    parser.add_argument("--report", default=None, help="markdown file whose cold-start section is rewritten")
    parser.add_argument("--ik", choices=IK_SOLVERS, default=None, help="both arms on this IK solver (default: the cell file's)")
    parser.add_argument("--cell", type=Path, default=None, help="another cell file (default: the dual UR3)")
    parser.add_argument("--target", type=float, default=TARGET_S, help=f"cold target in seconds (default {TARGET_S:g})")
    parser.add_argument(
        "--baseline-cell", type=Path, default=None, help="with --cell and --baseline: the baseline's own file of that cell (its schema)"
    )
    args = parser.parse_args()
    if args.cell and args.ik:
        sys.exit("bench_cold_start: error: --cell times a cell as its file gives it; leave out --ik")
    if args.cell and args.baseline and not args.baseline_cell:
        sys.exit("bench_cold_start: error: --cell with --baseline: give --baseline-cell, the baseline's own file of the cell")
    if args.baseline_cell and not (args.cell and args.baseline):
        sys.exit("bench_cold_start: error: --baseline-cell goes with --cell and --baseline")
    for flag, path in (("--cell", args.cell), ("--baseline-cell", args.baseline_cell)):
        if path and not path.is_file():
            sys.exit(f"bench_cold_start: error: {flag}: {path} is not a file")
    if args.ik and args.baseline:
        sys.exit("bench_cold_start: error: --ik and --baseline: an earlier install's scene schema may not know robot.ik")
    if args.runs < 1:
        sys.exit("bench_cold_start: error: --runs must be at least 1")
    target = args.target
    exe = Path(args.exe or Path(sys.executable).parent / "tetherplan")
    installs = {"this install": exe} | ({args.baseline_label: Path(args.baseline)} if args.baseline else {})
    if args.baseline and args.baseline_label == "this install":
        sys.exit("bench_cold_start: error: --baseline-label must differ from 'this install'")
    for name, path in installs.items():
        for needed in (path, path.parent / "python"):
            if not needed.is_file():
                sys.exit(f"bench_cold_start: error: {name}: no {needed} (give a virtual environment's bin/tetherplan)")
    cells = {"this install": args.cell} | ({args.baseline_label: args.baseline_cell or args.cell} if args.baseline else {})
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in installs}
    for _ in range(args.runs):
        for name, path in installs.items():
            runs[name].append(measure(path, args.goal, args.ik, cells[name]))
    table = [
        f"| install | cold `tetherplan plan --goal {args.goal}` s | warm s | `import tetherplan` s | cold ≤ {target:g} s |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name, rs in runs.items():
        cold = [r["cold"] for r in rs]
        within = sum(c <= target for c in cold)
        table.append(
            f"| {name} | {_summary(cold)} | {_summary([r['warm'] for r in rs])} | {_summary([r['import'] for r in rs])} | {within} of {len(cold)} |"
        )
    cold = statistics.median(r["cold"] for r in runs["this install"])
    ratios = [f"cold / warm {cold / statistics.median(r['warm'] for r in runs['this install']):.2f}"]
    if args.baseline:
        base = statistics.median(r["cold"] for r in runs[args.baseline_label])
        ratios.append(f"this install / {args.baseline_label} (cold) {cold / base:.2f}")
    verdict = "met" if cold <= target and all(r["cold"] <= target for r in runs["this install"]) else "missed"
    head = (
        f"Median (range) wall time of {args.runs} runs, each cold run with an empty cache, on {os.cpu_count()} cores"
        f" (`python scripts/bench_cold_start.py --runs {args.runs}{' --baseline EXE' if args.baseline else ''}"
        f"{f' --baseline-label {args.baseline_label!r}' if args.baseline and args.baseline_label != 'baseline' else ''}{f' --ik {args.ik}' if args.ik else ''}"
        f"{f' --cell {args.cell} --target {target:g}' if args.cell else ''}{' --baseline-cell FILE' if args.baseline_cell else ''}`):"
    )
    foot = f"{'; '.join(ratios)}. Every cold run ≤ {target:g} s: {verdict}."
    print("\n".join([head, "", *table, "", foot]))
    if args.report:
        tag = f"cold-start-{args.ik}" if args.ik else f"cold-start-{args.cell.stem}" if args.cell else "cold-start"
        tag += "-baseline" if args.baseline and args.cell else ""
        update_marked(Path(args.report), "\n".join([head, "", *table, "", foot, ""]), tag)


if __name__ == "__main__":
    main()
