"""The replay's distance probe: a copy of the MuJoCo model in which the cable's distance to every link is measured
(MuJoCo's contacts say only where they touch), with the links' kinds and the cable's pairs with them."""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from ..cell.parts import HOUSING_NAME
from ..defaults import CABLE_PROBE_M as PROBE_M
from .model import FRAGMENT, HOUSING, RELIEF_END, ROBOT, CellModel


def cable_pairs(model: mujoco.MjModel, data: mujoco.MjData, kind: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The contacts of the cable beyond its strain relief (edges before RELIEF_END are in the tool) with the geoms that ``kind``
    maps to a body index (>= 0): per contact that index, the cable's edge and the signed distance."""
    if data.ncon == 0:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    con = data.contact
    flex, geom, elem = con.flex, con.geom, con.elem
    first = flex[:, 0] >= 0  # the flex is the first party, the geom the second
    other = np.where(first, geom[:, 1], geom[:, 0])
    edge = np.where(first, elem[:, 0], elem[:, 1])
    mine = (first | (flex[:, 1] >= 0)) & (other >= 0)
    body, edge, dist = kind[other[mine]], edge[mine], con.dist[mine]
    keep = (body >= 0) & (edge >= RELIEF_END)
    return body[keep], edge[keep], dist[keep]


def link_kinds(model: mujoco.MjModel) -> tuple[list[str], np.ndarray]:
    """The robot links (the URDF's bodies that have geoms) and, per geom, its link's index; then the tool's parts
    (index ``len(links)``) and the table (``len(links) + 1``); -1 for the rest."""
    bodies = [model.body(model.geom_bodyid[g]).name for g in range(model.ngeom)]
    links = sorted({b for b in bodies if b != "world" and not b.startswith(FRAGMENT)})
    index = {name: i for i, name in enumerate(links)}
    kind = np.array([index.get(b, -1) for b in bodies])
    kind[[g for g in range(model.ngeom) if model.geom(g).name.startswith("tool_part_")]] = len(links)
    kind[model.geom("table").id] = len(links) + 1
    return links, kind


class Probe:
    """The cable's distance to each robot link, out to PROBE_M: a copy of the model whose cable has that contact
    margin, never stepped, so its contacts report the gap where the simulated model's (no margin: see
    ``model._solid``) report only touching.  The margin goes on the flex, not the geoms: MuJoCo widens a flex
    element's bounding box by the flex's margin only, so a geom's margin finds nothing beyond their boxes."""

    def __init__(self, cm: CellModel, kind: np.ndarray, links: int):
        self.model = m = copy.deepcopy(cm.model)
        m.flex_margin[:] = PROBE_M
        others = (kind < 0) | (kind >= links)  # the tool, the table, the eyelet: not measured, and not collided
        m.geom_contype[others] = m.geom_conaffinity[others] = 0
        # The housing meets the robot's links and the tool's parts (not the cable: the reeled cable runs inside it).
        self.housing = np.flatnonzero(m.geom_bodyid == m.body(HOUSING_NAME).id)
        self.tool_parts = np.array([g for g in range(m.ngeom) if m.geom(g).name.startswith("tool_part_")])
        m.geom_conaffinity[self.tool_parts] = HOUSING
        m.geom_contype[self.housing], m.geom_conaffinity[self.housing] = HOUSING, HOUSING | ROBOT
        m.geom_margin[self.housing] = PROBE_M
        # The tool hangs from the world, the housing is welded to it: MuJoCo's parent filter would skip the pair.
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_FILTERPARENT
        for b in {*m.geom_bodyid[self.housing], *m.geom_bodyid[self.tool_parts]}:  # the broad phase reads bodies' bits
            mine = m.geom_bodyid == b
            m.body_contype[b], m.body_conaffinity[b] = (
                np.bitwise_or.reduce(m.geom_contype[mine]),
                np.bitwise_or.reduce(m.geom_conaffinity[mine]),
            )
        self.data = mujoco.MjData(m)
        self.kind, self.links = kind, links

    def distances(self, data: mujoco.MjData, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(links,) the cable's distance to each link in the state ``data`` holds, and that of the cable's edges
        where ``upper`` is set (per edge); inf beyond PROBE_M."""
        m, d = self.model, self.data
        d.qpos[:] = data.qpos
        for stage in (mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_flex, mujoco.mj_collision):  # the positions, no constraints
            stage(m, d)
        if d.warning[mujoco.mjtWarning.mjWARN_CONTACTFULL].number:
            raise RuntimeError("the cable probe's contact buffer overflowed: its distances would be incomplete")
        body, edge, dist = cable_pairs(m, d, self.kind)
        link = body < self.links
        far = link & upper[edge]
        out = np.full((2, self.links), np.inf)
        np.minimum.at(out[0], body[link], dist[link])
        np.minimum.at(out[1], body[far], dist[far])
        return out[0], out[1]

    def housing_distances(self) -> np.ndarray:
        """(links + 1,) each robot link's and (last) the tool's distance to the balancer's housing in the state the
        last :meth:`distances` placed; inf beyond PROBE_M."""
        out = np.full(self.links + 1, np.inf)
        con = self.data.contact
        geom = con.geom[: self.data.ncon]
        mine = np.isin(geom[:, 0], self.housing) ^ np.isin(geom[:, 1], self.housing)
        other = np.where(np.isin(geom[mine, 0], self.housing), geom[mine, 1], geom[mine, 0])
        body = np.where(np.isin(other, self.tool_parts), self.links, self.kind[other])
        keep = (body >= 0) & (body <= self.links)
        np.minimum.at(out, body[keep], con.dist[: self.data.ncon][mine][keep])
        return out
