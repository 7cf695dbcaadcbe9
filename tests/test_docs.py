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


def test_transfer_example_runs(capsys):
    exec(compile(examples()[1], "docs/api.md", "exec"), {})
    out = capsys.readouterr().out
    assert out.startswith("TransferPath") and "max Γ" in out
