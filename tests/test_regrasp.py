"""The regrasp graph: fewest key poses, seeded ties, removal and re-search."""

import numpy as np
import pytest

from tetherplan.errors import NoSequence
from tetherplan.regrasp.graph import RegraspGraph
from tetherplan.regrasp.grasps import Grasp
from tetherplan.regrasp.keyposes import KeyPose, Node
from tetherplan.scene.geometry import make_transform

# Grasps whose TCPs sit far apart on the tool, so every left/right pair may hand over.
GRASPS = [Grasp(make_transform(None, [0.2 * k, 0.0, 0.0]), 0.03) for k in range(4)]
POSES = [
    KeyPose("start", "start", np.eye(4)),
    KeyPose("h1", "handover", np.eye(4)),
    KeyPose("h2", "handover", np.eye(4)),
    KeyPose("goal", "goal", np.eye(4)),
]


def nodes(spec):
    """spec: {(arm, pose): [grasp ids]}"""
    q = np.zeros(6)
    return {key: {g: Node(key[0], g, key[1], q, q) for g in gids} for key, gids in spec.items()}


def test_single_handover_has_three_key_poses():
    graph = RegraspGraph(
        POSES, nodes({("left", 0): [0, 1], ("left", 1): [0, 1], ("right", 1): [2, 3], ("right", 3): [2, 3]}), GRASPS, ["left"], "right", 0
    )
    path = graph.search()
    assert path[0][0] == "left" and path[0][2] == 0 and path[-1] == (path[-1][0], path[-1][1], 3)
    assert graph.key_pose_count(path) == 3
    assert [k[0] for k in path] == ["left", "left", "right", "right"]


def test_fewest_key_poses_wins_over_two_handovers():
    spec = {
        ("left", 0): [0],
        ("left", 1): [0, 1],
        ("right", 1): [2],
        ("right", 2): [2],
        ("left", 2): [1],
        ("right", 3): [2],
    }
    graph = RegraspGraph(POSES, nodes(spec), GRASPS, ["left"], "right", 0)
    assert graph.key_pose_count(graph.search()) == 3


def test_more_than_one_handover_when_needed():
    # The start grasp reaches only h1; the only goal grasp (3) exists only at h2: the tool
    # goes left -> right at h1, right -> left -> right at h2.
    spec = {("left", 0): [0], ("left", 1): [0], ("right", 1): [2], ("right", 2): [2, 3], ("left", 2): [1], ("right", 3): [3]}
    graph = RegraspGraph(POSES, nodes(spec), GRASPS, ["left"], "right", 0)
    path = graph.search()
    assert sum(a[0] != b[0] for a, b in zip(path, path[1:])) >= 2


def test_ties_are_broken_by_the_seed():
    spec = {("left", 0): [0, 1], ("left", 1): [0, 1], ("left", 2): [0, 1], ("right", 1): [2, 3], ("right", 2): [2, 3], ("right", 3): [2, 3]}
    paths = {tuple(RegraspGraph(POSES, nodes(spec), GRASPS, ["left"], "right", s).search()) for s in range(12)}
    assert len(paths) > 1
    again = RegraspGraph(POSES, nodes(spec), GRASPS, ["left"], "right", 5).search()
    assert again == RegraspGraph(POSES, nodes(spec), GRASPS, ["left"], "right", 5).search()


def test_removal_and_re_search():
    spec = {("left", 0): [0], ("left", 1): [0], ("left", 2): [0], ("right", 1): [2], ("right", 2): [3], ("right", 3): [2, 3]}
    graph = RegraspGraph(POSES, nodes(spec), GRASPS, ["left"], "right", 0)
    first = graph.search()
    handover = next((a, b) for a, b in zip(first, first[1:]) if a[0] != b[0])
    graph.remove(*handover)
    second = graph.search()
    assert second != first and handover not in list(zip(second, second[1:]))
    graph.remove(second[0])
    with pytest.raises(NoSequence):
        graph.search()


class _Costs:
    """A chain cost like low_torque's: node loads, and per chain a load plus a surcharge."""

    def __init__(self, node_loads, chain_costs):
        self.node_loads, self.chain_costs = node_loads, chain_costs

    def node(self, key):
        return self.node_loads[key[1]]

    def chain(self, keys):
        return self.chain_costs[(keys[1][1], keys[2][1])]


def test_a_chain_whose_straight_transfer_fails_wins_when_it_loads_the_wrists_much_less():
    """Chain costs are one number in N·m, surcharges included: a collision-free chain with a
    heavy load loses to one whose straight motion needs a search (+1 N·m) but loads far less."""
    spec = {("left", 0): [0, 1], ("left", 1): [0, 1], ("right", 1): [2, 3], ("right", 3): [2, 3]}
    heavy_but_straight, light_needs_search = 3.0, 0.4 + 1.0
    costs = {(0, 2): heavy_but_straight, (0, 3): heavy_but_straight, (1, 2): heavy_but_straight, (1, 3): light_needs_search}
    for seed in range(5):
        graph = RegraspGraph(POSES, nodes(spec), GRASPS, ["left"], "right", seed, _Costs([1.0, 1.0, 1.0, 1.0], costs))
        path = graph.search()
        assert (path[1][1], path[2][1]) == (1, 3)
