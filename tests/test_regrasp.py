"""The regrasp graph: fewest key poses, seeded ties, removal and re-search."""

import numpy as np
import pytest

from tetherplan.cell.geometry import make_transform
from tetherplan.errors import NoSequence
from tetherplan.regrasp.graph import RegraspGraph
from tetherplan.regrasp.grasps import Grasp
from tetherplan.regrasp.keyposes import KeyPose, Node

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


def test_a_chain_set_aside_gives_way_to_the_next_cheapest():
    """The low_torque objective's candidates: each search after a chain is set aside (planned in full) offers
    the next cheapest, until the shortlist is spent."""
    spec = {("left", 0): [0, 1], ("left", 1): [0, 1], ("right", 1): [2, 3], ("right", 3): [2, 3]}
    costs = {(0, 2): 1.0, (0, 3): 2.0, (1, 2): 3.0, (1, 3): 4.0}
    graph = RegraspGraph(POSES, nodes(spec), GRASPS, ["left"], "right", 0, _Costs([1.0, 1.0, 1.0, 1.0], costs))
    seen = []
    for _ in range(4):
        path = graph.search()
        seen.append(costs[(path[1][1], path[2][1])])
        graph.set_aside(path)
    assert seen == [1.0, 2.0, 3.0, 4.0]
    with pytest.raises(NoSequence):
        graph.search()


def _chains_using_no_removed_edge(graph):
    """Brute force: every one-handover chain whose three edges all survive (the reference for
    the graph's index, which masks chains as edges go)."""
    index = graph._handover_index()
    chains = [index.chains[i] for i in range(len(index.chains))]
    return [c for c in chains if not any((a, b) in graph.removed_edges for a, b in zip(c, c[1:]))]


def test_removing_edges_masks_exactly_the_chains_that_use_them():
    spec = {(arm, p): [0, 1, 2, 3] for arm in ("left", "right") for p in range(4)}
    graph = RegraspGraph(POSES, nodes(spec), GRASPS, ["left"], "right", 0, _Costs([0.4, 0.1, 0.3, 0.2], {}))
    graph._chain_cost = lambda keys: 0.0  # every shortlisted chain ties: the node costs decide the shortlist
    rng = np.random.default_rng(3)
    index = graph._handover_index()
    for _ in range(12):
        live = [index.chains[i] for i in index.live()]
        assert live == _chains_using_no_removed_edge(graph)
        chain = live[rng.integers(len(live))]
        edge = list(zip(chain, chain[1:]))[rng.integers(3)]
        graph.remove(*edge)
    shortlist = [index.chains[i] for i in index.shortlist(5)]
    loads = [np.mean([graph.cost.node(k) for k in c]) for c in shortlist]
    assert loads == sorted(loads) and all(c in _chains_using_no_removed_edge(graph) for c in shortlist)


def test_an_unreachable_handover_is_refused_with_the_failure_the_leg_would_meet(cell):
    """The taker's pre-grasp pose and straight approach at a handover are checked before any of the
    chain's motions: the preflight must report what planning the leg up to there reports."""
    from tetherplan.errors import MotionFailure
    from tetherplan.io.task_file import task_for_goals
    from tetherplan.regrasp.planner import Planner
    from tetherplan.regrasp.sequence import MotionSettings, SequenceBuilder, start_state

    planner = Planner(cell, task_for_goals([2]), "proposed")
    settings = MotionSettings(planner.planner, 0, float("inf"), 10.0, planner.task.motion_edge_budget)
    builder = SequenceBuilder(cell, planner.grasps, planner.constraints, settings, start_state(cell, cell.robot.q_home, planner.task.start))
    start, goal = KeyPose("start", "start", planner.task.start), KeyPose("goal", "goal", planner.task.goals[0])
    graph, poses = planner._leg_graph(start, goal, None, 7919)
    seen = {"blocked": 0, "invalid_goal": 0, None: 0}
    for _ in range(40):
        keys = graph.search()
        ka, kb = next((a, b) for a, b in zip(keys, keys[1:]) if a[0] != b[0])
        found = builder.handover_failure(graph.node(ka), graph.node(kb), (ka, kb))
        saved = builder.snapshot()
        try:
            builder.leg([graph.node(k) for k in keys], keys, len(poses) - 1)
            met = None
        except MotionFailure as failure:
            met = failure
        builder.restore(saved)
        if found is not None:  # the leg fails too: at the handover as found, unless an earlier motion fails first
            assert met is not None
            assert met.element != found.element or (met.kind, met.reason) == (found.kind, found.reason)
        elif met is not None and met.element == (ka, kb):  # the leg got to the handover: the taker's own search may fail
            assert (met.kind, met.reason) not in (("transit", "invalid_goal"), ("approach", "blocked"), ("approach", "ik_branch"))
        seen[None if found is None else found.reason] += 1
        graph.remove(*(met.element if met is not None else (ka, kb)))
    assert seen["blocked"] and seen["invalid_goal"] and seen[None]


@pytest.mark.parametrize("goal", [3, 4])
def test_the_objectives_reach_verdicts_are_what_the_planner_meets(cell, goal):
    """The low-torque objective charges a chain for a blocked straight transit from home to its pick
    and for a blocked way home after its place (the tool resting; its cable is the usual obstacle).
    Its verdicts must be the planner's: straight where it predicts free, a search where blocked."""
    from tetherplan.io.task_file import task_for_goals
    from tetherplan.regrasp.objective import REACH_NM
    from tetherplan.regrasp.planner import Planner

    task = task_for_goals([goal])
    planner = Planner(cell, task, "proposed")
    plan = planner.plan(0)
    graph, poses = planner._leg_graph(KeyPose("start", "start", task.start), KeyPose("goal", "goal", task.goals[0]), None, 7919)
    robot, objective = cell.robot, graph.cost
    pick_transit, way_home = plan.segments[0], [s for s in plan.segments if s.kind == "home"][-1]

    def node(arm, pose, q_pre):
        # A depart ends on its IK-tracked line, within IK tolerance of the node's pre-pose.
        return next((arm, g, pose) for g, n in graph.nodes[(arm, pose)].items() if np.allclose(n.q_pre, q_pre, atol=1e-6))

    first = node(pick_transit.arm, 0, robot.arm_q(pick_transit.q[-1], pick_transit.arm))
    last = node(way_home.arm, len(poses) - 1, robot.arm_q(way_home.q[0], way_home.arm))
    pick, place = graph.node(first), graph.node(last)
    home = robot.q_home
    blocked_pick = objective._reach(pick.arm, robot.arm_q(home, pick.arm), pick.q_pre, task.start)
    placed_T_tool = robot.tcp_poses_batch(place.arm, place.q[None])[0] @ planner.grasps[place.grasp].tcp_T_tool
    blocked_home = objective._reach(place.arm, place.q_pre, robot.arm_q(home, place.arm), placed_T_tool)
    assert (pick_transit.path.stats["search"] == "straight") == (blocked_pick == 0)
    assert (way_home.path.stats["search"] == "straight") == (blocked_home == 0)
    assert objective._reaches(first, last) == REACH_NM * (blocked_pick + blocked_home)
