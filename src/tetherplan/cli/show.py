"""``tetherplan show``: plans drawn as an animation or plots."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError
from .common import check_bent_fraction, output_dir, output_file, positive, render

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    pass


def run(args: argparse.Namespace) -> int:
    from ..io.plan_file import read_plan
    from ..service.cells import CELLS, same_joints

    if not args.html and not args.plots:
        raise ConfigError("show: nothing to do; give --html FILE and/or --plots DIR")
    check_bent_fraction(args.bent_fraction)
    positive("--speed", args.speed)
    output_file("--html", args.html)
    output_dir("--plots", args.plots)
    plans = [read_plan(p) for p in args.plans]
    if any(not p.segments for p in plans):
        raise ConfigError("show: a plan without segments (no_solution) has nothing to show")
    labels = [f"{p.mode} ({Path(name).name})" for p, name in zip(plans, args.plans)]
    cell = CELLS.of_plan(plans[0], args.cell, args.plans[0])
    first = plans[0].cell.get("digest") or cell.digest
    for plan, name in zip(plans[1:], args.plans[1:]):
        if (plan.cell.get("digest") or first) != first or not same_joints(plan, cell):
            raise ConfigError(
                f"{name}: made in another cell than {args.plans[0]} ({plan.cell.get('path')}); show plans of one cell together"
            )
    render(cell, list(zip(labels, plans)), args.html, args.plots, args.bent_fraction, args.speed)
    return 0
