"""The on-disk cache of derived databases (grasps, key-pose nodes): where it is, what is in it, its cap.

Entries live at ``cache_dir()/<code digest>/<kind>/<key digest>.npz``: the digest of the code that
wrote an entry is its directory, so the entries of other builds (and release 0.8's flat
``grasps/`` and ``nodes/`` folders) are *stale* — never read, and removed by ``clear(stale=True)``.
The cache is capped (``TETHERPLAN_CACHE_MB``, default ``DEFAULT_CAP_MB``): at a process's first
write and every ``EVICT_EVERY``-th after it, the least recently used entries go until it fits (so it
may pass the cap by what one process writes between two checks, ~30 entries of ~10 kB).  Several processes may share it: writes are atomic,
and an entry evicted between another process's look and its read is simply computed again.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import io
import itertools
import os
import time
import warnings
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..lru import Lru
from .disk import digest, write_atomic

DEFAULT_CAP_MB = 512.0  # one cell's databases take ~10 MB; a cap keeps years of rebuilt code from piling up
CAP_VARIABLE = "TETHERPLAN_CACHE_MB"
# The libraries whose results a database holds: collision, kinematics, IK, arithmetic, convex pieces.
DATABASE_LIBRARIES = ("coal", "pin", "ur-analytic-ik", "numpy", "coacd")


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/tetherplan`` (default ``~/.cache/tetherplan``)."""
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "tetherplan"


def cap_bytes() -> float:
    """The cache's size cap, from ``TETHERPLAN_CACHE_MB`` (a positive number of megabytes)."""
    text = os.environ.get(CAP_VARIABLE)
    if text is None:
        return DEFAULT_CAP_MB * 1e6
    try:
        mb = float(text)
    except ValueError:
        mb = float("nan")
    if not mb > 0:
        raise ConfigError(f"{CAP_VARIABLE}: {text!r} is not a positive number of megabytes")
    return mb * 1e6


@functools.cache
def code_digest() -> str:
    """A hash of the code that computes the databases: this installation's modules, its compiled
    kernels and the versions of the libraries in DATABASE_LIBRARIES.

    It names the directory of every entry, so an entry is read only by the code that wrote it.
    Keys name the inputs of a database, not how it is computed, and a change to the collision
    model once left release 0.7's node databases valid for its predecessor's nodes.
    """
    from ..kernels import EXTENSION_FILE

    root = Path(__file__).resolve().parents[1]
    # The shipped convex pieces of link meshes (data/decompositions/*.npz) are collision geometry the databases depend on.
    sources = sorted(p for p in root.rglob("*") if p.suffix in (".py", ".cpp", ".hpp", ".npz") and "__pycache__" not in p.parts)
    h = hashlib.sha256()
    for path in [*sources, Path(EXTENSION_FILE)]:  # the extension may live outside the sources (editable installs)
        h.update(path.name.encode())
        try:
            h.update(path.read_bytes())
        except OSError:
            h.update(b"unreadable")  # the name still counts; the entry is rebuilt when it becomes readable
    for name in DATABASE_LIBRARIES:
        try:
            h.update(f"{name}=={importlib.metadata.version(name)}".encode())
        except importlib.metadata.PackageNotFoundError:
            h.update(f"{name} missing".encode())
    return h.hexdigest()[:16]


# (path, mtime, size) -> the arrays of a cache entry this process has read.  A plan reads ~16 entries
# (~10 kB each), the eight benchmarks ~70 together; a process planning ever new tasks holds at most
# this many (scripts/soak.py: 512 kept its memory growing for 500 plans of 208 tasks).
_READ = Lru(128)
# The cap is checked at a process's first write and every EVICT_EVERY-th after it: a cold start
# writes ~100 entries, and a walk of the cache costs a few milliseconds.
EVICT_EVERY = 32
LASTING = "lasting-"  # the folder prefix of entries whatever code reads (cached_arrays' ``lasting``)
_writes = itertools.count()


def _read(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    for a in arrays.values():
        a.flags.writeable = False
    return arrays


def cached_arrays(
    kind: str,
    key: str,
    compute: Callable[[], dict[str, np.ndarray]],
    valid: Callable[[dict[str, np.ndarray]], bool] | None = None,
    lasting: str | None = None,
) -> dict[str, np.ndarray]:
    """The arrays stored under ``cache_dir()/<code digest>/kind/``, named by ``key``, computed and
    stored when absent.

    A corrupt entry — unreadable, or refused by ``valid`` — is rebuilt (with a warning); an
    unwritable cache only costs the recomputation next time (with a warning).  ``key`` must
    cover every input the arrays depend on; the code that computes them names the directory.
    ``lasting``: a result that outlives the code (a library's, slow to compute, its key naming how
    it is made) goes under ``cache_dir()/lasting-<lasting>/kind/`` instead, and is never stale.
    """
    folder = f"{LASTING}{lasting}" if lasting else code_digest()
    path = cache_dir() / folder / kind / f"{digest(key)}.npz"
    try:
        stat = path.stat()
    except OSError:
        stat = None  # absent, or evicted by another process since
    if stat is not None:
        try:
            # Every plan reads the same entries again (~15 ms a plan from disk): an entry read
            # before is reused while the file is unchanged.  Its arrays are read-only, as shared.
            arrays = dict(_READ.get((str(path), stat.st_mtime_ns, stat.st_size), lambda: _read(path)))
            if valid is None or valid(arrays):
                _touch(path, stat)
                return arrays
            corrupt = True
        except FileNotFoundError:
            corrupt = False  # evicted between the look and the read: computed again, no warning
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
            corrupt = True
        if corrupt:
            warnings.warn(f"{path}: corrupt cache entry, rebuilding it", stacklevel=2)
    arrays = compute()
    for a in arrays.values():
        a.flags.writeable = False  # as a read entry's, whether or not it came from the disk
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    try:
        write_atomic(path, buffer.getvalue())
    except (ConfigError, OSError) as exc:
        warnings.warn(f"{path}: cache not written ({exc})", stacklevel=2)
        return arrays
    if next(_writes) % EVICT_EVERY == 0:
        evict(cap_bytes())
    return arrays


def _touch(path: Path, stat: os.stat_result) -> None:
    """Mark an entry used now (its access time; the modification time keys the in-process memo)."""
    try:
        os.utime(path, ns=(time.time_ns(), stat.st_mtime_ns))
    except OSError:
        pass  # a read-only cache still serves; it only forgets the order of use


@dataclass(frozen=True)
class Entry:
    path: Path
    code: str  # the code digest that wrote it; "" for the flat layout of release 0.8 and before
    size: int
    used_ns: int  # last access

    @property
    def stale(self) -> bool:
        return self.code != code_digest() and not self.code.startswith(LASTING)


def entries(root: Path | None = None) -> list[Entry]:
    """Every cache entry under ``root`` (default ``cache_dir()``), oldest use first."""
    root = cache_dir() if root is None else root
    out = []
    for path in root.rglob("*.npz") if root.is_dir() else []:
        try:
            st = path.stat()
        except OSError:
            continue  # removed while we looked
        parts = path.relative_to(root).parts
        out.append(Entry(path, parts[0] if len(parts) == 3 else "", st.st_size, st.st_atime_ns))
    return sorted(out, key=lambda e: (e.used_ns, str(e.path)))


def evict(cap: float) -> int:
    """Remove least recently used entries until the cache holds at most ``cap`` bytes; how many went."""
    found = entries()
    total, gone = sum(e.size for e in found), 0
    for e in found:
        if total <= cap:
            break
        try:
            e.path.unlink()
        except FileNotFoundError:
            pass  # another process evicted it first
        except OSError:
            continue  # not ours to remove (a read-only cache): it stays counted
        total -= e.size
        gone += 1
    return gone


def clear(stale: bool = False) -> tuple[int, int]:
    """Remove every entry (or, ``stale``, those no current code reads) and emptied folders: (entries, bytes)."""
    gone = []
    for e in entries():
        if stale and not e.stale:
            continue
        try:
            e.path.unlink()
        except FileNotFoundError:
            pass  # another process's eviction got there first
        except OSError as exc:
            raise ConfigError(f"{e.path}: cannot remove it ({exc.strerror})") from None
        gone.append(e)
    root = cache_dir()
    for folder in sorted((p for p in root.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)) if root.is_dir() else []:
        try:
            folder.rmdir()  # only if empty: an entry another process just wrote stays
        except OSError:
            pass
    return len(gone), sum(e.size for e in gone)
