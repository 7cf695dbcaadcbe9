"""The cell drawn in a viser scene: arms and grippers with their meshes, obstacles, table, balancer,
tool and cable, and the handles that move them.

The HTML animation (:mod:`.animation`) draws into a scene it serializes; ``tetherplan serve`` draws
into each browser tab's own scene.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import trimesh

from ..cell.collision import PLACEHOLDER_LINKS
from ..cell.geometry import matrix_to_quat_wxyz
from ..cell.meshes import load_mesh
from ..cell.parts import HOUSING_NAME
from ..cell.workcell import WorkCell
from ..model.plan import Thresholds

BLUE, YELLOW, RED = (40, 110, 230), (240, 190, 20), (220, 40, 40)
TOOL_COLOUR = (230, 120, 30)
TABLE_COLOUR = (150, 120, 90)
MARKED_COLOUR = (220, 30, 30)  # a body a refused pose meets
BALANCER_COLOUR = (130, 60, 160)  # its housing, a link of the cell (balancer.housing)
# From the table top's centre: the camera in front of the robot, to its right, above the table,
# looking at the space above it (the dual UR3's: from (1.45, -0.95, 1.85) at (0.3, 0, 1.3)).
CAMERA_FROM_TABLE = np.array([1.0, -0.95, 0.82])
LOOK_FROM_TABLE = np.array([-0.15, 0.0, 0.27])


def cable_colour(theta: float, gamma: float, thresholds: Thresholds, bent_fraction: float = 0.75) -> tuple[int, int, int]:
    """The paper's Figure 1 colours: red past θ_t or Γ_t, yellow past ``bent_fraction`` of θ_t, else blue."""
    if theta > thresholds.bending_max_deg or gamma > thresholds.accumulation_max_deg:
        return RED
    return YELLOW if theta > bent_fraction * thresholds.bending_max_deg else BLUE


def wxyz(T: np.ndarray) -> tuple[float, float, float, float]:
    return matrix_to_quat_wxyz(T[:3, :3])


def mesh_of(obj: pin.GeometryObject) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a URDF geometry object: its primitive, or its mesh file (any format trimesh reads)."""
    g = obj.geometry
    if isinstance(g, coal.Box):
        shape = trimesh.creation.box(extents=2 * np.asarray(g.halfSide))
    elif isinstance(g, coal.Cylinder):
        shape = trimesh.creation.cylinder(radius=g.radius, height=2 * g.halfLength)
    elif isinstance(g, coal.Sphere):
        shape = trimesh.creation.icosphere(subdivisions=2, radius=g.radius)
    else:
        vertices, faces = load_mesh(obj.meshPath)
        return vertices * np.asarray(obj.meshScale), faces
    return shape.vertices, shape.faces


def _link_colour(name: str) -> tuple[int, int, int]:
    if name == HOUSING_NAME:
        return BALANCER_COLOUR
    if name.startswith("frame"):
        return (90, 90, 100)
    return (60, 60, 60) if "finger" in name or "palm" in name else (170, 175, 185)


def camera_pose(cell: WorkCell) -> tuple[tuple, tuple]:
    """The initial camera's position and look-at point for the cell."""
    s = cell.config
    table = np.array([np.mean(s.table_x), np.mean(s.table_y), s.table_top_z])
    return tuple(table + CAMERA_FROM_TABLE), tuple(table + LOOK_FROM_TABLE)


class CellView:
    """The cell in a viser scene (``scene``: a server's or one client's ``SceneApi``)."""

    def __init__(self, scene: object, cell: WorkCell, prefix: str = ""):
        self.scene, self.cell, self.prefix = scene, cell, prefix
        self._lines: dict[str, object] = {}
        scene.set_up_direction("+z")
        robot = cell.robot
        self.geom = robot.build_geometry()
        self.gdata = pin.GeometryData(self.geom)
        self.links, self._link_names, self._marked = [], [], frozenset()
        for k, obj in enumerate(self.geom.geometryObjects):
            name = robot.model.frames[obj.parentFrame].name
            if name in PLACEHOLDER_LINKS:
                continue
            verts, faces = mesh_of(obj)
            self.links.append((k, scene.add_mesh_simple(f"{prefix}/robot/{obj.name}", verts, faces, color=_link_colour(name))))
            self._link_names.append(name)
        s = cell.config
        (x0, x1), (y0, y1) = s.table_x, s.table_y
        self.table = scene.add_box(
            f"{prefix}/table",
            dimensions=(x1 - x0, y1 - y0, s.table_thickness),
            color=TABLE_COLOUR,
            position=((x0 + x1) / 2, (y0 + y1) / 2, s.table_top_z - s.table_thickness / 2),
        )
        self.tool_mesh = trimesh.load(s.tool_mesh, force="mesh")
        self.tool = self.add_tool(f"{prefix}/tool", TOOL_COLOUR)

    def add_tool(self, name: str, colour: tuple[int, int, int], opacity: float | None = None, T: np.ndarray | None = None) -> object:
        """A tool mesh at ``T`` (a ghost when ``opacity`` < 1)."""
        T = np.eye(4) if T is None else T
        mesh = self.tool_mesh
        return self.scene.add_mesh_simple(
            name, mesh.vertices, mesh.faces, color=colour, opacity=opacity, position=tuple(T[:3, 3]), wxyz=wxyz(T)
        )

    def pose(self, q: np.ndarray, world_T_tool: np.ndarray) -> None:
        """The arms at joints ``q``, the tool at ``world_T_tool``."""
        robot = self.cell.robot
        pin.updateGeometryPlacements(robot.model, robot.data, self.geom, self.gdata, q)
        for k, handle in self.links:
            M = self.gdata.oMg[k]
            handle.position, handle.wxyz = tuple(M.translation), wxyz(M.homogeneous)
        self.tool.position, self.tool.wxyz = tuple(world_T_tool[:3, 3]), wxyz(world_T_tool)

    def mark(self, bodies: "set[str] | frozenset[str]") -> None:
        """Draw the named bodies (links, obstacles, ``table``) in red, every other in its own colour."""
        bodies = frozenset(bodies)
        if bodies == self._marked:
            return
        for (_, handle), name in zip(self.links, self._link_names):
            handle.color = MARKED_COLOUR if name in bodies else _link_colour(name)
        self.table.color = MARKED_COLOUR if "table" in bodies else TABLE_COLOUR
        self._marked = bodies

    def cable(self, name: str, points: np.ndarray, colour: tuple[int, int, int], thickness: float = 0.008) -> None:
        """A polyline (the cable from the tool to the anchor) in one colour; drawn again, it moves
        (its points and colours updated, not a new object for the browser to build)."""
        segments = np.stack([points[:-1], points[1:]], axis=1).astype(np.float32)
        colours = np.tile(np.array(colour, dtype=np.uint8), (len(segments), 2, 1))
        line = self._lines.get(name)
        if line is not None and line.points.shape == segments.shape:
            if not (np.array_equal(line.points, segments) and np.array_equal(line.colors, colours)):  # no redraw for no change
                line.points, line.colors = segments, colours
            return
        if line is not None:
            line.remove()
        self._lines[name] = self.scene.add_line_segments(f"{self.prefix}{name}", segments, colors=colours, thickness=thickness)

    def remove(self, name: str) -> None:
        """Take a polyline drawn by :meth:`cable` out of the scene."""
        line = self._lines.pop(name, None)
        if line is not None:
            line.remove()
