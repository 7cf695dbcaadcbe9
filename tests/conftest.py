import numpy as np
import pytest

from tetherplan.scene.workcell import default_workcell


@pytest.fixture(scope="session")
def cell():
    return default_workcell()


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def down_pose(xyz) -> np.ndarray:
    """A TCP pose in the world with the gripper pointing straight down."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = xyz
    return T
