"""The database cache: entries by code digest, clearing what no current code reads, the size cap."""

import os
import subprocess
import sys

import numpy as np
import pytest

from tetherplan.files import cache


def run(*args, **env):
    return subprocess.run(
        [sys.executable, "-m", "tetherplan.cli", "cache", *args], capture_output=True, text=True, env={**os.environ, **env}
    )


def old_cache(root):
    """A cache as releases 0.7 and 0.8 left it (flat kind folders) beside one of another build."""
    for kind in ("grasps", "nodes"):
        (root / kind).mkdir(parents=True)
        np.savez(root / kind / f"old{kind}.npz", x=np.arange(10))
    (root / "0123456789abcdef" / "nodes").mkdir(parents=True)
    np.savez(root / "0123456789abcdef" / "nodes" / "other.npz", x=np.arange(10))


def test_clear_stale_leaves_only_what_the_current_code_reads(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    root = tmp_path / "tetherplan"
    old_cache(root)
    cache.cached_arrays("nodes", "k", lambda: {"x": np.arange(3)})
    info = run("info", XDG_CACHE_HOME=str(tmp_path))
    assert info.returncode == 0 and "4 entries" in info.stdout and "stale" in info.stdout and "current" in info.stdout
    cleared = run("clear", "--stale", XDG_CACHE_HOME=str(tmp_path))
    assert cleared.returncode == 0 and "removed 3 stale entries" in cleared.stdout
    left = cache.entries()
    assert len(left) == 1 and not left[0].stale and sorted(p.name for p in root.iterdir()) == [cache.code_digest()]
    assert cache.cached_arrays("nodes", "k", lambda: {"x": np.arange(9)})["x"].tolist() == [0, 1, 2]  # still read
    assert "removed 1 entries" in run("clear", XDG_CACHE_HOME=str(tmp_path)).stdout and not cache.entries()


def test_the_cap_evicts_the_least_recently_used_entries(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(cache, "EVICT_EVERY", 1)
    big = lambda: {"x": np.zeros(20_000)}  # 160 kB an entry
    for k in "abc":
        cache.cached_arrays("nodes", k, big)
    os.utime(cache.entries()[0].path, ns=(1, 1))  # "a" is the least recently used ...
    cache.cached_arrays("nodes", "b", big)  # ... after "b" is read again
    monkeypatch.setenv(cache.CAP_VARIABLE, "0.4")  # room for two
    cache.cached_arrays("nodes", "d", big)
    names = {e.path.name for e in cache.entries()}
    digests = {k: cache.digest(k) + ".npz" for k in "abcd"}
    assert names == {digests["b"], digests["d"]}


def test_a_bad_cap_is_one_line_and_exit_2(tmp_path):
    result = run("info", XDG_CACHE_HOME=str(tmp_path), TETHERPLAN_CACHE_MB="lots")
    assert result.returncode == 2 and result.stderr.strip().splitlines() == [
        "tetherplan: error: TETHERPLAN_CACHE_MB: 'lots' is not a positive number of megabytes"
    ]
    assert run("info", "--stale", XDG_CACHE_HOME=str(tmp_path)).returncode == 2


def test_two_cold_processes_share_one_cache(tmp_path):
    """Two processes building the same entries at once: both get them, and one copy of each stays."""
    code = "import numpy as np; from tetherplan.files.cache import cached_arrays; print(cached_arrays('nodes', 'k', lambda: {'x': np.arange(5)})['x'].sum())"
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env) for _ in range(2)]
    assert [p.communicate()[0].strip() for p in procs] == ["10", "10"]
    assert len(list((tmp_path / "tetherplan").rglob("*.npz"))) == 1


@pytest.mark.parametrize("stale", [False, True])
def test_clear_on_an_absent_cache_is_a_no_op(tmp_path, stale):
    result = run("clear", *(["--stale"] if stale else []), XDG_CACHE_HOME=str(tmp_path / "none"))
    assert result.returncode == 0 and "removed 0" in result.stdout
