"""Atomic file writes and the on-disk cache of derived databases (grasps, key-pose nodes)."""

from __future__ import annotations

import functools
import glob
import hashlib
import importlib.metadata
import io
import os
import tempfile
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..lru import Lru


def write_atomic(path: Path | str, data: str | bytes) -> Path:
    """Write a whole file or nothing: a temporary file beside it, then a rename.

    The file gets the ordinary permissions (0666 less the umask), not mkstemp's 0600.  The
    temporary file's name carries the writer's pid, so one left by a killed writer is removed
    by the next write of the same file.
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _remove_orphans(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write there: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
    return path


def _remove_orphans(path: Path) -> None:
    """Temporary files of earlier writes of ``path`` whose writer was killed mid-write."""
    for tmp in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
        pid = tmp.name[len(path.name) + 2 :].split(".", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            tmp.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/tetherplan`` (default ``~/.cache/tetherplan``)."""
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "tetherplan"


def digest(*parts: bytes | str) -> str:
    """A short hash of the inputs a cache entry is derived from."""
    h = hashlib.sha256()
    for part in parts:
        h.update(part.encode() if isinstance(part, str) else part)
        h.update(b"\0")
    return h.hexdigest()[:24]


# The libraries whose results a database holds: collision, kinematics, IK, arithmetic.
DATABASE_LIBRARIES = ("coal", "pin", "ur-analytic-ik", "numpy")


@functools.cache
def code_digest() -> str:
    """A hash of the code that computes the databases: this installation's modules, its compiled
    kernels and the versions of the libraries in DATABASE_LIBRARIES.

    Every cache key includes it, so an entry is read only by the code that wrote it.  Keys name
    the inputs of a database, not how it is computed, and a change to the collision model once
    left release 0.7's node databases valid for its predecessor's nodes.
    """
    from .. import _kernels

    root = Path(__file__).resolve().parents[1]
    sources = sorted(p for p in root.rglob("*") if p.suffix in (".py", ".cpp") and "__pycache__" not in p.parts)
    h = hashlib.sha256()
    for path in [*sources, Path(_kernels.__file__)]:  # the extension may live outside the sources (editable installs)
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


_READ = Lru(512)  # (path, mtime, size) -> the arrays of a cache entry this process has read


def _read(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    for a in arrays.values():
        a.flags.writeable = False
    return arrays


def cached_arrays(
    kind: str, key: str, compute: Callable[[], dict[str, np.ndarray]], valid: Callable[[dict[str, np.ndarray]], bool] | None = None
) -> dict[str, np.ndarray]:
    """The arrays stored under ``cache_dir()/kind/``, named by ``key`` and :func:`code_digest`,
    computed and stored when absent.

    A corrupt entry — unreadable, or refused by ``valid`` — is rebuilt (with a warning); an
    unwritable cache only costs the recomputation next time (with a warning).  ``key`` must
    cover every input the arrays depend on; the code that computes them is added to it
    (:func:`code_digest`), so a stale entry is never read.
    """
    path = cache_dir() / kind / f"{digest(key, code_digest())}.npz"
    if path.is_file():
        try:
            stat = path.stat()
            # Every plan reads the same entries again (~15 ms a plan from disk): an entry read
            # before is reused while the file is unchanged.  Its arrays are read-only, as shared.
            arrays = dict(_READ.get((str(path), stat.st_mtime_ns, stat.st_size), lambda: _read(path)))
            if valid is None or valid(arrays):
                return arrays
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
            pass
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
