"""Atomic file writes and content digests."""

from __future__ import annotations

import glob
import hashlib
import os
import tempfile
from pathlib import Path

from ..errors import ConfigError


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


def digest(*parts: bytes | str) -> str:
    """A short hash of the inputs a cache entry is derived from."""
    h = hashlib.sha256()
    for part in parts:
        h.update(part.encode() if isinstance(part, str) else part)
        h.update(b"\0")
    return h.hexdigest()[:24]
