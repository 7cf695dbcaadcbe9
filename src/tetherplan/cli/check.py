"""``tetherplan check``: the independent audit of a plan file."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    pass


def run(args: argparse.Namespace) -> int:
    from ..io.plan_file import read_plan
    from ..service import pipeline
    from ..service.cells import CELLS

    plan = read_plan(args.plan)
    ok, lines = pipeline.check(CELLS.of_plan(plan, args.cell, args.plan), plan, args.plan)
    print("\n".join(lines))
    return 0 if ok else 1
