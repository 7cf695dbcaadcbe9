"""``tetherplan tasks``: random task files."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError
from .common import positive

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    pass


def run(args: argparse.Namespace) -> int:
    import yaml

    from ..bench.generate import generate_tasks
    from ..files.disk import write_atomic
    from ..service.cells import CELLS

    positive("--seed", args.seed, integer=True)
    if not 1 <= args.n <= 100_000:
        raise ConfigError(f"--n: {args.n} is out of range (1 to 100000 tasks)")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} is a file, not a directory")
    if out.is_dir() and any(out.glob("*.yaml")):
        raise ConfigError(f"--out: {out} already holds task files; give an empty or new directory")
    scene = Path(args.cell).resolve() if args.cell else None
    tasks = generate_tasks(CELLS.get(scene), args.n, args.seed)
    texts = [yaml.safe_dump({**t, **({"cell": str(scene)} if scene else {})}, sort_keys=False, default_flow_style=None) for t in tasks]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out: {out} cannot be made ({exc.strerror})") from None
    for task, text in zip(tasks, texts):
        write_atomic(out / f"{task['name']}.yaml", text)
    print(f"wrote {len(tasks)} tasks (seed {args.seed}) → {out}/")
    return 0
