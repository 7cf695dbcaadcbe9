import os

import numpy as np
import pytest
from hypothesis import settings

from tetherplan.cable.constraints import CableConstraints
from tetherplan.motion.evaluators import HeldToolEvaluator
from tetherplan.scene.geometry import invert, make_transform
from tetherplan.scene.workcell import default_workcell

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


# A held-tool transfer after a benchmark-3 plan: the right arm carries the tool from near the
# handover towards goal 3 (the start moved 0.2 rad off the plan's in release 0.7, where the
# widened cable obstacle touches the palm). The straight joint move sweeps the cable 125 deg
# through the accumulation region at the wrist, and no one-corner move is valid; the constrained
# planners find a way round it, the unconstrained do not.
TRANSFER_ARM = "right"
TRANSFER_TCP_T_TOOL = np.array(
    [[0.056641, 0.864171, 0.5, 0.001105], [0.997859, -0.065404, 0.0, 0.0], [0.032702, 0.498929, -0.866025, -0.00062], [0.0, 0.0, 0.0, 1.0]]
)
TRANSFER_OPENING = 0.0559
TRANSFER_START = np.array([2.013, 0.0882, 1.8073, -2.1045, 1.0514, -0.0787])
TRANSFER_GOAL = np.array([2.1038, -1.6072, 1.4013, -1.6087, 4.6085, 2.1435])
