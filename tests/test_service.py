"""The application service: the process's work cells, by their cell file and its content."""

import shutil
from pathlib import Path

from tetherplan.cell.config import DEFAULT_CONFIG_DIR
from tetherplan.service.cells import Cells

REPO_FILES = ("config", "urdf")


def _checkout(root: Path) -> Path:
    """A copy of the repository's cell files (the dual UR3's names its SRDF and poses relative to itself)."""
    for name in REPO_FILES:
        shutil.copytree(DEFAULT_CONFIG_DIR.parent / name, root / name)
    return root / "config" / "cells" / "dual_ur3.yaml"


def test_one_cell_per_file_and_content(tmp_path):
    cells = Cells()
    a, b = _checkout(tmp_path / "a"), _checkout(tmp_path / "b")
    assert a.read_bytes() == b.read_bytes()
    first = cells.get(a)
    assert cells.get(a) is first  # parsed and built once
    other = cells.get(b)  # the same bytes, another directory: its own files
    assert other is not first and other.config.source.resolve() == b.resolve()
    a.write_text(a.read_text().replace("tension_n: 10.0", "tension_n: 12.0"))
    edited = cells.get(a)
    assert edited is not first and edited.config.tension == 12.0 and edited.digest != first.digest


def test_a_file_the_cell_names_edited_builds_the_cell_again(tmp_path):
    """The cell file unchanged, its SRDF edited on disk: the cell is built again, its digest the new files'."""
    cells = Cells()
    path = _checkout(tmp_path)
    first = cells.get(path)
    srdf = tmp_path / "urdf" / "dual_ur3.srdf"
    srdf.write_text(srdf.read_text() + "\n<!-- edited -->\n")
    again = cells.get(path)
    assert again is not first and again.digest != first.digest
    assert cells.get(path) is again
