"""The cost of the engine: one sweep on the default local cluster, then on a cluster of a
``dask scheduler`` and W ``dask worker`` processes on this machine (started here), same seeds,
same workers; their wall times side by side, and whether they planned the same plans.

  local     tetherplan bench ... --jobs W               (LocalCluster: scheduler in the process)
  cluster   tetherplan bench ... --scheduler tcp://...  (scheduler and workers of their own)
  baseline  the same sweep by another interpreter's tetherplan (--baseline-python), e.g. the
            spawn pool of a version before Dask

Wall time is the whole command (for the external cluster, once its workers have joined); "sweep" is from the first submitted run to the last row; "Σ run"
the runs' own wall times on their workers, so Σ run / (W × sweep) is the share of the workers'
time spent running (what the engine and the last runs' tail leave idle is the rest).

    python scripts/bench_dask_overhead.py                      # the full sweep: 8 benchmarks x 20 seeds x 3 modes
    python scripts/bench_dask_overhead.py --quick --benchmarks 1
    python scripts/bench_dask_overhead.py --report docs/results.md [--baseline-python /other/venv/bin/python]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tetherplan.bench.report import update_marked

DASK = Path(sys.executable).parent / "dask"


def sweep_args(args) -> list[str]:
    out = ["--quick"] if args.quick else ["--seeds", str(args.seeds)]
    if args.benchmarks:
        out += ["--benchmarks", args.benchmarks]
    if args.modes:
        out += ["--modes", args.modes]
    return [*out, "--no-progress"]


def timed_bench(python: str, bench: list[str], out: Path) -> dict:
    """Run one sweep; its wall time, and the rows and meta it wrote."""
    t0 = time.perf_counter()
    result = subprocess.run([python, "-m", "tetherplan.cli", "bench", *bench, "--out", str(out)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if result.returncode != 0:
        sys.exit(f"bench failed ({result.returncode}): {result.stderr.strip()[-2000:]}")
    data = json.loads((out / "results.json").read_text())
    return {"wall_s": wall, "rows": data["runs"], "meta": data["meta"]}


def spawn(*args: str) -> subprocess.Popen:
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def on_own_cluster(workers: int, bench: list[str], out: Path) -> dict:
    """The sweep on a scheduler and ``workers`` worker processes started for it, stopped after."""
    from distributed import Client

    out.parent.mkdir(parents=True, exist_ok=True)
    file = out.parent / "scheduler.json"
    procs = [
        spawn(
            str(DASK),
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--dashboard-address",
            "127.0.0.1:0",
            "--scheduler-file",
            str(file),
        )
    ]
    try:
        procs += [spawn(str(DASK), "worker", "--scheduler-file", str(file), "--nthreads", "1", "--no-dashboard") for _ in range(workers)]
        deadline = time.monotonic() + 60
        while not file.is_file():
            if time.monotonic() > deadline or procs[0].poll() is not None:
                raise SystemExit("bench_dask_overhead: the dask scheduler did not start")
            time.sleep(0.1)
        with Client(scheduler_file=str(file), timeout=60) as client:
            client.wait_for_workers(workers, timeout=300)
            address = client.scheduler.address
        return timed_bench(sys.executable, [*bench, "--scheduler", address], out)
    finally:
        for proc in procs:
            with contextlib.suppress(ProcessLookupError):  # already gone
                os.killpg(proc.pid, signal.SIGTERM)
        for proc in procs:
            proc.wait()


def summary(name: str, run: dict, workers: int, reference: float) -> dict:
    rows, meta = run["rows"], run["meta"]
    sweep = meta.get("sweep_wall_s")
    busy = sum(r.get("run_s", 0.0) for r in rows)
    return {
        "name": name,
        "runs": len(rows),
        "wall_s": run["wall_s"],
        "sweep_s": sweep,
        "busy_s": busy if sweep else None,
        "share": busy / (workers * sweep) if sweep else None,
        "ratio": run["wall_s"] / reference,
    }


def plans(run: dict) -> dict:
    return {r["key"]: (r["status"], r.get("plan_digest")) for r in run["rows"]}


def table(lines: list[dict]) -> str:
    fmt = lambda v, f: "—" if v is None else format(v, f)
    out = [
        "| cluster | runs | wall s | sweep s | Σ run s | workers busy | wall / local |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for x in lines:
        out.append(
            f"| {x['name']} | {x['runs']} | {x['wall_s']:.1f} | {fmt(x['sweep_s'], '.1f')} | {fmt(x['busy_s'], '.1f')} "
            f"| {fmt(x['share'], '.0%')} | {x['ratio']:.3f} |"
        )
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="3 seeds")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--benchmarks", default=None, help="as tetherplan bench --benchmarks (default: all)")
    parser.add_argument("--modes", default=None, help="as tetherplan bench --modes (default: all)")
    parser.add_argument("--baseline-python", default=None, help="also time this interpreter's tetherplan bench on the same sweep")
    parser.add_argument("--report", default=None, help="markdown file whose dask section is rewritten")
    args = parser.parse_args()
    bench = sweep_args(args)
    with tempfile.TemporaryDirectory(prefix="dask_overhead_") as tmp:
        tmp = Path(tmp)
        local = timed_bench(sys.executable, [*bench, "--jobs", str(args.workers)], tmp / "local" / "out")
        cluster = on_own_cluster(args.workers, bench, tmp / "cluster" / "out")
        runs = [("local (LocalCluster)", local), (f"dask scheduler + {args.workers} dask worker", cluster)]
        if args.baseline_python:
            runs.append(
                (
                    f"baseline ({args.baseline_python})",
                    timed_bench(args.baseline_python, [*bench, "--jobs", str(args.workers)], tmp / "base"),
                )
            )
    lines = [summary(name, run, args.workers, local["wall_s"]) for name, run in runs]
    same = plans(local) == plans(cluster)
    command = "python scripts/bench_dask_overhead.py " + " ".join(sys.argv[1:])
    text = (
        f"Measured by `{command}` on {time.strftime('%Y-%m-%d')} ({platform.machine()}, {os.cpu_count()} cores), "
        f"`tetherplan bench {' '.join(bench)}` on {args.workers} workers each way (the external cluster's "
        "processes were started, and their workers had joined, before its clock started).\n\n"
        f"{table(lines)}\n\n"
        f"Overhead of an external cluster over the local one: {100 * (lines[1]['ratio'] - 1):+.1f} % of the wall time; "
        f"plans identical on both: {'yes' if same else 'NO'} ({len(plans(local))} runs).\n"
    )
    print(text)
    if args.report:
        update_marked(Path(args.report), text, "dask")
        print(f"updated {args.report}")


if __name__ == "__main__":
    main()
