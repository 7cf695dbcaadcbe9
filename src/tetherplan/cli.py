"""The ``tetherplan`` command line.  Bad input ends in one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import sys

from .errors import TetherplanError


def _cmd_plan(args: argparse.Namespace) -> int:
    from .workcell import WorkCell

    cell = WorkCell.from_file(args.scene)
    if not cell.is_free(cell.robot.q_home):
        raise TetherplanError(f"{cell.scene.source}: the home configuration is in collision")
    print(f"work cell loaded from {cell.scene.source}: 12 joints, {len(cell.collision.geom.geometryObjects)} collision bodies")
    print(f"goal {args.goal}: regrasp planning is not available yet (see the planner issue)")
    return 1


def _cmd_check_scene(args: argparse.Namespace) -> int:
    from .workcell import WorkCell

    cell = WorkCell.from_file(args.scene)
    free = cell.is_free(cell.robot.q_home)
    print(f"{cell.scene.source}: valid; home configuration {'collision-free' if free else 'IN COLLISION'}")
    return 0 if free else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tetherplan", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    plan = sub.add_parser("plan", help="plan a tool re-posing task")
    plan.add_argument("--goal", default="3", help="goal pose number(s), e.g. 3 or 5,2")
    plan.add_argument("--scene", default=None, help="scene YAML (default: config/scene.yaml)")
    plan.set_defaults(func=_cmd_plan)
    scene = sub.add_parser("scene", help="validate a scene file and check the home configuration")
    scene.add_argument("--scene", default=None)
    scene.set_defaults(func=_cmd_check_scene)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except TetherplanError as exc:
        print(f"tetherplan: error: {exc}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":
    sys.exit(main())
