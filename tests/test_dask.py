"""tetherplan bench on Dask: a real scheduler and two workers on 127.0.0.1 give the plans a local
sweep gives; a worker killed mid-sweep loses no run; an interrupted sweep resumes; the sweep
expands task files and threshold grids, and records a run that raises."""

import json
import os
import pickle
import signal
import socket
import subprocess
import sys
import time

import pytest
import yaml

from reference import assert_bench_rows
from tetherplan.bench import sweep
from tetherplan.cell.config import DEFAULT_CONFIG_DIR
from tetherplan.errors import ConfigError

SWEEP = ["--quick", "--benchmarks", "1", "--modes", "proposed,unconstrained", "--no-progress"]  # 6 runs
CLI = [sys.executable, "-m", "tetherplan.cli", "bench"]


def bench(*args, **kwargs):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=300, **kwargs)


def plans(out):
    """What each run planned, by run key: equal across machines when the plans are."""
    rows = json.loads((out / "results.json").read_text())["runs"]
    return {r["key"]: (r["benchmark"], r["mode"], r["seed"], r["status"], r.get("plan_digest"), r.get("waypoints")) for r in rows}


def lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def default_sigint():
    """In the child: Ctrl-C as a terminal's foreground process has it, even where the tests themselves were started
    with SIGINT ignored (a shell's background job), which the child would inherit."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def wait_for_rows(path, count, proc, timeout=120):
    """Until ``path`` holds ``count`` run rows (the sweep is under way)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.is_file() and sum('"key"' in line for line in path.read_text().splitlines()) >= count:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"{path}: fewer than {count} rows after {timeout} s")


def stop(proc):
    """The process and everything it started (it leads its own session)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def spawn(*args, **env):
    return subprocess.Popen(args, env={**os.environ, **env}, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


@pytest.fixture(scope="module")
def local_plans(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    result = bench(*SWEEP, "--jobs", "2", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "dask cluster (local): 2 workers; dashboard http" in result.stdout
    return plans(out)


@pytest.fixture
def cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` on 127.0.0.1, each worker with a cache of its own
    (empty: no shared filesystem); yields the scheduler's address and the worker processes."""
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    file = tmp_path / "scheduler.json"
    procs = [
        spawn(dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(file))
    ]
    try:
        for k in range(2):
            cache = str(tmp_path / f"cache{k}")
            procs.append(spawn(dask, "worker", "--scheduler-file", str(file), "--nthreads", "1", "--no-dashboard", XDG_CACHE_HOME=cache))
        from distributed import Client

        deadline = time.monotonic() + 60
        while not file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        with Client(scheduler_file=str(file), timeout=30) as client:
            client.wait_for_workers(2, timeout=120)
            yield client.scheduler.address, procs[1:]
    finally:
        for proc in procs:
            stop(proc)


def test_a_cluster_plans_what_one_machine_plans(cluster, local_plans, tmp_path):
    address, _ = cluster
    out = tmp_path / "out"
    result = bench(*SWEEP, "--scheduler", address, "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert f"dask cluster {address}: 2 workers; dashboard http://127.0.0.1:" in result.stdout
    cluster_plans = plans(out)
    assert cluster_plans == local_plans and len(cluster_plans) == 6
    assert all(digest and status != "error" for _, _, _, status, digest, _ in cluster_plans.values())
    workers = {r["worker"] for r in lines(out / "runs.jsonl") if "key" in r}
    assert len(workers) == 2, "both workers ran some of the sweep"


def test_a_worker_killed_mid_sweep_loses_no_run(cluster, local_plans, tmp_path):
    address, workers = cluster
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [*CLI, *SWEEP, "--scheduler", address, "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        wait_for_rows(out / "runs.jsonl", 1, proc)
        os.killpg(workers[0].pid, signal.SIGKILL)  # the nanny and its worker: gone, mid-run
        stdout, stderr = proc.communicate(timeout=240)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr
    rows = [r for r in lines(out / "runs.jsonl") if "key" in r]
    assert len(rows) == len({r["key"] for r in rows}) == 6  # every run once
    assert plans(out) == local_plans  # a run handed to another worker plans the same
    assert sum(r["retries"] for r in rows) >= 1 and "were run again after their worker died" in stdout


def test_an_interrupted_sweep_resumes_without_redoing_runs(local_plans, tmp_path):
    out = tmp_path / "out"
    results = out / "runs.jsonl"
    # 30 runs: a loaded machine must not finish them all between the second row and the Ctrl-C.
    args = [*SWEEP, "--seeds", "15", "--jobs", "2", "--out", str(out)]
    proc = subprocess.Popen(
        [*CLI, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=default_sigint
    )
    try:
        wait_for_rows(results, 2, proc)
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole process group, as a terminal sends it
        _, stderr = proc.communicate(timeout=60)
    finally:
        stop(proc)
    assert proc.returncode == 130 and "the same command with --resume goes on" in stderr
    before = results.read_text()
    done = [r for r in lines(results) if "key" in r]
    assert 2 <= len(done) < 30
    with open(results, "a") as f:
        f.write('{"benchmark": "1", "key": "ab')  # and a line cut short, as a crash leaves it
    result = bench(*args, "--resume")
    assert result.returncode == 0, result.stderr
    assert f"resuming: {len(done)} of 30 runs" in result.stdout and "last line was cut short" in result.stderr
    after = results.read_text()
    assert after.startswith(before)  # nothing finished was rewritten
    rows = [r for r in lines(results) if "key" in r]
    assert len(rows) == len({r["key"] for r in rows}) == 30
    assert {k: v for k, v in plans(out).items() if k in local_plans} == local_plans
    again = bench(*args, "--resume")  # nothing left: no cluster, the tables from the file
    assert again.returncode == 0 and "resuming: 30 of 30 runs" in again.stdout and "dask cluster" not in again.stdout


def test_task_files_a_threshold_grid_and_a_run_that_raises(tmp_path):
    base = yaml.safe_load((DEFAULT_CONFIG_DIR / "tasks" / "goal3.yaml").read_text())
    base.update(name="near", cell=str(DEFAULT_CONFIG_DIR / "cells" / "dual_ur3.yaml"))
    base["goals"] = [{"xyz": [0.30, -0.15, 1.25], "rpy_deg": [0, 0, 0]}]
    far = {**base, "name": "far", "goals": [{"xyz": [1.2, 0.0, 1.3], "rpy_deg": [0, 0, 0]}]}  # no arm reaches it
    tasks = tmp_path / "tasks"
    tasks.mkdir()
    for data in (base, far):
        (tasks / f"{data['name']}.yaml").write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    grid = ["--set", "constraints.bending.max_deg=110,120"]
    result = bench(
        "--tasks", str(tasks / "*.yaml"), *grid, "--seeds", "1", "--modes", "proposed", "--jobs", "2", "--no-progress", "--out", str(out)
    )
    assert result.returncode == 0, result.stderr
    rows = json.loads((out / "results.json").read_text())["runs"]
    assert [r["benchmark"] for r in rows] == [
        "far constraints.bending.max_deg=110",
        "far constraints.bending.max_deg=120",
        "near constraints.bending.max_deg=110",
        "near constraints.bending.max_deg=120",
    ]
    assert_bench_rows(rows)
    far_rows, near_rows = rows[:2], rows[2:]
    assert all(r["status"] == "error" and "NoGrasp" in r["error"] for r in far_rows)
    assert "2 of 4 runs raised (status error)" in result.stdout
    for row, limit in zip(near_rows, (110, 120)):
        assert row["overrides"] == {"constraints.bending.max_deg": limit} and row["status"] == "success"
        assert row["max_theta_deg"] <= limit
    # the tables and the files come back from the sweep's directory alone
    (out / "results.json").unlink()
    again = bench("--from-results", str(out))
    assert again.returncode == 0, again.stderr
    assert json.loads((out / "results.json").read_text())["runs"] == rows


def test_an_unreachable_scheduler_is_one_line(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # nothing listens there once the socket is closed
    out = tmp_path / "out"
    result = bench(*SWEEP, "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(out))
    assert result.returncode == 2 and not out.exists()
    assert result.stderr.strip().splitlines() == [result.stderr.strip()] and "--scheduler: cannot reach" in result.stderr


def test_a_grid_over_the_cells_cable_plans_and_replays_in_that_cell():
    """--set cable.* / balancer.* / tool.*: each value is another cell (its own digest, cache and key) and
    the task is untouched; the run's planner and its replay use the value."""
    from tetherplan.bench.runner import work_cell
    from tetherplan.cell.balancer import cable_sag

    tasks = sweep.builtin_tasks(["1"])
    grid = sweep.parse_grid(["cable.mass_per_m_kg=0.05,0.2", "balancer.tension_n=5"])
    runs = sweep.expand(tasks, ["RRTConnect"], ["proposed"], [0], grid)
    assert [r.label for r in runs] == ["1 cable.mass_per_m_kg=0.05 balancer.tension_n=5", "1 cable.mass_per_m_kg=0.2 balancer.tension_n=5"]
    assert len({r.cell_digest for r in runs}) == 2 and len({r.key for r in runs}) == 2
    assert runs[0].task.build(runs[0].overrides).source == tasks[0].build().source  # the task file's keys as they were
    light, heavy = (work_cell(r.cell_file, r.cell_overrides) for r in pickle.loads(pickle.dumps(runs)))  # as a worker gets them
    assert (light.config.cable_mass_per_m, heavy.config.cable_mass_per_m, heavy.config.tension) == (0.05, 0.2, 5)
    assert len({light.digest, heavy.digest, work_cell(None).digest}) == 3
    same = sweep.expand(tasks, ["RRTConnect"], ["proposed"], [0], sweep.parse_grid(["balancer.tension_n=5.0", "cable.mass_per_m_kg=0.05"]))
    assert same[0].cell_digest == runs[0].cell_digest  # the values make the cell, not how they were written
    assert cable_sag(light.config) < cable_sag(heavy.config)  # the planner's cable obstacle sags with the cable's weight


def test_the_results_file_drops_a_line_cut_short(tmp_path):
    results = sweep.ResultsFile(tmp_path / "runs.jsonl")
    results.start({"seeds": 1}, resume=False)
    results.append({"benchmark": "1", "key": "a", "status": "success"})
    with open(results.path, "a") as f:
        f.write('{"benchmark": "1", "key": "b", "sta')
    with pytest.warns(UserWarning, match="cut short"):
        rows, meta = results.read(repair=True)
    assert list(rows) == ["a"] and meta == {"seeds": 1}
    results.append({"benchmark": "1", "key": "b", "status": "success"})
    assert list(results.read()[0]) == ["a", "b"]


def test_run_keys_name_the_content_not_the_order():
    tasks = sweep.builtin_tasks(["1", "5,2"])
    runs = sweep.expand(tasks, ["RRTConnect"], ["proposed"], [0, 1], sweep.parse_grid(["constraints.bending.max_deg=100,120"]))
    assert len(runs) == 8 and len({r.key for r in runs}) == 8
    again = sweep.expand(tasks[::-1], ["RRTConnect"], ["proposed"], [1, 0], sweep.parse_grid(["constraints.bending.max_deg=120,100"]))
    assert {r.key for r in again} == {r.key for r in runs}
    assert runs[0].label == "1 constraints.bending.max_deg=100" and runs[0].task.build(runs[0].overrides).constraints.bending_max_deg == 100
    assert sweep.parse_seed_list("3,0-2") == [3, 0, 1, 2]
    with pytest.raises(ConfigError, match="--seed-list: 2 is given twice"):
        sweep.parse_seed_list("0-2,2")
