"""What ends a replay as an accident, as the paper counts them (its Table 2's ⊘): the robot stopping itself or
the cable being pulled, rather than a reading of torque.

The arms are kinematic in the replay: they never yield, so a cable caught between a link and the tool, or
pulled onto the reel's stop, reads whatever force the contact solver needs (hundreds of newtons).  A real arm
would have stopped: a UR's protective stop trips on the force it senses (150 N by default) or the torque its
wrist can give.  So the replay ends at the first of:

- **squeeze**: the cable pressing on one robot link (or a fixed body of the cell) harder than
  ``physics.protective_stop_force_n`` (the sum of the normal forces of that link's contacts with it);
- **protective stop**: a wrist force/torque sensor reading more than ``physics.protective_stop_force_n`` or
  ``physics.protective_stop_torque_nm``;
- **pulled onto the stop**: a stop resting on the eyelet while the tension at the tool passes
  ``physics.max_tension_ratio`` times the balancer's — the robot pulling the cable out of a reel that has
  none left;
- **housing**: a robot link or the tool touching the balancer's housing.

Wrist means then cover the run up to the accident (the records end there).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..cell.workcell import WorkCell
from .model import ARMS, CellModel


@dataclass(frozen=True)
class Accident:
    t_s: float
    kind: str  # squeeze, protective stop, pulled onto the stop, housing
    link: str  # the link pressed, the arm's wrist, "reel", or what touched the housing

    def to_json(self) -> dict:
        return {"t_s": round(self.t_s, 3), "kind": self.kind, "link": self.link}


class Watch:
    """Checks the simulated cell for an accident: every step (forces), and at every record (tension, housing)."""

    def __init__(self, cell: WorkCell, cm: CellModel, links: list[str], kind: np.ndarray):
        s = cell.config
        self.cm, self.links, self.kind = cm, links, kind
        self.force_limit, self.torque_limit = s.protective_stop_force_n, s.protective_stop_torque_nm
        self.tension_limit = s.max_tension_ratio * s.tension
        m = cm.model
        address = lambda name: int(m.sensor_adr[m.sensor(name).id])
        self.wrists = {arm: (address(f"{arm}_force"), address(f"{arm}_torque")) for arm in ARMS}
        self._force = np.zeros(6)

    def step(self, now: float) -> Accident | None:
        """A squeeze or a protective stop in the state just stepped."""
        d = self.cm.data
        for arm, (f, t) in self.wrists.items():
            if np.linalg.norm(d.sensordata[f : f + 3]) > self.force_limit or np.linalg.norm(d.sensordata[t : t + 3]) > self.torque_limit:
                return Accident(now, "protective stop", f"{arm} wrist")
        pressed = self._pressed()
        if pressed is not None:
            return Accident(now, "squeeze", pressed)
        return None

    def _pressed(self) -> str | None:
        """The link the cable presses hardest, if that is over the force limit."""
        m, d = self.cm.model, self.cm.data
        if d.ncon == 0:
            return None
        con = d.contact
        flex, geom = con.flex[: d.ncon], con.geom[: d.ncon]
        other = np.where(flex[:, 0] >= 0, geom[:, 1], geom[:, 0])
        mine = np.flatnonzero(((flex[:, 0] >= 0) | (flex[:, 1] >= 0)) & (other >= 0))
        pressed = self.kind[other[mine]]
        mine = mine[(pressed >= 0) & (pressed != len(self.links))]  # links, obstacles and the table; not the tool
        if len(mine) == 0:
            return None
        total = np.zeros(len(self.links) + 2)
        for i in mine:
            mujoco.mj_contactForce(m, d, int(i), self._force)
            total[self.kind[other[i]]] += abs(self._force[0])  # the normal force, in the contact frame
        worst = int(np.argmax(total))
        return [*self.links, "tool", "table"][worst] if total[worst] > self.force_limit else None

    def take(self, now: float, tension: float, on_stop: bool, housing: list[str]) -> Accident | None:
        """At a record: the cable pulled onto a stop, or the housing touched."""
        if on_stop and tension > self.tension_limit:
            return Accident(now, "pulled onto the stop", "reel")
        touched = [b for b in housing if b != "cable"]
        if touched:
            return Accident(now, "housing", touched[0])
        return None
