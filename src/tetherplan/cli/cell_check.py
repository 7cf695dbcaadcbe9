"""``tetherplan cell check`` (``tetherplan scene`` before release 0.10): a cell file checked and described."""

from __future__ import annotations

import argparse
import sys


def run(args: argparse.Namespace) -> int:
    from ..cell.query import CollisionQuery
    from ..service.cells import CELLS

    cell = CELLS.get(args.cell)
    robot, config = cell.robot, cell.config
    for arm, joints in ((arm, a.joints) for arm, a in config.arms.items()):
        tcp = robot.tcp_pose(robot.q_home, arm)[:3, 3]
        print(
            f"{arm:<6} {len(joints)} joints ({joints[0]} … {joints[-1]}), IK {config.arms[arm].ik}, home TCP at {[round(float(v), 3) for v in tcp]} m"
        )
    srdf = config.srdf or "sampled (no robot.srdf)"
    print(
        f"bodies {len(set(cell.collision.body.values()))} ({len(config.obstacles)} obstacles), {len(cell.collision.disabled)} pairs disabled ({srdf})"
    )
    hits = cell.prepare(CollisionQuery(cable=False)).touching(robot.q_home)
    if hits:  # exit code 1 (docs/config.md, "Checking a cell"): the file reads, its home does not work
        print(
            f"{config.source}: the file reads, but its home configuration collides: {', '.join(f'{a} with {b}' for a, b in hits)} "
            "(change robot.arms.*.home_deg)"
        )
        return 1
    print(f"{config.source}: valid; home configuration collision-free")
    return 0


def run_scene(args: argparse.Namespace) -> int:
    """``tetherplan scene``, the name of ``cell check`` before release 0.10: it still works, and says so."""
    print("tetherplan: warning: tetherplan scene is deprecated: use tetherplan cell check", file=sys.stderr)
    return run(args)
