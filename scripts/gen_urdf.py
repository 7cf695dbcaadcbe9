"""Write the URDF a cell file composes (arms, mounts, limits, gripper boxes, obstacles), to read or
to load in another tool; tetherplan itself composes it at load time and never reads this file.

    python scripts/gen_urdf.py --cell config/cells/dual_ur3.yaml --out dual_ur3.urdf
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from tetherplan.cell.compose import cell_urdf
from tetherplan.cell.config import load_cell
from tetherplan.errors import ConfigError
from tetherplan.files.disk import write_atomic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cell", type=Path, default=None, help="cell file (default: the dual UR3)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    try:
        robot = ET.fromstring(cell_urdf(load_cell(args.cell)))
        ET.indent(robot)
        write_atomic(args.out, '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n")
    except ConfigError as exc:
        sys.exit(f"gen_urdf: error: {exc}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
