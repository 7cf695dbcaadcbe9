"""The runnable examples in docs/api.md stay runnable."""

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def examples():
    return re.findall(r"```python\n(.*?)```", (DOCS / "api.md").read_text(), re.S)


def test_plan_example_runs(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(examples()[0], "docs/api.md", "exec"), {})
    out = capsys.readouterr().out
    assert "○ success" in out and "max θ" in out
    assert (tmp_path / "plan.json").is_file()


def test_plan_example_audits_the_written_file(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(examples()[0], "docs/api.md", "exec"), {})
    assert "check: success 0 collisions" in capsys.readouterr().out


def test_transfer_example_runs(capsys):
    exec(compile(examples()[1], "docs/api.md", "exec"), {})
    out = capsys.readouterr().out
    assert out.startswith("straight move:") and "valid False" in out
    assert "DensePath" in out and "relaxed+revalidated" in out


def test_plugin_example_runs(capsys):
    exec(compile(examples()[2], "docs/api.md", "exec"), {})
    out = capsys.readouterr().out
    assert out.startswith("KPIECE1") and "metadata: True" in out


def test_trajectory_and_physics_example_runs(capsys):
    exec(compile(examples()[3], "docs/api.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith("samples") and out[1].startswith("0.0 [] {'near_tool_m': ")  # a proposed plan: no contact, no wrap


def test_api_examples_import_only_the_public_package():
    for code in examples():
        imports = re.findall(r"^(?:from|import) (\S+)", code, re.M)
        assert set(imports) <= {"tetherplan", "numpy"}, imports


def test_plan_format_doc_holds_the_schema_the_code_checks():
    import json

    from tetherplan.io.plan_file import PLAN_SCHEMA

    text = (DOCS / "plan-format.md").read_text()
    documented = json.loads(re.search(r"```json\n(.*?)```", text, re.S).group(1))
    assert documented == PLAN_SCHEMA
