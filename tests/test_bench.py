"""tetherplan bench: rows, tables, OMPL logs that ompl_benchmark_statistics accepts, bad arguments."""

import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from tetherplan.analysis import runner as bench
from tetherplan.errors import ConfigError


def test_parse_benchmarks():
    assert bench.parse_benchmarks(None) == list(bench.BENCHMARKS)
    assert bench.parse_benchmarks("1,5+2 4+3") == ["1", "5,2", "4,3"]
    with pytest.raises(ConfigError, match="unknown benchmark '7'"):
        bench.parse_benchmarks("1,7")


def test_zero_seeds_is_an_error():
    with pytest.raises(ConfigError, match="--seeds: 0"):
        bench.run_bench(["3"], 0)


@pytest.mark.parametrize(
    "args,message",
    [
        (["--benchmarks", "9"], "unknown benchmark"),
        (["--seeds", "0"], "--seeds"),
        (["--modes", "fast"], "unknown mode"),
        (["--planners", "RRT,Fast"], "--planners: unknown planner 'Fast'"),
        (["--planners", "PRMstar"], "--planners: planner PRMstar: grows its roadmap"),
    ],
)
def test_cli_bad_arguments(tmp_path, args, message):
    result = subprocess.run(
        [sys.executable, "-m", "tetherplan.cli", "bench", *args, "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert result.returncode == 2 and message in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_bench_run_writes_results_and_a_planner_arena_database(tmp_path):
    out = tmp_path / "results"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "tetherplan.cli",
            "bench",
            "--benchmarks",
            "1",
            "--seeds",
            "1",
            "--jobs",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "Table 1 analogue" in result.stdout and "Table 2 analogue" in result.stdout
    rows = json.loads((out / "results.json").read_text())["runs"]
    assert {(r["mode"], r["seed"]) for r in rows} == {("proposed", 0), ("proposed-shortest", 0), ("unconstrained", 0)}
    objectives = {r["mode"]: r["objective"] for r in rows}
    assert objectives == {"proposed": "low_torque", "proposed-shortest": "shortest", "unconstrained": "shortest"}
    proposed = next(r for r in rows if r["mode"] == "proposed")
    assert proposed["status"] == "success" and proposed["check_agrees"]
    assert proposed["mean_torque_left_nm"] > 0 and len(proposed["figure9"]["left"]) == proposed["segments"]
    assert proposed["mean_cable_torque_left_nm"] > 0
    assert proposed["held_straight"] + proposed["held_carried"] + proposed["held_revalidated"] >= 2
    unconstrained = next(r for r in rows if r["mode"] == "unconstrained")
    assert unconstrained["held_straight"] + unconstrained["held_searched"] >= 2 and unconstrained["held_revalidated"] == 0
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["benchmark", "planner", "mode", "seed", "status"]
    log = out / "ompl" / "benchmark_1.log"
    db = tmp_path / "arena.db"
    stats = Path(sys.executable).parent / "ompl_benchmark_statistics"
    command = [str(stats)] if stats.exists() else [sys.executable, "-m", "ompl.ompl_benchmark_statistics"]
    subprocess.run([*command, str(log), "-d", str(db)], check=True, capture_output=True)
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT runcount FROM experiments").fetchone()[0] == 1
        solved = dict(
            conn.execute(
                "SELECT plannerConfigs.name, runs.success FROM runs JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id"
            ).fetchall()
        )
    assert solved["tetherplan_proposed"] == 1
