"""``tetherplan cell init``: a first cell file, its poses file and SRDF, written from an arm's URDF."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import ConfigError
from .common import output_file, positive


def run(args: argparse.Namespace) -> int:
    from ..service.cell_init import Layout, init_cell

    out = output_file("--out", args.out)
    positive("--spacing", args.spacing)
    positive("--mount-height", args.mount_height)
    if (args.second_urdf is None) != (args.second_flange is None):
        raise ConfigError("--second-urdf: give it with --second-flange (the right arm's URDF and its flange link)")
    second = (args.second_urdf, args.second_flange) if args.second_urdf else None
    result = init_cell(args.urdf, args.flange, Path(out), Layout(args.spacing, args.mount_height, args.ik), second)
    print(f"wrote {result.cell}, {result.poses} and {result.srdf}")
    for note in result.notes:
        print(f"  - {note}")
    print(f"next: tetherplan cell check --cell {result.cell}; tetherplan plan --cell {result.cell} --goal 1")
    return 0
