"""The regrasp graph: grasps at key poses, searched for the sequence with the fewest key poses.

Vertices are nodes (arm, grasp, key pose).  A *transfer* edge joins two nodes of the same
arm and grasp at different key poses (one more key pose); a *handover* edge joins a left and
a right node at the same handover pose whose jaw centres are apart (no new key pose).  The
pick arm's nodes at the start are the sources, the place arm's nodes at the goal the sinks.

The search enumerates the shortest chains directly: first pick-and-place by one arm (two key
poses), then one handover (three); a uniformly random one of the shortest chains is returned,
drawn with the task's seed.  Longer chains (several handovers) come from a shortest-path
search over the whole graph, built only when no short chain is left (transfers weigh 1,
handovers 0.1 so that needless extra handovers lose; a small random perturbation breaks
ties).  Whatever the motion planner finds infeasible is removed with :meth:`remove`.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Protocol

import networkx as nx
import numpy as np

from ..cell.geometry import invert
from ..cell.robot import other_arm
from ..errors import NoSequence
from .grasps import Grasp
from .keyposes import KeyPose, Node

SOURCE, SINK = "source", "sink"
MIN_JAW_DISTANCE = 0.07  # m between the two TCPs of a handover pair
HANDOVER_WEIGHT = 0.1  # < 1, so key poses dominate, yet a needless extra handover costs
LOAD_WEIGHT = 0.005  # per N·m of node cost: a few N·m stay below a handover's weight
SHORTLIST = 24  # chains costed in full (``ChainCost.chain``), the lowest node cost first


class ChainCost(Protocol):
    def node(self, key: tuple) -> float: ...

    def chain(self, keys: list[tuple]) -> float: ...


class HandoverChains:
    """The chains with one handover, as grasp-index arrays: there can be 10⁵ of them per search,
    so they are built as lists of node keys only when drawn or costed in full."""

    def __init__(self, giver: str, taker: str, start: int, goal: int):
        self.giver, self.taker, self.start, self.goal = giver, taker, start, goal
        self.h = self.a = self.b = np.zeros(0, dtype=int)

    def extend(self, h: int, a: np.ndarray, b: np.ndarray) -> None:
        """Chains through handover pose ``h``: the giver holds grasp a[i], the taker takes b[i]."""
        self.h = np.concatenate([self.h, np.full(len(a), h, dtype=int)])
        self.a, self.b = np.concatenate([self.a, a]), np.concatenate([self.b, b])

    def __len__(self) -> int:
        return len(self.h)

    def __getitem__(self, i: int) -> list[tuple]:
        h, a, b = int(self.h[i]), int(self.a[i]), int(self.b[i])
        return [(self.giver, a, self.start), (self.giver, a, h), (self.taker, b, h), (self.taker, b, self.goal)]

    def mean_cost(self, table: Callable[[str, int], np.ndarray]) -> np.ndarray:
        """The mean node cost of every chain, summed in chain order (the value np.mean gives);
        ``table(arm, pose)[grasp]`` is a node's cost."""
        total = _node_costs(table, self.giver, self.a, self.start) + _node_costs(table, self.giver, self.a, self.h)
        return (total + _node_costs(table, self.taker, self.b, self.h) + _node_costs(table, self.taker, self.b, self.goal)) / 4


def _node_costs(table: Callable[[str, int], np.ndarray], arm: str, grasps: np.ndarray, pose: np.ndarray | int) -> np.ndarray:
    """The cost of node (arm, grasps[i], pose[i]) for every i."""
    if np.ndim(pose) == 0:
        return table(arm, int(pose))[grasps]
    out = np.empty(len(grasps))
    for p in np.unique(pose):
        at = pose == p
        out[at] = table(arm, int(p))[grasps[at]]
    return out


class _HandoverIndex:
    """The one-handover chains of a graph, which of them an edge removal has cut, and (with a node
    cost) their stable order by mean node cost."""

    def __init__(self, chains: HandoverChains, static: np.ndarray | None):
        self.chains = chains
        self.alive = np.ones(len(chains), dtype=bool)
        self.order = None if static is None else np.argsort(static, kind="stable")

    def live(self) -> np.ndarray:
        """The indices of the chains no removal has cut, in chain order."""
        return np.flatnonzero(self.alive)

    def shortlist(self, n: int) -> np.ndarray:
        """The first ``n`` live chains by node cost (ties in chain order)."""
        return self.order[self.alive[self.order]][:n]

    def cut(self, x: tuple, y: tuple) -> None:
        """Drop the chains that use edge x -> y: the giver's transfer to a handover pose, the
        handover itself, or the taker's transfer from it to the goal."""
        c = self.chains
        if x[0] == y[0] == c.giver and x[1] == y[1] and x[2] == c.start:
            self.alive &= (c.h != y[2]) | (c.a != x[1])
        elif x[0] == c.giver and y[0] == c.taker and x[2] == y[2]:
            self.alive &= (c.h != x[2]) | (c.a != x[1]) | (c.b != y[1])
        elif x[0] == y[0] == c.taker and x[1] == y[1] and y[2] == c.goal:
            self.alive &= (c.h != x[2]) | (c.b != x[1])


class RegraspGraph:
    def __init__(
        self,
        poses: list[KeyPose],
        nodes: dict,
        grasps: list[Grasp],
        pick_arms: list[str],
        place_arm: str,
        seed: int,
        cost: ChainCost | None = None,
    ):
        """``nodes[(arm, pose_index)]`` maps grasp id -> Node; pose 0 is the start, the last the goal.

        ``cost`` (optional): what nodes and chains cost, e.g. the wrist load of the low-torque objective.
        """
        self.cost = cost
        self.poses, self.nodes = poses, nodes
        self.pick_arms, self.place_arm = tuple(pick_arms), place_arm
        self.rng = np.random.default_rng(seed)
        self.start, self.goal = 0, len(poses) - 1
        self.handover_poses = [p for p, pose in enumerate(poses) if pose.kind == "handover"]
        self.tcp_in_tool = np.array([invert(g.tcp_T_tool)[:3, 3] for g in grasps])
        self.removed_nodes: set = set()
        self.removed_edges: set = set()
        self._graph: nx.DiGraph | None = None
        self._tables: dict[tuple[str, int], np.ndarray] = {}
        # A search follows every failure, and one leg can see dozens: what does not change with an
        # edge removed (the alive grasps, the one-handover chains, their node-cost order, a chain's
        # cost) is kept, and a removal only masks the chains it cuts.
        self._alive_sets: dict[tuple[str, int], set[int]] = {}
        self._handovers: _HandoverIndex | None = None
        self._chain_costs: dict[tuple, float] = {}
        self.planned: set[tuple] = set()  # chains already planned in full (the objective's candidates): not offered again

    @staticmethod
    def key(node: Node) -> tuple:
        return (node.arm, node.grasp, node.pose)

    def node(self, key: tuple) -> Node:
        arm, gid, p = key
        return self.nodes[(arm, p)][gid]

    # -- removal -----------------------------------------------------------------------
    def remove(self, a: tuple, b: tuple | None = None) -> None:
        """Drop an edge (a, b) (both directions of a handover), or the node a with its edges."""
        if b is None:
            self.removed_nodes.add(a)
            self._alive_sets.pop((a[0], a[2]), None)
            self._handovers = None
            if self._graph is not None and a in self._graph:
                self._graph.remove_node(a)
            return
        gone = {(a, b), (b, a)} if a[0] != b[0] else {(a, b)}
        self.removed_edges |= gone
        if self._handovers is not None:
            for edge in sorted(gone):
                self._handovers.cut(*edge)
        if self._graph is not None:
            self._graph.remove_edges_from([e for e in gone if self._graph.has_edge(*e)])

    def _alive(self, arm: str, p: int) -> set[int]:
        if (arm, p) not in self._alive_sets:
            self._alive_sets[(arm, p)] = {g for g in self.nodes.get((arm, p), {}) if (arm, g, p) not in self.removed_nodes}
        return self._alive_sets[(arm, p)]

    def _edge_ok(self, a: tuple, b: tuple) -> bool:
        return (a, b) not in self.removed_edges

    # -- search --------------------------------------------------------------------------
    def search(self) -> list[tuple]:
        """Node keys of a shortest chain (fewest key poses).

        Without a node cost, a uniformly random one of them; with one (the ``low_torque``
        objective), the one whose nodes' mean cost is lowest, ties at random.
        """
        direct = self._direct()
        if direct:
            static = None if self.cost is None else np.array([np.mean([self.cost.node(k) for k in c]) for c in direct])
            shortlist = None if static is None else np.argsort(static, kind="stable")[:SHORTLIST]
            return direct[self._pick(direct, np.arange(len(direct)), shortlist)]
        index = self._handover_index()
        live = index.live()
        if len(live):
            return index.chains[self._pick(index.chains, live, None if self.cost is None else index.shortlist(SHORTLIST))]
        return self._general()

    def set_aside(self, keys: list[tuple]) -> None:
        """A chain planned in full: the next search offers the next cheapest instead."""
        self.planned.add(tuple(keys))

    def _pick(self, chains: HandoverChains | list[list[tuple]], live: np.ndarray, shortlist: np.ndarray | None) -> int:
        """The index of one of the chains: without a cost, uniformly random among ``live``; with
        one, the cheapest in full of ``shortlist`` (the live chains of lowest node cost, less those
        set aside), ties at random."""
        if self.cost is None:
            return int(live[self.rng.integers(len(live))])
        shortlist = [i for i in shortlist if tuple(chains[i]) not in self.planned]
        if not shortlist:
            raise NoSequence("every chain of the shortlist has been planned")
        costs = [self._chain_cost(chains[i]) for i in shortlist]
        lowest = min(costs)
        best = [i for i, c in zip(shortlist, costs) if c <= lowest + 1e-9]
        return int(best[self.rng.integers(len(best))])

    def _chain_cost(self, keys: list[tuple]) -> float:
        key = tuple(keys)
        if key not in self._chain_costs:
            self._chain_costs[key] = self.cost.chain(keys)
        return self._chain_costs[key]

    def _cost_table(self, arm: str, p: int) -> np.ndarray:
        """Node costs at (arm, pose p) indexed by grasp id (NaN where there is no node), built once."""
        if (arm, p) not in self._tables:
            table = np.full(len(self.tcp_in_tool), np.nan)
            for g in self.nodes.get((arm, p), {}):
                table[g] = self.cost.node((arm, g, p))
            self._tables[(arm, p)] = table
        return self._tables[(arm, p)]

    def _direct(self) -> list[list[tuple]]:
        arm, s, g = self.place_arm, self.start, self.goal
        if arm not in self.pick_arms:
            return []
        both = self._alive(arm, s) & self._alive(arm, g)
        return [[(arm, k, s), (arm, k, g)] for k in sorted(both) if self._edge_ok((arm, k, s), (arm, k, g))]

    def _handover_index(self) -> _HandoverIndex:
        """Every one-handover chain through alive nodes, built again only when a node goes."""
        if self._handovers is None:
            self._handovers = self._build_handovers()
        return self._handovers

    def _build_handovers(self) -> _HandoverIndex:
        taker = self.place_arm
        giver = other_arm(taker)
        chains = HandoverChains(giver, taker, self.start, self.goal)
        if giver in self.pick_arms:
            for h in self.handover_poses:
                gives = np.array(sorted(self._alive(giver, self.start) & self._alive(giver, h)), dtype=int)
                takes = np.array(sorted(self._alive(taker, h) & self._alive(taker, self.goal)), dtype=int)
                if not len(gives) or not len(takes):
                    continue
                gap = np.linalg.norm(self.tcp_in_tool[gives][:, None] - self.tcp_in_tool[takes][None], axis=2)
                i, j = np.nonzero(gap >= MIN_JAW_DISTANCE)
                chains.extend(h, gives[i], takes[j])
        static = None if self.cost is None else chains.mean_cost(self._cost_table)
        index = _HandoverIndex(chains, static)
        for edge in sorted(self.removed_edges):
            index.cut(*edge)
        return index

    def _general(self) -> list[tuple]:
        if self._graph is None:
            self._graph = self._build()
        try:
            path = nx.dijkstra_path(self._graph, SOURCE, SINK, weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            raise NoSequence("no chain of key poses links the start to the goal") from None
        return path[1:-1]

    def _build(self) -> nx.DiGraph:
        graph = nx.DiGraph()

        def edge(a: object, b: object, weight: float, kind: str) -> None:
            if (a, b) not in self.removed_edges:
                graph.add_edge(a, b, weight=weight + 1e-3 * self.rng.random(), kind=kind)

        for (arm, p), _by_grasp in self.nodes.items():
            for gid in self._alive(arm, p):
                if p == self.start and arm in self.pick_arms:
                    edge(SOURCE, (arm, gid, p), self._load_weight((arm, gid, p)), "pick")
                if p == self.goal and arm == self.place_arm:
                    edge((arm, gid, p), SINK, 0.0, "place")
        for arm in sorted({a for a, _ in self.nodes}):
            at: dict[int, list[int]] = {}
            for p in range(len(self.poses)):
                for gid in self._alive(arm, p):
                    at.setdefault(gid, []).append(p)
            for gid, ps in at.items():
                for p1, p2 in itertools.permutations(ps, 2):
                    if p1 != self.goal and p2 != self.start:
                        edge((arm, gid, p1), (arm, gid, p2), 1.0 + self._load_weight((arm, gid, p2)), "transfer")
        for h in self.handover_poses:
            left, right = sorted(self._alive("left", h)), sorted(self._alive("right", h))
            for gl, gr in itertools.product(left, right):
                if np.linalg.norm(self.tcp_in_tool[gl] - self.tcp_in_tool[gr]) >= MIN_JAW_DISTANCE:
                    edge(("left", gl, h), ("right", gr, h), HANDOVER_WEIGHT + self._load_weight(("right", gr, h)), "handover")
                    edge(("right", gr, h), ("left", gl, h), HANDOVER_WEIGHT + self._load_weight(("left", gl, h)), "handover")
        return graph

    def _load_weight(self, key: tuple) -> float:
        """A node's cost as an edge weight, small enough that key poses and handovers still dominate."""
        return 0.0 if self.cost is None else LOAD_WEIGHT * self.cost.node(key)

    @staticmethod
    def key_pose_count(path: list[tuple]) -> int:
        """Key poses visited: the start plus one per transfer (a handover stays at its pose)."""
        return 1 + sum(1 for a, b in zip(path, path[1:]) if a[2] != b[2])
