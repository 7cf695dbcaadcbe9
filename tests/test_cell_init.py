"""``tetherplan cell init`` from example-robot-data's URDFs: a two-Panda cell (its fingers measured from the URDF) and a
two-UR5 cell that pass ``scene``, plan ``--goal 1`` and pass ``check``; the Panda's exports name ``panda_joint1…7``."""

import json
import subprocess
import sys

import pytest
import yaml

from tetherplan.errors import ConfigError
from tetherplan.service.cell_init import Layout, init_cell

PANDA = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
UR5 = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tetherplan.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module", params=[("panda", PANDA, "panda_hand"), ("ur5", UR5, "tool0")], ids=["panda", "ur5"])
def initialised(request, tmp_path_factory):
    name, urdf, flange = request.param
    folder = tmp_path_factory.mktemp(name)
    run = cli("cell", "init", "--urdf", urdf, "--flange", flange, "--out", str(folder / f"{name}.yaml"))
    assert run.returncode == 0, run.stderr
    return name, folder, run.stdout


def test_the_cell_passes_scene_plans_goal_1_and_passes_check(initialised):
    name, folder, stdout = initialised
    cell = folder / f"{name}.yaml"
    assert "goal 1 plans" in stdout and (folder / f"{name}_poses.yaml").is_file() and (folder / f"{name}.srdf").is_file()
    scene = cli("scene", "--cell", str(cell))
    assert scene.returncode == 0 and "valid; home configuration collision-free" in scene.stdout, scene.stdout + scene.stderr
    plan = cli("plan", "--cell", str(cell), "--goal", "1", "--out", str(folder / "plan.json"))
    assert plan.returncode == 0 and "success" in plan.stdout, plan.stdout + plan.stderr
    check = cli("check", str(folder / "plan.json"))
    assert check.returncode == 0, check.stdout


def test_the_panda_gripper_is_measured_and_its_exports_use_its_own_joint_names(initialised):
    name, folder, _ = initialised
    if name != "panda":
        pytest.skip("the Panda's gripper and names")
    data = yaml.safe_load((folder / "panda.yaml").read_text())
    gripper = data["gripper"]
    assert gripper["finger_joints"]["left"] == {"panda_finger_joint1": 1, "panda_finger_joint2": 1}
    assert gripper["stroke_m"] == pytest.approx(0.08) and gripper["zero_opening_m"] == 0.0
    assert gripper["tcp_z_m"] == pytest.approx(0.1034)  # the URDF's panda_hand_tcp
    plan = folder / "plan.json"
    if not plan.is_file():
        assert cli("plan", "--cell", str(folder / "panda.yaml"), "--goal", "1", "--out", str(plan)).returncode == 0
    run = cli("export", str(plan), "--format", "trajectory-json", "--out", str(folder / "arm.json"))
    assert run.returncode == 0, run.stderr
    for arm in ("left", "right"):
        names = json.loads((folder / f"arm_{arm}.json").read_text())["joint_names"]
        assert names == [f"panda_joint{k}" for k in range(1, 8)]
    assert json.loads(plan.read_text())["joint_names"][0] == "left_panda_joint1"  # the plan keeps the cell's names


def test_cell_init_refuses_a_flange_the_urdf_lacks_and_writes_nothing(tmp_path):
    with pytest.raises(ConfigError, match="--flange: .* has no link 'panda_wrist'"):
        init_cell(PANDA, "panda_wrist", tmp_path / "c.yaml", Layout())
    assert not list(tmp_path.iterdir())
    run = cli("cell", "init", "--urdf", PANDA, "--flange", "panda_wrist", "--out", str(tmp_path / "c.yaml"))
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "panda_wrist" in run.stderr
