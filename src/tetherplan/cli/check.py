"""``tetherplan check``: the independent audit of a plan file."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..errors import ConfigError

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    pass


def run(args: argparse.Namespace) -> int:
    from ..io.plan_file import read_plan
    from ..service import pipeline
    from ..service.cells import CELLS

    plan = read_plan(args.plan)
    cell = CELLS.of_plan(plan, args.cell, args.plan)
    previous = None
    if args.after:
        before = read_plan(args.after)
        if before.cell.get("digest") and before.cell.get("digest") != plan.cell.get("digest"):
            raise ConfigError(f"--after: {args.after} was planned in another cell (or its files changed) than {args.plan}")
        previous = (before, args.after)
    ok, lines = pipeline.check(cell, plan, args.plan, previous)
    print("\n".join(lines))
    return 0 if ok else 1
