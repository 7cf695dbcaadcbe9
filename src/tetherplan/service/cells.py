"""The process's work cells: each cell file parsed and built once, found again by its content."""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

from ..cell.config import DEFAULT_CELL, cell_digest, load_cell
from ..cell.workcell import WorkCell
from ..errors import ConfigError
from ..lru import Lru
from ..model.plan import Plan

MAX_CELLS = 4  # ~100 MB each with their planners' state


class Cells:
    """Work cells by their cell file and its content: a cell file edited on disk is another cell.  The path is part
    of the key because a cell file names its URDF, SRDF, poses and meshes relative to itself: two files of the same
    bytes in two directories are two cells."""

    def __init__(self, size: int = MAX_CELLS):
        self._cells = Lru(size)

    def get(self, path: Path | str | None = None, overrides: tuple = ()) -> WorkCell:
        """The work cell of the cell file ``path`` (None: the default cell) with ``overrides`` set over its values."""
        source = Path(path) if path is not None else DEFAULT_CELL
        try:
            content = hashlib.sha256(source.read_bytes()).hexdigest()
        except OSError:
            return WorkCell(load_cell(source, overrides))  # which says what is wrong with the file
        key, build = (source.resolve(), content, overrides), lambda: _built(source, overrides)
        cell = self._cells.get(key, build)
        if cell.digest != cell_digest(cell.config):  # a file the cell file names (URDF, mesh) changed: build again
            self._cells = Lru(self._cells.size)
            cell = self._cells.get(key, build)
        return cell

    def of_plan(self, plan: Plan, path: str | None, plan_path: str) -> WorkCell:
        """The cell the plan was made in: ``path`` (``--cell``), else the plan's recorded cell file, else the default.
        A cell of other joints is refused, and so is one whose files differ from the recorded digest — unless the
        recorded file is gone (a plan of release 0.8, whose config/scene.yaml is now config/cells/dual_ur3.yaml)
        and ``path`` names the one to use: then a warning."""
        recorded = plan.cell.get("path")
        gone = bool(recorded) and not Path(recorded).is_file()
        explicit = path is not None
        if path is None and recorded and not gone:
            path = recorded
        cell = self.get(path)
        if not same_joints(plan, cell):
            count = len(plan.joint_names) or plan.segments[0].q.shape[1]
            first = f" ({plan.joint_names[0]} …)" if plan.joint_names else ""
            raise ConfigError(
                f"{plan_path}: made for {count} joints{first}; the cell {cell.config.source} has "
                f"{cell.robot.nq} ({cell.robot.joint_names[0]} …): give the plan's cell with --cell"
            )
        digest = plan.cell.get("digest")
        if digest and digest != cell.digest:
            if gone and explicit:
                print(
                    f"warning: {plan_path}: made in {recorded}, which no longer exists; using {cell.config.source} (its joints match)",
                    file=sys.stderr,
                )
                return cell
            advice = "it no longer exists: give the cell file to use with --cell" if gone else "give the plan's cell with --cell"
            raise ConfigError(
                f"{plan_path}: made in the cell with digest {digest} ({recorded}), but {cell.config.source} has digest {cell.digest}; {advice}"
            )
        return cell


def _built(source: Path, overrides: tuple) -> WorkCell:
    """A new work cell, its digest read now: the files as they are when it is built (the digest is read lazily)."""
    cell = WorkCell(load_cell(source, overrides))
    cell.digest  # noqa: B018
    return cell


def same_joints(plan: Plan, cell: WorkCell) -> bool:
    """The plan's joints are the cell's: by name, or (files without names) by count."""
    if plan.joint_names:
        return plan.joint_names == cell.robot.joint_names
    return not plan.segments or plan.segments[0].q.shape[1] == cell.robot.nq


CELLS = Cells()  # the process's (one thread's: a bench thread keeps a Cells of its own)
