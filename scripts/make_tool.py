"""Build the tethered tool's meshes (a drill/driver like the paper's 3D-printed tool).

Writes ``src/tetherplan/data/tool.stl`` (the watertight union, used for grasp sampling and
drawing) and one convex-friendly STL per part for collision checking.  The tool frame has
its origin at the cable connection point on the back face and z along that face's outward
normal, so the body extends along -z.

    python scripts/make_tool.py      # needs the dev extra (manifold3d for the boolean union)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

OUT = Path(__file__).resolve().parents[1] / "src" / "tetherplan" / "data"

BODY_RADIUS, BODY_LENGTH = 0.028, 0.15
NOSE_RADIUS, NOSE_LENGTH = 0.008, 0.045
HANDLE_SIZE = (0.11, 0.032, 0.036)  # along -x (grip), y (jaw width), z
HANDLE_CENTER = (-0.075, 0.0, -0.085)


def _cylinder(radius: float, z0: float, z1: float) -> trimesh.Trimesh:
    mesh = trimesh.creation.cylinder(radius=radius, height=z1 - z0, sections=48)
    mesh.apply_translation((0, 0, (z0 + z1) / 2))
    return mesh


def primitives() -> tuple[trimesh.Trimesh, trimesh.Trimesh, trimesh.Trimesh]:
    body = _cylinder(BODY_RADIUS, -BODY_LENGTH, 0.0)
    nose = _cylinder(NOSE_RADIUS, -BODY_LENGTH - NOSE_LENGTH, -BODY_LENGTH + 0.001)
    handle = trimesh.creation.box(extents=HANDLE_SIZE)
    handle.apply_translation(HANDLE_CENTER)
    return body, nose, handle


def main() -> None:
    body, nose, handle = primitives()
    tool = trimesh.boolean.union([body, nose, handle], engine="manifold")
    assert tool.is_watertight and tool.is_volume, "tool union is not watertight"
    OUT.mkdir(parents=True, exist_ok=True)
    tool.export(OUT / "tool.stl")
    # Collision parts are convex: the body with its nose as one hull, and the handle box.
    trimesh.util.concatenate([body, nose]).convex_hull.export(OUT / "tool_body.stl")
    handle.export(OUT / "tool_handle.stl")
    extent = np.ptp(tool.vertices, axis=0)
    print(f"wrote {OUT}/tool*.stl; extents {np.round(extent, 3)} m, volume {tool.volume * 1e6:.0f} cm^3")


if __name__ == "__main__":
    main()
