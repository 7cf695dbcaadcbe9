"""Generated tasks: drawn within reach and under θ_t; every one is planned and checked, fails with its
failures listed, or is refused for a reason of the documented list (docs/config.md)."""

import contextlib
import io
import re

import numpy as np
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

import tetherplan as tp
from tetherplan.cell.geometry import pose_from_dict
from tetherplan.cli import main
from tetherplan.regrasp.keyposes import pose_bending_deg

REFUSALS = (
    r"the cable bends [\d.]+ deg at the pose itself, over the [\d.]+ deg threshold",
    r"the hanging cable would pay out [\d.]+ m there \([\d.]+ m straight\); the balancer allows [\d.]+–[\d.]+ m "
    r"\(its stops at [\d.]+ and [\d.]+ m, balancer\.stop_margin_m [\d.]+ m inside\)",
    r"the cable would leave the balancer's eyelet [\d.]+ deg from straight down \(balancer\.max_exit_angle_deg: [\d.]+\)",
    r"the connection point would be [\d.]+ cm above the balancer's eyelet \(the cable leaves it downwards\)",
    r"the (tool|cable) there collides with [\w, ()]+, the arms at home",
    r"the cable there is within [\w., ]+ \(clearance [\d.]+ cm\), the (left |right )?arms? at home",
    r"the (left|right) arm has no collision-free grasp there",
)


def test_the_generator_draws_the_same_tasks_for_a_seed_within_the_limits(cell):
    tasks = tp.generate_tasks(cell, 20, seed=3)
    assert tasks == tp.generate_tasks(cell, 20, seed=3) != tp.generate_tasks(cell, 20, seed=4)
    for task in tasks:
        for pose in (task["start"], *task["goals"]):
            T = pose_from_dict(pose)
            assert pose_bending_deg(cell, T) <= 120.0
            assert 0.3 <= np.linalg.norm(cell.anchor - T[:3, 3]) <= 1.3


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_a_generated_task_is_planned_failed_or_refused_for_a_listed_reason(cell, tmp_path_factory, seed):
    folder = tmp_path_factory.mktemp("gen")
    path, out = folder / "task.yaml", folder / "plan.json"
    path.write_text(yaml.safe_dump(tp.generate_tasks(cell, 1, seed)[0]))
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
        code = main(["plan", "--task", str(path), "--out", str(out)])
    if code == 0:
        assert tp.verify(cell, tp.read_plan(out)).passed
    elif code == 1:
        assert tp.read_plan(out).failures
    else:
        (line,) = stderr.getvalue().strip().splitlines()
        assert code == 2 and any(re.search(f": (start|goal1): {r}$", line) for r in REFUSALS), line
