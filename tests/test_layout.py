"""The package's layering: data flows config → scene → cable → motion → trajectory → regrasp → plan → analysis → viz → serve."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import tetherplan

ROOT = Path(tetherplan.__file__).parent
# Stage of each module (by dotted prefix, longest match wins); a module may import only from stages <= its own.
STAGES = {
    "errors": 0,
    "defaults": 0,
    "kernels": 0,
    "lru": 0,
    "memory": 0,
    "_kernels": 0,
    "io.schema": 0,
    "io.files": 0,
    "io.options": 0,
    "io.cache": 0,
    "scene": 1,
    "cable": 2,
    "io.task_file": 2,
    "motion": 3,
    "trajectory.timed": 3,
    "io.plan_file": 3,
    "trajectory": 4,
    "regrasp": 5,
    "io.export": 5,
    "analysis": 6,
    "physics": 6,
    "viz": 7,
    "serve": 8,
    "cli": 9,
    "__init__": 10,
}


def stage(dotted: str) -> int:
    keys = [k for k in STAGES if dotted == k or dotted.startswith(k + ".")]
    return STAGES[max(keys, key=len)]


def modules():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = [p for p in rel.parts if p != "__init__"] or ["__init__"]
        yield ".".join(parts), path


def imported(name: str, path: Path):
    package = name.split(".")[:-1] if path.name != "__init__.py" else name.split(".")
    if name == "__init__":
        package = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - node.level + 1]
            target = ".".join([*base, *(node.module.split(".") if node.module else [])])
            yield (target or node.names[0].name), node.lineno


@pytest.mark.parametrize("name,path", list(modules()), ids=lambda x: str(x))
def test_no_module_imports_from_a_later_stage(name, path):
    if name.endswith("__init__") or name in (
        "scene",
        "cable",
        "motion",
        "trajectory",
        "regrasp",
        "io",
        "analysis",
        "physics",
        "viz",
        "serve",
    ):
        return
    for target, line in imported(name, path):
        assert stage(target) <= stage(name), f"{path.name}:{line} imports {target} (stage {stage(target)} > {stage(name)})"


def test_import_has_no_side_effects_on_ompl_or_matplotlib():
    code = (
        "import ompl.util as ou, matplotlib; level = ou.getLogLevel(); backend = matplotlib.get_backend();"
        "import tetherplan, tetherplan.viz.plots, tetherplan.motion.search;"
        "assert ou.getLogLevel() == level, 'OMPL log level changed';"
        "assert matplotlib.get_backend() == backend, 'matplotlib backend changed'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_public_api_is_complete():
    for name in (
        "plan_task",
        "Planner",
        "Plan",
        "read_plan",
        "write_plan",
        "verify",
        "CableValidityChecker",
        "CableMotionValidator",
        "PLANNERS",
        "Trajectory",
        "export",
        "simulate",
    ):
        assert name in tetherplan.__all__ and getattr(tetherplan, name) is not None
    assert tetherplan.__version__
    with pytest.raises(AttributeError):
        tetherplan.nonexistent  # noqa: B018
