"""The package's layering, as the README's "Layout" table states it: every import of every file read, none upward,
no two files and no two packages importing each other."""

import ast
import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

import tetherplan

REPO = Path(__file__).resolve().parents[1]
# The sources beside this test (the installed copy when the tests run from a wheel's unpacked tree).
ROOT = REPO / "src" / "tetherplan" if (REPO / "src" / "tetherplan").is_dir() else Path(tetherplan.__file__).parent
README = REPO / "README.md"
COMPILED = {"_kernels"}  # extension modules: no source to read


def readme_layers(text: str) -> list[list[str]]:
    """The README's layers, bottom first: per row of the table between the layer markers, its modules (the names
    in backticks of its second column)."""
    block = re.search(r"<!-- layers -->(.*?)<!-- /layers -->", text, re.S)
    assert block, "README.md: the Layout section must hold its layer table between <!-- layers --> markers"
    rows = [line.split("|") for line in block.group(1).strip().splitlines()[2:]]
    return [re.findall(r"`([^`]+)`", row[2]) for row in rows]


LAYERS = readme_layers(README.read_text())


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package by dotted name ("" for the package itself)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = [p for p in path.relative_to(root).with_suffix("").parts if p != "__init__"]
        out[".".join(parts)] = path
    return out


def imports(name: str, path: Path, known: set[str]):
    """(module imported, line) for every import of the package in a file: absolute and relative, each name of a
    ``from x import a, b`` (a name that is a module counts as that module), at the top, inside functions and under
    TYPE_CHECKING alike."""
    package = name.split(".") if path.name == "__init__.py" and name else name.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join([*base, *(node.module.split(".") if node.module else [])])
            elif node.module == "tetherplan" or (node.module or "").startswith("tetherplan."):
                module = node.module[len("tetherplan") + 1 :]
            else:
                continue
            for alias in node.names:
                full = f"{module}.{alias.name}" if module else alias.name
                yield (full if full in known else module), node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "tetherplan" or alias.name.startswith("tetherplan."):
                    yield alias.name[len("tetherplan.") :], node.lineno  # "": the package, i.e. its public API
        elif isinstance(node, ast.Call) and _dynamic_import(node):
            yield node.args[0].value[len("tetherplan.") :], node.lineno


def _dynamic_import(call: ast.Call) -> bool:
    """``importlib.import_module("tetherplan.x")`` or ``__import__("tetherplan.x")`` with the name written out."""
    func = call.func
    named = (isinstance(func, ast.Attribute) and func.attr == "import_module") or (
        isinstance(func, ast.Name) and func.id in ("import_module", "__import__")
    )
    first = call.args[0] if call.args else None
    return (
        named
        and isinstance(first, ast.Constant)
        and isinstance(first.value, str)
        and (first.value == "tetherplan" or first.value.startswith("tetherplan."))
    )


def layer(module: str) -> int:
    """The index of the module's layer: its own entry in the table, else its package's."""
    for candidate in (module, module.split(".")[0]):
        for k, names in enumerate(LAYERS):
            if candidate in names or (candidate == "" and "__init__" in names):
                return k
    raise AssertionError(f"{module or '__init__'} is in no layer of README.md's Layout table: add it where it belongs")


def scan(root: Path = ROOT) -> list[tuple[str, str, int]]:
    """(importer, imported, line) for every import between the package's modules."""
    files = module_files(root)
    known = set(files) | COMPILED
    edges = []
    for name, path in files.items():
        for target, line in imports(name, path, known):
            assert target in known, f"{path}:{line} imports {target}, which is not a module of the package"
            edges.append((name, target, line))
    return edges


def upward(edges) -> list[str]:
    return [
        f"{a or '__init__'}:{line} imports {b or 'tetherplan (the package)'} (layer {layer(b)} > {layer(a)})"
        for a, b, line in edges
        if layer(b) > layer(a)
    ]


def cycles(pairs) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan)."""
    graph = defaultdict(set)
    for a, b in pairs:
        if a != b:
            graph[a].add(b)
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v), on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
                on.discard(component[-1])
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def package(module: str) -> str:
    return module.split(".")[0] if "." in module else module


def test_the_readme_names_every_module_once():
    names = [n for row in LAYERS for n in row]
    assert len(names) == len(set(names)), "a module is in two layers of README.md's table"
    for module in module_files():
        layer(module)


def test_no_module_imports_from_a_later_layer():
    assert upward(scan()) == []


def test_no_files_import_each_other():
    assert cycles((a, b) for a, b, _ in scan()) == []


def test_no_packages_import_each_other():
    assert cycles((package(a), package(b)) for a, b, _ in scan()) == []


def test_the_scan_catches_a_function_local_import_from_the_lowest_module_up_to_the_front_end(tmp_path):
    """A copy of the package whose errors.py imports the serve app inside a function, absolutely, as a second name
    of one statement: the scan finds the upward import and the cycle it closes."""
    copy = tmp_path / "tetherplan"
    for path in ROOT.rglob("*.py"):
        target = copy / path.relative_to(ROOT)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(path.read_text())
    errors = copy / "errors.py"
    errors.write_text(errors.read_text() + "\n\ndef _sneak():\n    from tetherplan.serve import draft, app\n")
    defaults = copy / "defaults.py"
    defaults.write_text(defaults.read_text() + "\n\ndef _api():\n    import tetherplan\n\n    return tetherplan\n")
    lru = copy / "lru.py"
    lru.write_text(
        lru.read_text() + "\n\ndef _viewer():\n    import importlib\n\n    return importlib.import_module('tetherplan.viz.plots')\n"
    )
    edges = scan(copy)
    assert any(line.startswith("errors:") and "serve.app" in line for line in upward(edges))
    assert any(line.startswith("defaults:") and "the package" in line for line in upward(edges))  # the package itself
    assert any(line.startswith("lru:") and "viz.plots" in line for line in upward(edges))
    assert any("errors" in c and "serve.app" in c for c in cycles((a, b) for a, b, _ in edges))
    (copy / "stray.py").write_text("X = 1\n")
    with pytest.raises(AssertionError, match="stray is in no layer"):
        [layer(m) for m in module_files(copy)]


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


def test_names_of_earlier_releases_still_work_and_say_what_they_are_now():
    """Release 0.10 named the cell one way: the old names return the new objects with a DeprecationWarning."""
    import tetherplan as tp

    with pytest.warns(DeprecationWarning, match="tetherplan.load_scene is now tetherplan.load_cell"):
        assert tp.load_scene is tp.load_cell
    with pytest.warns(DeprecationWarning, match="SceneConfig is now tetherplan.CellConfig"):
        assert tp.SceneConfig is tp.CellConfig
    task = tp.task_for_goals([3])
    with pytest.warns(DeprecationWarning, match=r"Task.scene is Task.cell since 0.10"):
        assert task.scene is task.cell


def test_no_file_is_over_its_size_limit():
    """One job per file: no Python module over 500 lines, no C++ source over 700 (docs/architecture.md)."""
    limits = {".py": 500, ".pyi": 500, ".cpp": 700, ".hpp": 700}
    over = [
        f"{path.relative_to(ROOT)}: {n} lines"
        for path in sorted(ROOT.rglob("*"))
        if path.suffix in limits and (n := len(path.read_text().splitlines())) > limits[path.suffix]
    ]
    assert not over, over


def test_the_package_of_earlier_releases_imports_as_the_cell_package_with_a_warning():
    """``tetherplan.scene`` (before 0.10) is ``tetherplan.cell``: its modules are the same module objects, not
    second copies, which keep their own spec; its old names give the new ones; a module it never had is not found
    under the name asked for.  In a fresh interpreter, so no other test sees the old names imported."""
    code = """
import importlib, importlib.resources, warnings
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as said:
    import tetherplan.cell.collision, tetherplan.cell.config
    assert importlib.import_module("tetherplan.scene.collision") is tetherplan.cell.collision
    from tetherplan.scene.config import load_scene
assert load_scene is tetherplan.cell.config.load_cell
assert tetherplan.cell.collision.__spec__.name == "tetherplan.cell.collision"
assert importlib.resources.files("tetherplan.cell").is_dir()
assert importlib.reload(tetherplan.cell.config).__name__ == "tetherplan.cell.config"
try:
    import tetherplan.scene.nothing
except ModuleNotFoundError as exc:
    assert exc.name == "tetherplan.scene.nothing", exc.name
print("|".join(str(w.message) for w in said))
"""
    said = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert said.returncode == 0, said.stderr
    assert said.stdout.strip().split("|") == [
        "tetherplan.scene is tetherplan.cell since 0.10",
        "tetherplan.scene.collision is tetherplan.cell.collision since 0.10",
        "tetherplan.scene.config is tetherplan.cell.config since 0.10",
        "load_scene (of tetherplan.cell.config) is load_cell since 0.10",
    ]
    with pytest.raises(AttributeError, match="has no attribute 'nothing'"):
        import tetherplan.cell.config

        tetherplan.cell.config.nothing  # noqa: B018
