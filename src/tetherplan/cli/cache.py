"""``tetherplan cache``: the database cache's entries, and clearing them."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..errors import ConfigError

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    pass


def run(args: argparse.Namespace) -> int:
    from ..files.cache import CAP_VARIABLE, LASTING, cache_dir, cap_bytes, clear, code_digest, entries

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
        state = "current" if code == code_digest() else "kept" if code.startswith(LASTING) else "stale"
        print(f"  {code or '(release 0.8 and before)':<24} {len(mine):>6} entries {sum(e.size for e in mine) / 1e6:8.1f} MB  {state}")
    return 0
