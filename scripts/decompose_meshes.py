"""Write the convex decompositions of the shipped cells' link meshes into the package, and print what they cost and
what they gain: each mesh's hull standoff, and for a decomposed one its pieces, their standoff and CoACD's time.

    python scripts/decompose_meshes.py [CELL_OR_URDF ...]
        (default: every cell in config/cells and the other arms of example-robot-data in SHIPPED_URDFS)

A link whose hull stands further than the cell's ``cable.hull_standoff_m`` off its mesh meets the cable as the
pieces written here (src/tetherplan/data/decompositions/, read before the database cache: a plan in a shipped
cell never waits for CoACD).  Run for every cell (no arguments), it removes the entries none of them uses.
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from tetherplan.cell import decomposition as dec
from tetherplan.cell.config import DEFAULT_CONFIG_DIR, load_cell
from tetherplan.cell.parts import package_share_dir
from tetherplan.cell.robot import RobotModel
from tetherplan.defaults import HULL_STANDOFF_M

OUT = Path(__file__).resolve().parents[1] / "src" / "tetherplan" / "data" / "decompositions"
# Arms a new cell is likely to bring (`tetherplan cell init`, the tests' UR5 cells): their first plan need not wait for CoACD.
SHIPPED_URDFS = ("ur_description/urdf/ur5_robot.urdf", "ur_description/urdf/ur10_robot.urdf", "panda_description/urdf/panda.urdf")


def meshes(source: Path) -> tuple[float, dict[tuple[str, tuple], str]]:
    """A cell's (or a URDF's, at the default limit) hull standoff limit and its link meshes: (path, scale) -> the
    first link that uses it."""
    if source.suffix == ".urdf":
        limit, model = HULL_STANDOFF_M, pin.buildModelFromUrdf(str(source))
        geom = pin.buildGeomFromUrdf(model, str(source), pin.GeometryType.COLLISION, package_dirs=[str(package_share_dir())])
    else:
        config = load_cell(source)
        robot = RobotModel(config)
        limit, model, geom = config.hull_standoff, robot.model, robot.build_geometry()
    out = {}
    for obj in geom.geometryObjects:
        if isinstance(obj.geometry, coal.BVHModelBase):
            out.setdefault((obj.meshPath, tuple(np.asarray(obj.meshScale, float))), model.frames[obj.parentFrame].name)
    return limit, out


def write(name: str, arrays: dict[str, np.ndarray]) -> None:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    (OUT / f"{name}.npz").write_bytes(buffer.getvalue())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cells", nargs="*", type=Path, help="cell files or URDFs (default: config/cells/*.yaml and SHIPPED_URDFS)")
    args = parser.parse_args()
    robots = package_share_dir() / "example-robot-data" / "robots"
    cells = args.cells or [*sorted((DEFAULT_CONFIG_DIR / "cells").glob("*.yaml")), *(robots / u for u in SHIPPED_URDFS)]
    OUT.mkdir(parents=True, exist_ok=True)
    kept, done = set(), {}
    print("| cell | link | triangles | hull standoff | pieces: used | their standoff | CoACD |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for cell in cells:
        limit, found = meshes(cell)
        for (path, scale), link in sorted(found.items(), key=lambda kv: kv[1]):
            key = dec.mesh_key(path, np.array(scale))
            entry = dec.standoff_entry(path, np.array(scale))
            write(f"standoff-{key}", entry)
            kept.add(f"standoff-{key}")
            hull = float(entry["hull_standoff_m"])
            vertices, faces = dec.scaled_mesh(path, np.array(scale))
            row = f"| {cell.stem} | {link} | {len(faces)} | {1000 * hull:.1f} mm |"
            if hull <= limit:
                print(f"{row} hull | | |", flush=True)
                continue
            start = time.perf_counter()
            cost = "as above"  # a mesh two cells share is cut once
            if key not in done:
                done[key] = dec.pieces_entry(path, np.array(scale))
                cost = f"{time.perf_counter() - start:.1f} s"
            pieces = done[key]
            write(f"pieces-{key}", pieces)
            kept.add(f"pieces-{key}")
            used = "pieces" if dec.worth_it(hull, pieces) else "hull (the pieces do not halve its standoff)"
            gained = float(pieces["standoff_m"])
            print(f"{row} {len(dec.pieces_of(pieces))}: {used} | {1000 * gained:.1f} mm | {cost} |", flush=True)
    if not args.cells:  # every shipped cell's: what none of them uses any more goes
        for stale in OUT.glob("*.npz"):
            if stale.stem not in kept:
                stale.unlink()
    return 0


if __name__ == "__main__":
    sys.exit(main())
