"""``tetherplan simulate``: a plan replayed in MuJoCo."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from .common import output_dir, output_file

if TYPE_CHECKING:  # the commands import what they use when they run, so --help stays fast
    pass


def run(args: argparse.Namespace) -> int:
    import json

    from ..files.disk import write_atomic
    from ..io.plan_file import read_plan
    from ..physics.metrics import report_lines
    from ..service import pipeline
    from ..service.cells import CELLS

    out = output_file("--out", args.out)
    output_dir("--plots", args.plots)
    output_file("--html", args.html)
    plan = read_plan(args.plan)
    cell = CELLS.of_plan(plan, args.cell, args.plan)
    record, metrics = pipeline.replay(cell, plan)
    write_atomic(out, json.dumps(metrics, indent=1))
    print("\n".join([*report_lines(metrics), f"metrics     → {out}"]))
    if args.plots:
        from ..physics.metrics import static_on
        from ..viz.plots import plot_physics

        path = Path(args.plots) / "physics.png"
        plot_physics(record, static_on(cell, plan, record.t), path)
        print(f"plot        {path}")
    if args.html:
        from ..viz.animation import animate

        animation = animate(cell, plan, cable=(record.t, record.nodes))
        write_atomic(Path(args.html), animation.html)
        print(f"animation   {animation.frames} frames, the simulated cable → {args.html}")
    return 0
