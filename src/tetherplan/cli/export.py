"""``tetherplan export``: a plan in a robot controller's format."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError
from .common import output_file

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    pass


def run(args: argparse.Namespace) -> int:
    from ..files.disk import write_atomic
    from ..io.plan_file import read_plan
    from ..service import pipeline
    from ..service.cells import CELLS

    out = output_file("--out", args.out)
    if args.format in ("mcap", "urdf") and args.arm not in (None, "both"):
        raise ConfigError(f"--arm: the {args.format} holds both arms; leave --arm out")
    one_arm_csv = args.format == "csv" and args.arm in ("left", "right")
    if args.names != "controller" and not (args.format == "trajectory-json" or one_arm_csv):
        raise ConfigError("--names: only trajectory-json and a one-arm CSV (--arm left|right) name their joints either way")
    plan = read_plan(args.plan)
    needs_cell = args.format in pipeline.NEEDS_CELL or (args.names == "controller" and (args.format == "trajectory-json" or one_arm_csv))
    cell = CELLS.of_plan(plan, args.cell, args.plan) if needs_cell or args.cell else None  # a --cell given is read
    files = pipeline.export(cell, plan, args.format, args.arm, Path(args.plan).name, args.names)
    for arm, content in files:
        path = out if arm is None or len(files) == 1 else out.with_name(f"{out.stem}_{arm}{out.suffix}")
        write_atomic(path, content)
        print(f"wrote {path} ({args.format}{'' if arm is None else ', ' + arm + ' arm'}, {plan.duration_s:.2f} s)")
    return 0
