"""Cell files for tests: the default cell's data with its file references made absolute, so a test
can change a key and write the result anywhere."""

from pathlib import Path

import yaml

from tetherplan.cell.config import DEFAULT_CELL


def _absolute(holder: dict, key: str, base: Path) -> None:
    if key in holder and not holder[key].startswith("package://"):
        holder[key] = str((base / holder[key]).resolve())


def cell_data(source: Path = DEFAULT_CELL) -> dict:
    data = yaml.safe_load(Path(source).read_text())
    base = Path(source).parent
    robot = data["robot"]
    for key in ("urdf", "srdf"):
        _absolute(robot, key, base)
    for arm in robot["arms"].values():
        _absolute(arm, "urdf", base)
    for obstacle in data.get("obstacles", []):
        _absolute(obstacle, "file", base)
    for key in ("poses", "grasps"):
        _absolute(data, key, base)
    return data


class _NoAliases(yaml.SafeDumper):
    """Shared lists written out each time (tetherplan refuses YAML aliases)."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def write_cell(folder: Path, data: dict, name: str = "cell.yaml") -> Path:
    path = Path(folder) / name
    path.write_text(yaml.dump(data, Dumper=_NoAliases, sort_keys=False))
    return path
