import os

import numpy as np
import pytest
from hypothesis import settings

from tetherplan.cable.constraints import CableConstraints
from tetherplan.cell.geometry import invert, make_transform
from tetherplan.cell.workcell import default_workcell
from tetherplan.motion.evaluators import HeldToolEvaluator

# The same examples on every run, so CI passes or fails on the code alone; HYPOTHESIS_PROFILE=explore
# draws new ones (run it when touching a property-tested definition).
settings.register_profile("deterministic", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


@pytest.fixture(scope="session")
def cell():
    return default_workcell()


# The left arm holding the tool by its body, the right arm at home: the held-tool case the kernel
# and collision tests (and scripts/bench_validity.py) check states and edges of.
HELD_TCP_T_TOOL = invert(make_transform(np.diag([-1.0, 1.0, -1.0]), [-0.085, 0.0, -0.085]))


@pytest.fixture(scope="session")
def evaluator(cell):
    q_right = cell.robot.arm_q(cell.robot.q_home, "right")
    return HeldToolEvaluator(cell, "left", HELD_TCP_T_TOOL, q_right, CableConstraints(), opening=0.032)


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def down_pose(xyz) -> np.ndarray:
    """A TCP pose in the world with the gripper pointing straight down."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = xyz
    return T


# A held-tool transfer of the cable-blind planner: the right arm carries the tool to goal 2 (benchmark 2,
# unconstrained, seed 3; release 0.9's 2 cm clearance made the earlier benchmark-3 transfer's ends
# touch the palm). The straight joint move sweeps the cable 129 deg through the accumulation region
# at the wrist; the constrained planners find a way round it, the unconstrained one a corner move
# that breaks both Γ_t and θ_t.
TRANSFER_ARM = "right"
TRANSFER_TCP_T_TOOL = np.array(  # benchmark 2's unconstrained plan, seed 3: the right arm carries the tool to goal 2
    [[-0.5, 0.866025, 0.0, -0.065781], [0.0, 0.0, 1.0, 0.085], [0.866025, 0.5, 0.0, 0.108173], [0.0, 0.0, 0.0, 1.0]]
)
TRANSFER_OPENING = 0.036
TRANSFER_START = np.array([2.3921, -0.8446, 0.9046, -1.7142, 3.8034, 1.0016])
TRANSFER_GOAL = np.array([2.8501, -0.2393, 2.0562, -2.5673, 2.7523, -2.2825])
