"""Validity of one arm's motion while it holds the tool: collision, bending, accumulation.

:class:`HeldToolEvaluator` is the batched core behind the OMPL plugins: it maps joint
configurations of the moving arm to collision results (one C++ call per batch), cable
directions in the tool frame and bending angles (vectorised numpy), and integrates the
accumulators along an edge.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import numpy as np

from .cable import MAX_STEP_DEG, AccumulationRegion, accumulate, bending_angle, gamma, max_step_deg
from .collision import CollisionQuery
from .errors import ConfigError
from .geometry import invert
from .workcell import WorkCell

JOINT_STEP = 0.05  # rad: the densest joint step between evaluated (and output) states


@dataclass(frozen=True)
class CableConstraints:
    """Thresholds in degrees; either constraint can be switched off (the unconstrained planner)."""

    bending: bool = True
    bending_max_deg: float = 120.0
    accumulation: bool = True
    accumulation_max_deg: float = 90.0
    w_theta_deg: float = 45.0
    w_phi_deg: float = 45.0
    cable_collision: bool = True

    def __post_init__(self):
        for name, low, high in (
            ("bending_max_deg", 0.0, 180.0),
            ("accumulation_max_deg", 0.0, np.inf),
            ("w_theta_deg", 0.0, 180.0),
            ("w_phi_deg", 0.0, 180.0),
        ):
            value = getattr(self, name)
            if not low < value <= high:  # NaN fails every comparison
                raise ConfigError(f"{name}: {value} is out of range ({low:g}, {high:g}]")

    @classmethod
    def off(cls) -> "CableConstraints":
        return cls(bending=False, accumulation=False, cable_collision=False)


@dataclass
class EdgeResult:
    """A densely evaluated edge: states, bending, accumulators after each state, verdict."""

    q: np.ndarray  # (M,6), first row the edge's start
    theta_deg: np.ndarray
    a_theta: np.ndarray
    a_phi: np.ndarray
    collision_free: bool | None  # None: not checked, the cable constraints failed first
    valid: bool

    @property
    def gamma_deg(self) -> np.ndarray:
        return gamma(self.a_theta, self.a_phi)


class HeldToolEvaluator:
    """Everything fixed for one transfer motion: arm, grasp, the other arm, thresholds."""

    def __init__(
        self,
        cell: WorkCell,
        arm: str,
        tcp_T_tool: np.ndarray,
        q_other: np.ndarray,
        constraints: CableConstraints = CableConstraints(),
        opening: float = 0.0,
    ):
        self.cell, self.arm, self.constraints = cell, arm, constraints
        self.robot = cell.robot
        self.tcp_T_tool = np.asarray(tcp_T_tool, dtype=float)
        other = "right" if arm == "left" else "left"
        self.q_full = cell.robot.q_home.copy()
        self.q_full[self.robot.arms[other].q_slice] = q_other
        self.checker = cell.prepare(
            CollisionQuery(
                holding=arm,
                tcp_T_tool=self.tcp_T_tool,
                openings={arm: opening},
                touching=frozenset({arm}),
                moving=frozenset({arm}),
                cable=constraints.cable_collision,
            )
        )
        hand = invert(self.tcp_T_tool)[:3, 3]  # the TCP in the tool frame: p_c -> TCP
        self.region = AccumulationRegion.from_hand(hand, constraints.w_theta_deg, constraints.w_phi_deg)
        self.anchor = cell.anchor

    @property
    def carries_accumulation(self) -> bool:
        return self.constraints.accumulation

    def relaxed(self) -> "HeldToolEvaluator":
        """The same evaluator without the accumulation constraint (for bidirectional search)."""
        out = copy.copy(self)
        out.constraints = dataclasses.replace(self.constraints, accumulation=False)
        return out

    def path_within_limits(self, path) -> bool:
        c = self.constraints
        return (not c.bending or path.theta_deg.max() <= c.bending_max_deg) and (
            not c.accumulation or path.gamma_deg.max() <= c.accumulation_max_deg
        )

    def full(self, q_arm: np.ndarray) -> np.ndarray:
        Q = np.tile(self.q_full, (len(q_arm), 1))
        Q[:, self.robot.arms[self.arm].q_slice] = q_arm
        return Q

    def tool_poses(self, q_arm: np.ndarray) -> np.ndarray:
        return self.robot.tcp_poses_batch(self.arm, np.atleast_2d(q_arm)) @ self.tcp_T_tool

    def cable(self, q_arm: np.ndarray, world_T_tool: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Cable directions b in the tool frame (N,3) and bending angles theta (N,) in degrees."""
        if world_T_tool is None:
            world_T_tool = self.tool_poses(q_arm)
        beta = self.anchor - world_T_tool[:, :3, 3]
        R = world_T_tool[:, :3, :3]
        b = np.einsum("nji,nj->ni", R, beta)
        b /= np.linalg.norm(b, axis=1, keepdims=True)
        return b, bending_angle(R[:, :, 2], beta)

    def states_valid(self, q_arm: np.ndarray) -> np.ndarray:
        """Collision-free (tool, cable, its length) and, if enabled, within the bending threshold."""
        q_arm = np.atleast_2d(q_arm)
        world_T_tool = self.tool_poses(q_arm)
        ok = self.checker.check(self.full(q_arm), world_T_tool)
        if self.constraints.bending:
            ok &= self.cable(q_arm, world_T_tool)[1] <= self.constraints.bending_max_deg
        return ok

    def densify(self, q1: np.ndarray, q2: np.ndarray):
        """States from q1 to q2 with joint steps <= JOINT_STEP and cable turns <= MAX_STEP_DEG.

        Returns the states (M,6), their tool poses, cable directions and bending angles.
        """
        n = max(1, int(np.ceil(np.max(np.abs(q2 - q1)) / JOINT_STEP)))
        for _ in range(6):
            Q = q1 + np.linspace(0.0, 1.0, n + 1)[:, None] * (q2 - q1)
            world_T_tool = self.tool_poses(Q)
            b, theta = self.cable(Q, world_T_tool)
            step = max_step_deg(b)
            if step <= MAX_STEP_DEG:
                break
            n = int(np.ceil(n * step / MAX_STEP_DEG * 1.1))
        return Q, world_T_tool, b, theta

    def edge(self, q1: np.ndarray, q2: np.ndarray, start=(0.0, 0.0), check_collision: bool = True) -> EdgeResult:
        """Evaluate the straight joint motion q1 -> q2 with accumulators carried in from q1."""
        Q, world_T_tool, b, theta = self.densify(np.asarray(q1, float), np.asarray(q2, float))
        a_theta, a_phi = accumulate(b, self.region, start)
        c = self.constraints
        valid = True
        if c.bending:
            valid &= bool(np.all(theta <= c.bending_max_deg))
        if c.accumulation:
            valid &= bool(np.all(gamma(a_theta, a_phi) <= c.accumulation_max_deg))
        # The cable test is cheap numpy; the collision batch runs only for edges that pass it.
        free = None
        if check_collision and valid:
            free = self.checker.all_free(self.full(Q[1:]), world_T_tool[1:])
        return EdgeResult(Q, theta, a_theta, a_phi, free, valid and free is not False)
