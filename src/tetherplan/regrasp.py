"""The regrasp graph: grasps at key poses, searched for the sequence with the fewest key poses.

Vertices are nodes (arm, grasp, key pose).  A *transfer* edge joins two nodes of the same
arm and grasp at different key poses (weight 1: one more key pose); a *handover* edge joins
a left and a right node at the same handover pose (weight 0.1: below one key pose).  A source feeds the pick
arm's nodes at the start pose and the place arm's nodes at the goal drain into a sink, so the
cheapest source-sink path has the fewest key poses.  Ties are broken at random with the
task's seed by a small random perturbation of the weights.  Handover pairs are filtered
cheaply up front (jaw centres apart); whatever the motion planner later finds infeasible
is removed with :meth:`RegraspGraph.remove` before searching again.
"""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np

from .geometry import invert
from .grasps import Grasp
from .keyposes import KeyPose, Node

SOURCE, SINK = "source", "sink"
MIN_JAW_DISTANCE = 0.07  # m between the two TCPs of a handover pair
HANDOVER_WEIGHT = 0.1  # < 1, so key poses dominate, yet a needless extra handover costs


class NoSequence(Exception):
    """No chain of key poses links the start to the goal any more."""


class RegraspGraph:
    def __init__(self, poses: list[KeyPose], nodes: dict, grasps: list[Grasp], pick_arms, place_arm: str, seed: int):
        """``nodes[(arm, pose_index)]`` maps grasp id -> Node; pose 0 is the start, the last the goal."""
        self.poses, self.nodes = poses, nodes
        self.rng = np.random.default_rng(seed)
        self.graph = nx.DiGraph()
        start, goal = 0, len(poses) - 1
        tcp_in_tool = np.array([invert(g.tcp_T_tool)[:3, 3] for g in grasps])
        for (arm, p), by_grasp in nodes.items():
            for gid, node in by_grasp.items():
                if p == start and arm in pick_arms:
                    self._edge(SOURCE, self.key(node), 0.0, "pick")
                if p == goal and arm == place_arm:
                    self._edge(self.key(node), SINK, 0.0, "place")
        for arm in {a for a, _ in nodes}:
            grasp_ids = set().union(*(set(nodes.get((arm, p), {})) for p in range(len(poses))))
            for gid in grasp_ids:
                at = [p for p in range(len(poses)) if gid in nodes.get((arm, p), {})]
                for p1, p2 in itertools.permutations(at, 2):
                    if p1 != goal and p2 != start:
                        self._edge((arm, gid, p1), (arm, gid, p2), 1.0, "transfer")
        for p, pose in enumerate(poses):
            if pose.kind != "handover":
                continue
            left, right = nodes.get(("left", p), {}), nodes.get(("right", p), {})
            for gl, gr in itertools.product(left, right):
                if np.linalg.norm(tcp_in_tool[gl] - tcp_in_tool[gr]) >= MIN_JAW_DISTANCE:
                    self._edge(("left", gl, p), ("right", gr, p), HANDOVER_WEIGHT, "handover")
                    self._edge(("right", gr, p), ("left", gl, p), HANDOVER_WEIGHT, "handover")

    @staticmethod
    def key(node: Node) -> tuple:
        return (node.arm, node.grasp, node.pose)

    def node(self, key: tuple) -> Node:
        arm, gid, p = key
        return self.nodes[(arm, p)][gid]

    def _edge(self, a, b, weight: float, kind: str) -> None:
        self.graph.add_edge(a, b, weight=weight + 1e-3 * self.rng.random(), kind=kind)

    def search(self) -> list[tuple]:
        """Node keys of a cheapest source-sink path (fewest key poses, ties at random)."""
        try:
            path = nx.dijkstra_path(self.graph, SOURCE, SINK, weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            raise NoSequence("no chain of key poses links the start to the goal") from None
        return path[1:-1]

    def remove(self, a, b=None) -> None:
        """Drop an edge (a, b), or the node a with all its edges."""
        if b is None:
            if a in self.graph:
                self.graph.remove_node(a)
        elif self.graph.has_edge(a, b):
            kind = self.graph.edges[a, b]["kind"]
            self.graph.remove_edge(a, b)
            if kind == "handover" and self.graph.has_edge(b, a):
                self.graph.remove_edge(b, a)

    @staticmethod
    def key_pose_count(path: list[tuple]) -> int:
        """Key poses visited: the start plus one per transfer (a handover stays at its pose)."""
        return 1 + sum(1 for a, b in zip(path, path[1:]) if a[2] != b[2])
